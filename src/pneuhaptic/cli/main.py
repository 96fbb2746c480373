"""Command-line interface: ``pneuhaptic <command> ...`` (also ``python -m pneuhaptic``).

Units at this edge are the paper's: mm, mm/s, psi gauge (psia where named), standard L/min,
percent duty, Hz. With ``--json`` standard output carries only the JSON object; progress
and warnings go to standard error. User mistakes end with a one-line error and exit code 2
(``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import PneuhapticError, PneuhapticWarning
from ..io.logs import json_default


# ------------------------------------------------------------------------------ helpers
def _params(path: str | None):
    from ..sim.params import TwinParams

    return TwinParams() if path is None else TwinParams.load(path)


def _with_pwm(params, pwm_hz: float | None):
    return params if pwm_hz is None else params.replace(pwm_hz=pwm_hz)


def _emit_json(obj) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, default=json_default) + "\n")



def _info(msg: str) -> None:
    sys.stderr.write(msg + "\n")


def _positive(name: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, found {text!r}") from None
        if not (np.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{name}: expected a number > 0, found {text!r}")
        return v
    return parse


def _percent(name: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a duty in %, found {text!r}") from None
        if not 0 <= v <= 100:
            raise argparse.ArgumentTypeError(f"{name}: expected 0-100 %, found {text!r}")
        return v
    return parse


def _read(args, required):
    from ..io.logs import parse_column_map, read_log

    return read_log(args.logs, required=required, columns=parse_column_map(args.columns),
                    resample_hz=args.resample_hz, atmosphere_psia=args.p_atm_psia)


def _source(args) -> str:
    return ", ".join(map(str, args.logs))


# ------------------------------------------------------------------------------ commands
def cmd_params(args) -> int:
    params = _params(args.params)
    if args.action == "show":
        sys.stdout.write(params.to_toml())
    else:
        if args.file is None:
            raise PneuhapticError("params write: give the FILE to write")
        params.save(args.file)
        _info(f"wrote {args.file}")
    return 0


def _profile_from_args(args):
    from ..sim.profiles import Profile

    kind = args.profile
    if kind == "ramp":
        prof = Profile.ramp(args.depth_mm, rate_mm_s=args.rate_mm_s)
        if args.duration_s and args.duration_s > prof.duration_s:
            prof = prof.then(Profile.hold(args.duration_s - prof.duration_s))
        return prof
    if kind == "triangle":
        return Profile.triangle(args.depth_mm, rate_mm_s=args.rate_mm_s, cycles=args.cycles,
                                hold_s=args.hold_s)
    if kind == "afs":
        return Profile.afs_protocol(rate_mm_s=args.rate_mm_s, depth_mm=args.depth_mm,
                                    cycles=args.cycles, hold_s=args.hold_s)
    if kind == "hold":
        return Profile.hold(args.duration_s or 2.0, args.depth_mm if args.hold_at_depth else 0.0)
    if kind == "sine":
        return Profile.sinusoid(amplitude_mm=args.depth_mm / 2, offset_mm=args.depth_mm / 2,
                                frequency_hz=args.frequency_hz, duration_s=args.duration_s or 5.0)
    if kind == "file":
        if not args.profile_file:
            raise PneuhapticError("--profile file needs --profile-file CSV with time_s and z_mm")
        from ..io.logs import read_log

        frame = read_log(args.profile_file, required=["time_s", "z_mm"])
        t = frame["time_s"].to_numpy() - frame["time_s"].iloc[0]
        return Profile.from_array(t, frame["z_mm"].to_numpy())
    raise PneuhapticError(f"unknown profile {kind!r}")


def cmd_simulate(args) -> int:
    from ..control.openloop import OpenLoop
    from ..sim.simulate import BenchSetup, simulate

    params = _with_pwm(_params(args.params), args.pwm_hz)
    profile = _profile_from_args(args)
    fs = params.sensors.sample_rate_hz
    duration = args.duration_s or profile.duration_s
    n = int(round(duration * fs))
    ctrl = OpenLoop(args.duty_in, args.duty_out).build(fs, n)
    setup = BenchSetup(initial_psig=args.initial_psi)
    result = simulate(profile, ctrl, params=params, setup=setup, duration_s=duration,
                      seed=args.seed, metadata={"command": "simulate"}, stream_to=args.out)
    if args.out:
        _info(f"wrote {args.out} ({len(result)} samples) and {args.out}.json")
    summary = result.summary()
    if args.json:
        _emit_json(summary)
    else:
        for k, v in summary.items():
            print(f"{k:>20}: {v:.4g}")
    return 0


def cmd_bench(args) -> int:
    from ..bench import procedures as pr
    from ..io.logs import write_log

    params = _with_pwm(_params(args.params), args.pwm_hz)
    if args.procedure == "force":
        log = pr.force_test(params, seed=args.seed, quick=args.quick)
    elif args.procedure == "flow":
        if args.valve == "out":
            log = pr.outlet_flow_test(params, seed=args.seed, quick=args.quick)
        else:
            log = pr.inlet_flow_test(params, seed=args.seed, quick=args.quick)
    elif args.procedure == "sweep":
        log = pr.sweep_test(params, offset_psi=args.offset_psi, amplitude_psi=args.amplitude_psi,
                            seed=args.seed, quick=args.quick)
    else:
        log = pr.volume_test(params, seed=args.seed, quick=args.quick)
    log.metadata["software"] = f"pneuhaptic {__version__}"
    write_log(log.frame, args.out, metadata=log.metadata)
    _info(f"wrote {args.out} ({len(log.frame)} samples, {args.procedure} procedure)")
    return 0


def cmd_identify_force(args) -> int:
    from ..ident.force import PolynomialForceModel

    frame = _read(args, ["z_mm", "pressure_psi", "force_N"])
    model = PolynomialForceModel(args.z_order, args.p_order).fit(
        frame["z_mm"], frame["pressure_psi"], frame["force_N"], source=_source(args))
    if args.save:
        model.save(args.save)
    if args.plot:
        from ..report.figures import force_figure

        force_figure(frame, model, args.plot)
    if args.json:
        _emit_json(model.to_json_dict())
    else:
        print("F = " + " + ".join(f"{v:.5g}*{k}" for k, v in model.coef_.items()))
        print(f"R^2 = {model.r2_:.4f}, RMSE = {model.rmse_n_:.3g} N, n = {model.n_samples_}, "
              f"bounds f_u/f_l = fit x (1 +- {model.bound_fraction_:.3f})")
    return 0


def cmd_identify_flow(args) -> int:
    from ..ident.flow import PowerFlowModel
    from ..models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP

    model = PowerFlowModel(args.valve, atmosphere_psia=args.p_atm_psia,
                           supply_psig=args.supply_psi, temperature_f=args.temperature_f,
                           flow_floor_lpm=args.flow_floor_lpm,
                           flow_full_scale_lpm=args.flow_full_scale_lpm, pwm_hz=args.pwm_hz)
    frame = _read(args, model.required_columns())
    model.fit(frame, source=_source(args))
    if args.save:
        model.save(args.save)
    if args.plot:
        from ..report.figures import flow_figure

        flow_figure(model, args.plot,
                    paper_map=PAPER_OUTLET_MAP if args.valve == "out" else PAPER_INLET_MAP)
    if args.json:
        _emit_json(model.to_json_dict())
    else:
        print(f"DC_{args.valve} = {model.a_:.5g} * L^(-{model.b_:.4f}) + {model.c_:.3f}  [%]")
        print(f"RMSE = {model.rmse_pct_:.3f} % duty, n = {model.n_samples_} "
              f"(excluded: {model.to_json_dict()['excluded']})")
    return 0


def cmd_identify_bandwidth(args) -> int:
    from ..ident.sweep import SecondOrderFit

    frame = _read(args, ["time_s", "pressure_des_psi", "pressure_psi"])
    if frame["source"].nunique() > 1:
        raise PneuhapticError("identify bandwidth: give one sweep log (each is one experiment)")
    fit = SecondOrderFit().fit(frame["time_s"], frame["pressure_des_psi"], frame["pressure_psi"],
                               method=args.method)
    if args.plot:
        from ..report.figures import bandwidth_figure

        bandwidth_figure({Path(args.logs[0]).stem: fit}, args.plot)
    if args.save:
        fit.save(args.save)
    if args.json:
        _emit_json(fit.to_json_dict())
    else:
        print(f"zeta = {fit.zeta_:.3f}, wn = {fit.wn_rad_s_:.2f} rad/s, bandwidth = "
              f"{fit.bandwidth_hz_:.2f} Hz ({len(fit.points_)} frequencies, {fit.method_})")
    return 0


def cmd_identify_volume(args) -> int:
    from ..ident.volume import VolumeModel
    from ..models.force import ForceModel

    frame = _read(args, ["z_mm", "pressure_psi"])
    fm = ForceModel.load(args.force_model) if args.force_model else None
    model = VolumeModel(polytropic_exponent=args.polytropic_exponent,
                        atmosphere_psia=args.p_atm_psia, force_model=fm).fit(
        frame["z_mm"], frame["pressure_psi"], source=_source(args))
    if args.save:
        model.save(args.save)
    if args.json:
        _emit_json(model.to_json_dict())
    else:
        d = model.to_json_dict()
        print(f"V0 = {d['V0_mL']:.2f} mL, V_min = {d['V_min_mL']:.2f} mL, "
              f"V_max = {d['V_max_mL']:.2f} mL, A_b,u = {d['A_max_mm2']:.0f} mm^2")
    return 0


def _models_from_args(args):
    """Controller models from saved identification files (defaults: the paper's)."""
    from ..ident.flow import PowerFlowModel
    from ..models.controller import ControllerModels
    from ..models.flow import AllocationParams
    from ..models.force import PAPER_EQ4, ForceModel
    from ..models.volume import VolumeFit

    force = ForceModel.load(args.force_model) if args.force_model else PAPER_EQ4
    alloc = AllocationParams(supply_psig=args.supply_psi)
    if args.flow_in:
        alloc = dataclasses.replace(alloc, inlet=PowerFlowModel.load(args.flow_in).model_)
    if args.flow_out:
        alloc = dataclasses.replace(alloc, outlet=PowerFlowModel.load(args.flow_out).model_)
    if args.volume_model:
        vol = VolumeFit.load(args.volume_model)
        return ControllerModels.from_identified(force, vol, alloc)
    return ControllerModels(force=force, allocation=alloc)


def cmd_faults(args) -> int:
    from ..sim.faults import describe

    print(describe())
    return 0


def cmd_workspace(args) -> int:
    from ..models.force import ForceModel
    from ..models.workspace import Workspace
    from ..terrain.curves import get_curve

    model = ForceModel.load(args.model) if args.model else None
    ws = Workspace.from_model(model, supply_psi=args.supply_psi, n_points=args.points)
    out = ws.to_json_dict()
    if args.curve:
        out["outside"] = {c: ws.outside_ranges(get_curve(c)) for c in args.curve.split(",")}
    if args.plot:
        from ..report.figures import workspace_figure

        names = args.curve.split(",") if args.curve else ["C1", "C2", "C3", "C4"]
        workspace_figure(ws, {n: get_curve(n) for n in names}, args.plot)
    if args.json:
        _emit_json(out)
    else:
        print(f"workspace of {'the paper eq. 4' if model is None else args.model} at 0-"
              f"{args.supply_psi:g} psi")
        step = max(1, len(ws.z_mm) // 10)
        rows = zip(ws.z_mm[::step], ws.force_min_n[::step], ws.force_max_n[::step], strict=True)
        for z, lo, hi in rows:
            print(f"  z = {z:5.1f} mm: {lo:6.1f} .. {hi:6.1f} N")
        for c, ranges in out.get("outside", {}).items():
            text = ", ".join(f"{r['from_mm']:.2f}-{r['to_mm']:.2f} mm {r['side']}" for r in ranges)
            print(f"  {c} outside: {text or 'none'}")
    return 0


def cmd_evaluate(args) -> int:
    from ..experiments.evaluate import evaluate, table1
    from ..io.logs import write_log
    from ..progress import progress
    from ..report.tables import format_table1

    params = _with_pwm(_params(args.params), args.pwm_hz)
    models = _models_from_args(args)
    curves = [c.strip() for c in args.curves.split(",") if c.strip()]
    try:
        rates = [float(r) for r in args.rates.split(",") if r.strip()]
    except ValueError:
        raise PneuhapticError(f"--rates={args.rates!r}: expected comma-separated rates in mm/s") from None
    if not rates or any(not (0 < r <= 200) for r in rates):
        raise PneuhapticError(f"--rates={args.rates!r}: expected rates in 0-200 mm/s")
    from ..models.workspace import Workspace
    from ..terrain.curves import get_curve

    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    for c in curves:
        ranges = ws.outside_ranges(get_curve(c))
        if ranges:
            text = ", ".join(f"{r['from_mm']:.2f}-{r['to_mm']:.2f} mm {r['side']}" for r in ranges)
            _info(f"warning: curve {c} leaves the workspace at {text}; those samples are not "
                  "counted in the statistics")
    out = Path(args.out) if args.out else None

    def save(r):
        if out is not None:
            write_log(r.frame, out / "logs" / f"evaluate_{r.curve}_{r.rate_mm_s:g}mms.parquet",
                      metadata=r.metadata)

    from ..sim.faults import Fault

    faults = tuple(Fault.parse(f) for f in args.fault)
    results = evaluate(curves, rates, law=args.controller, params=params, models=models,
                       cycles=args.cycles, hold_s=args.hold_s, jobs=args.jobs,
                       progress=lambda it, total: progress(it, label="evaluate", total=total),
                       on_result=save, faults=faults, gains={"safe_state": args.safe_state})
    tab = table1(results)
    if out is not None:
        from ..report.figures import time_response_figure, tracking_grid_figure

        tracking_grid_figure(ws, results, out / "figures" / "fig12_tracking.png")
        for r in results:
            if r.curve == "C3" and r.rate_mm_s in (2.0, 20.0):
                no = 13 if r.rate_mm_s == 2.0 else 14
                time_response_figure(r, out / "figures" / f"fig{no}_c3_{r.rate_mm_s:g}mms.png",
                                     title=f"Fig. {no}: C3 at {r.rate_mm_s:g} mm/s")
        (out / "table1.json").write_text(json.dumps({"table1": tab}, indent=2))
        _info(f"wrote logs, figures and table1.json to {out}")
    if args.json:
        _emit_json({"table1": tab})
    else:
        print(format_table1(tab))
    return 0


def cmd_reproduce(args) -> int:
    from ..experiments.reproduce import run
    from ..report.html import format_summary
    from ..sim.faults import Fault

    params = _params(args.params)
    jobs = args.jobs or (os.cpu_count() or 1)
    faults = tuple(Fault.parse(f) for f in args.fault)
    doc = run(args.out, quick=args.quick, params=params, jobs=jobs, force=args.force,
              show=not args.no_progress, faults=faults)
    if args.json:
        _emit_json(doc)
    else:
        print(format_summary(doc))
        print(f"\nreport: {Path(args.out) / 'report.html'}  (results.json, logs/, figures/ beside it;"
              f" {doc['timing_s']['total']:.1f} s)")
    return 0


# ------------------------------------------------------------------------------ parser
def _log_args(p: argparse.ArgumentParser, *, many: bool = True) -> None:
    p.add_argument("logs", nargs="+" if many else 1, metavar="LOG",
                   help="CSV, Parquet or MAT log(s); columns with unit suffixes (time_s, z_mm, "
                        "pressure_psi gauge, force_N, flow_lpm, duty_in_pct, ...)")
    p.add_argument("--columns", metavar="OLD=NEW,...", help="rename columns before reading units")
    p.add_argument("--resample-hz", type=_positive("--resample-hz"), metavar="HZ",
                   help="align channels recorded at different rates onto one clock [Hz]")
    p.add_argument("--p-atm-psia", type=_positive("--p-atm-psia"), default=14.696,
                   metavar="PSIA", help="local atmospheric pressure [psia] (default 14.696)")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pneuhaptic",
        description="Identify, simulate and control soft pneumatic bladder actuators (the "
                    "Smart Shoe bench). Units: mm, psi gauge, standard L/min, %% duty.")
    parser.add_argument("--version", action="version", version=f"pneuhaptic {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("params", help="print or write the twin's default parameters (TOML)")
    p.add_argument("action", choices=["show", "write"])
    p.add_argument("file", nargs="?", help="TOML file to write (params write)")
    p.add_argument("--params", metavar="TOML", help="start from these parameters")
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("simulate", help="open-loop run of the twin, log to CSV/Parquet",
                       description="Run the twin with constant valve duties while the AFS robot "
                                   "imposes a compression profile.")
    p.add_argument("--profile", choices=["ramp", "triangle", "afs", "hold", "sine", "file"],
                   default="ramp", help="compression profile (default ramp)")
    p.add_argument("--rate-mm-s", type=_positive("--rate-mm-s"), default=20.0, metavar="MM_S",
                   help="compression rate [mm/s] (default 20)")
    p.add_argument("--depth-mm", type=float, default=20.0, metavar="MM",
                   help="compression depth [mm] (default 20)")
    p.add_argument("--cycles", type=int, default=1, help="cycles of triangle/afs profiles")
    p.add_argument("--hold-s", type=float, default=0.0, metavar="S",
                   help="holds of triangle/afs profiles [s]")
    p.add_argument("--hold-at-depth", action="store_true", help="hold profile at --depth-mm")
    p.add_argument("--frequency-hz", type=_positive("--frequency-hz"), default=1.0,
                   help="sine profile frequency [Hz]")
    p.add_argument("--profile-file", metavar="CSV", help="profile from a log with time_s, z_mm")
    p.add_argument("--duration-s", type=_positive("--duration-s"), metavar="S",
                   help="simulated time [s] (default: the profile's)")
    p.add_argument("--duty-in", type=_percent("--duty-in"), default=0.0, metavar="PCT",
                   help="inlet valve duty [%%] (default 0)")
    p.add_argument("--duty-out", type=_percent("--duty-out"), default=0.0, metavar="PCT",
                   help="outlet valves duty [%%] (default 0)")
    p.add_argument("--initial-psi", type=float, default=0.0, metavar="PSI",
                   help="initial bladder gauge pressure [psi]")
    p.add_argument("--pwm-hz", type=_positive("--pwm-hz"), metavar="HZ",
                   help="PWM frequency [Hz] (default: the parameters', 40)")
    p.add_argument("--params", metavar="TOML", help="twin parameters (pneuhaptic params write)")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--out", metavar="LOG", help="write the log (.csv or .parquet) and a .json sidecar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("bench", help="run one of the paper's bench procedures on the twin",
                       description="force: quasi-static 20 mm compressions at regulated 0-10 psi; "
                                   "flow: outlet duty ramps at 10-1 psi or inlet fills at 10-100 %% "
                                   "duty; sweep: closed-loop pressure stepped sine; volume: sealed "
                                   "compression.")
    p.add_argument("procedure", choices=["force", "flow", "sweep", "volume"])
    p.add_argument("--out", required=True, metavar="LOG", help="log to write (.csv or .parquet)")
    p.add_argument("--valve", choices=["in", "out"], default="out", help="flow test valve")
    p.add_argument("--pwm-hz", type=_positive("--pwm-hz"), metavar="HZ", help="PWM frequency [Hz]")
    p.add_argument("--offset-psi", type=float, default=5.0, help="sweep offset [psi gauge]")
    p.add_argument("--amplitude-psi", type=_positive("--amplitude-psi"), default=1.0,
                   help="sweep amplitude [psi]")
    p.add_argument("--params", metavar="TOML", help="twin parameters")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--quick", action="store_true", help="shortened protocol (for tests)")
    p.set_defaults(func=cmd_bench)

    ident = sub.add_parser("identify", help="fit models to bench logs").add_subparsers(
        dest="model", required=True)
    p = sub.add_parser("reproduce", help="the whole paper on the twin: bench, identify, evaluate, report",
                       description="Runs the paper's bench procedures on the twin (or on --params), "
                                   "identifies eqs. 4, 6, 7, 8 and the volume from the logs it wrote, "
                                   "evaluates C1-C4 at 2/4/8/20 mm/s with the sliding-mode and PD "
                                   "controllers built from those models, and writes report.html, "
                                   "results.json, logs/ and figures/ into --out. Reuses up-to-date "
                                   "logs unless --force.")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default results)")
    p.add_argument("--quick", action="store_true", help="shortened protocols (about 20 s)")
    p.add_argument("--params", metavar="TOML", help="twin parameters (default: the calibrated bench)")
    p.add_argument("--jobs", type=int, default=0, help="parallel processes (default: all cores)")
    p.add_argument("--force", action="store_true", help="rerun every stage even if logs are current")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION][=VALUE]",
                   help="inject a fault into every sliding-mode evaluation run (repeatable)")
    p.add_argument("--json", action="store_true", help="print results.json on stdout")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("faults", help="list the faults the twin can inject (for evaluate --fault)")
    p.set_defaults(func=cmd_faults)

    p = sub.add_parser("workspace", help="haptic workspace: force band at 0 psi .. supply (Fig. 11)")
    p.add_argument("--model", metavar="FORCE.json", help="force model (default: the paper's eq. 4)")
    p.add_argument("--supply-psi", type=_positive("--supply-psi"), default=10.0,
                   help="supply gauge pressure [psi] (default 10)")
    p.add_argument("--points", type=int, default=41, help="grid points over 0-20 mm (>= 41)")
    p.add_argument("--curve", metavar="C1,C3,...", help="report where these curves leave the band")
    p.add_argument("--plot", metavar="PNG", help="write Fig. 11")
    p.add_argument("--json", action="store_true", help="print JSON on stdout")
    p.set_defaults(func=cmd_workspace)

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
    p.add_argument("--supply-psi", type=_positive("--supply-psi"), default=10.0,
                   help="supply gauge pressure the controller assumes [psi]")
    p.add_argument("--pwm-hz", type=_positive("--pwm-hz"), help="PWM frequency [Hz] (default 40)")
    p.add_argument("--params", metavar="TOML", help="twin parameters")
    p.add_argument("--jobs", type=int, default=1, help="parallel processes")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION][=VALUE]",
                   help="inject a fault (repeatable; times in s; list: pneuhaptic faults)")
    p.add_argument("--safe-state", choices=["vent", "hold"], default="vent",
                   help="valve state on invalid, stale or implausible readings (default vent)")
    p.add_argument("--out", metavar="DIR", help="write logs, Figs. 12-14 and table1.json")
    p.add_argument("--json", action="store_true", help="print JSON on stdout")
    p.set_defaults(func=cmd_evaluate)

    p = ident.add_parser("force", help="force polynomial F(z, P) (eq. 4)")
    _log_args(p)
    p.add_argument("--z-order", type=int, default=3, help="polynomial order in z (default 3)")
    p.add_argument("--p-order", type=int, default=1, help="polynomial order in P (default 1)")
    p.add_argument("--plot", metavar="PNG", help="write Fig. 5")
    p.add_argument("--save", metavar="MODEL.json", help="save the fitted model")
    p.set_defaults(func=cmd_identify_force)

    p = ident.add_parser("flow", help="duty-cycle flow map DC = a L^-b + c (eqs. 6-7)")
    _log_args(p)
    p.add_argument("--valve", choices=["in", "out"], required=True)
    p.add_argument("--supply-psi", type=_positive("--supply-psi"), default=10.0,
                   help="supply gauge pressure [psi] if the log has no supply_psi column")
    p.add_argument("--pwm-hz", type=_positive("--pwm-hz"), help="PWM frequency of the test [Hz] "
                   "(recorded with the model)")
    p.add_argument("--temperature-f", type=float, default=70.0, help="gas temperature [degF] for f_T")
    p.add_argument("--flow-floor-lpm", type=float, default=0.4,
                   help="meter noise floor [L/min] (default 0.4)")
    p.add_argument("--flow-full-scale-lpm", type=_positive("--flow-full-scale-lpm"), default=20.0,
                   help="meter full scale [L/min] (default 20, Omron D6F-20A6)")
    p.add_argument("--plot", metavar="PNG", help="write Fig. 6 (out) or Fig. 7 (in)")
    p.add_argument("--save", metavar="MODEL.json", help="save the fitted map")
    p.set_defaults(func=cmd_identify_flow)

    p = ident.add_parser("bandwidth", help="closed-loop bandwidth, eq. 8 fit (Fig. 8)")
    _log_args(p, many=False)
    p.add_argument("--method", choices=["auto", "stepped", "chirp"], default="auto",
                   help="stepped sine or chirp estimate (default: detect)")
    p.add_argument("--plot", metavar="PNG", help="write Fig. 8")
    p.add_argument("--save", metavar="FIT.json", help="save the fit")
    p.set_defaults(func=cmd_identify_bandwidth)

    p = ident.add_parser("volume", help="V(z), V0, V_min, V_max and A(z) from a sealed compression")
    _log_args(p, many=False)
    p.add_argument("--force-model", metavar="FORCE.json",
                   help="force model whose dF/dP gives the contact area (default: eq. 4)")
    p.add_argument("--polytropic-exponent", type=float, default=1.4,
                   help="n of the compression (1.4 adiabatic, 1.0 isothermal)")
    p.add_argument("--save", metavar="MODEL.json", help="save the fit")
    p.set_defaults(func=cmd_identify_volume)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pneuhaptic`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if isinstance(getattr(args, "logs", None), list) and args.command == "identify":
        args.logs = [str(x) for x in args.logs]

    def show_warning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, PneuhapticWarning):
            sys.stderr.write(f"warning: {message}\n")
        elif args.debug:
            sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))

    warnings.showwarning = show_warning
    try:
        return int(args.func(args) or 0)
    except PneuhapticError as exc:
        if args.debug:
            raise
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
