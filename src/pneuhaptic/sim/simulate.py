"""Run the twin: one bladder in closed loop, a batch of bladders, or a Python controller."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..control.actuator import ACTUATOR
from ..control.base import CompiledController
from ..errors import ParameterError
from ..io.logs import StreamingLog
from ..units import PA_PER_PSI
from .backend import BenchSetup, TwinBackend, bench_actuator, prepare
from .faults import events as fault_events
from .layouts import CHANNELS, LOG, L
from .loops import batch_for, loop_for
from .params import TwinParams
from .profiles import Profile
from .relief import check_protected, relief_metadata
from .result import ChannelStats, SimulationResult
from .sensors import seed_rng
from .valves import initial_valves

__all__ = ["BatchResult", "BenchSetup", "simulate", "simulate_batch", "simulate_python",
           "warm_up"]

def _metadata(params: TwinParams, controller_meta: dict, setup: BenchSetup, seed: int,
              profile: Profile, extra: dict | None) -> dict:
    meta = {
        "software": f"pneuhaptic {__version__}",
        "backend": "twin",
        "started_unix_s": time.time(),
        "seed": seed,
        "controller": controller_meta,
        "setup": {**asdict(setup), "faults": [f.to_dict() for f in setup.faults]},
        "profile": {"n_knots": int(profile.t_s.size), "duration_s": profile.duration_s,
                    "max_z_mm": float(profile.z_m.max() * 1e3)},
        "params": params.to_dict(),
    }
    if extra:
        meta.update(extra)
    return meta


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
        A person may be on the device: a twin without a relief valve whose supply exceeds
        the hard limit is refused (:func:`~pneuhaptic.sim.relief.check_protected`). Bench
        procedures with nobody on the device pass False, and the log's metadata says so.

    Returns
    -------
    SimulationResult
    """
    params = TwinParams() if params is None else params
    aprm = bench_actuator(params) if actuator is None else np.asarray(actuator, dtype=float)
    if person_on_device:
        check_protected(params, float(ACTUATOR.unpack(aprm)["p_hard_pa"]) / PA_PER_PSI)
    setup = BenchSetup() if setup is None else setup
    prm, st, y, vs, pwm, n_ticks = prepare(params, profile, setup, duration_s)
    meta = _metadata(params, controller.metadata, setup, seed, profile, metadata)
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
    try:
        while k0 < n_ticks:
            n = min(chunk, n_ticks - k0)
            part = log[k0:k0 + n] if keep else log[:n]
            loop(prm, st, aprm, profile.t_s, profile.z_m, y, vs, pwm, controller.params, state,
                 k0, n, rng, part)
            if writer is not None:
                writer.append(part)
            if stats is not None:
                stats.update(part)
            if marks is not None:
                marks.update(part[:, L.TIME_S], part[:, L.STATUS])
            k0 += n
        if setup.faults:
            t_s, status = (log[:, L.TIME_S], log[:, L.STATUS]) if marks is None else marks.arrays()
            meta["events"] = fault_events(t_s, status, setup.faults)
        if writer is not None:
            writer.metadata.update(meta)
            writer.finish()
    except BaseException:
        if writer is not None:
            writer.close(complete=False)
        raise
    if keep:
        return SimulationResult(log, CHANNELS, meta)
    return SimulationResult(log[:n].copy(), CHANNELS, meta, path=Path(stream_to) if stream_to
                            else None, stats=stats)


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
    backend = TwinBackend(params, profile, setup=setup, duration_s=duration_s, seed=seed)
    backend.run(controller)
    return SimulationResult(backend.log, CHANNELS,
                            _metadata(params, {"kind": name}, setup, seed, profile, None))


#: Channels :func:`simulate_batch` records by default (the force and the true pressure).
BATCH_DEFAULT_CHANNELS = ("force_N", "pressure_true_psi")


