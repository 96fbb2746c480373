"""The actuator layer: the one place between every controller and the valves.

Whatever produced the command vector (a compiled controller, a Python prototype, an
open-loop schedule, the exported C code, a hardware loop), :func:`actuate` turns it into
the valve drive. Today it sanitises the command: duties are clipped to the layer's range
and a NaN duty shuts its valve and sets :data:`~pneuhaptic.control.signals.ST_NAN_COMMAND`.

Its parameters have their own layout (:data:`ACTUATOR`, enum ``A``) so that the next
safeguards land here for every controller and backend without touching them: pressure
limits (no inflow above a maximum pressure, outlets open above a hard limit), a watchdog
on the command's age, and vent/shut overrides. Its output, the drive vector (:data:`DRIVE`,
enum ``D``), is what the PWM driver latches; with a variable number of valves it becomes
one duty per PWM channel.

Examples
--------
>>> import numpy as np
>>> from pneuhaptic.control.signals import CMD
>>> out = CMD.pack(duty_in=float("nan"), duty_out=1.5)
>>> drive = DRIVE.zeros()
>>> actuate(out, default_actuator(), drive)
>>> drive.tolist(), int(out[CMD.offset("status")])
([0.0, 1.0], 1)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from ..layout import Layout
from .signals import CMD, ST_NAN_COMMAND

C: Any = CMD.enum

ACTUATOR = Layout("ACTUATOR", [("duty_min", 1), ("duty_max", 1)])
"""Actuator parameters: the range duties are clipped to [0-1]; a NaN duty becomes 0."""
A: Any = ACTUATOR.enum

DRIVE = Layout("DRIVE", [("duty_in", 1), ("duty_out", 1)])
"""The valve drive the PWM driver latches: inlet and outlet duty [0-1]."""
D: Any = DRIVE.enum


def default_actuator(duty_min: float = 0.0, duty_max: float = 1.0) -> np.ndarray:
    """The actuator parameter array.

    Parameters
    ----------
    duty_min, duty_max : float
        Range of the duties [0-1], ``0 <= duty_min < duty_max <= 1``.

    Returns
    -------
    ndarray, shape (ACTUATOR.size,)
    """
    if not 0.0 <= duty_min < duty_max <= 1.0:
        raise ValueError(f"actuator duty range [{duty_min!r}, {duty_max!r}]: expected "
                         "0 <= duty_min < duty_max <= 1")
    return ACTUATOR.pack(duty_min=duty_min, duty_max=duty_max)


@njit(cache=True, inline="always")
def _clip(d, lo, hi):
    """``d`` clipped to [lo, hi]; NaN -> 0. Returns (duty, was_nan)."""
    if not (d == d):
        return 0.0, True
    if d < lo:
        return lo, False
    if d > hi:
        return hi, False
    return d, False


@njit(cache=True, inline="always")
def actuate(out, aprm, drive):
    """Sanitise the command ``out`` in place and write the valve drive.

    Parameters
    ----------
    out : ndarray, shape (CMD.size,)
        The controller's command vector (layout :data:`~pneuhaptic.control.signals.CMD`);
        its duties are clipped and its status gains ``ST_NAN_COMMAND`` for a NaN duty.
    aprm : ndarray, shape (ACTUATOR.size,)
        Actuator parameters (:func:`default_actuator`).
    drive : ndarray, shape (DRIVE.size,)
        Receives the inlet and outlet duty [0-1].
    """
    lo = aprm[A.DUTY_MIN]
    hi = aprm[A.DUTY_MAX]
    d_in, nan_in = _clip(out[C.DUTY_IN], lo, hi)
    d_out, nan_out = _clip(out[C.DUTY_OUT], lo, hi)
    if nan_in or nan_out:
        out[C.STATUS] = float(int(out[C.STATUS]) | ST_NAN_COMMAND)
    out[C.DUTY_IN] = d_in
    out[C.DUTY_OUT] = d_out
    drive[D.DUTY_IN] = d_in
    drive[D.DUTY_OUT] = d_out
