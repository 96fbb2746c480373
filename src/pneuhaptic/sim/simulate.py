"""Run the twin: one bladder in closed loop, a batch of bladders, or a Python controller."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..control.actuator import ACTUATOR
from ..control.base import CompiledController
from ..io.logs import StreamingLog
from ..units import PA_PER_PSI
from .backend import BenchSetup, TwinBackend, bench_actuator, prepare
from .batch import BatchResult, simulate_batch
from .faults import events as fault_events
from .layouts import CHANNELS, LOG, L, P
from .loops import loop_for
from .params import TwinParams
from .profiles import Profile
from .protection import check_run
from .relief import relief_metadata
from .result import ChannelStats, NumericalFailure, SimulationResult, numerical_failure, run_metadata
from .sensors import seed_rng
from .tick import NO_FAILURE

__all__ = ["BatchResult", "BenchSetup", "simulate", "simulate_batch", "simulate_python",
           "warm_up"]

class _StatusMarks:
    """The status channel of a streamed run, compressed to what fault events need: the
    samples where the status changes and the first sample at or after each fault's start
    and end (every "first sample at or after T with status bits X" is exact on them)."""

    def __init__(self, faults: tuple) -> None:
        self._bounds = sorted({f.start_s for f in faults} | {f.end_s for f in faults
                                                             if np.isfinite(f.end_s)})
        self._t: list[np.ndarray] = []
        self._s: list[np.ndarray] = []
        self._last = np.nan
        self._last_t = -np.inf

    def update(self, t: np.ndarray, status: np.ndarray) -> None:
        if t.size == 0:
            return
        keep = status != np.concatenate([[self._last], status[:-1]])
        for b in self._bounds:
            i = int(np.searchsorted(t, b - 1e-9))
            if i < t.size and self._last_t < b - 1e-9:
                keep[i] = True
        self._t.append(t[keep].copy())
        self._s.append(status[keep].copy())
        self._last, self._last_t = float(status[-1]), float(t[-1])

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._t:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(self._t), np.concatenate(self._s)


def simulate(profile: Profile, controller: CompiledController, *,
             params: TwinParams | None = None, setup: BenchSetup | None = None,
             duration_s: float | None = None, seed: int = 0,
             metadata: dict | None = None, stream_to: str | Path | None = None,
             chunk_s: float = 1.0, keep_log: bool | None = None,
             actuator: np.ndarray | None = None,
             person_on_device: bool = True) -> SimulationResult:
    """Run the compiled closed loop of one bladder.

    Parameters
    ----------
    profile : Profile
        Compression z(t) imposed by the AFS robot.
    controller : CompiledController
        Step kernel called at the sensor sample rate.
    params : TwinParams, optional
        Twin parameters (defaults: the calibrated bench).
    setup : BenchSetup, optional
        Regulator, flow meter and initial pressure.
    duration_s : float, optional
        Simulated time [s]; defaults to the profile's duration.
    seed : int
        Seed of the sensor noise.
    metadata : dict, optional
        Extra entries of the run's metadata (and of its log's sidecar).
    stream_to : path, optional
        Record the log to this file while the run goes (:class:`~pneuhaptic.io.writers.StreamingLog`):
        the kernel loop runs ``chunk_s`` of simulated time at a time into one fixed buffer,
        and each chunk is appended (and flushed to disk) to ``<name>.partial.csv``, so a
        crash, kill or Ctrl-C keeps everything up to the last chunk; at the end the final
        log (CSV or Parquet by suffix) is made from the stream by a rename and its JSON
        sidecar says complete. Memory stays bounded however long the run.
    chunk_s : float
        Streaming chunk [s of simulated time].
    keep_log : bool, optional
        Keep every sample in memory as well (default: only when not streaming). A streamed
        run without it returns a result holding the last chunk, the per-channel
        min/max/sum and the log's path (:class:`~pneuhaptic.sim.result.SimulationResult`).
    actuator : ndarray, optional
        The actuator layer's parameters (``ACTUATOR`` layout; default
        :func:`~pneuhaptic.sim.backend.bench_actuator` of ``params``: a 12 psig hard limit).
    person_on_device : bool
        A person may be on the device: the run passes the protection gate first
        (:func:`~pneuhaptic.sim.protection.check_run`: the relief valve, or without one the
        supply and the outlets, must hold the hard limit against a stuck-open inlet and the
        profile's fastest compression). Bench
        procedures with nobody on the device pass False, and the log's metadata says so.

    Returns
    -------
    SimulationResult

    Raises
    ------
    NumericalFailure
        The integrator failed (a step would have made the true state non-finite, or its
        pressure or air mass not positive): the run stopped at that tick; the exception's
        ``result`` holds what was recorded before it (a streamed log is left marked
        incomplete) and its metadata's ``"failure"`` the time and the state fields.
    """
    params = TwinParams() if params is None else params
    aprm = bench_actuator(params) if actuator is None else np.asarray(actuator, dtype=float)
    if person_on_device:
        check_run(params, profile, float(ACTUATOR.unpack(aprm)["p_hard_pa"]) / PA_PER_PSI,
                  () if setup is None else setup.faults)
    setup = BenchSetup() if setup is None else setup
    prm, st, y, vs, pwm, n_ticks = prepare(params, profile, setup, duration_s)
    meta = run_metadata(params, controller.metadata, setup, seed, profile, metadata)
    meta.setdefault("relief_valve", relief_metadata(
        params, None if person_on_device else "bench procedure, no person on the device"))
    meta["actuator"] = ACTUATOR.unpack(aprm)
    keep = stream_to is None if keep_log is None else bool(keep_log) or stream_to is None
    chunk = n_ticks if stream_to is None else max(1, int(round(chunk_s * params.sensors.sample_rate_hz)))
    # a kept log is one array written in place; a streamed one reuses a single chunk buffer
    log = np.zeros((n_ticks if keep else min(chunk, n_ticks), LOG.size))
    state = controller.state0.copy()
    rng = seed_rng(seed)
    writer = None if stream_to is None else StreamingLog(stream_to, CHANNELS, meta)
    stats = None if keep else ChannelStats(LOG.size)
    marks = _StatusMarks(setup.faults) if (setup.faults and not keep) else None
    loop = loop_for(controller.kernel)
    k0 = n = 0
    failure = None
    try:
        while k0 < n_ticks:
            n = min(chunk, n_ticks - k0)
            part = log[k0:k0 + n] if keep else log[:n]
            k_fail, bad = loop(prm, st, aprm, profile.t_s, profile.z_m, y, vs, pwm,
                               controller.params, state, k0, n, rng, part)
            if k_fail != NO_FAILURE:  # rows from k_fail on were not written
                failure = numerical_failure(k_fail * float(prm[P.CTRL_DT]), bad)
                n = k_fail - k0
                part = part[:n]
            if writer is not None:
                writer.append(part)
            if stats is not None:
                stats.update(part)
            if marks is not None:
                marks.update(part[:, L.TIME_S], part[:, L.STATUS])
            k0 += n
            if failure is not None:
                break
        if failure is not None:
            meta["failure"] = failure
            if keep:
                log = log[:k0]
        if setup.faults:
            t_s, status = (log[:, L.TIME_S], log[:, L.STATUS]) if marks is None else marks.arrays()
            meta["events"] = fault_events(t_s, status, setup.faults)
        if writer is not None:
            writer.metadata.update(meta)
            if failure is None:
                writer.finish()
            else:  # the stream keeps what was recorded, marked incomplete
                writer.close(complete=False)
    except BaseException:
        if writer is not None:
            writer.close(complete=False)
        raise
    if keep:
        result = SimulationResult(log, CHANNELS, meta)
    else:
        result = SimulationResult(log[:n].copy(), CHANNELS, meta,
                                  path=Path(stream_to) if stream_to and failure is None else None,
                                  stats=stats)
    if failure is not None:
        raise NumericalFailure(failure, result)
    return result


def simulate_python(profile: Profile,
                    controller: Callable[[float, np.ndarray, np.ndarray], None], *,
                    params: TwinParams | None = None, setup: BenchSetup | None = None,
                    duration_s: float | None = None, seed: int = 0,
                    name: str = "python") -> SimulationResult:
    """Run the twin with a controller written in plain Python.

    The same tick as :func:`simulate` (:func:`pneuhaptic.sim.tick.tick`, run through its
    ``py_func`` by :meth:`~pneuhaptic.sim.backend.TwinBackend.run`): plant, sensors,
    actuator layer and logging stay compiled; only the controller call is interpreted,
    once per sample. Slower, but any Python code can be tried before it is written as a
    kernel.

    Parameters
    ----------
    profile : Profile
        Compression z(t) imposed by the AFS robot.
    controller : callable
        ``controller(t, meas, out)``: read ``meas`` (layout MEAS: compression [m], force
        [N], gauge pressure [Pa], flow [SLPM], age [s]) and fill ``out`` (layout CMD: inlet
        duty 0-1, outlet duty 0-1, desired flow [m^3/s], desired force [N], status).
    params : TwinParams, optional
        Twin parameters (defaults: the calibrated bench).
    setup : BenchSetup, optional
        Regulator, flow meter, initial pressure and faults.
    duration_s : float, optional
        Simulated time [s]; defaults to the profile's duration.
    seed : int
        Seed of the sensor noise.
    name : str
        Controller name recorded in the metadata.

    Returns
    -------
    SimulationResult
    """
    params = TwinParams() if params is None else params
    setup = BenchSetup() if setup is None else setup
    # the backend passes the protection gate (against its actuator layer) before it starts
    backend = TwinBackend(params, profile, setup=setup, duration_s=duration_s, seed=seed)
    backend.run(controller)
    return SimulationResult(backend.log, CHANNELS,
                            run_metadata(params, {"kind": name}, setup, seed, profile, None))


def warm_up(*controllers: CompiledController) -> None:
    """Compile (or load from the disk cache) the loop for these controllers now.

    Call before forking worker processes: they then inherit the compiled code instead of
    compiling it once each.

    Parameters
    ----------
    *controllers : CompiledController
        Controllers whose kernels get their loops.
    """
    for c in controllers:
        simulate(Profile.hold(0.002), c, params=TwinParams())
