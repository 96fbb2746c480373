"""``pneuhaptic reproduce``: the whole paper on the twin, then the report."""

from __future__ import annotations

import argparse
import time
from typing import Any

from .checks import afs_duration_s, check_faults, check_out, check_relief
from .common import add_jobs_arg, emit_json, jobs, load_params
from .gains import add_gain_args, load_config, parse_gains
from .options import add_json_arg, add_params_arg


def add_parser(sub: Any) -> None:
    """Add the ``reproduce`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("reproduce", help="the whole paper on the twin: bench, identify, evaluate, report",
                       description="Runs the paper's bench procedures on the twin (or on --params), "
                                   "identifies eqs. 4, 6, 7, 8 and the volume from the logs it wrote, "
                                   "tunes the force controllers from those models (ctrl.toml), "
                                   "evaluates C1-C4 at 2/4/8/20 mm/s with the paper's sliding mode, "
                                   "the sound sliding mode, PD and the cascade, and writes report.html, "
                                   "results.json, logs/ and figures/ into --out. Reuses up-to-date "
                                   "logs unless --force.")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="shortened protocols (17-20 s warm on 2 idle cores; a first run also "
                        "compiles the loops once)")
    add_params_arg(p, "twin parameters (default: the calibrated bench)")
    add_jobs_arg(p)
    p.add_argument("--force", action="store_true", help="rerun every stage even if logs are current")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION][=VALUE]",
                   help="inject a fault into every sliding-mode evaluation run (repeatable)")
    add_gain_args(p)
    add_json_arg(p, "print results.json on stdout")
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the parameters, faults and output folder before the bench starts.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..sim.faults import Fault

    check_relief(f"--params {args.params or '(default twin)'}", load_params(args.params))
    shortest = afs_duration_s(20.0, 1 if args.quick else 3, 1.0)
    check_faults("--fault", [Fault.parse(f) for f in args.fault], shortest)
    check_out("--out", args.out, folder=True)
    parse_gains(args.gain)
    config = load_config(args)
    if config is not None:
        missing = [c for c in ("C1", "C2", "C3", "C4") if c not in config["curves"]]
        if missing:
            from ..errors import PneuhapticError

            raise PneuhapticError(f"--controller-config {args.controller_config}: no design for "
                                  f"curve {missing[0]}; run pneuhaptic tune --curve C1,C2,C3,C4")


def run(args: argparse.Namespace) -> int:
    """Reproduce the paper, write the report and print the summary.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..report.html import write_report
    from ..report.tables import format_summary
    from ..sim.faults import Fault
    from ..workflows import reproduce

    faults = tuple(Fault.parse(f) for f in args.fault)
    result = reproduce.run(args.out, quick=args.quick, params=load_params(args.params),
                           jobs=jobs(args), force=args.force,
                           show=not args.no_progress, faults=faults, config=load_config(args),
                           overrides=parse_gains(args.gain))
    t0 = time.perf_counter()
    report = write_report(result)
    result.record_timing("report", time.perf_counter() - t0)
    if args.json:
        emit_json(result.doc)
    else:
        print(format_summary(result.doc))
        print(f"\nreport: {report}  (results.json, logs/, figures/ beside it;"
              f" {result.doc['timing_s']['total']:.1f} s)")
    return 0
