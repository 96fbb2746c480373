"""Open-loop duty commands: a schedule of inlet and outlet duties, one value per sample.

Parameter array: :func:`open_loop_layout` (enum :data:`O`): the schedule length and sample
period, then the inlet and the outlet duties [0-1]. The kernel keeps no state
(:data:`OPEN_LOOP_STATE` is one unused value, so that every controller has a state array).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..jit import njit
from ..layout import Layout
from .base import CompiledController
from .signals import C


def open_loop_layout(n_samples: int) -> Layout:
    """Layout of the :class:`OpenLoop` parameter array.

    Parameters
    ----------
    n_samples : int
        Schedule length [samples].

    Returns
    -------
    Layout
        Fields ``n_samples``, ``dt_s`` [s], ``duty_in`` (n) and ``duty_out`` (n) [0-1].
    """
    return Layout("OPEN_LOOP", [("n_samples", 1), ("dt_s", 1), ("duty_in", n_samples),
                                ("duty_out", n_samples)])


O = open_loop_layout(1).enum  # noqa: E741
"""Offsets that do not depend on the schedule length (``duty_out`` starts n after ``duty_in``)."""

OPEN_LOOP_STATE = Layout("OPEN_LOOP_STATE", [("unused", 1)])
"""State of :func:`open_loop_step` (none; one placeholder value)."""


@njit(cache=True, inline="always")
def open_loop_step(t: float, meas: np.ndarray, params: np.ndarray, state: np.ndarray,
                   out: np.ndarray) -> None:
    """Play back the duty schedule (the last sample holds beyond its end).

    Parameters
    ----------
    t : float
        Sample time [s]; selects the schedule sample.
    meas : ndarray, shape (MEAS.size,)
        Measurement vector (unused).
    params : ndarray
        Parameter array (:func:`open_loop_layout`).
    state : ndarray, shape (OPEN_LOOP_STATE.size,)
        State (unused).
    out : ndarray, shape (CMD.size,)
        Command vector: the duties are written.
    """
    n = int(params[O.N_SAMPLES])
    k = int(t / params[O.DT_S] + 0.5)
    if k >= n:
        k = n - 1
    out[C.DUTY_IN] = params[O.DUTY_IN + k]
    out[C.DUTY_OUT] = params[O.DUTY_IN + n + k]


@dataclass(frozen=True)
class OpenLoop:
    """Duty schedule, each a constant [%] or an array [%] with one value per sample.

    Attributes
    ----------
    duty_in_pct : float or array_like
        Inlet duty cycle [%], 0-100.
    duty_out_pct : float or array_like
        Outlet duty cycle [%], 0-100.
    """

    duty_in_pct: float | np.ndarray = 0.0
    duty_out_pct: float | np.ndarray = 0.0

    def build(self, sample_rate_hz: float, n_samples: int = 1) -> CompiledController:
        """Kernel, parameters and state.

        Parameters
        ----------
        sample_rate_hz : float
            Controller sample rate [Hz].
        n_samples : int
            Schedule length [samples]; constant duties are repeated.

        Returns
        -------
        CompiledController
        """
        d_in = np.broadcast_to(np.asarray(self.duty_in_pct, dtype=float), (n_samples,))
        d_out = np.broadcast_to(np.asarray(self.duty_out_pct, dtype=float), (n_samples,))
        for name, d in (("duty_in_pct", d_in), ("duty_out_pct", d_out)):
            if not np.all(np.isfinite(d)) or d.min() < 0 or d.max() > 100:
                raise ParameterError(
                    f"OpenLoop.{name}: expected duties within 0-100 %, found "
                    f"{np.nanmin(d):.4g} to {np.nanmax(d):.4g}")
        params = open_loop_layout(n_samples).pack(
            n_samples=float(n_samples), dt_s=1.0 / sample_rate_hz, duty_in=d_in / 100.0,
            duty_out=d_out / 100.0)
        return CompiledController(open_loop_step, params, OPEN_LOOP_STATE.zeros(), "open-loop",
                                  {"kind": "open-loop"})
