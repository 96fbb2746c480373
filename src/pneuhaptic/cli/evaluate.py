"""``pneuhaptic evaluate``: closed-loop tracking of C1-C4 on the twin (Table 1, Figs. 12-14)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError
from .common import emit_json, info, load_params, outside_text, positive


def add_parser(sub: Any) -> None:
    """Add the ``evaluate`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("evaluate", help="closed-loop tracking of C1-C4 on the twin (Table 1)",
                       description="For each curve and rate: hold 1 s, compress 20 mm, hold 1 s, "
                                   "release, three cycles; the sliding-mode (or PD) controller "
                                   "tracks the curve at 40 Hz PWM. Reports mean and std of "
                                   "|F - F_des| [N] inside the workspace.")
    p.add_argument("--curves", default="C1,C2,C3,C4",
                   help="curves: C1-C4, library names or CSV files (z_mm, force_N)")
    p.add_argument("--rates", default="2,4,8,20", help="compression rates [mm/s]")
    p.add_argument("--controller", choices=["smc", "pd"], default="smc")
    p.add_argument("--cycles", type=int, default=3, help="compression cycles (default 3)")
    p.add_argument("--hold-s", type=float, default=1.0, help="holds [s] (default 1)")
    p.add_argument("--force-model", metavar="FORCE.json", help="identified force model")
    p.add_argument("--flow-in", metavar="FLOW.json", help="identified inlet map (default eq. 7)")
    p.add_argument("--flow-out", metavar="FLOW.json", help="identified outlet map (default eq. 6)")
    p.add_argument("--volume-model", metavar="VOLUME.json", help="identified volume bounds")
    p.add_argument("--supply-psi", type=positive("--supply-psi"), default=10.0,
                   help="supply gauge pressure the controller assumes [psi]")
    p.add_argument("--pwm-hz", type=positive("--pwm-hz"), help="PWM frequency [Hz] (default 40)")
    p.add_argument("--params", metavar="TOML", help="twin parameters")
    p.add_argument("--jobs", type=int, default=1, help="parallel processes")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION][=VALUE]",
                   help="inject a fault (repeatable; times in s; list: pneuhaptic faults)")
    p.add_argument("--safe-state", choices=["vent", "hold"], default="vent",
                   help="valve state on invalid, stale or implausible readings (default vent)")
    p.add_argument("--out", metavar="DIR", help="write logs, Figs. 12-14 and table1.json")
    p.add_argument("--json", action="store_true", help="print JSON on stdout")
    p.set_defaults(func=run)


def parse_rates(text: str) -> list[float]:
    """``--rates`` as a list of compression rates.

    Parameters
    ----------
    text : str
        Comma-separated rates [mm/s], each in 0-200.

    Returns
    -------
    list of float
        Rates [mm/s].
    """
    try:
        rates = [float(r) for r in text.split(",") if r.strip()]
    except ValueError:
        raise PneuhapticError(f"--rates={text!r}: expected comma-separated rates in mm/s") from None
    if not rates or any(not (0 < r <= 200) for r in rates):
        raise PneuhapticError(f"--rates={text!r}: expected rates in 0-200 mm/s")
    return rates


def run(args: argparse.Namespace) -> int:
    """Evaluate the curves at the rates and print Table 1.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..experiments import evaluate as ev
    from ..progress import progress
    from ..report.tables import format_table1
    from ..sim.faults import Fault

    params = load_params(args.params, args.pwm_hz)
    models = ev.controller_models(args.force_model, args.flow_in, args.flow_out, args.volume_model,
                                  supply_psi=args.supply_psi)
    curves = [c.strip() for c in args.curves.split(",") if c.strip()]
    rates = parse_rates(args.rates)
    for c, ranges in ev.workspace_outside(models, curves).items():
        if ranges:
            info(f"warning: curve {c} leaves the workspace at {outside_text(ranges)}; those samples "
                 "are not counted in the statistics")
    faults = tuple(Fault.parse(f) for f in args.fault)

    def bar(it: Iterable[Any], total: int) -> Iterable[Any]:
        return progress(it, label="evaluate", total=total)

    evaluation = ev.run(curves, rates, law=args.controller, params=params, models=models,
                        cycles=args.cycles, hold_s=args.hold_s, jobs=args.jobs, faults=faults,
                        gains={"safe_state": args.safe_state}, out=args.out, progress=bar)
    tab = evaluation.table1
    if args.out:
        from ..report.figures import evaluation_figures

        out = Path(args.out)
        evaluation_figures(evaluation.workspace, evaluation.results, out / "figures")
        (out / "table1.json").write_text(json.dumps({"table1": tab}, indent=2))
        info(f"wrote logs, figures and table1.json to {out}")
    if args.json:
        emit_json({"table1": tab})
    else:
        print(format_table1(tab))
    return 0
