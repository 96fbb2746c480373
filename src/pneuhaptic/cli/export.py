"""``pneuhaptic export``: the force controller as a C99 library, and its verification.

``export c`` writes ``pneuhaptic_ctrl.c``/``.h`` (and a JSON sidecar) for a controller, with
the device side of the serial protocol next to it (``export device`` writes only that);
``export verify DIR LOG...`` compiles it with the system C compiler and replays evaluation
logs through it and the Python kernel (:mod:`pneuhaptic.export`, ``docs/embedded.md``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from .checks import check_curves, check_out
from .common import emit_json, info, number
from .options import add_json_arg, add_model_args, controller_models, load_model_files

_NOT_CONFIG = {"curve", "law", "models"}


def add_parser(sub: Any) -> None:
    """Add the ``export`` command with ``c`` and ``verify``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("export", help="the force controller as a C99 library; its verification",
                       description="Export the force controller as a self-contained C99 library "
                                   "(pneuhaptic_ctrl.c/.h) and verify it against the Python "
                                   "kernel on recorded logs.")
    ex = p.add_subparsers(dest="target", required=True, metavar="TARGET")
    c = ex.add_parser("c", help="write pneuhaptic_ctrl.c and pneuhaptic_ctrl.h",
                      description="Write the whole controller step (curve lookup, F_des rate "
                                  "limit, filters, dead zone, the law, flow-to-duty allocation, "
                                  "every safeguard) as C99 with the curve and models baked in.")
    c.add_argument("--controller", choices=["smc", "smc-paper", "pd", "cascade"], default="smc",
                   help="controller, built as `pneuhaptic evaluate` builds it without a "
                        "--controller-config: smc (the sound sliding mode designed from the "
                        "models), smc-paper (eqs. 9-13 with the paper's gains at "
                        "--paper-gains-rate) or pd; cascade has no C export yet (refused)")
    c.add_argument("--controller-config", metavar="CTRL.toml",
                   help="ForceController settings (e.g. beta0_m3_s = 1e-5, mu_n = 5.0, "
                        "safe_state = \"vent\"), top level or under [controller]")
    add_model_args(c)
    c.add_argument("--supply-psi", type=number(unit="psi", lo=0.0, lo_open=True), default=10.0,
                   metavar="PSI", help="supply gauge pressure the controller assumes [psi]")
    c.add_argument("--curve", default="C3", help="desired curve: C1-C4, a library name or a CSV "
                   "file (z_mm, force_N)")
    c.add_argument("--paper-gains-rate", type=number(unit="mm/s", lo=0.0, lo_open=True, hi=200.0),
                   metavar="MM_S", help="compression rate whose paper gains (beta0, mu) smc-paper takes, "
                   "as `pneuhaptic evaluate` does (required for smc-paper; the designed smc "
                   "and pd do not depend on it); a config overrides them")
    c.add_argument("--rate-hz", type=number(unit="Hz", lo=10.0, hi=100000.0), default=1000.0,
                   metavar="HZ", help="control rate the library runs at [Hz]")
    c.add_argument("--pwm-hz", type=number(unit="Hz", lo=0.0, hi=500.0), default=40.0,
                   metavar="HZ", help="the valves' PWM frequency [Hz] (the mass-balance check; 0 off)")
    c.add_argument("--float32", action="store_true",
                   help="single precision (an FPU without doubles, e.g. Cortex-M4F); time stays double")
    c.add_argument("--out", required=True, metavar="DIR",
                   help="folder to write into (the device side of the protocol, "
                        "pneuhaptic_device.c/.h, is written next to the controller)")
    add_json_arg(c)
    c.set_defaults(func=run_c, check=check_c)
    d = ex.add_parser("device", help="write the device side of the protocol (pneuhaptic_device.c/.h)",
                      description="Write the firmware side of the serial protocol (C99, no "
                                  "allocation; docs/device.md) into DIR.")
    d.add_argument("--out", required=True, metavar="DIR", help="folder to write into")
    d.set_defaults(func=run_device, check=lambda a: check_out("--out", a.out, folder=True))
    v = ex.add_parser("verify", help="compile and replay logs through the C and the Python kernel",
                      description="Compile DIR's library (cc -std=c99 -Wall -Wextra -Werror "
                                  "-pedantic -ffp-contract=off), replay each evaluation log "
                                  "through it and the Python kernel, and compare the duties: "
                                  "identical in double except at branch ties, within the derived "
                                  "bound in float32. Exit 1 when they disagree.")
    v.add_argument("dir", metavar="DIR", help="a folder written by `pneuhaptic export c`")
    v.add_argument("logs", nargs="+", metavar="LOG",
                   help="evaluation logs (`pneuhaptic evaluate --out`: logs/*.parquet)")
    add_json_arg(v)
    v.set_defaults(func=run_verify, check=check_verify)


