"""``pneuhaptic identify force|flow|bandwidth|volume``: fit models to bench logs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import PneuhapticError
from .checks import check_out, load_model
from .common import emit_json, number
from .options import add_log_args, add_pwm_arg, read_logs, source

if TYPE_CHECKING:
    from ..ident.sealed import SealedChamberModel
    from ..ident.volume import VolumeModel

#: Columns a flow test's log needs, per valve (``PowerFlowModel.required_columns``, spelled
#: out here so that a log is read, or refused, before the estimator's libraries load; a test
#: keeps the two equal).
FLOW_COLUMNS: dict[str, list[str]] = {
    "in": ["pressure_psi", "flow_lpm", "duty_in_pct"],
    "out": ["pressure_psi", "flow_lpm", "duty_out_pct"],
}


def add_parser(sub: Any) -> Any:
    """Add the ``identify`` command group (its subcommands are added by :func:`add_models`).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.

    Returns
    -------
    argparse._SubParsersAction
        The group's subparsers.
    """
    p = sub.add_parser("identify", help="fit models to bench logs",
                       description="Fit eq. 4 (force), eqs. 6-7 (flow), eq. 8 (bandwidth) or the "
                                   "volume to bench logs; --save writes the model JSON that "
                                   "evaluate and workspace read.")
    return p.add_subparsers(dest="model", required=True, metavar="MODEL")


def add_models(ident: Any) -> None:
    """Add ``identify force``, ``flow``, ``bandwidth`` and ``volume``.

    Parameters
    ----------
    ident : argparse._SubParsersAction
        The group's subparsers (:func:`add_parser`).
    """
    p = ident.add_parser("force", help="force polynomial F(z, P) (eq. 4)")
    add_log_args(p)
    p.add_argument("--z-order", type=number(lo=1, hi=6, integer=True), default=3,
                   help="polynomial order in z")
    p.add_argument("--p-order", type=number(lo=1, hi=3, integer=True), default=1,
                   help="polynomial order in P")
    _degenerate_flag(p)
    p.add_argument("--allow-poor-fit", action="store_true",
                   help="keep a fit explaining under 80 percent of the data's variance, or predicting "
                        "beyond the data's force range by over 20 percent of it within the fitted "
                        "domain (marked poor, with a warning) instead of refusing it")
    p.add_argument("--plot", metavar="PNG", help="write Fig. 5")
    p.add_argument("--save", metavar="MODEL.json", help="save the fitted model")
    p.set_defaults(func=run_force, check=check_outputs)

    p = ident.add_parser("flow", help="duty-cycle flow map DC = a L^-b + c (eqs. 6-7)")
    add_log_args(p)
    p.add_argument("--valve", choices=["in", "out"], required=True,
                   help="the valve the log tested: in (inlet fills, eq. 7) or out (outlet duty "
                        "ramps, eq. 6)")
    p.add_argument("--supply-psi", type=number(unit="psi", lo=0.0, lo_open=True, hi=60.0),
                   default=10.0,
                   help="supply gauge pressure [psi] if the log has no supply_psi column")
    add_pwm_arg(p, "PWM frequency of the test [Hz] (recorded with the model)")
    p.add_argument("--temperature-f", type=number(unit="degF", lo=-40.0, hi=200.0), default=70.0,
                   help="gas temperature [degF] for f_T")
    p.add_argument("--flow-floor-lpm", type=number(unit="L/min", lo=0.0, hi=100.0), default=0.4,
                   help="meter noise floor [L/min]")
    p.add_argument("--flow-full-scale-lpm", type=number(unit="L/min", lo=0.0, lo_open=True,
                                                        hi=10000.0), default=20.0,
                   help="meter full scale [L/min] (Omron D6F-20A6: 20)")
    _degenerate_flag(p)
    p.add_argument("--plot", metavar="PNG", help="write Fig. 6 (out) or Fig. 7 (in)")
    p.add_argument("--save", metavar="MODEL.json", help="save the fitted map")
    p.set_defaults(func=run_flow, check=check_outputs)

    p = ident.add_parser("bandwidth", help="closed-loop bandwidth, eq. 8 fit (Fig. 8)")
    add_log_args(p, many=False)
    p.add_argument("--method", choices=["auto", "stepped", "chirp"], default="auto",
                   help="stepped sine or chirp estimate (auto: detect)")
    p.add_argument("--fit", choices=["auto", "complex", "magnitude"], default="auto",
                   help="complex fit with gain and delay, or the paper's fixed-DC magnitude fit "
                        "(auto: complex unless the phase leads eq. 8)")
    add_pwm_arg(p, "PWM frequency of the loop [Hz]: bands above half of it are dropped")
    p.add_argument("--model-hold", action="store_true",
                   help="model the PWM sample-and-hold explicitly (needs --pwm-hz)")
    _degenerate_flag(p)
    p.add_argument("--plot", metavar="PNG", help="write Fig. 8")
    p.add_argument("--save", metavar="FIT.json", help="save the fit")
    p.set_defaults(func=run_bandwidth, check=check_outputs)

    p = ident.add_parser("volume", help="V0, the heat-transfer time, V(z), V_min, V_max and A(z) from "
                                        "sealed compressions",
                         description="By default the sealed-chamber fit (gamma = 1.4 with heat "
                                     "exchange to the walls, ident.sealed): V0 and the heat-transfer "
                                     "time from the pressure of one or more sealed compressions "
                                     "(best two rates with holds, as `bench sealed` records). "
                                     "--polytropic-exponent N instead assumes a polytropic "
                                     "compression with your N (the older, approximate shortcut).")
    add_log_args(p, many=False)
    p.add_argument("--force-model", metavar="FORCE.json",
                   help="force model whose dF/dP gives the contact area (default: eq. 4)")
    p.add_argument("--polytropic-exponent", type=number(lo=1.0, hi=1.67), metavar="N",
                   help="assume a polytropic compression with this n (1.4 adiabatic, 1.0 "
                        "isothermal) instead of fitting the heat-transfer time")
    p.add_argument("--save", metavar="MODEL.json", help="save the fit")
    p.set_defaults(func=run_volume, check=check_volume)


def _degenerate_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-degenerate", action="store_true",
                   help="keep a fit whose parameter sits on a bound or is not pinned by the data "
                        "(marked degenerate, with a warning) instead of refusing it")


def _save(model: Any, args: argparse.Namespace) -> None:
    """Write the model's JSON with the logs it was fitted on (``fitted_logs``: name, path,
    SHA-256), from which ``compare`` tells a consistency check from a validation."""
    from ..ident.compare_checks import fitted_logs
    from ..io.atomic import write_json_atomic

    write_json_atomic(args.save, {**model.to_json_dict(), "fitted_logs": fitted_logs(args.logs)})


def _no_tare(args: argparse.Namespace, what: str) -> None:
    if args.tare:
        raise PneuhapticError(f"--tare: identify {what} reads no force; the tare is the load cell's "
                              "(identify force, compare and calibrate with a force log)")


def check_outputs(args: argparse.Namespace) -> None:
    """Check that ``--save`` and ``--plot`` can be written, before the fit.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    check_out("--save", getattr(args, "save", None))
    check_out("--plot", getattr(args, "plot", None))


