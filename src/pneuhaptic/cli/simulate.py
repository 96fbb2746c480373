"""``pneuhaptic simulate``: open-loop run of the twin, log to CSV/Parquet."""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import PneuhapticError
from .checks import (
    BYTES_PER_CSV_ROW,
    BYTES_PER_SAMPLE_IN_MEMORY,
    MAX_RUN_S,
    afs_duration_s,
    check_disk,
    check_duration,
    check_memory,
    check_out,
    check_pressure,
)
from .common import emit_json, info, load_params, number, percent
from .options import add_json_arg, add_params_arg, add_pwm_arg

#: Fastest compression rate a flag accepts [mm/s] (the AFS robot).
MAX_RATE_MM_S = 200.0
#: Deepest compression a flag accepts [mm] (the bladder's height).
MAX_DEPTH_MM = 25.0


def add_parser(sub: Any) -> None:
    """Add the ``simulate`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("simulate", help="open-loop run of the twin, log to CSV/Parquet",
                       description="Run the twin with constant valve duties while the AFS robot "
                                   "imposes a compression profile. With --out the log is streamed "
                                   "to disk as it is recorded (bounded memory, however long the "
                                   "run; a killed run leaves a readable <LOG>.partial.csv).")
    p.add_argument("--profile", choices=["ramp", "triangle", "afs", "hold", "sine", "file"],
                   default="ramp", help="compression profile")
    p.add_argument("--rate-mm-s", type=number(unit="mm/s", lo=0.01, hi=MAX_RATE_MM_S),
                   default=20.0, metavar="MM_S", help="compression rate [mm/s]")
    p.add_argument("--depth-mm", type=number(unit="mm", lo=0.0, lo_open=True, hi=MAX_DEPTH_MM),
                   default=20.0, metavar="MM", help="compression depth [mm]")
    p.add_argument("--cycles", type=number(lo=1, hi=100000, integer=True), default=1,
                   help="cycles of triangle/afs profiles")
    p.add_argument("--hold-s", type=number(unit="s", lo=0.0, hi=MAX_RUN_S), default=0.0,
                   metavar="S", help="holds of triangle/afs profiles [s]")
    p.add_argument("--hold-at-depth", action="store_true", help="hold profile at --depth-mm")
    p.add_argument("--frequency-hz", type=number(unit="Hz", lo=0.0, lo_open=True, hi=100.0),
                   default=1.0, help="sine profile frequency [Hz]")
    p.add_argument("--profile-file", metavar="CSV", help="profile from a log with time_s, z_mm")
    p.add_argument("--duration-s", type=number(unit="s", lo=0.0, lo_open=True, hi=MAX_RUN_S),
                   metavar="S", help="simulated time [s] (default: the profile's)")
    p.add_argument("--duty-in", type=percent(), default=0.0, metavar="PCT",
                   help="inlet valve duty [%%]")
    p.add_argument("--duty-out", type=percent(), default=0.0, metavar="PCT",
                   help="outlet valves duty [%%]")
    p.add_argument("--initial-psi", type=float, default=0.0, metavar="PSI",
                   help="initial bladder gauge pressure [psi], between 0 and the supply")
    add_pwm_arg(p)
    add_params_arg(p, "twin parameters (pneuhaptic params write)")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--out", metavar="LOG",
                   help="stream the log to this file (.csv or .parquet) with a .json sidecar")
    add_json_arg(p, "print the summary as JSON")
    p.set_defaults(func=run, check=check)


def _duration(args: argparse.Namespace) -> float:
    """The simulated time the flags ask for [s] (the profile's unless --duration-s)."""
    if args.duration_s is not None:
        return float(args.duration_s)
    if args.profile == "hold":
        return 2.0
    if args.profile == "sine":
        return 5.0
    if args.profile == "ramp":
        return args.depth_mm / args.rate_mm_s
    if args.profile in ("triangle", "afs"):
        return afs_duration_s(args.rate_mm_s, args.cycles, args.hold_s, args.depth_mm)
    return 0.0  # file: known once read


def check(args: argparse.Namespace) -> None:
    """Check the flags before the run: duration, memory or disk, pressures, output.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    params = load_params(args.params, args.pwm_hz)
    if (args.profile_file is not None) != (args.profile == "file"):
        raise PneuhapticError("--profile-file and --profile file go together: found "
                              f"--profile {args.profile} with --profile-file {args.profile_file}")
    check_duration("--duration-s/--rate-mm-s/--cycles/--hold-s", _duration(args))
    supply = params.environment.supply_psig
    check_pressure("--initial-psi", args.initial_psi, lo=0.0, hi=supply,
                   why=f"atmospheric pressure up to the supply of the twin, {supply:g} psig")
    if args.out is not None:
        check_out("--out", args.out)
    _check_size(args, _duration(args) * params.sensors.sample_rate_hz,
                "--profile-file" if args.profile == "file" else "--duration-s")


def _check_size(args: argparse.Namespace, n: float, flag: str) -> None:
    """Refuse a run of ``n`` samples that exceeds the memory budget (kept) or the disk (--out)."""
    if args.out is None:
        check_memory(args, flag, n * BYTES_PER_SAMPLE_IN_MEMORY,
                     f"the run records {n:.3g} samples in memory without --out",
                     "--out streams the log to disk in bounded memory")
    else:
        check_disk("--out", args.out, n * BYTES_PER_CSV_ROW * 2)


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
    from ..workflows import simulate as sim

    params = load_params(args.params, args.pwm_hz)
    profile = sim.make_profile(args.profile, depth_mm=args.depth_mm, rate_mm_s=args.rate_mm_s,
                               cycles=args.cycles, hold_s=args.hold_s,
                               hold_at_depth=args.hold_at_depth, frequency_hz=args.frequency_hz,
                               duration_s=args.duration_s, profile_file=args.profile_file)
    if args.profile == "file" and args.duration_s is None:  # its length is known once read
        check_duration("--profile-file", profile.duration_s)
        _check_size(args, profile.duration_s * params.sensors.sample_rate_hz, "--profile-file")
    result = sim.run(profile, duty_in_pct=args.duty_in, duty_out_pct=args.duty_out, params=params,
                     initial_psig=args.initial_psi, duration_s=args.duration_s, seed=args.seed,
                     out=args.out)
    if args.out:
        info(f"wrote {args.out} ({result.n_samples} samples) and {args.out}.json")
    summary = result.summary()
    if args.json:
        emit_json(summary)
    else:
        for k, v in summary.items():
            print(f"{k:>20}: {v:.4g}")
    return 0
