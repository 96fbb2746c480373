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

import numpy as np

from ..errors import ParameterError
from ..procedures.log import LOG_COLUMNS
from ..sim.backend import bench_actuator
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
                 seed: int, metadata: dict | None = None) -> list[SimulationResult]:
    """Runs of one profile in the batch loop, grouped by kernel, at most :data:`BATCH_MAX` a call.

    Parameters
    ----------
    runs : sequence of (profile, controller, params, setup, actuator)
        The runs: one profile and one setup for all (checked), the actuator layer per run
        (None: the bench's of its parameters).
    channels : sequence of str
        Log channels to record.
    seed : int
        Every run's noise seed (as a single run of each would use).
    metadata : dict, optional
        Extra entries of every run's metadata.

    Returns
    -------
    list of pneuhaptic.sim.result.SimulationResult
        One per run, in order.

    Raises
    ------
    ParameterError
        Runs that do not share their profile and setup.
    """
    if not runs:
        return []
    profile, setup = runs[0][0], runs[0][3]
    for r in runs[1:]:
        same_profile = r[0] is profile or (np.array_equal(r[0].t_s, profile.t_s)
                                           and np.array_equal(r[0].z_m, profile.z_m))
        if not same_profile or r[3] != setup:
            raise ParameterError("run_together: the runs must share one profile and one setup")
    groups: dict[tuple, list[int]] = {}
    for i, (_, ctrl, _, _, _) in enumerate(runs):
        groups.setdefault((id(ctrl.kernel), ctrl.params.size, ctrl.state0.size), []).append(i)
    out: list[Any] = [None] * len(runs)
    for idx in groups.values():
        for k in range(0, len(idx), BATCH_MAX):
            part = idx[k:k + BATCH_MAX]
            acts = [bench_actuator(runs[i][2]) if runs[i][4] is None else runs[i][4] for i in part]
            res = simulate_batch(profile, [runs[i][1] for i in part], [runs[i][2] for i in part],
                                 setup=setup, seed=[seed] * len(part), channels=channels,
                                 actuators=acts, parallel=False, metadata=metadata)
            for j, i in enumerate(part):
                out[i] = res.result(j)
    return out


__all__ = ["BATCH_MAX", "CASE_CHANNELS", "SWEEP_CHANNELS", "run_together"]
