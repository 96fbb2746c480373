"""``pneuhaptic calibrate``: a twin of your own rig, fitted to your bench logs.

Parsing and printing only; the fit is :func:`pneuhaptic.workflows.calibrate.calibrate`,
the report :func:`pneuhaptic.report.calibrate.write_report`.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..errors import PneuhapticError
from .checks import check_out
from .common import emit_json, info, load_params, number
from .options import add_json_arg, add_params_arg, add_reading_args, read_paths, subtract_tare

#: Experiment -> (flag, columns it needs, experiment name of the range checks).
LOG_FLAGS: dict[str, tuple[str, list[str], Any]] = {
    "force": ("--force", ["time_s", "z_mm", "force_N", "pressure_psi"], "force"),
    "volume": ("--volume", ["time_s", "z_mm", "pressure_psi"], "volume"),
    "flow_in": ("--flow-in", ["time_s", "pressure_psi", "flow_lpm", "duty_in_pct"], "flow"),
    "flow_out": ("--flow-out", ["time_s", "pressure_psi", "flow_lpm", "duty_out_pct"], "flow"),
    "step": ("--step", ["time_s", "pressure_psi", "duty_in_pct", "duty_out_pct"], None),
    "sweep": ("--sweep", ["time_s", "pressure_psi", "duty_in_pct", "duty_out_pct"], "sweep"),
    "holdout": ("--holdout", ["time_s", "z_mm", "force_N", "pressure_psi", "duty_in_pct",
                              "duty_out_pct"], None),
}


FLAG_OF = {name: flag for name, (flag, _, _) in LOG_FLAGS.items()}


def add_parser(sub: Any) -> None:
    """Add the ``calibrate`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser(
        "calibrate", help="fit the twin's physical parameters to your bench logs (a twin of your rig)",
        description="Fit the twin (V0 and contact area, wall force, hysteresis and damping, "
                    "heat-transfer time, Lohm ratings and switching times of each valve, line "
                    "volume, sensor noise) so that it reproduces your bench logs, each "
                    "experiment pinning the parameters it is sensitive to. A missing log "
                    "narrows what is calibrated; parameters the logs do not determine are "
                    "listed as unidentified (a parameter confounded with another, e.g. the line "
                    "length with V0 and the pull-in times, is named with it, and the sum the "
                    "logs do determine is printed). Logs: columns with unit suffixes as written by "
                    "`pneuhaptic bench`.")
    p.add_argument("--force", metavar="F.csv", help="force test (regulated compressions, eq. 4)")
    p.add_argument("--flow-in", metavar="IN.csv", help="inlet flow test (fills at fixed duties)")
    p.add_argument("--flow-out", metavar="OUT.csv",
                   help="outlet flow test (duty ramps at regulated pressures)")
    p.add_argument("--volume", metavar="V.csv", help="sealed compression(s) (all valves shut)")
    p.add_argument("--sweep", metavar="S.csv", help="closed-loop pressure sweep with its duty commands")
    p.add_argument("--step", metavar="STEP.csv", help="valve step test (duty steps, pressure logged)")
    p.add_argument("--holdout", metavar="TRACK.csv",
                   help="a tracking log not fitted: the calibrated twin predicts its force")
    add_params_arg(p, "starting twin (default: the paper's bench); sets sample rate and meter range",
                   metavar="START.toml")
    add_reading_args(p)
    p.add_argument("--supply-psi", type=number(unit="psi", lo=0.0, lo_open=True, hi=150.0), default=10.0,
                   help="supply gauge pressure [psi] of the regulated tests (force, flow, sweep) "
                        "when a log has no supply_psi column; a log reading above it is refused")
    p.add_argument("--out", required=True, metavar="twin.toml",
                   help="calibrated twin (TOML that --params accepts)")
    p.add_argument("--report", metavar="DIR", help="write the overlay figures and index.html here")
    add_json_arg(p, "print the result as JSON on stdout")
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the outputs and that at least one log is given, before any work.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    if not any(getattr(args, name) for name in LOG_FLAGS if name != "holdout"):
        raise PneuhapticError("calibrate: no log given; expected at least one of "
                              + ", ".join(f for n, (f, _, _) in LOG_FLAGS.items() if n != "holdout"))
    check_out("--out", args.out)
    check_out("--report", args.report, folder=True)


def _read(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, str]]:
    """Every log read with the shared reading options (the same rules as identify and compare)."""
    logs, sources = {}, {}
    for name, (_, required, experiment) in LOG_FLAGS.items():
        path = getattr(args, name)
        if path:
            frame = read_paths(args, [path], required, experiment=experiment, supply_psi=args.supply_psi)
            if "force_N" in required:
                frame = subtract_tare(args, frame, str(path))
            logs[name] = frame.drop(columns=["source"])
            sources[name] = str(path)
    return logs, sources


def precheck(logs: dict[str, Any], sources: dict[str, str]) -> None:
    """Checks of each log that take seconds, before the fit that takes minutes.

    The force log must give a usable eq. 4 (:class:`~pneuhaptic.ident.force.PolynomialForceModel`'s
    degenerate and poor-fit gates, no bootstrap); every log must cut into replays at the
    starting twin's sample rate (done by the calibration's first step, which names the file).

    Parameters
    ----------
    logs : dict
        Experiment -> log frame.
    sources : dict
        Experiment -> file.
    """
    if "force" in logs:
        from ..ident.force import PolynomialForceModel

        f = logs["force"]
        PolynomialForceModel(n_resamples=0).fit(f["z_mm"], f["pressure_psi"], f["force_N"],
                                                source=f"{sources['force']} (--force)")


def run(args: argparse.Namespace) -> int:
    """Calibrate, write the twin (and the report), print the summary or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    import time

    t0 = time.perf_counter()
    logs, sources = _read(args)  # a bad log is refused before the twin's libraries load
    precheck(logs, sources)
    start = load_params(args.params)
    from ..workflows.calibrate import calibrate, replays_of

    replays_of(logs, start, sources)  # the sample rate of every log, named by file
    info(f"checked {len(logs)} log(s) in {time.perf_counter() - t0:.1f} s: "
         + ", ".join(f"{FLAG_OF[k]} {sources[k]}" for k in logs))

    cal = calibrate(logs, start=start, sources=sources, progress=info)
    cal.params.save(args.out)
    doc = cal.to_json()
    doc["out"] = str(args.out)
    if args.report:
        from ..report.calibrate import write_report

        doc["report"] = str(write_report(cal, args.report))
    if args.json:
        emit_json(doc)
        return 0
    print(f"calibrated twin -> {args.out} ({cal.elapsed_s:.1f} s)")
    for exp, rmse in cal.residuals.items():
        unit = {"force": "N", "holdout": "N"}.get(exp, "L/min" if exp.startswith("flow") else "psi")
        print(f"  residual {exp}: {rmse:.4g} {unit}")
    print("  (+- : one standard deviation, a lower bound from the fit; not a 95 % interval)")
    for s in cal.stages:
        for k, v in s.values.items():
            sd = s.std[k]
            flag = "" if s.identified[k] else "  UNIDENTIFIED"
            if s.confounded.get(k):
                flag += f" (confounded with {', '.join(s.confounded[k])})"
            print(f"  {k} = {v:.5g} +- {sd:.2g}{flag}" if math.isfinite(sd) else
                  f"  {k} = {v:.5g}{flag}")
    for k, c in cal.combinations.items():
        state = "identified" if c["identified"] else "not determined"
        print(f"  {k} = {c['value']:.5g} +- {c['std']:.2g} ({' + '.join(c['parts'])}; {state})")
    for k, flag in sorted(cal.not_calibrated.items()):
        print(f"  {k}: not calibrated (give {flag})")
    if cal.holdout:
        print(f"  holdout: fit {cal.holdout['fit_pct']:.1f} %, rms error {cal.holdout['rmse_N']:.3g} N")
    if "report" in doc:
        print(f"report -> {doc['report']}")
    return 0
