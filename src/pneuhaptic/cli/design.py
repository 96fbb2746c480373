"""``pneuhaptic design sweep``: a design study over the twin's parameters (toward 10 Hz)."""

from __future__ import annotations

import argparse
import functools
import time
from typing import Any

from .checks import check_out
from .common import add_jobs_arg, emit_json, info, jobs, load_params, number
from .options import add_json_arg, add_params_arg


def add_parser(sub: Any) -> None:
    """Add the ``design`` command group (``design sweep``).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("design", help="design studies over the twin's parameters",
                       description="Sweep design levers (supply, exhaust, valve ratings, PWM, "
                                   "switching times, volume, wall stiffness) through the paper's "
                                   "procedures on the twin.")
    dsub = p.add_subparsers(dest="design_command", required=True, metavar="SUBCOMMAND")
    s = dsub.add_parser("sweep", help="run a grid or Latin-hypercube sweep from a TOML spec",
                        description="For every design of SPEC: flow tests; force, sealed-compression "
                                    "and valve step tests (V0, heat-transfer time, dead times); the "
                                    "closed-loop pressure sweep with a controller given those "
                                    "identified values, and its bandwidth (eq. 8; where eq. 8 cannot "
                                    "describe the loop, the -3 dB frequency of the measured gains); "
                                    "the spec's Table 1 "
                                    "subset with the force controller tuned from the design's "
                                    "identified models (default law: smc). Results are appended to "
                                    "OUT/designs/*.parquet as they finish; a rerun resumes. Writes "
                                    "OUT/design_report.html with its figures. Before any design runs "
                                    "the sweep's memory and time are estimated (2.5 kB per design "
                                    "plus 0.5 GB; 1.1 CPU-s per design and tracked case) and a "
                                    "sweep beyond --max-memory-gb is refused.")
    s.add_argument("spec", metavar="SPEC.toml", help="sweep file (see examples/design_10hz.toml)")
    add_params_arg(s, "starting twin parameters (default: the calibrated bench)")
    s.add_argument("--out", metavar="DIR", default="design_results", help="output folder")
    add_jobs_arg(s)
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786): run the tasks on that cluster")
    s.add_argument("--task-designs", type=number(lo=1, hi=100000, integer=True), metavar="N",
                   help="designs per task (default: 4 locally, the spec's task_designs on Dask); "
                        "the store grows by one part per finished task")
    s.add_argument("--no-report", action="store_true", help="skip the HTML report and figures")
    s.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_arg(s, 'print {"n_designs", "baseline", "pareto", "reach_10hz", ...} on stdout')
    s.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the spec, the parameters and the output folder before any design runs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..studies.budget import estimate
    from ..studies.spec import load_spec
    from .checks import check_memory

    args.spec_obj = load_spec(args.spec)
    cost = estimate(args.spec_obj, 1 if args.scheduler else jobs(args))
    check_memory(args, args.spec, cost.memory_bytes,
                 f"{cost.n_designs:,} designs ({args.spec_obj.sampling})",
                 "sweep fewer designs: smaller lists or num, or fewer lhs samples")
    info(f"{cost.n_designs:,} designs: about {cost.memory_bytes / 1e9:.2g} GB and "
         f"{cost.cpu_s / 3600:.3g} CPU-hours" + ("" if args.scheduler else
                                                 f" ({cost.wall_s / 3600:.3g} h on {jobs(args)} "
                                                 "workers)"))
    args.params_obj = load_params(args.params)
    check_out("--out", args.out, folder=True)


def run(args: argparse.Namespace) -> int:
    """Run the sweep, write the report, print the summary.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (checked by :func:`check`).

    Returns
    -------
    int
        0.
    """
    from ..progress import progress
    from ..studies.analysis import summary
    from ..studies.runner import run_sweep

    spec = args.spec_obj
    t0 = time.perf_counter()
    bar = functools.partial(progress, label="designs", enabled=not args.no_progress)
    table = run_sweep(spec, args.out, base=args.params_obj, jobs=jobs(args), scheduler=args.scheduler,
                      progress=bar, task_designs=args.task_designs)
    wall = time.perf_counter() - t0
    doc = summary(table)
    doc["wall_s"] = wall
    if not args.no_report:
        from ..report.design import write_design_report

        page = write_design_report(table, doc, args.out)
        info(f"report: {page}")
    if args.json:
        emit_json(doc)
    else:
        b = doc["baseline"]
        info(f"{doc['n_designs']} designs ({doc['n_ok']} evaluated) in {wall:.1f} s; start: "
             f"{b['bandwidth_hz']:.2f} Hz, tracking {b['track_mean_N']:.2f} N")
        print(f"reach {doc['goal_hz']:g} Hz with tracking no worse than the start: {doc['n_reach_10hz']} "
              f"designs; highest bandwidth {doc['max_bandwidth_hz']:.2f} Hz")
        for k, v in doc["lever_effects_hz"].items():
            print(f"  {k}: {v:.2f} Hz")
    return 0
