"""First call of each family of numba kernels, timed in this process.

``benchmarks/run.py --only compile`` runs this script in fresh processes, first with an
empty temporary ``NUMBA_CACHE_DIR`` (and ``PNEUHAPTIC_LOOP_DIR``: the generated loop modules
of :mod:`pneuhaptic.sim.loops` and the shoe's lockstep loop live there), then again with the
cache that run filled. Run by hand::

    NUMBA_CACHE_DIR=$(mktemp -d) .venv/bin/python benchmarks/compile_probe.py closed_loop_force

It prints one JSON object per family named on the command line (comma-separated, in that
order, all in this one process; ``all`` for every family):

* ``first_s``: the family's setup and calls the first time (compiling, or loading from the
  disk cache, whatever they need that this process has not compiled yet);
* ``repeat_s``: the same setup and calls again (nothing left to compile);
* ``compile_s``: ``first_s - repeat_s``, the first-call cost;
* ``compile_cpu_s``: the same in this process's CPU time (user and system, all threads),
  which a busy machine inflates less than the wall time;
* ``compile_events_s``: the time numba reports compiling (its ``numba:compile`` events, the
  outermost only; cache loads and saves are not events);
* ``specialisations``: compiled or loaded signatures (``dispatcher.signatures``) this family
  added to pneuhaptic's dispatchers (the package's, the generated loops', this probe's); a
  jitted function inlined (``inline="always"``) into its caller adds none, a non-inlined
  callee adds its own; ``dispatchers``: the count per dispatcher, by module and name, numba's
  own helpers (array allocation and the like) included;
* ``compiled``: per dispatcher numba compiled (cache misses), the seconds of its outermost
  compile event (a callee compiled inside its caller's compile is listed with 0 and counted
  in the caller's time); ``cache_hits``: signatures loaded from the disk cache.

The first row also carries ``import_s`` (importing pneuhaptic's modules, before any family).
"""

from __future__ import annotations

import dataclasses
import gc
import json
import sys
import time
import warnings
from collections.abc import Callable

T_START = time.perf_counter()

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402
from numba.core import event  # noqa: E402
from numba.core.registry import CPUDispatcher  # noqa: E402

from pneuhaptic.control.base import CompiledController  # noqa: E402
from pneuhaptic.control.openloop import OpenLoop, open_loop_step  # noqa: E402
from pneuhaptic.control.pressure import PressureController  # noqa: E402
from pneuhaptic.control.smc import ForceController  # noqa: E402
from pneuhaptic.device.realtime import SimClock, run_loop  # noqa: E402
from pneuhaptic.device.session import twin_backend  # noqa: E402
from pneuhaptic.export.inloop import case_controller  # noqa: E402
from pneuhaptic.export.verify import python_replay  # noqa: E402
from pneuhaptic.ident.sealed_ode import theta_from_pressure, theta_from_volume  # noqa: E402
from pneuhaptic.models.controller import ControllerModels  # noqa: E402
from pneuhaptic.physics.lee import lee_flow_slpm, lohm_drive  # noqa: E402
from pneuhaptic.shoe.config_file import load_config  # noqa: E402
from pneuhaptic.shoe.run import simulate_shoe  # noqa: E402
from pneuhaptic.shoe.terrain import parse_terrain  # noqa: E402
from pneuhaptic.sim.params import TwinParams  # noqa: E402
from pneuhaptic.sim.profiles import Profile  # noqa: E402
from pneuhaptic.sim.simulate import simulate, simulate_batch, simulate_python  # noqa: E402
from pneuhaptic.terrain.curves import get_curve  # noqa: E402

IMPORT_S = time.perf_counter() - T_START
FS = 1000.0
"""The twin's sample rate [Hz]."""
HOLD = Profile.hold(0.002)
"""Two ticks: enough to compile a loop, too short to time anything but the compile."""


@njit
def probe_step(t, meas, params, state, out):  # pragma: no cover
    """The open-loop kernel behind a kernel of ``__main__``: not importable, so the
    simulator runs it through its uncached generic loop (as a prototype in a notebook)."""
    open_loop_step(t, meas, params, state, out)


