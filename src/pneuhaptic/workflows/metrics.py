"""Tracking error, chatter and cost of a force-control run: the Table 1 statistic, valve
reversals, air used, peak pressure.

* ``tracking_stats``: mean and std of ``|F - F_des|`` over the samples inside the workspace
  (:func:`counted_samples`), the paper's Table 1 statistic;

Measured on a run's log (unit-suffixed columns of :class:`pneuhaptic.sim.result.SimulationResult`):

* ``reversals_per_s``: sign changes of the net commanded flow ``q_des_lpm`` per second of
  the run, skipping the samples at exactly 0 (the dead zone, where the valves stay shut):
  an inflate command followed, after any number of shut samples, by a vent command is one
  reversal;
* ``valve_reversals_per_s``: the same count on what the valves actually did: sign changes of
  the twin's true net flow into the bladder, ``flow_in_lpm - flow_out_lpm`` (true mean flows
  over each sample, SLPM), skipping the samples where it is within
  :data:`VALVE_FLOW_FLOOR_SLPM` of 0 (valves shut). A command reversal that the valves do not
  follow (a pulse shorter than the pull-in time, the dead band) is not counted here, and a
  valve that keeps passing air after its command reversed is counted when its flow does;
* ``air_std_l``: air drawn from the supply per compression cycle [standard L], the true
  inlet flow ``flow_in_lpm`` [SLPM] integrated over the run and divided by the cycles;
* ``peak_psi``: the largest true bladder pressure ``pressure_true_psi`` [psi gauge];
* ``rho_clipped_fraction``: fraction of the counted samples (inside the workspace) in
  which the sound sliding-mode gain was clipped at the valve capacity
  (:data:`pneuhaptic.control.signals.ST_RHO_CLIPPED`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..control.signals import ST_RHO_CLIPPED
from ..models.workspace import Workspace

VALVE_FLOW_FLOOR_SLPM = 0.05
"""Net true flow below which the valves count as shut for :func:`valve_reversals_per_s`
[SLPM]: the flow meter's noise (0.05 L/min), 1 % of a 5 SLPM pulse, so the closing tail of a
valve is not counted as a direction."""


def tracking_stats(frame: pd.DataFrame, workspace: Workspace) -> tuple[float, float, int]:
    """Mean and std of ``|F - F_des|`` [N] inside the workspace, and the sample count.

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``z_mm`` [mm], ``force_N`` and ``force_des_N`` [N].
    workspace : pneuhaptic.models.workspace.Workspace
        The controller force model's band; samples outside it (or at z <= 0.05 mm) are
        not counted.

    Returns
    -------
    tuple
        ``(mean [N], std [N], n_samples)``; NaNs and 0 when no sample counts.
    """
    fd = frame["force_des_N"].to_numpy()
    inside = counted_samples(frame, workspace)
    err = np.abs(frame["force_N"].to_numpy() - fd)[inside]
    if err.size == 0:
        return float("nan"), float("nan"), 0
    return float(err.mean()), float(err.std()), int(err.size)


def counted_samples(frame: pd.DataFrame, workspace: Workspace) -> np.ndarray:
    """The samples Table 1 counts: (z, F_des) inside the workspace and z > 0.05 mm.

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``z_mm`` [mm] and ``force_des_N`` [N].
    workspace : pneuhaptic.models.workspace.Workspace
        The controller force model's band.

    Returns
    -------
    ndarray of bool
    """
    z = frame["z_mm"].to_numpy()
    return workspace.contains(z, frame["force_des_N"].to_numpy()) & (z > 0.05)


def reversals_per_s(frame: pd.DataFrame) -> float:
    """Sign changes of the commanded flow outside the dead zone per second [1/s].

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``time_s`` [s] and ``q_des_lpm`` [L/min].

    Returns
    -------
    float
        Reversals per second of the run (0 for a run shorter than two samples).
    """
    return _sign_changes_per_s(frame["time_s"].to_numpy(), frame["q_des_lpm"].to_numpy(), 0.0)


def _sign_changes_per_s(t: np.ndarray, q: np.ndarray, floor: float) -> float:
    s = np.sign(q[np.isfinite(q) & (np.abs(q) > floor)])
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    if duration <= 0 or s.size < 2:
        return 0.0
    return float(np.count_nonzero(s[1:] != s[:-1])) / duration


def valve_reversals_per_s(frame: pd.DataFrame, floor_slpm: float = VALVE_FLOW_FLOOR_SLPM) -> float:
    """Sign changes of the true net valve flow into the bladder per second [1/s].

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``time_s`` [s], ``flow_in_lpm`` and ``flow_out_lpm`` (the twin's true
        mean flows per sample) [SLPM].
    floor_slpm : float
        Net flows within this of 0 count as valves shut and are skipped [SLPM].

    Returns
    -------
    float
        Reversals per second of the run (0 for a run shorter than two samples).

    Examples
    --------
    >>> f = pd.DataFrame({"time_s": [0.0, 1.0, 2.0, 3.0, 4.0],
    ...                   "flow_in_lpm": [2.0, 0.0, 0.0, 0.0, 2.0],
    ...                   "flow_out_lpm": [0.0, 0.0, 3.0, 0.01, 0.0]})
    >>> valve_reversals_per_s(f)  # in, shut, out, shut (0.01 < floor), in: 2 in 4 s
    0.5
    """
    t = frame["time_s"].to_numpy()
    net = frame["flow_in_lpm"].to_numpy() - frame["flow_out_lpm"].to_numpy()
    return _sign_changes_per_s(t, net, floor_slpm)


def air_std_l(frame: pd.DataFrame, cycles: int) -> float:
    """Supply air per compression cycle [standard L].

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``time_s`` [s] and ``flow_in_lpm`` (true mean inlet flow per tick) [SLPM].
    cycles : int
        Compression cycles in the run.

    Returns
    -------
    float
    """
    t = frame["time_s"].to_numpy()
    q = np.nan_to_num(frame["flow_in_lpm"].to_numpy())
    if t.size < 2:
        return 0.0
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    return float(np.sum(q * dt) / 60.0 / max(int(cycles), 1))


def peak_psi(frame: pd.DataFrame) -> float:
    """Largest true bladder pressure [psi gauge].

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``pressure_true_psi``.

    Returns
    -------
    float
    """
    return float(np.nanmax(frame["pressure_true_psi"].to_numpy()))


def rho_clipped_fraction(frame: pd.DataFrame, counted: np.ndarray) -> float:
    """Fraction of the counted samples with the ``rho_clipped`` status bit [-].

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log with ``status``.
    counted : ndarray of bool
        The samples Table 1 counts (inside the workspace).

    Returns
    -------
    float
        0 when nothing is counted.
    """
    if not np.any(counted):
        return 0.0
    st = np.nan_to_num(frame["status"].to_numpy()).astype(np.int64)
    return float(np.mean((st[counted] & ST_RHO_CLIPPED) != 0))


def run_metrics(frame: pd.DataFrame, cycles: int, counted: np.ndarray) -> dict[str, float]:
    """All chatter and cost figures of a run.

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log.
    cycles : int
        Compression cycles.
    counted : ndarray of bool
        Samples inside the workspace.

    Returns
    -------
    dict
        ``reversals_per_s`` (command) and ``valve_reversals_per_s`` (true valve flow) [1/s],
        ``air_std_l`` [standard L per cycle], ``peak_psi``
        [psi gauge], ``rho_clipped_fraction`` [-].
    """
    return {"reversals_per_s": reversals_per_s(frame),
            "valve_reversals_per_s": valve_reversals_per_s(frame),
            "air_std_l": air_std_l(frame, cycles),
            "peak_psi": peak_psi(frame),
            "rho_clipped_fraction": rho_clipped_fraction(frame, counted)}


__all__ = ["VALVE_FLOW_FLOOR_SLPM", "air_std_l", "counted_samples", "peak_psi", "reversals_per_s",
           "rho_clipped_fraction", "run_metrics", "tracking_stats", "valve_reversals_per_s"]