def check_volume(args: argparse.Namespace) -> None:
    """Check ``--save`` and the ``--force-model`` file before the fit.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..models.force import ForceModel

    check_outputs(args)
    load_model("--force-model", args.force_model, ForceModel.load)


def run_force(args: argparse.Namespace) -> int:
    """Fit eq. 4 to force-test logs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    import math

    frame = read_logs(args, ["z_mm", "pressure_psi", "force_N"], experiment="force")
    from ..ident.force import PolynomialForceModel  # after the logs: a bad one is refused fast

    model = PolynomialForceModel(args.z_order, args.p_order, allow_degenerate=args.allow_degenerate,
                                 subtract_tare=args.tare,
                                 allow_poor_fit=args.allow_poor_fit).fit(
        frame["z_mm"], frame["pressure_psi"], frame["force_N"], source=source(args))
    if args.save:
        _save(model, args)
    if args.plot:
        from ..report.figures import force_figure

        force_figure(frame, model, args.plot)
    if args.json:
        emit_json(model.to_json_dict())
    else:
        from ..report.numbers import equation

        print("F = " + equation([(v, k) for k, v in model.coef_.items()], 5, times="*"))
        print(f"R^2 = {model.r2_:.4f}, RMSE = {model.rmse_n_:.3g} N, n = {model.n_samples_}, "
              f"bounds f_u/f_l = fit x (1 +- {model.bound_fraction_:.3f})")
        tare = model.tare_
        print(f"tare: the load cell reads {tare.offset:.3g} N at rest (noise {tare.noise:.2g} N, "
              f"{tare.n_samples} samples; {'subtracted' if args.tare else 'not subtracted'})"
              if math.isfinite(tare.offset) else
              f"tare: not estimated ({tare.n_samples} samples at rest, z <= 0; 20 needed)")
        if model.poor_fit_:
            print("poor fit (kept with --allow-poor-fit): " + "; ".join(model.poor_fit_))
    return 0