def closed_loop_open_loop() -> None:
    simulate(HOLD, OpenLoop(duty_in_pct=30.0).build(FS, 1))


def closed_loop_force() -> None:
    simulate(HOLD, ForceController(get_curve("C1")).build(FS))


def closed_loop_pressure() -> None:
    simulate(HOLD, PressureController(np.zeros(1), 40.0).build(FS))


def closed_loop_generic() -> None:
    ol = OpenLoop(duty_in_pct=30.0).build(FS, 1)
    simulate(HOLD, CompiledController(probe_step, ol.params, ol.state0, "probe"))


def python_prototype() -> None:
    def law(t: float, meas: np.ndarray, out: np.ndarray) -> None:
        out[0], out[1] = 0.3, 0.0

    simulate_python(HOLD, law)


def _batch(parallel: bool) -> None:
    ctrl = ForceController(get_curve("C1")).build(FS)
    simulate_batch(Profile.triangle(20.0, rate_mm_s=20.0), [ctrl] * 2, [TwinParams()] * 2,
                   duration_s=0.01, parallel=parallel)


def batch_parallel() -> None:
    _batch(True)


def batch_serial() -> None:
    _batch(False)


def shoe_lockstep() -> None:
    params = TwinParams()
    cfg = load_config()
    base = ControllerModels()
    models = dataclasses.replace(base, allocation=dataclasses.replace(
        base.allocation, supply_psig=params.environment.supply_psig,
        atmosphere_psia=params.environment.atmosphere_psia))
    simulate_shoe(cfg, parse_terrain("stone@heel_lateral", cfg), n_steps=1, params=params,
                  models=models)


def calibrate_replay() -> None:
    n = 20
    ctrl = OpenLoop(np.linspace(0.0, 60.0, n), np.zeros(n)).build(FS, n)
    simulate_batch(Profile.hold(n / FS), [ctrl] * 2, [TwinParams()] * 2,
                   channels=("pressure_psi",), person_on_device=False)


def sealed_ode() -> None:
    t = np.linspace(0.0, 1.0, 50)
    theta_from_volume(t, np.log(np.linspace(70e-6, 50e-6, 50)), 1.4, 1.0 / 3.0)
    theta_from_pressure(t, np.log(np.linspace(1.0e5, 1.3e5, 50)), 1.4, 1.0 / 3.0)


def export_verify_replay() -> None:
    built = case_controller("C3", 20.0, TwinParams(), ControllerModels()).build(FS)
    n = 20
    now = np.arange(n) / FS
    python_replay(built.params, now, now, np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n))


def device_twin() -> None:
    ctrl = ForceController(get_curve("C3")).build(FS)
    run_loop(twin_backend(8.0, 0.01, TwinParams()), ctrl, 5, SimClock())


def physics_helpers() -> None:
    lee_flow_slpm(24.7, 14.7, 445.0, 276.0, 1.0)
    lohm_drive(24.7, 14.7, 276.0, 1.0)


FAMILIES: dict[str, Callable[[], None]] = {f.__name__: f for f in (
    physics_helpers, sealed_ode, export_verify_replay, closed_loop_open_loop,
    closed_loop_force, closed_loop_pressure, closed_loop_generic, python_prototype,
    batch_serial, batch_parallel, calibrate_replay, shoe_lockstep, device_twin)}
