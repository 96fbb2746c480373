"""Bench logs turned into replays: what the twin must re-run to reproduce each log.

A :class:`Replay` is one segment of a user's log (one regulated level of the force test,
one fill of the inlet test, one window of the sweep, ...) with everything the twin needs
to run it again through the bench's plumbing: the compression profile (the log's own
``z_mm``, smoothed), the recorded duty commands (played back open loop), the plumbing
(:class:`~pneuhaptic.sim.simulate.BenchSetup`: regulator, flow meter, initial pressure,
sealed valves), and the logged channel the twin's run is compared with. Only measured
columns are read (``z_mm``, ``force_N``, ``pressure_psi``, ``flow_lpm``, duties,
``regulator_psi``); the twin's ``*_true_*`` columns of a twin-made log are never used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.signal import savgol_filter

from ..errors import LogFormatError
from ..sim.profiles import Profile
from ..sim.simulate import BenchSetup

#: Channel weights: the typical noise of each logged channel, in its unit (force [N],
#: gauge pressure [psi], flow [L/min]); residuals are divided by them so that stages mixing
#: channels weigh them alike.
CHANNEL_SIGMA = {"force_N": 0.5, "pressure_psi": 0.05, "flow_lpm": 0.2}
SETTLE_S = 0.2
"""Start of each replayed window left out of the residual: the twin starts it with the valves
shut and the coils off, the bench did not [s]."""
KNOT_STRIDE = 10
"""Samples between knots of the replayed compression profile (smoothed ``z_mm``)."""


@dataclass(frozen=True)
class Replay:
    """One log segment and how to run it on the twin.

    Attributes
    ----------
    experiment : str
        ``force``, ``volume``, ``flow_in``, ``flow_out``, ``sweep``, ``step`` or ``holdout``.
    label : str
        Segment name for reports (e.g. ``"force 4 psi"``).
    time_s : ndarray, shape (n,)
        Sample times from the segment's start [s].
    profile : Profile
        Compression z(t) of the log (smoothed ``z_mm``).
    setup : BenchSetup
        Regulator, flow meter and initial pressure.
    duty_in_pct, duty_out_pct : ndarray, shape (n,)
        Logged duty commands [%], played back open loop.
    channel : str
        Logged column the twin's run is compared with.
    target : ndarray, shape (n,)
        The logged values [unit of ``channel``].
    mask : ndarray of bool, shape (n,)
        Samples that enter the residual (e.g. flow below the meter's full scale).
    sealed : bool
        All valves shut and no relief valve (the sealed compression, nobody on the device).
    """

    experiment: str
    label: str
    time_s: np.ndarray
    profile: Profile
    setup: BenchSetup
    duty_in_pct: np.ndarray
    duty_out_pct: np.ndarray
    channel: str
    target: np.ndarray
    mask: np.ndarray
    sealed: bool = False

    @property
    def n(self) -> int:
        """Samples [-]."""
        return int(self.time_s.size)


def _need(frame: pd.DataFrame, source: str, columns: list[str], why: str) -> None:
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise LogFormatError(f"{source}: missing column(s) {missing}; record {why}")


def _profile(t: np.ndarray, z_mm: np.ndarray) -> Profile:
    """Piecewise-linear profile through the smoothed compression, one knot every few samples."""
    n = z_mm.size
    win = min(21, n - (1 - n % 2)) if n >= 5 else 0
    zs = savgol_filter(z_mm, win, 2) if win >= 5 else z_mm
    idx = np.unique(np.r_[np.arange(0, n, KNOT_STRIDE), n - 1])
    dt = float(np.median(np.diff(t))) if n > 1 else 1e-3
    kt = np.r_[t[idx] - t[0], t[-1] - t[0] + dt]
    kz = np.r_[zs[idx], zs[-1]]
    return Profile.from_array(kt, np.clip(kz, -49.0, 49.0))


def _segments(frame: pd.DataFrame, key: str | None) -> list[pd.DataFrame]:
    if key is not None and key in frame.columns:
        return [g.reset_index(drop=True) for _, g in frame.groupby(key, sort=False)]
    return [frame.reset_index(drop=True)]


def _duties(seg: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    n = len(seg)
    d_in = seg["duty_in_pct"].to_numpy(float) if "duty_in_pct" in seg else np.zeros(n)
    d_out = seg["duty_out_pct"].to_numpy(float) if "duty_out_pct" in seg else np.zeros(n)
    return np.clip(np.nan_to_num(d_in), 0, 100), np.clip(np.nan_to_num(d_out), 0, 100)


def _replay(experiment: str, label: str, seg: pd.DataFrame, setup: BenchSetup, channel: str,
            mask: np.ndarray | None = None, sealed: bool = False) -> Replay:
    t = seg["time_s"].to_numpy(float)
    d_in, d_out = _duties(seg)
    y = seg[channel].to_numpy(float)
    m = np.isfinite(y) if mask is None else (mask & np.isfinite(y))
    return Replay(experiment, label, t - t[0], _profile(t, seg["z_mm"].to_numpy(float)
                                                       if "z_mm" in seg else np.zeros(t.size)),
                  setup, d_in, d_out, channel, np.nan_to_num(y), m, sealed)


def _start_psig(seg: pd.DataFrame) -> float:
    return float(np.median(seg["pressure_psi"].to_numpy(float)[:5]))


def force_replays(frame: pd.DataFrame, source: str) -> list[Replay]:
    """Force test: one replay per regulated level, the logged force compared.

    Parameters
    ----------
    frame : pandas.DataFrame
        The force log (``time_s``, ``z_mm``, ``force_N``, ``pressure_psi``; the regulated
        level from ``regulator_psi`` or else the median pressure of each segment).
    source : str
        File name for errors.

    Returns
    -------
    list of Replay
    """
    _need(frame, source, ["time_s", "z_mm", "force_N", "pressure_psi"],
          "time_s [s], z_mm [mm], force_N [N] and pressure_psi [psi gauge] of each regulated "
          "compression")
    key = "regulator_psi" if "regulator_psi" in frame.columns else (
        "segment" if "segment" in frame.columns else None)
    out = []
    for seg in _segments(frame, key):
        lvl = (float(seg["regulator_psi"].iloc[0]) if "regulator_psi" in seg
               else float(np.median(seg["pressure_psi"])))
        setup = BenchSetup(regulator_psig=lvl, initial_psig=lvl)
        out.append(_replay("force", f"force {lvl:g} psi", seg, setup, "force_N"))
    return out


def volume_replays(frame: pd.DataFrame, source: str) -> list[Replay]:
    """Sealed compression(s): the logged pressure compared (one replay per segment).

    Parameters
    ----------
    frame : pandas.DataFrame
        ``time_s``, ``z_mm``, ``pressure_psi`` (a ``segment`` column splits several
        compressions, e.g. at two rates).
    source : str
        File name for errors.

    Returns
    -------
    list of Replay
    """
    _need(frame, source, ["time_s", "z_mm", "pressure_psi"],
          "time_s [s], z_mm [mm] and pressure_psi [psi gauge] of a compression with all valves shut")
    return [_replay("volume", f"sealed {i}", seg, BenchSetup(initial_psig=_start_psig(seg)),
                    "pressure_psi", sealed=True)
            for i, seg in enumerate(_segments(frame, "segment"))]


def flow_in_replays(frame: pd.DataFrame, source: str, full_scale_lpm: float) -> list[Replay]:
    """Inlet fills: the logged flow (below the meter's full scale) compared, per duty.

    Parameters
    ----------
    frame : pandas.DataFrame
        ``time_s``, ``pressure_psi``, ``flow_lpm``, ``duty_in_pct``.
    source : str
        File name for errors.
    full_scale_lpm : float
        Flow meter full scale [L/min]; saturated samples are left out.

    Returns
    -------
    list of Replay
    """
    _need(frame, source, ["time_s", "pressure_psi", "flow_lpm", "duty_in_pct"],
          "time_s [s], pressure_psi [psi gauge], flow_lpm [L/min] (meter in the supply line) "
          "and duty_in_pct [%] of each fill")
    out = []
    for seg in _segments(frame, "segment"):
        d = float(np.median(seg["duty_in_pct"]))
        mask = seg["flow_lpm"].to_numpy(float) < 0.98 * full_scale_lpm
        out.append(_replay("flow_in", f"inlet {d:g} %", seg,
                           BenchSetup(flow_meter="inlet", initial_psig=_start_psig(seg)),
                           "flow_lpm", mask))
    return out


def flow_out_replays(frame: pd.DataFrame, source: str, full_scale_lpm: float) -> list[Replay]:
    """Outlet duty ramps at regulated pressures: the logged outlet flow compared.

    Parameters
    ----------
    frame : pandas.DataFrame
        ``time_s``, ``pressure_psi``, ``flow_lpm``, ``duty_out_pct`` (``regulator_psi``).
    source : str
        File name for errors.
    full_scale_lpm : float
        Flow meter full scale [L/min]; saturated samples are left out.

    Returns
    -------
    list of Replay
    """
    _need(frame, source, ["time_s", "pressure_psi", "flow_lpm", "duty_out_pct"],
          "time_s [s], pressure_psi [psi gauge], flow_lpm [L/min] (meter on the outlet port) "
          "and duty_out_pct [%] of each regulated ramp")
    key = "regulator_psi" if "regulator_psi" in frame.columns else "segment"
    out = []
    for seg in _segments(frame, key):
        lvl = (float(seg["regulator_psi"].iloc[0]) if "regulator_psi" in seg
               else float(np.median(seg["pressure_psi"])))
        mask = seg["flow_lpm"].to_numpy(float) < 0.98 * full_scale_lpm
        out.append(_replay("flow_out", f"outlet {lvl:g} psi", seg,
                           BenchSetup(regulator_psig=lvl, initial_psig=lvl, flow_meter="outlet"),
                           "flow_lpm", mask))
    return out


def step_replays(frame: pd.DataFrame, source: str) -> list[Replay]:
    """Valve step test: each repeat (``segment``) replayed from its logged pressure.

    A log without a ``segment`` column is cut into 2 s windows (:func:`window_replays`).

    Parameters
    ----------
    frame : pandas.DataFrame
        ``time_s``, ``pressure_psi``, ``duty_in_pct``, ``duty_out_pct`` (``segment``).
    source : str
        File name for errors.

    Returns
    -------
    list of Replay
    """
    if "segment" not in frame.columns:
        return window_replays(frame, source, "step", window_s=2.0)
    _need(frame, source, ["time_s", "pressure_psi", "duty_in_pct", "duty_out_pct"],
          "time_s [s], pressure_psi [psi gauge], duty_in_pct and duty_out_pct [%] of each step")
    return [_replay("step", f"step {i}", seg, BenchSetup(initial_psig=_start_psig(seg)),
                    "pressure_psi") for i, seg in enumerate(_segments(frame, "segment"))]


def window_replays(frame: pd.DataFrame, source: str, experiment: str, *,
                   window_s: float, channel: str = "pressure_psi") -> list[Replay]:
    """Windows of a log with duty commands, each replayed open loop from its logged pressure.

    Used for the sweep (closed-loop duties recorded, replayed open loop so that the twin's
    pressure response to the same valve commands is compared), the valve step test and
    the held-out tracking log. Each window starts at the logged pressure, so open-loop
    drift does not accumulate over the whole log.

    Parameters
    ----------
    frame : pandas.DataFrame
        ``time_s``, ``pressure_psi``, ``duty_in_pct``, ``duty_out_pct`` (``z_mm``).
    source : str
        File name for errors.
    experiment : str
        Name of the experiment (``sweep``, ``step``, ``holdout``).
    window_s : float
        Window length [s]; inf replays the whole log at once.
    channel : str
        Logged column compared.

    Returns
    -------
    list of Replay
    """
    _need(frame, source, ["time_s", "pressure_psi", "duty_in_pct", "duty_out_pct", channel],
          f"time_s [s], pressure_psi [psi gauge], duty_in_pct and duty_out_pct [%] (the "
          f"valve commands) and {channel} of the {experiment} run")
    t = frame["time_s"].to_numpy(float)
    if t.size < 10:
        raise LogFormatError(f"{source}: {t.size} samples; expected a {experiment} run of at "
                             "least 10 samples")
    edges = np.arange(t[0], t[-1], window_s) if np.isfinite(window_s) else np.array([t[0]])
    idx = np.searchsorted(t, edges)
    bounds = list(zip(idx, np.r_[idx[1:], t.size], strict=True))
    out = []
    for i, (a, b) in enumerate(bounds):
        if b - a < 10:
            continue
        seg = frame.iloc[a:b].reset_index(drop=True)
        setup = BenchSetup(initial_psig=_start_psig(seg))
        t_seg = seg["time_s"].to_numpy(float)
        settle = (t_seg - t_seg[0] >= SETTLE_S) if np.isfinite(window_s) else None
        out.append(_replay(experiment, f"{experiment} {i}", seg, setup, channel, settle))
    return out


__all__ = ["CHANNEL_SIGMA", "Replay", "flow_in_replays", "flow_out_replays", "force_replays",
           "step_replays", "volume_replays", "window_replays"]