def run_flow(args: argparse.Namespace) -> int:
    """Fit eq. 6 (outlet) or eq. 7 (inlet) to flow-test logs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    _no_tare(args, "flow")
    frame = read_logs(args, FLOW_COLUMNS[args.valve], experiment="flow", supply_psi=args.supply_psi)
    from ..ident.flow import PowerFlowModel  # after the logs: a bad one is refused fast
    from ..models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP

    model = PowerFlowModel(args.valve, atmosphere_psia=args.p_atm_psia,
                           supply_psig=args.supply_psi, temperature_f=args.temperature_f,
                           flow_floor_lpm=args.flow_floor_lpm,
                           flow_full_scale_lpm=args.flow_full_scale_lpm, pwm_hz=args.pwm_hz,
                           allow_degenerate=args.allow_degenerate)
    model.fit(frame, source=source(args))
    if args.save:
        _save(model, args)
    if args.plot:
        from ..report.figures import flow_figure

        flow_figure(model, args.plot,
                    paper_map=PAPER_OUTLET_MAP if args.valve == "out" else PAPER_INLET_MAP)
    if args.json:
        emit_json(model.to_json_dict())
    else:
        from ..report.numbers import equation

        print(f"DC_{args.valve} = "
              + equation([(model.a_, f"L^(-{model.b_:.4f})"), (model.c_, "")], 5, times=" * ")
              + "  [%]")
        print(f"RMSE = {model.rmse_pct_:.3f} % duty, n = {model.n_samples_} "
              f"(excluded: {model.to_json_dict()['excluded']})")
    return 0


def run_bandwidth(args: argparse.Namespace) -> int:
    """Fit eq. 8 to one pressure sweep log.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    _no_tare(args, "bandwidth")
    frame = read_logs(args, ["time_s", "pressure_des_psi", "pressure_psi"], experiment="sweep")
    if frame["source"].nunique() > 1:
        raise PneuhapticError("identify bandwidth: give one sweep log (each is one experiment)")
    if args.model_hold and args.pwm_hz is None:
        raise PneuhapticError("--model-hold: give the loop's PWM frequency with --pwm-hz")
    from ..ident.sweep import SecondOrderFit  # after the logs: a bad one is refused fast

    fit = SecondOrderFit(fit=args.fit, pwm_hz=args.pwm_hz, model_hold=args.model_hold,
                         allow_degenerate=args.allow_degenerate).fit(
        frame["time_s"], frame["pressure_des_psi"], frame["pressure_psi"], method=args.method,
        source=source(args))
    if args.plot:
        from ..report.figures import bandwidth_figure

        bandwidth_figure({Path(args.logs[0]).stem: fit}, args.plot)
    if args.save:
        _save(fit, args)
    if args.json:
        emit_json(fit.to_json_dict())
    else:
        print(f"zeta = {fit.zeta_:.3f}, wn = {fit.wn_rad_s_:.2f} rad/s, bandwidth = "
              f"{fit.bandwidth_hz_:.2f} Hz ({len(fit.points_)} frequencies, {fit.method_})")
    return 0


def run_volume(args: argparse.Namespace) -> int:
    """Fit the volume and contact-area bounds to a sealed compression log.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..models.force import ForceModel

    _no_tare(args, "volume")
    fm = load_model("--force-model", args.force_model, ForceModel.load)
    model: SealedChamberModel | VolumeModel
    if args.polytropic_exponent is None:
        frame = read_logs(args, ["time_s", "z_mm", "pressure_psi"], experiment="volume")
        from ..ident.sealed import SealedChamberModel  # after the log: a bad one is refused fast

        model = SealedChamberModel(atmosphere_psia=args.p_atm_psia, force_model=fm).fit(
            frame, source=source(args))
    else:
        frame = read_logs(args, ["z_mm", "pressure_psi"], experiment="volume")
        from ..ident.volume import VolumeModel

        model = VolumeModel(polytropic_exponent=args.polytropic_exponent,
                            atmosphere_psia=args.p_atm_psia, force_model=fm).fit(
            frame["z_mm"], frame["pressure_psi"], source=source(args))
    if args.save:
        _save(model, args)
    if args.json:
        emit_json(model.to_json_dict())
    else:
        d = model.to_json_dict()
        print(f"V0 = {d['V0_mL']:.2f} mL, V_min = {d['V_min_mL']:.2f} mL, "
              f"V_max = {d['V_max_mL']:.2f} mL, A_b,u = {d['A_max_mm2']:.0f} mm^2")
    return 0