"""Each family: setup and the calls that make numba compile its kernels, tiny inputs. In
this order in one process, what families share (the Lee-law helpers, ``advance``) is
counted in the first that compiles it: the small helpers first, then the loops."""
DESCRIPTIONS = {
    "closed_loop_open_loop": "simulate() with the open-loop kernel (generated run_loop)",
    "closed_loop_force": "simulate() with the force kernel (SMC, PD, cascade share it)",
    "closed_loop_pressure": "simulate() with the pressure PI kernel",
    "closed_loop_generic": "simulate() with a kernel of __main__ (uncached generic loop)",
    "python_prototype": "simulate_python(): tick's py_func, its callees jitted one by one",
    "batch_parallel": "simulate_batch(parallel=True), force kernel (generated run_batch)",
    "batch_serial": "simulate_batch(parallel=False), force kernel (the single run_loop)",
    "shoe_lockstep": "simulate_shoe(): the five-zone lockstep loop",
    "calibrate_replay": "calibrate's replays: open-loop duty arrays, parallel batch",
    "sealed_ode": "the sealed compression's temperature ODEs (identify volume, calibrate)",
    "export_verify_replay": "export verify's Python kernel replay",
    "device_twin": "pneuhaptic run on the twin: kernel and backend called from Python",
    "physics_helpers": "Lee-law helpers called from Python (relief check, allocation)",
}


class _Compiles(event.Listener):
    """Outermost ``numba:compile`` events: seconds per dispatcher, nested ones named too."""

    def __init__(self) -> None:
        self.depth = 0
        self.start = 0.0
        self.total = 0.0
        self.per: dict[str, float] = {}

    def on_start(self, ev: event.Event) -> None:
        if self.depth == 0:
            self.start = time.perf_counter()
        self.per.setdefault(_name(ev.data["dispatcher"]), 0.0)
        self.depth += 1

    def on_end(self, ev: event.Event) -> None:
        self.depth -= 1
        if self.depth == 0:
            dt = time.perf_counter() - self.start
            self.total += dt
            name = _name(ev.data["dispatcher"])
            self.per[name] = self.per.get(name, 0.0) + dt


def _name(d: CPUDispatcher) -> str:
    return f"{d.py_func.__module__}.{d.py_func.__qualname__}"


def _ours(name: str) -> bool:
    """A dispatcher of pneuhaptic's (or a generated loop, or this probe), not numba's own."""
    return name.startswith(("pneuhaptic", "__main__"))


def _dispatchers() -> dict[int, tuple[CPUDispatcher, int, int]]:
    """Every live CPU dispatcher: id -> (dispatcher, signatures, cache hits)."""
    gc.collect()
    return {id(o): (o, len(o.signatures), sum(o.stats.cache_hits.values()))
            for o in gc.get_objects() if isinstance(o, CPUDispatcher)}


def probe(family: str) -> dict:
    """Time one family's first and repeated run, with what numba compiled for it."""
    fn = FAMILIES[family]
    before = _dispatchers()
    listener = _Compiles()
    with event.install_listener("numba:compile", listener):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        first, first_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    repeat, repeat_cpu = time.perf_counter() - t0, time.process_time() - c0
    per: dict[str, int] = {}
    hits = 0
    for key, (d, n_sig, n_hit) in _dispatchers().items():
        _, n0, h0 = before.get(key, (d, 0, 0))
        if n_sig > n0:
            per[_name(d)] = per.get(_name(d), 0) + n_sig - n0
        hits += n_hit - h0
    return {"family": family, "what": DESCRIPTIONS[family], "first_s": first, "repeat_s": repeat,
            "compile_s": max(0.0, first - repeat), "compile_events_s": listener.total,
            "compile_cpu_s": max(0.0, first_cpu - repeat_cpu),
            "specialisations": sum(v for k, v in per.items() if _ours(k)),
            "dispatchers": dict(sorted(per.items())),
            "compiled": {k: round(v, 3) for k, v in sorted(listener.per.items())},
            "cache_hits": hits}


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(f"usage: compile_probe.py FAMILY[,FAMILY...] | all; families: {', '.join(FAMILIES)}",
              file=sys.stderr)
        return 2
    names = list(FAMILIES) if argv[0] == "all" else argv[0].split(",")
    unknown = [n for n in names if n not in FAMILIES]
    if unknown:
        print(f"compile_probe.py: unknown families {unknown}; expected some of {list(FAMILIES)}",
              file=sys.stderr)
        return 2
    warnings.simplefilter("ignore")
    for i, name in enumerate(names):
        row = probe(name)
        if i == 0:
            row["import_s"] = IMPORT_S
        print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
