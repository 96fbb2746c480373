"""``pneuhaptic bench``: one of the paper's bench procedures on the twin, to a log."""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import PneuhapticError
from .checks import check_log_out, check_pressure
from .common import info, load_params, number
from .options import add_params_arg, add_pwm_arg

PROCEDURES = ("force", "flow", "sweep", "volume", "sealed", "step")
"""The bench procedures (``procedures.catalog.PROCEDURES``, spelled out here so that parsing the
command line does not import the twin; a test keeps the two equal)."""


def add_parser(sub: Any) -> None:
    """Add the ``bench`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("bench", help="run one of the paper's bench procedures on the twin",
                       description="force: quasi-static 20 mm compressions at regulated 0-10 psi; "
                                   "flow: outlet duty ramps at 10-1 psi or inlet fills at 10-100 % "
                                   "duty; sweep: closed-loop pressure stepped sine; volume: sealed "
                                   "compression at one rate; sealed: sealed compressions at 20 and 2 "
                                   "mm/s with holds (V0 and the heat-transfer time); step: duty "
                                   "steps of one valve (its dead time). The log is streamed to "
                                   "disk as each segment finishes (a killed run leaves <LOG>.partial.csv).")
    p.add_argument("procedure", choices=list(PROCEDURES),
                   help="the procedure (" + ", ".join(PROCEDURES) + ")")
    p.add_argument("--out", required=True, metavar="LOG", help="log to write (.csv or .parquet)")
    p.add_argument("--valve", choices=["in", "out"], default="out",
                   help="valve of the flow and step tests: in (inlet fills, meter in the supply "
                        "line, eq. 7) or out (outlet duty ramps, meter on the outlet port, eq. 6)")
    add_pwm_arg(p)
    p.add_argument("--offset-psi", type=number(unit="psi", lo=0.0), default=5.0, metavar="PSI",
                   help="sweep offset [psi gauge]")
    p.add_argument("--amplitude-psi", type=number(unit="psi", lo=0.0, lo_open=True), default=1.0,
                   metavar="PSI", help="sweep amplitude [psi]; offset +- amplitude within 0 psi .. "
                                       "the supply")
    add_params_arg(p)
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--quick", action="store_true", help="shortened protocol (for tests)")
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the flags before the procedure runs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    params = load_params(args.params, args.pwm_hz)
    if args.procedure == "sweep":
        supply = params.environment.supply_psig
        check_pressure("--offset-psi/--amplitude-psi", args.offset_psi - args.amplitude_psi,
                       lo=0.0, hi=supply, why="the sweep's lowest reference")
        if args.offset_psi + args.amplitude_psi >= supply:
            raise PneuhapticError(
                f"--offset-psi/--amplitude-psi: the sweep reaches {args.offset_psi + args.amplitude_psi:g} "
                f"psi; expected below the supply of {supply:g} psig")
    check_log_out("--out", args.out)


def run(args: argparse.Namespace) -> int:
    """Run the procedure and stream its log.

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
    from ..procedures.catalog import run_procedure
    from ..procedures.log import BenchStream

    params = load_params(args.params, args.pwm_hz)
    start = {"software": f"pneuhaptic {__version__}", "procedure": args.procedure}
    with BenchStream(args.out, start) as stream:
        log = run_procedure(args.procedure, params, valve=args.valve, offset_psi=args.offset_psi,
                            amplitude_psi=args.amplitude_psi, seed=args.seed, quick=args.quick,
                            sink=stream)
        stream.finish({**log.metadata, "software": start["software"]})
    info(f"wrote {args.out} ({len(log.frame)} samples, {args.procedure} procedure)")
    return 0
