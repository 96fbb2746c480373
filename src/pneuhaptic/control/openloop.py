"""Open-loop duty commands: a schedule of inlet and outlet duties, one value per sample."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import ParameterError
from .base import CompiledController


@njit(cache=True, inline="always")
def open_loop_step(t, meas, params, state, out):
    """Play back the duty schedule: ``params = [n, dt, duty_in[0:n], duty_out[0:n]]``."""
    n = int(params[0])
    k = int(t / params[1] + 0.5)
    if k >= n:
        k = n - 1
    out[0] = params[2 + k]
    out[1] = params[2 + n + k]



@dataclass(frozen=True)
class OpenLoop:
    """Duty schedule, each a constant [%] or an array [%] with one value per sample.

    Attributes
    ----------
    duty_in_pct, duty_out_pct : float or array_like
        Inlet and outlet duty cycles [%], 0-100.
    """

    duty_in_pct: float | np.ndarray = 0.0
    duty_out_pct: float | np.ndarray = 0.0

    def build(self, sample_rate_hz: float, n_samples: int = 1) -> CompiledController:
        """Kernel for ``n_samples`` samples at ``sample_rate_hz`` [Hz]."""
        d_in = np.broadcast_to(np.asarray(self.duty_in_pct, dtype=float), (n_samples,))
        d_out = np.broadcast_to(np.asarray(self.duty_out_pct, dtype=float), (n_samples,))
        for name, d in (("duty_in_pct", d_in), ("duty_out_pct", d_out)):
            if not np.all(np.isfinite(d)) or d.min() < 0 or d.max() > 100:
                raise ParameterError(
                    f"OpenLoop.{name}: expected duties within 0-100 %, found "
                    f"{np.nanmin(d):.4g} to {np.nanmax(d):.4g}")
        params = np.concatenate([[float(n_samples), 1.0 / sample_rate_hz], d_in / 100.0,
                                 d_out / 100.0])
        return CompiledController(open_loop_step, params, np.zeros(1), "open-loop",
                                  {"kind": "open-loop"})
