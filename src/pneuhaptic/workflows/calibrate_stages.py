"""The calibration stages: which log pins which knobs, and how each stage searches.

See :mod:`pneuhaptic.workflows.calibrate` for the table of stages.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..sim.params import TwinParams
from . import calibrate_replay as cr
from .calibrate_space import Knob, exists

LINE_KNOBS = ("line.length_m",)
"""Line-volume parameters fitted by the sweep stage when the twin has them."""


def _valve_knobs(prefix: str) -> list[Knob]:
    times = [Knob(f"{prefix}.{f}", lo=5e-5, hi=0.045) for f in
             ("coil_rise_time_s", "opening_time_s", "coil_decay_time_s", "closing_time_s")]
    return [Knob(f"{prefix}.lohm", lo=50.0, hi=5000.0), *times]


def _force_knobs(start: TwinParams) -> list[Knob]:
    c = start.bladder.force_poly_mm_psi
    poly = [Knob(f"bladder.force_poly_mm_psi[{i}]", log=False, lo=-math.inf,
                 scale=max(abs(c[i]), 1e-3)) for i in range(5)]
    return poly + [
        Knob("bladder.force_z3p_n_per_mm3_psi", log=False, lo=-math.inf, scale=5e-5),
        Knob("bladder.damping_n_s_per_m", lo=1.0, hi=1e4),
        Knob("bladder.hysteresis_offset_n", lo=1e-3, hi=30.0),
        Knob("bladder.hysteresis_ratio", lo=1e-4, hi=0.3),
        Knob("bladder.hysteresis_length_m", lo=1e-5, hi=5e-3)]


def _volume_knobs(start: TwinParams) -> list[Knob]:
    return [Knob("bladder.volume_uncompressed_m3", lo=10e-6, hi=1e-3),
            Knob("bladder.heat_transfer_time_s", lo=0.02, hi=1e4)]


def _sweep_knobs(start: TwinParams, have: set[str]) -> list[Knob]:
    # the sealed compression pins V0 plus the line's volume, the sweep's dynamics the line's
    # transport delay: both are fitted together, to the sweep and (if given) the volume log
    knobs = [Knob(n, log=False, lo=0.0, hi=5.0, scale=0.1) for n in LINE_KNOBS if exists(start, n)]
    return [*knobs, Knob("bladder.volume_uncompressed_m3", lo=10e-6, hi=1e-3)]


@dataclass(frozen=True)
class Stage:
    """A calibration stage: the logs it reads and the knobs they pin.

    Attributes
    ----------
    name : str
        Stage name.
    logs : tuple of str
        Experiments whose replays form its residual.
    knobs : callable
        ``knobs(start, have) -> list of Knob`` (``have``: the experiments given).
    derivative_free : bool
        Nelder-Mead before least_squares (valve switching edges).
    grid : callable, optional
        ``grid(start) -> {knob: values [its unit]}``, a coarse grid evaluated first (see
        ``fit_stage``).
    max_nfev : int
        Residual evaluations of each least_squares run [-].
    """

    name: str
    logs: tuple[str, ...]
    knobs: Callable[[TwinParams, set[str]], list[Knob]]
    derivative_free: bool = False
    grid: Callable[[TwinParams], dict[str, np.ndarray]] | None = None
    max_nfev: int = 25


STAGES = (
    # the linear eq. 4 fit starts the force stage close: a few Gauss-Newton steps suffice
    Stage("force", ("force",), lambda p, h: _force_knobs(p), max_nfev=8),
    # V0 and the heat-transfer time trade off along the compression: a coarse grid (V0
    # +-50 % in 4 % steps, heat-transfer time 0.05 s to 1000 s) finds the narrow valley,
    # local searches start from its best points
    Stage("volume", ("volume",), lambda p, h: _volume_knobs(p),
          grid=lambda p: {
              "bladder.volume_uncompressed_m3": p.bladder.volume_uncompressed_m3
              * np.exp(np.linspace(-0.5, 0.5, 26)),
              "bladder.heat_transfer_time_s": np.logspace(-1.3, 3, 13)}),
    Stage("inlet", ("flow_in",), lambda p, h: _valve_knobs("inlet"), derivative_free=True),
    Stage("outlet", ("flow_out",), lambda p, h: _valve_knobs("outlets"), derivative_free=True),
    Stage("step", ("step",), lambda p, h: [Knob("inlet.coil_rise_time_s", lo=5e-5, hi=0.045),
                                           Knob("outlets.coil_rise_time_s", lo=5e-5, hi=0.045)]),
    # the step log rides along: the line's transport delay must not move the dead time
    # the step stage fitted (the pull-in times stay fixed here)
    Stage("sweep", ("sweep", "volume", "step"), _sweep_knobs),
)


def rates_mm_s(replays: list[cr.Replay]) -> list[float]:
    """Median compression speed of each segment's moving samples [mm/s].

    Parameters
    ----------
    replays : list of Replay
        Force-test segments.

    Returns
    -------
    list of float
        One speed per segment that moves [mm/s].
    """
    out = []
    for r in replays:
        v = np.abs(np.diff(r.profile.z_m) / np.diff(r.profile.t_s)) * 1e3
        moving = v[v > 0.2]
        if moving.size:
            out.append(float(np.median(moving)))
    return out



__all__ = ["LINE_KNOBS", "STAGES", "Stage", "rates_mm_s"]
