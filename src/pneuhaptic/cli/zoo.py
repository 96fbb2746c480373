"""``pneuhaptic zoo``: the whole chain on every plant of the zoo, one table and one page."""

from __future__ import annotations

import argparse
from typing import Any, Literal

from .checks import check_out
from .common import add_jobs_arg, emit_json, jobs
from .options import add_json_arg, split_names

VERIFY_CASE: tuple[Literal["smc"], str, float] = ("smc", "C3", 20.0)
"""The evaluation run whose log ``export verify`` replays per plant: law, curve, rate [mm/s]
(the tuned default law on the curve at the workspace's lower edge, at the fastest rate)."""


def add_parser(sub: Any) -> None:
    """Add the ``zoo`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("zoo", help="the whole chain on every plant of the zoo: one table, one page",
                       description="Runs reproduce's chain (bench procedures, identification, tuning, "
                                   "Table 1 for every law) and the C export's replay (export verify) "
                                   "on each plant shipped in pneuhaptic/data/zoo/, one plant per "
                                   "process (or on a Dask cluster), and writes zoo.json, zoo.html and "
                                   "one folder per plant into --out. A plant whose chain stops is "
                                   "recorded with the refusal's message; the others go on.")
    p.add_argument("--out", default="zoo", metavar="DIR", help="output folder")
    p.add_argument("--quick", action="store_true", help="reproduce --quick's shortened protocols")
    p.add_argument("--plants", metavar="NAMES",
                   help="comma-separated plant names (default: all; see src/pneuhaptic/data/zoo/plants.toml)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786): run the plants on that cluster "
                        "(--out on a file system the workers share)")
    add_jobs_arg(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_arg(p, "print zoo.json on stdout")
    p.set_defaults(func=run, check=check)


def _names(args: argparse.Namespace) -> list[str] | None:
    if args.plants is None:
        return None
    names = split_names(args.plants)
    if not names:
        from ..errors import ParameterError

        raise ParameterError(f"--plants {args.plants!r}: expected comma-separated plant names")
    return names


def check(args: argparse.Namespace) -> None:
    """Check the plant names and the output folder before any plant starts.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..workflows.zoo_plants import plants

    plants(_names(args))
    check_out("--out", args.out, folder=True)


def verify_export(result: Any) -> dict[str, Any]:
    """``export verify`` of a finished plant: the controller of :data:`VERIFY_CASE`, built as
    the evaluation built it (the plant's tuned config), exported to C, compiled and fed the
    run's log.

    Parameters
    ----------
    result : pneuhaptic.workflows.reproduce.ReproduceResult
        The plant's run.

    Returns
    -------
    dict
        ``ok`` (the C agrees with the Python kernel), ``case``, ``n_steps``,
        ``max_abs_duty_diff_pct``, ``n_branch_ties``, ``status_mismatches`` and
        ``log_replay_max_diff_pct`` (the Python replay against the log's commanded duties:
        0 when the exported controller is the one that ran) [% duty].
    """
    import tempfile

    from ..export.build import check_compiles
    from ..export.codegen import export_controller
    from ..export.verify import verify
    from ..sim.params import TwinParams
    from ..terrain.curves import get_curve
    from ..workflows.cases import EvaluationCase, prepare_case

    law, curve, rate = VERIFY_CASE
    doc = result.doc
    params = TwinParams.from_dict(doc["params"])
    cycles = doc["protocol"]["evaluation"]["cycles"]
    case = EvaluationCase(get_curve(curve), rate, law, cycles, doc["protocol"]["evaluation"]["hold_s"])
    run_ = prepare_case(case, params, result.models, config=doc["controller_config"])
    fs = params.sensors.sample_rate_hz
    log = result.out / "logs" / f"evaluate_{law}_{curve}_{rate:g}mms.parquet"
    ex = export_controller(run_.controller, fs, result.out / "export", summary=f"{law} on {curve}")
    with tempfile.TemporaryDirectory(prefix="pneuhaptic_zoo_verify_") as work:
        check_compiles(ex, work)
        res = verify(ex, [log], work)
    return {"ok": bool(res["ok"]), "case": f"{law} {curve} {rate:g} mm/s",
            "n_steps": int(res["n_steps"]), "max_abs_duty_diff_pct": float(res["max_abs_duty_diff_pct"]),
            "n_branch_ties": int(res["n_branch_ties"]),
            "status_mismatches": int(res["status_mismatches"]),
            "log_replay_max_diff_pct": float(res["log_replay_max_diff_pct"])}


def run(args: argparse.Namespace) -> int:
    """Run the zoo, write zoo.json and zoo.html, print the table.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code (0 even when plants fail: their failures are the table's findings).
    """
    from ..progress import progress
    from ..report.zoo import format_zoo, write_zoo_page
    from ..workflows.zoo import run_zoo

    show = not (args.json or args.no_progress)

    def bar(it: Any, total: int) -> Any:
        return progress(it, label="zoo plants", total=total, enabled=show)

    doc = run_zoo(args.out, names=_names(args), quick=args.quick, jobs=jobs(args),
                  scheduler=args.scheduler, check=verify_export, progress=bar)
    page = write_zoo_page(doc, args.out)
    if args.json:
        emit_json(doc)
    else:
        print(format_zoo(doc))
        print(f"\npage: {page}  (zoo.json and one folder per plant beside it; {doc['wall_s']:.1f} s)")
    return 0