@dataclass
class BatchResult:
    """Traces of a batch run.

    Parameters
    ----------
    time_s : ndarray, shape (n_samples,)
        Sample times [s].
    channels : tuple of str
        The recorded log channels (names of :data:`~pneuhaptic.sim.layouts.CHANNELS`, with
        their unit suffixes).
    data : ndarray, shape (n_bladders, n_samples, n_channels)
        The recorded channels in their log units.
    metadata : list of dict
        Each bladder's run metadata (as :func:`simulate` records it).
    """

    time_s: np.ndarray
    channels: tuple[str, ...]
    data: np.ndarray
    metadata: list[dict] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        """One channel of every bladder, shape (n_bladders, n_samples), in its log unit."""
        try:
            return self.data[:, :, self.channels.index(name)]
        except ValueError:
            raise KeyError(f"simulate_batch did not record {name!r}; recorded channels are "
                           f"{list(self.channels)} (pass channels=...)") from None

    @property
    def force_N(self) -> np.ndarray:
        """Measured force [N], shape (n_bladders, n_samples)."""
        return self["force_N"]

    @property
    def pressure_psi(self) -> np.ndarray:
        """True gauge pressure [psi], shape (n_bladders, n_samples) (the ``pressure_true_psi``
        channel)."""
        return self["pressure_true_psi"]

    def result(self, i: int) -> SimulationResult:
        """Bladder ``i``'s run as a :class:`SimulationResult` (time first, then its channels).

        Parameters
        ----------
        i : int
            Bladder index.

        Returns
        -------
        SimulationResult
        """
        names = ("time_s", *(c for c in self.channels if c != "time_s"))
        cols = [self.time_s] + [self.data[i, :, self.channels.index(c)] for c in names[1:]]
        meta = self.metadata[i] if i < len(self.metadata) else {}
        return SimulationResult(np.column_stack(cols), names, meta)


