"""``pneuhaptic run``: the impedance controller on the host in a real-time 1 kHz loop, on the
twin or on a serial device (a rig, or ``pneuhaptic emulate --pty``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError
from .checks import check_curves, check_log_out
from .common import emit_json, info, load_params, number
from .options import add_afs_rate_arg, add_json_arg, add_params_arg, add_seed_arg


def add_parser(sub: Any) -> None:
    """Add the ``run`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser(
        "run", help="run the force controller in a real-time loop on the twin or a serial device",
        description="Run the sliding-mode impedance controller (the evaluation's, with the paper's "
                    "gains for the curve and rate) at the backend's sample rate (1 kHz) with "
                    "absolute-deadline scheduling on the wall clock. Reports the loop timing "
                    "(period_mean_us, jitter_std_us, p99_abs_err_us, max_abs_err_us, "
                    "deadline_misses) and the tracking error mean_N, std_N of |F - F_des| inside "
                    "the workspace, as pneuhaptic evaluate does; with a serial backend also the "
                    "link events the host detected.")
    p.add_argument("--backend", default="twin", metavar="twin|serial:PATH",
                   help="twin (in-process, under the evaluation's compression profile) or "
                        "serial:PATH (a device speaking the protocol of docs/device.md)")
    p.add_argument("--curve", default="C3", help="curve: C1-C4, a library name or a CSV file")
    add_afs_rate_arg(p, "compression rate [mm/s] (the twin's profile; selects the paper's gains)")
    p.add_argument("--duration", type=number(unit="s", lo=0.0, hi=3600.0, lo_open=True),
                   default=20.0, metavar="S", help="run length [s]")
    p.add_argument("--baud", type=number(lo=1200, hi=1e8, integer=True), default=921600,
                   help="serial baud rate [bit/s] (ignored by USB CDC devices and ptys)")
    p.add_argument("--spin-us", type=number(unit="us", lo=0.0, hi=1000.0), default=150.0,
                   metavar="US", help="busy-wait this long before each deadline instead of "
                                      "sleeping [us]")
    add_seed_arg(p, "sensor noise seed (twin backend)")
    add_params_arg(p, "twin parameters (twin backend)")
    p.add_argument("--out", metavar="LOG", help="stream the host's log here (.csv or .parquet)")
    add_json_arg(p)
    p.set_defaults(func=run, check=check)


def parse_backend(text: str) -> tuple[str, str | None]:
    """``--backend`` as ``("twin", None)`` or ``("serial", PATH)``.

    Parameters
    ----------
    text : str
        The flag's value.

    Returns
    -------
    tuple
    """
    if text == "twin":
        return "twin", None
    kind, sep, path = text.partition(":")
    if kind == "serial" and sep and path:
        return "serial", path
    raise PneuhapticError(f"--backend {text!r}: expected twin or serial:PATH (e.g. "
                          "serial:/dev/ttyACM0)")


def check(args: argparse.Namespace) -> None:
    """Check the backend, curve, parameters and output before the loop starts.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    kind, path = parse_backend(args.backend)
    if kind == "serial" and path is not None and path.startswith("/") and not Path(path).exists():
        raise PneuhapticError(f"--backend serial:{path}: cannot open the port (no such device; "
                              "is the rig plugged in, or pneuhaptic emulate --pty running?)")
    check_curves("--curve", [args.curve])
    load_params(args.params, None)
    check_log_out("--out", args.out)


def run(args: argparse.Namespace) -> int:
    """Run the loop and print its figures.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..control.signals import CMD, MEAS
    from ..device.host import SerialBackend
    from ..device.links import SerialLink
    from ..device.realtime import SimClock, WallClock, run_loop
    from ..device.session import build_controller, run_on, twin_backend
    from ..models.controller import ControllerModels
    from ..progress import compiling
    from ..units import PA_PER_PSI

    kind, path = parse_backend(args.backend)
    params = load_params(args.params, None)
    models = ControllerModels()
    ctrl = build_controller(args.curve, args.rate_mm_s, params, models)
    with compiling("controller kernel", enabled=not args.json):  # compile before the clock runs
        ctrl.kernel(0.0, MEAS.zeros(), ctrl.params, ctrl.state0.copy(), CMD.zeros())
        if kind == "twin":
            run_loop(twin_backend(args.rate_mm_s, 0.01, params), ctrl, 5, SimClock())
    clock = WallClock(args.spin_us)
    link = None
    if kind == "twin":
        backend: Any = twin_backend(args.rate_mm_s, args.duration, params, seed=args.seed)
    else:
        assert path is not None
        link = SerialLink(path, int(args.baud))
        backend = SerialBackend(link, clock, name=path)
        caps = backend.connect()
        info(f"connected to {path}: protocol v{caps['version']}, {caps['sample_rate_hz']} Hz, "
             f"heartbeat timeout {caps['heartbeat_timeout_us'] / 1e3:g} ms, pressure limit "
             f"{caps['pressure_limit_pa'] / PA_PER_PSI:.3g} psig")
    try:
        result = run_on(backend, ctrl, args.duration, clock, models, out=args.out,
                        metadata={"backend": args.backend, "curve": args.curve,
                                  "rate_mm_s": args.rate_mm_s})
    finally:
        if link is not None:
            link.close()
    report = result.report()
    if args.json:
        emit_json(report)
    else:
        for key, value in report.items():
            print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")
    if args.out:
        info(f"wrote {args.out}")
    return 0