def _config(path: str | None) -> dict[str, Any]:
    import tomllib
    from dataclasses import fields

    from ..control.smc import ForceController

    if path is None:
        return {}
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ParameterError(f"--controller-config {p}: cannot read it ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"--controller-config {p}: not TOML ({exc})") from None
    data = data.get("controller", data)
    allowed = {f.name for f in fields(ForceController)} - _NOT_CONFIG
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ParameterError(f"--controller-config {p}: unknown setting(s) {unknown}; expected "
                             f"ForceController fields: {sorted(allowed)}")
    return dict(data)


def _controller(args: argparse.Namespace) -> Any:
    from ..control.smc import ForceController
    from ..export.inloop import evaluate_kwargs
    from ..terrain.curves import get_curve

    if args.controller == "smc-paper" and args.paper_gains_rate is None:
        raise ParameterError("--controller smc-paper: needs --paper-gains-rate MM_S (the "
                             "paper's gains depend on the compression rate)")
    models = controller_models(args, supply_psi=args.supply_psi)
    curve = get_curve(args.curve)
    rate = args.paper_gains_rate if args.paper_gains_rate is not None else 20.0
    kw = evaluate_kwargs(args.controller, curve.name, rate, models, args.pwm_hz, args.rate_hz)
    kw.update(_config(args.controller_config))
    try:
        return ForceController(curve, models=models, **kw)
    except TypeError as exc:
        raise ParameterError(f"--controller-config: {exc}") from None


def check_c(args: argparse.Namespace) -> None:
    """Check ``export c``'s flags and files before anything is written.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    check_curves("--curve", [args.curve])
    load_model_files(args)
    _controller(args)  # every setting validated
    check_out("--out", args.out, folder=True)


def run_c(args: argparse.Namespace) -> int:
    """Write the C library.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..export.codegen import export_controller

    ctrl = _controller(args)
    built = ctrl.build(args.rate_hz)
    summary = (f"{args.controller} on {ctrl.curve.name}, beta0 {ctrl.beta0_m3_s:g} m^3/s, "
               f"mu {ctrl.mu_n:g} N, {args.rate_hz:g} Hz")
    ex = export_controller(built, args.rate_hz, args.out, float32=args.float32, summary=summary)
    from ..device.csource import write_device_sources

    files = [str(ex.header), str(ex.source), str(ex.out_dir / "pneuhaptic_ctrl.json"),
             *(str(f) for f in write_device_sources(args.out))]
    if args.json:
        emit_json({"files": files, "float32": args.float32, "summary": summary})
    else:
        for f in files:
            print(f)
    return 0


def run_device(args: argparse.Namespace) -> int:
    """Write the device's C sources.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..device.csource import write_device_sources

    for f in write_device_sources(args.out):
        print(f)
    return 0


def check_verify(args: argparse.Namespace) -> None:
    """Check ``export verify``'s folder and logs before compiling.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..export.codegen import load_export
    from ..export.verify import read_replay_log

    load_export(args.dir)
    for log in args.logs:
        read_replay_log(log)


def run_verify(args: argparse.Namespace) -> int:
    """Compile, replay, report.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 when the C agrees with the Python kernel, 1 when not.
    """
    import tempfile

    from ..export.build import check_compiles
    from ..export.codegen import load_export
    from ..export.verify import verify

    ex = load_export(args.dir)
    with tempfile.TemporaryDirectory(prefix="pneuhaptic_verify_") as work:
        check_compiles(ex, work)
        res = verify(ex, list(args.logs), work)
    if res["log_replay_max_diff_pct"] > 1e-6:
        info(f"warning: the Python replay differs from a log's commanded duties by up to "
             f"{res['log_replay_max_diff_pct']:.3g} %: were the logs recorded with this "
             "controller's settings (curve, gains, rate)?")
    if args.json:
        emit_json({k: v for k, v in res.items()})
    else:
        print(f"{res['precision']}: {res['n_steps']} steps, {res['n_branch_ties']} branch ties "
              f"({res['n_resyncs']} resynced), max |duty diff| {res['max_abs_duty_diff_pct']:.3g} % "
              f"(bound {res['bound_pct']:.3g} %), {res['status_mismatches']} status mismatches, "
              f"{res['ns_per_step']:.0f} ns/step: {'OK' if res['ok'] else 'MISMATCH'}")
    return 0 if res["ok"] else 1
