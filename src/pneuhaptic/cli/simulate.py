"""``pneuhaptic simulate``: open-loop run of the twin, log to CSV/Parquet."""

from __future__ import annotations

import argparse
from typing import Any

from .common import emit_json, info, load_params, percent, positive


def add_parser(sub: Any) -> None:
    """Add the ``simulate`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("simulate", help="open-loop run of the twin, log to CSV/Parquet",
                       description="Run the twin with constant valve duties while the AFS robot "
                                   "imposes a compression profile.")
    p.add_argument("--profile", choices=["ramp", "triangle", "afs", "hold", "sine", "file"],
                   default="ramp", help="compression profile (default ramp)")
    p.add_argument("--rate-mm-s", type=positive("--rate-mm-s"), default=20.0, metavar="MM_S",
                   help="compression rate [mm/s] (default 20)")
    p.add_argument("--depth-mm", type=float, default=20.0, metavar="MM",
                   help="compression depth [mm] (default 20)")
    p.add_argument("--cycles", type=int, default=1, help="cycles of triangle/afs profiles")
    p.add_argument("--hold-s", type=float, default=0.0, metavar="S",
                   help="holds of triangle/afs profiles [s]")
    p.add_argument("--hold-at-depth", action="store_true", help="hold profile at --depth-mm")
    p.add_argument("--frequency-hz", type=positive("--frequency-hz"), default=1.0,
                   help="sine profile frequency [Hz]")
    p.add_argument("--profile-file", metavar="CSV", help="profile from a log with time_s, z_mm")
    p.add_argument("--duration-s", type=positive("--duration-s"), metavar="S",
                   help="simulated time [s] (default: the profile's)")
    p.add_argument("--duty-in", type=percent("--duty-in"), default=0.0, metavar="PCT",
                   help="inlet valve duty [%%] (default 0)")
    p.add_argument("--duty-out", type=percent("--duty-out"), default=0.0, metavar="PCT",
                   help="outlet valves duty [%%] (default 0)")
    p.add_argument("--initial-psi", type=float, default=0.0, metavar="PSI",
                   help="initial bladder gauge pressure [psi]")
    p.add_argument("--pwm-hz", type=positive("--pwm-hz"), metavar="HZ",
                   help="PWM frequency [Hz] (default: the parameters', 40)")
    p.add_argument("--params", metavar="TOML", help="twin parameters (pneuhaptic params write)")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--out", metavar="LOG", help="write the log (.csv or .parquet) and a .json sidecar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the twin open loop and print the run's summary.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..experiments import simulate as sim

    params = load_params(args.params, args.pwm_hz)
    profile = sim.make_profile(args.profile, depth_mm=args.depth_mm, rate_mm_s=args.rate_mm_s,
                               cycles=args.cycles, hold_s=args.hold_s,
                               hold_at_depth=args.hold_at_depth, frequency_hz=args.frequency_hz,
                               duration_s=args.duration_s, profile_file=args.profile_file)
    result = sim.run(profile, duty_in_pct=args.duty_in, duty_out_pct=args.duty_out, params=params,
                     initial_psig=args.initial_psi, duration_s=args.duration_s, seed=args.seed,
                     out=args.out)
    if args.out:
        info(f"wrote {args.out} ({len(result)} samples) and {args.out}.json")
    summary = result.summary()
    if args.json:
        emit_json(summary)
    else:
        for k, v in summary.items():
            print(f"{k:>20}: {v:.4g}")
    return 0