def simulate_batch(profile: Profile, controllers: list[CompiledController],
                   params_list: list[TwinParams], *, setup: BenchSetup | None = None,
                   duration_s: float | None = None, seed: int | Sequence[int] = 0,
                   decimate: int = 1, channels: Sequence[str] = BATCH_DEFAULT_CHANNELS,
                   actuators: Sequence[np.ndarray] | None = None,
                   person_on_device: bool = True, parallel: bool = True) -> BatchResult:
    """Run many bladders in parallel (one thread per core), one controller each.

    All controllers must share one kernel (their parameter arrays may differ but must
    have one length). Use for design studies and Monte Carlo. Every bladder runs the same
    tick as :func:`simulate` (:func:`pneuhaptic.sim.tick.tick`) with its own plant, setup
    array (the shared ``setup`` packed for its parameters) and actuator layer, so bladder
    ``i`` is the single run ``simulate(profile, controllers[i], params=params_list[i],
    seed=seeds[i], actuator=actuators[i])``, sample for sample.

    Parameters
    ----------
    profile : Profile
        Compression z(t), shared by all bladders.
    controllers : list of CompiledController
        One per bladder, all with the same kernel.
    params_list : list of TwinParams
        One per bladder, all with the same sample rate.
    setup : BenchSetup, optional
        Shared plumbing and faults.
    duration_s : float, optional
        Simulated time [s]; defaults to the profile's duration.
    seed : int or sequence of int
        Noise seeds: one per bladder, or an int ``s`` for seeds ``s, s + 1, ...``.
    decimate : int
        Record every ``decimate``-th sample.
    channels : sequence of str
        Log channels to record (:data:`~pneuhaptic.sim.layouts.CHANNELS`); memory is
        n_bladders x n_samples x len(channels) x 8 bytes.
    actuators : sequence of ndarray, optional
        Each bladder's actuator layer (``ACTUATOR`` layout; default
        :func:`~pneuhaptic.sim.backend.bench_actuator` of its parameters).
    person_on_device : bool
        As for :func:`simulate`: with False, bench procedures with nobody on the device run
        twins whose supply exceeds the hard limit.
    parallel : bool
        Bladders on numba's threads (the compiled parallel batch loop, one thread per core),
        or one after the other in this thread through the compiled single-bladder loop (for
        worker processes that are already one per core: no thread pool, so safe in a forked
        process and from several threads, and nothing more to compile). The results are the
        same, sample for sample.

    Returns
    -------
    BatchResult
    """
    if len(controllers) != len(params_list) or not params_list:
        raise ParameterError("simulate_batch: expected one controller per parameter set (and at least one)")
    kernel = controllers[0].kernel
    if any(c.kernel is not kernel for c in controllers):
        raise ParameterError("simulate_batch: all controllers must use the same kernel")
    nb = len(params_list)
    seeds_in = [seed + i for i in range(nb)] if isinstance(seed, int) else [int(s) for s in seed]
    if len(seeds_in) != nb:
        raise ParameterError(f"simulate_batch: expected {nb} seeds, got {len(seeds_in)}")
    if actuators is not None and len(actuators) != nb:
        raise ParameterError(f"simulate_batch: expected {nb} actuator arrays, got {len(actuators)}")
    unknown = [c for c in channels if c not in CHANNELS]
    if unknown or not channels:
        raise ParameterError(f"simulate_batch: channels {unknown or list(channels)} are not log "
                             f"channels; expected some of {list(CHANNELS)}")
    setup = BenchSetup() if setup is None else setup
    prms, sts, y0s, acts = [], [], [], []
    n_ticks = None
    for i, p in enumerate(params_list):
        prm, st, y, _, _, nt = prepare(p, profile, setup, duration_s)
        if n_ticks is not None and nt != n_ticks:
            raise ParameterError("simulate_batch: all parameter sets must share one sample rate")
        n_ticks = nt
        if person_on_device:
            check_protected(p)
        prms.append(prm)
        sts.append(st)
        y0s.append(y)
        acts.append(bench_actuator(p) if actuators is None else np.asarray(actuators[i], float))
    assert n_ticks is not None
    if len({s.size for s in sts}) != 1:
        raise ParameterError("simulate_batch: the setups must have one size (one fault list)")
    cparams = np.stack([c.params for c in controllers])
    cstates = np.stack([c.state0 for c in controllers])
    n_out = (n_ticks + decimate - 1) // decimate
    cols = np.array([LOG.offset(c) for c in channels], dtype=np.int64)
    out = np.zeros((nb, n_out, cols.size))
    seeds = np.array([seed_rng(s)[0] for s in seeds_in], dtype=np.uint64)
    if parallel:
        batch_for(kernel)(np.stack(prms), np.stack(sts), np.stack(acts), profile.t_s,
                          profile.z_m, np.stack(y0s), cparams, cstates, n_ticks, seeds, decimate,
                          cols, out)
    else:  # the compiled single-bladder loop, one bladder after the other: the same tick
        loop, log = loop_for(kernel), np.zeros((n_ticks, LOG.size))
        for b in range(nb):
            vs, pwm = initial_valves()
            loop(prms[b], sts[b], acts[b], profile.t_s, profile.z_m, y0s[b], vs, pwm,
                 cparams[b], cstates[b].copy(), 0, n_ticks, seeds[b:b + 1].copy(), log)
            out[b] = log[::decimate][:, cols]
    dt = 1.0 / params_list[0].sensors.sample_rate_hz
    meta = []
    for p, c, s, a in zip(params_list, controllers, seeds_in, acts, strict=True):
        m = _metadata(p, c.metadata, setup, s, profile, {"batch": True})
        m["relief_valve"] = relief_metadata(
            p, None if person_on_device else "bench procedure, no person on the device")
        m["actuator"] = ACTUATOR.unpack(a)
        meta.append(m)
    return BatchResult(np.arange(n_out) * dt * decimate, tuple(channels), out, meta)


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
