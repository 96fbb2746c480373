"""``pneuhaptic emulate --pty``: the twin served as a device behind a pseudo-terminal."""

from __future__ import annotations

import argparse
from typing import Any

from .checks import check_log_out
from .common import emit_json, info, load_params, number
from .options import add_afs_rate_arg, add_json_arg, add_params_arg, add_seed_arg


def add_parser(sub: Any) -> None:
    """Add the ``emulate`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser(
        "emulate", help="serve the twin as a device (the serial protocol) on a pseudo-terminal",
        description="Open a pseudo-terminal, print its path on stdout, and answer the pneuhaptic "
                    "device protocol on it (docs/device.md) with the twin behind it, stepped at its "
                    "sample rate on the wall clock. The twin's clock starts at the host's HELLO; "
                    "the compression follows the evaluation protocol (hold 1 s, 20 mm at the rate, "
                    "hold 1 s, release, three cycles). Connect with: pneuhaptic run --backend "
                    "serial:PATH.")
    p.add_argument("--pty", action="store_true", required=True,
                   help="serve on a new pseudo-terminal (the only transport so far)")
    add_afs_rate_arg(p, "compression and release rate [mm/s]")
    p.add_argument("--duration", type=number(unit="s", lo=0.0, hi=3600.0, lo_open=True),
                   metavar="S", help="simulated time after the handshake [s] (default: the "
                                     "profile's, plus 1 s)")
    p.add_argument("--wait-s", type=number(unit="s", lo=0.0, lo_open=True), default=60.0,
                   metavar="S", help="give up when no host said HELLO within this time [s]")
    p.add_argument("--link-fault", action="append", default=[],
                   metavar="KIND@T[:DUR]",
                   help="inject a link fault (repeatable): corrupt, drop, duplicate, delay or "
                        "disconnect, from T s after the handshake for DUR s (default 0.1; "
                        "disconnect: to the end)")
    add_seed_arg(p)
    add_params_arg(p)
    p.add_argument("--out", metavar="LOG", help="write the twin's log (true channels) here "
                                                "(.csv or .parquet)")
    add_json_arg(p, "print the summary as JSON on stdout (after the path line)")
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the faults, the parameters and the output before opening the terminal.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..device.links import LinkFault

    args.faults = [LinkFault.parse(f) for f in args.link_fault]
    load_params(args.params, None)
    check_log_out("--out", args.out)


def _warm_up(profile: Any, params: Any) -> None:
    """Compile (or load) the twin's kernels by running a few ticks on a loopback link."""
    from ..device import protocol as pr
    from ..device.emulator import Emulator
    from ..device.links import LoopbackPair

    pair = LoopbackPair()
    emu = Emulator(pair.device, profile, params=params, duration_s=0.01)
    pair.host.write(pr.encode(pr.HELLO, 1, version=pr.PROTOCOL_VERSION))
    emu.service(0.0)
    emu.service(0.005)
    if emu.k == 0:
        raise RuntimeError("emulator warm-up: no tick ran")


def run(args: argparse.Namespace) -> int:
    """Serve until the simulated time is over (or no host came within ``--wait-s``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code (1 when no host connected).
    """
    import pandas as pd

    from ..device.emulator import Emulator
    from ..device.links import PtyDeviceLink
    from ..device.realtime import WallClock
    from ..device.session import afs_profile
    from ..io.writers import write_log
    from ..progress import compiling
    from ..sim.layouts import CHANNELS

    params = load_params(args.params, None)
    profile = afs_profile(args.rate_mm_s)
    duration = profile.duration_s + 1.0 if args.duration is None else args.duration
    with compiling("twin kernels", enabled=not args.json):  # before the clock runs
        _warm_up(profile, params)
    link = PtyDeviceLink()
    emu = Emulator(link, profile, params=params, duration_s=duration, seed=args.seed,
                   faults=tuple(args.faults))
    print(link.path, flush=True)
    info(f"emulating the twin on {link.path} ({emu.config.sample_rate_hz} Hz, heartbeat timeout "
         f"{emu.config.heartbeat_timeout_us / 1e3:g} ms); waiting for a host")
    clock = WallClock()
    t_begin = clock.now_ns()
    period = int(round(emu.dt_s * 1e9))
    k = 0
    try:
        while not emu.done:
            k += 1
            clock.sleep_until_ns(t_begin + k * period)
            now_s = (clock.now_ns() - t_begin) * 1e-9
            emu.service(now_s)
            if not emu.started and now_s > args.wait_s:
                info(f"error: no host said HELLO on {link.path} within {args.wait_s:g} s")
                return 1
    except KeyboardInterrupt:
        info("interrupted")
    finally:
        link.close()
    n = min(emu.k, emu.twin.n_ticks)
    summary = {"device": link.path, "ticks": emu.k, "rx_errors": dict(emu.core.errors),
               "faults_applied": dict(emu.link.affected), "dropped_bytes": link.dropped_bytes,
               "max_true_pressure_psig": float(emu.true_pressure_psig().max()) if n else None}
    if args.out:
        write_log(pd.DataFrame(emu.twin.log[:n], columns=list(CHANNELS)), args.out,
                  metadata={"experiment": "emulate", "rate_mm_s": args.rate_mm_s,
                            "link_faults": args.link_fault, **summary})
        info(f"wrote {args.out}")
    if args.json:
        emit_json(summary)
    else:
        info(" ".join(f"{k}={v}" for k, v in summary.items()))
    return 0
