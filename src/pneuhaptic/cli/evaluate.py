"""``pneuhaptic evaluate``: closed-loop tracking of C1-C4 on the twin (Table 1, Figs. 12-14)."""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError
from .checks import (
    BYTES_PER_SAMPLE_IN_MEMORY,
    PRESSURE_RANGE_PSIG,
    afs_duration_s,
    check_curves,
    check_duration,
    check_faults,
    check_memory,
    check_out,
    check_pressure,
    check_relief,
)
from .common import (
    add_jobs_arg,
    emit_json,
    info,
    jobs,
    load_params,
    number,
    outside_text,
)
from .curves import add_curve_columns, curve_columns
from .gains import add_gain_args, load_config, parse_gains
from .options import (
    add_json_arg,
    add_model_args,
    add_params_arg,
    add_pwm_arg,
    controller_models,
    design_inputs,
    load_model_files,
    split_names,
)

P_SENSOR_MAX = PRESSURE_RANGE_PSIG[1]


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
    add_curve_columns(p)
    p.add_argument("--rates", default="2,4,8,20", help="compression rates [mm/s], each 0-200")
    p.add_argument("--controller", choices=["smc-paper", "smc", "pd", "cascade"], default="smc",
                   help="smc-paper: the paper's sliding-mode law as printed (eqs. 10-13, the z / "
                        "z-dot typo fixed) with its gains; smc: the sound sliding mode of "
                        "docs/control.md; pd: the PD baseline; cascade: inverse eq. 4 with "
                        "curve-slope feedforward around a pressure loop. The last three take "
                        "their gains from --controller-config (pneuhaptic tune) or, without it, "
                        "from the same design run on the models given")
    add_gain_args(p)
    p.add_argument("--cycles", type=number(lo=1, hi=1000, integer=True), default=3,
                   help="compression cycles")
    p.add_argument("--hold-s", type=number(unit="s", lo=0.0, hi=3600.0), default=1.0,
                   metavar="S", help="holds before, at the bottom of and after each compression [s]")
    add_model_args(p)
    p.add_argument("--supply-psi", type=number(unit="psi", lo=0.0, lo_open=True), metavar="PSI",
                   help="supply gauge pressure the controller assumes [psi], at most the twin's "
                        "(default: the twin's supply, 10)")
    add_pwm_arg(p)
    add_params_arg(p)
    add_jobs_arg(p)
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION][=VALUE]",
                   help="inject a fault (repeatable; times in s; list: pneuhaptic faults)")
    p.add_argument("--safe-state", choices=["vent", "hold", "rate"], default="vent",
                   help="valve state on invalid, stale or implausible readings: vent (outlets open), "
                        "hold (all shut; vents if the pressure rises) or rate (a vent ramped at 10 psi/s)")
    p.add_argument("--out", metavar="DIR", help="write logs, Figs. 12-14 and table1.json")
    add_json_arg(p)
    p.set_defaults(func=run, check=check)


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


def check(args: argparse.Namespace) -> None:
    """Check flags and files before any case runs: rates, memory, supply, faults, models, out.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    rates = parse_rates(args.rates)  # the flags' syntax first: refused before the twin loads
    curves = split_names(args.curves)
    n_curves = len(curves)
    if n_curves == 0:
        raise PneuhapticError(f"--curves={args.curves!r}: expected at least one curve")
    parse_gains(args.gain)
    check_curves("--curves", curves, curve_columns(args))
    params = load_params(args.params, args.pwm_hz)
    check_relief(f"--params {args.params or '(default twin)'}", params, rate_mm_s=max(rates))
    durations = [afs_duration_s(r, args.cycles, args.hold_s) for r in rates]
    fs = params.sensors.sample_rate_hz
    samples = n_curves * sum(durations) * fs
    check_memory(args, "--rates/--cycles/--hold-s", samples * BYTES_PER_SAMPLE_IN_MEMORY,
                 f"--rates {args.rates} makes {n_curves} x {len(rates)} runs of up to "
                 f"{max(durations):.3g} s ({samples:.3g} samples kept for Table 1 and the figures)")
    check_duration("--rates/--cycles/--hold-s", max(durations), "the slowest run lasts")
    twin_supply = params.environment.supply_psig
    if args.supply_psi is not None:
        check_pressure("--supply-psi", args.supply_psi, lo=0.0, hi=min(twin_supply, P_SENSOR_MAX),
                       why=f"above 0, at most the twin's supply of {twin_supply:g} psig, which "
                           "sets the controller's inflow limit")
    from ..sim.faults import Fault

    check_faults("--fault", [Fault.parse(f) for f in args.fault], min(durations))
    check_out("--out", args.out, folder=True)
    load_model_files(args)
    config = load_config(args)
    if config is not None and args.controller != "smc-paper":
        missing = [c for c in curves if c not in config["curves"]]
        if missing:
            raise PneuhapticError(f"--controller-config {args.controller_config}: no design for "
                                  f"curve {missing[0]} (has: {', '.join(config['curves'])}); run "
                                  f"pneuhaptic tune --curve {','.join(curves)}")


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
    from ..progress import progress
    from ..report.tables import format_metrics, format_table1
    from ..sim.faults import Fault
    from ..workflows import evaluate as ev

    params = load_params(args.params, args.pwm_hz)
    supply = params.environment.supply_psig if args.supply_psi is None else args.supply_psi
    models = controller_models(args, supply_psi=supply)
    from ..terrain.curves import get_curve

    columns = curve_columns(args)
    curves = [get_curve(c, columns=columns) if columns else c for c in split_names(args.curves)]
    rates = parse_rates(args.rates)
    for c, ranges in ev.workspace_outside(models, curves).items():
        if ranges:
            info(f"warning: curve {c} leaves the workspace at {outside_text(ranges)}; those samples "
                 "are not counted in the statistics")
    faults = tuple(Fault.parse(f) for f in args.fault)

    t0 = time.perf_counter()  # the stage's time includes the compilation

    def bar(it: Iterable[Any], total: int) -> Iterable[Any]:
        return progress(it, label="evaluate", total=total, since=t0)

    config = load_config(args)
    if config is None and args.controller != "smc-paper" and args.flow_in and args.flow_out:
        from ..workflows import controllers as cc

        config = cc.tune(design_inputs(args, models, params), [ev.as_curve(c) for c in curves],
                         rates)
    evaluation = ev.run(curves, rates, law=args.controller, params=params, models=models,
                        cycles=args.cycles, hold_s=args.hold_s, jobs=jobs(args), faults=faults,
                        gains={"safe_state": args.safe_state}, out=args.out, progress=bar,
                        config=config, overrides=parse_gains(args.gain))
    tab = evaluation.table1
    if args.out:
        from ..io.atomic import write_json_atomic
        from ..provenance import collect
        from ..report.figures import evaluation_figures

        out = Path(args.out)
        evaluation_figures(evaluation.workspace, evaluation.results, out / "figures")
        write_json_atomic(out / "table1.json", {"table1": tab, "provenance": collect()})
        info(f"wrote logs, figures and table1.json to {out}")
    if args.json:
        emit_json({"table1": tab})
    else:
        print(format_table1(tab))
        print(format_metrics(tab))
    return 0
