"""Runs of many designs through the batch loop, grouped by what they share.

Runs that share a profile, a setup and a controller kernel (the sweeps of a group of
designs, the tracking runs of one case) go through the batch loop
(:func:`~pneuhaptic.sim.simulate.simulate_batch`) together; bladder ``i`` is the single run
of design ``i``, sample for sample, with the same noise seed. The serial batch loop is
used: the sweep's workers (forked processes, Dask workers' threads) are already one per core,
and numba's parallel (OpenMP) loop is unsafe in a process forked after its parent used it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..bench.log import LOG_COLUMNS
from ..sim.layouts import CHANNELS
from ..sim.params import TwinParams
from ..sim.result import SimulationResult
from ..sim.simulate import simulate_batch

BATCH_MAX = 16
"""Designs per call of the batch loop (bounds its memory: a full sweep log is ~7 MB)."""

SWEEP_CHANNELS = tuple(c for c in LOG_COLUMNS if c != "time_s")
"""Channels a sweep's log keeps (the bench log's columns)."""
CASE_CHANNELS = tuple(c for c in CHANNELS if c != "time_s")
"""Channels a tracking run records (every log channel: the metrics read status and flows)."""


def run_together(runs: Sequence[tuple[Any, Any, TwinParams, Any, Any]], channels: Sequence[str],
                 seed: int) -> list[SimulationResult]:
    """Runs of one profile in the batch loop, grouped by kernel, at most :data:`BATCH_MAX` a call.

    Parameters
    ----------
    runs : sequence of (profile, controller, params, setup, actuator)
        The runs (the profile and setup shared within a group; actuator None for the bench's).
    channels : sequence of str
        Log channels to record.
    seed : int
        Every run's noise seed (as a single run of each would use).

    Returns
    -------
    list of pneuhaptic.sim.result.SimulationResult
        One per run, in order.
    """
    groups: dict[tuple, list[int]] = {}
    for i, (_, ctrl, _, _, _) in enumerate(runs):
        groups.setdefault((id(ctrl.kernel), ctrl.params.size, ctrl.state0.size), []).append(i)
    out: list[Any] = [None] * len(runs)
    for idx in groups.values():
        for k in range(0, len(idx), BATCH_MAX):
            part = idx[k:k + BATCH_MAX]
            profile, _, _, setup, act = runs[part[0]]
            acts = None if act is None else [runs[i][4] for i in part]
            res = simulate_batch(profile, [runs[i][1] for i in part], [runs[i][2] for i in part],
                                 setup=setup, seed=[seed] * len(part), channels=channels,
                                 actuators=acts, parallel=False)
            for j, i in enumerate(part):
                out[i] = res.result(j)
    return out


__all__ = ["BATCH_MAX", "CASE_CHANNELS", "SWEEP_CHANNELS", "run_together"]
