"""``pneuhaptic bench``: one of the paper's bench procedures on the twin, to a log."""

from __future__ import annotations

import argparse
from typing import Any

from .common import info, load_params, positive


def add_parser(sub: Any) -> None:
    """Add the ``bench`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("bench", help="run one of the paper's bench procedures on the twin",
                       description="force: quasi-static 20 mm compressions at regulated 0-10 psi; "
                                   "flow: outlet duty ramps at 10-1 psi or inlet fills at 10-100 %% "
                                   "duty; sweep: closed-loop pressure stepped sine; volume: sealed "
                                   "compression.")
    p.add_argument("procedure", choices=["force", "flow", "sweep", "volume"])
    p.add_argument("--out", required=True, metavar="LOG", help="log to write (.csv or .parquet)")
    p.add_argument("--valve", choices=["in", "out"], default="out", help="flow test valve")
    p.add_argument("--pwm-hz", type=positive("--pwm-hz"), metavar="HZ", help="PWM frequency [Hz]")
    p.add_argument("--offset-psi", type=float, default=5.0, help="sweep offset [psi gauge]")
    p.add_argument("--amplitude-psi", type=positive("--amplitude-psi"), default=1.0,
                   help="sweep amplitude [psi]")
    p.add_argument("--params", metavar="TOML", help="twin parameters")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--quick", action="store_true", help="shortened protocol (for tests)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the procedure and write its log.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from .. import __version__
    from ..bench.procedures import run_procedure
    from ..io.logs import write_log

    params = load_params(args.params, args.pwm_hz)
    log = run_procedure(args.procedure, params, valve=args.valve, offset_psi=args.offset_psi,
                        amplitude_psi=args.amplitude_psi, seed=args.seed, quick=args.quick)
    log.metadata["software"] = f"pneuhaptic {__version__}"
    write_log(log.frame, args.out, metadata=log.metadata)
    info(f"wrote {args.out} ({len(log.frame)} samples, {args.procedure} procedure)")
    return 0
