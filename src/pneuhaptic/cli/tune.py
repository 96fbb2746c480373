"""``pneuhaptic tune``: controller gains for a stated margin from identified models."""

from __future__ import annotations

import argparse
from typing import Any

from .checks import check_curves, check_out, load_model
from .common import emit_json, info, load_params, number
from .options import (
    add_json_arg,
    add_model_args,
    add_params_arg,
    controller_models,
    design_inputs,
    load_model_files,
    split_names,
)


def add_parser(sub: Any) -> None:
    """Add the ``tune`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("tune", help="gains of the force controllers from identified models",
                       description="The design procedure of docs/control.md: the dead time of the "
                                   "PWM loop (latch, valve switching from the maps' dead band, one "
                                   "sample, force filter), the gain at which the loop would start "
                                   "a limit cycle, and the gains of the sound sliding mode, PD and "
                                   "the cascade for the margin; rho bounds with the maps' allocation "
                                   "error, clipped at the valve capacity. Prints per rate the "
                                   "predicted loop gain, dead time and boundary layer, and where "
                                   "rho is clipped. Uses identified models only.")
    p.add_argument("--curve", required=True, help="curve(s): C1-C4, library names or CSV files")
    add_model_args(p, required=True)
    add_params_arg(p, "bench settings used: PWM frequency, sample rate, supply (not its physics)")
    p.add_argument("--margin", type=number(lo=1.0, lo_open=True, hi=100.0), default=None,
                   help="gain margin on the identified dead time [-] (default 2.5)")
    p.add_argument("--valve-delay-model", action="append", default=[], metavar="VALVE.json",
                   help="identified valve dead time (the duty-step fit, reproduce's "
                        "valve_delay_in/out.json; repeatable, the larger is used; default: the "
                        "maps' dead band times their PWM period)")
    p.add_argument("--valve-delay-ms", type=number(unit="ms", lo=0.0, hi=100.0), default=None,
                   metavar="MS", help="a valve switching delay [ms] measured otherwise")
    p.add_argument("--rates", default="2,4,8,20", help="rates to predict [mm/s]")
    p.add_argument("--out", metavar="CTRL.toml", help="write the controller config")
    add_json_arg(p)
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the curve, model files and output before designing.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..models.valve import ValveDelay
    from .evaluate import parse_rates

    check_curves("--curve", split_names(args.curve), None)
    parse_rates(args.rates)
    load_model_files(args)
    for path in args.valve_delay_model:
        load_model("--valve-delay-model", path, ValveDelay.load)
    if args.out:
        check_out("--out", args.out)


def _fmt(name: str, doc: dict[str, Any]) -> str:
    d = doc["design"]
    g = doc["gains"]
    lines = [f"curve {name}: dead time {d['dead_time_s'] * 1e3:.1f} ms (latch "
             f"{d['pwm_period_s'] * 1e3:.0f} ms period, valve {d['valve_delay_s'] * 1e3:.1f} ms, "
             f"sample {d['sample_s'] * 1e3:.0f} ms, filter tau {d['filter_tau_s'] * 1e3:.1f} ms); "
             f"onset gain {d['onset_force_rad_s']:.0f} rad/s (force loop), "
             f"{d['onset_pressure_rad_s']:.0f} rad/s (pressure loop); margin {d['margin']:g}",
             f"  bounds: dF/dz {d['dfdz_bound_frac']:.3f}, dF/dP {d['dfdp_bound_frac']:.3f}, "
             f"V {d['volume_bound_frac']:.4f}, allocation {d['alloc_error_frac']:.3f}; "
             f"beta0 {d['beta0_m3_s'] * 6e4:.3f} L/min",
             f"  smc: lambda {g['smc']['boundary_bandwidth_rad_s']:.1f} rad/s; pd: kp "
             f"{g['pd']['kp_m3_s_per_n']:.3g} m^3/s/N; cascade: k_p "
             f"{g['cascade']['pressure_gain_rad_s']:.1f} rad/s, k_i "
             f"{g['cascade']['force_integral_rad_s']:.1f} rad/s, lead {g['cascade']['lead_s'] * 1e3:.1f} ms",
             "  rate [mm/s] | loop gain smc/pd/cascade [rad/s] | boundary layer [N] | rho max "
             "[L/min] | capacity [L/min] | rho clipped at z [mm]"]
    for r, c in doc["predicted"].items():
        clip = ", ".join(f"{a:g}-{b:g}" for a, b in c["clipped_mm"]) or "nowhere"
        lines.append(f"  {r:>11} | {c['loop_gain_rad_s']:5.1f} / {c['pd_loop_gain_rad_s']:5.1f} / "
                     f"{c['cascade_loop_gain_rad_s']:5.1f} | {c['boundary_layer_n'][0]:5.1f}-"
                     f"{c['boundary_layer_n'][1]:5.1f} | {c['rho_max_lpm']:6.2f} | "
                     f"{c['capacity_min_lpm']:6.2f} | {clip}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Design, print and write the controller config.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..terrain.curves import get_curve
    from ..workflows import controllers as cc
    from .evaluate import parse_rates

    params = load_params(args.params)
    models = controller_models(args, supply_psi=params.environment.supply_psig)
    from ..models.valve import ValveDelay

    delay = None if args.valve_delay_ms is None else args.valve_delay_ms * 1e-3
    if args.valve_delay_model:
        delay = max(ValveDelay.load(p).dead_time_s for p in args.valve_delay_model)
    inp = design_inputs(args, models, params, margin=args.margin, valve_delay_s=delay)
    curves = [get_curve(c) for c in split_names(args.curve)]
    config = cc.tune(inp, curves, parse_rates(args.rates))
    if args.out:
        cc.write_config(args.out, config)
        info(f"wrote {args.out}")
    if args.json:
        emit_json(config)
    else:
        print("\n".join(_fmt(n, d) for n, d in config["curves"].items()))
    return 0
