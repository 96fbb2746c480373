"""Many bladders at once: the batch loop over one profile, one controller kernel.

Bladder ``i`` of :func:`simulate_batch` is the single run
:func:`~pneuhaptic.sim.simulate.simulate` with its parameters, setup, actuator layer and
seed, sample for sample; the parallel mode runs the bladders on numba's threads, the serial
mode through the compiled single-bladder loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..control.actuator import ACTUATOR
from ..control.base import CompiledController
from ..errors import ParameterError
from ..units import PA_PER_PSI
from .backend import BenchSetup, bench_actuator, prepare
from .layouts import CHANNELS, LOG, P
from .loops import batch_for, loop_for
from .params import TwinParams
from .profiles import Profile
from .protection import check_run
from .relief import relief_metadata
from .result import NumericalFailure, SimulationResult, numerical_failure, run_metadata
from .sensors import seed_rng
from .tick import NO_FAILURE
from .valves import initial_valves

_P_HARD = ACTUATOR.offset("p_hard_pa")
SERIAL_CHUNK = 4096
"""Recorded rows per call of the single-bladder loop in the serial mode."""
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
    def pressure_true_psi(self) -> np.ndarray:
        """True gauge pressure [psi], shape (n_bladders, n_samples) (``self["pressure_psi"]``
        is the sensor's reading)."""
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
                   person_on_device: bool = True, parallel: bool = True,
                   metadata: dict | None = None) -> BatchResult:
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
    metadata : dict, optional
        Extra entries of every bladder's metadata. Fault events are not extracted (use
        :func:`simulate` for a run with faults).

    Returns
    -------
    BatchResult

    Raises
    ------
    NumericalFailure
        The integrator failed in one or more bladders (see :func:`simulate`): each stopped
        at that tick (its later samples are zero), the others ran to the end; the
        exception's ``result`` is the whole batch, each failed bladder's metadata holding
        its ``"failure"``.
    """
    if len(controllers) != len(params_list) or not params_list:
        raise ParameterError("simulate_batch: expected one controller per parameter set (and at least one)")
    kernel = controllers[0].kernel
    if any(c.kernel is not kernel for c in controllers):
        raise ParameterError("simulate_batch: all controllers must use the same kernel")
    nb = len(params_list)
    seeds_in = ([int(seed) + i for i in range(nb)] if isinstance(seed, (int, np.integer))
                else [int(s) for s in seed])
    if len(seeds_in) != nb:
        raise ParameterError(f"simulate_batch: expected {nb} seeds, got {len(seeds_in)}")
    if actuators is not None and len(actuators) != nb:
        raise ParameterError(f"simulate_batch: expected {nb} actuator arrays, got {len(actuators)}")
    if int(decimate) != decimate or decimate < 1:
        raise ParameterError(f"simulate_batch: decimate={decimate!r}: expected an integer >= 1")
    decimate = int(decimate)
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
        act = bench_actuator(p) if actuators is None else np.asarray(actuators[i], float)
        if person_on_device:  # as simulate: against this bladder's own hard limit
            check_run(p, profile, float(act[_P_HARD]) / PA_PER_PSI, setup.faults)
        prms.append(prm)
        sts.append(st)
        y0s.append(y)
        acts.append(act)
    assert n_ticks is not None
    if len({s.size for s in sts}) != 1:
        raise ParameterError("simulate_batch: the setups must have one size (one fault list)")
    cparams = np.stack([c.params for c in controllers])
    cstates = np.stack([c.state0 for c in controllers])
    n_out = (n_ticks + decimate - 1) // decimate
    cols = np.array([LOG.offset(c) for c in channels], dtype=np.int64)
    out = np.zeros((nb, n_out, cols.size))
    seeds = np.array([seed_rng(s)[0] for s in seeds_in], dtype=np.uint64)
    fails = np.full((nb, 2), NO_FAILURE, dtype=np.int64)
    if parallel:
        batch_for(kernel)(np.stack(prms), np.stack(sts), np.stack(acts), profile.t_s,
                          profile.z_m, np.stack(y0s), cparams, cstates, n_ticks, seeds, decimate,
                          cols, out, fails)
    else:  # the compiled single-bladder loop, one bladder after the other: the same tick,
        # in chunks of whole decimation periods (memory bounded as the parallel loop's)
        chunk = min(n_ticks, SERIAL_CHUNK * decimate)
        loop, log = loop_for(kernel), np.zeros((chunk, LOG.size))
        for b in range(nb):
            vs, pwm = initial_valves()
            state, rng, j = cstates[b].copy(), seeds[b:b + 1].copy(), 0
            for k0 in range(0, n_ticks, chunk):
                n = min(chunk, n_ticks - k0)
                k_fail, bad = loop(prms[b], sts[b], acts[b], profile.t_s, profile.z_m, y0s[b],
                                   vs, pwm, cparams[b], state, k0, n, rng, log[:n])
                if k_fail != NO_FAILURE:
                    n = k_fail - k0
                    fails[b] = k_fail, bad
                rec = log[:n:decimate][:, cols]
                out[b, j:j + rec.shape[0]] = rec
                j += rec.shape[0]
                if k_fail != NO_FAILURE:
                    break
    dt = 1.0 / params_list[0].sensors.sample_rate_hz
    meta = []
    for p, c, s, a in zip(params_list, controllers, seeds_in, acts, strict=True):
        m = run_metadata(p, c.metadata, setup, s, profile, {**(metadata or {}), "batch": True})
        m["relief_valve"] = relief_metadata(
            p, None if person_on_device else "bench procedure, no person on the device")
        m["actuator"] = ACTUATOR.unpack(a)
        meta.append(m)
    dt_tick = float(prms[0][P.CTRL_DT])
    failures = [numerical_failure(int(k) * dt_tick, int(bad), bladder=b)
                for b, (k, bad) in enumerate(fails) if k != NO_FAILURE]
    for f in failures:
        meta[f["bladder"]]["failure"] = f
    # tick k runs at k * dt (the tick's own product, so the times equal the single run's)
    result = BatchResult((np.arange(n_out) * decimate) * dt, tuple(channels), out, meta)
    if failures:
        first = failures[0]
        more = f" (and {len(failures) - 1} more bladders)" if len(failures) > 1 else ""
        raise NumericalFailure({**first, "message": first["message"] + more,
                                "bladders": [f["bladder"] for f in failures]}, result)
    return result


__all__ = ["BATCH_DEFAULT_CHANNELS", "BatchResult", "simulate_batch"]
