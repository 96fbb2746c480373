"""A valve's dead time from duty steps (:func:`pneuhaptic.procedures.step.step_test`'s log).

For each step (a segment whose valve duty column rises from 0):

1. The noise band: mean and standard deviation of the pressure over the ``baseline_s``
   before the step (the deviation floored at the reading's quantisation step / sqrt(12));
   the band is ``band_sigmas`` deviations wide on each side.
2. Detection: the first sample after the step from which the pressure stays outside the
   band, in the valve's direction (up for the inlet, down for the outlet), for ``persist``
   samples. Its time after the step is the *crossing* time.
3. Onset: the crossing is late by the time the change needs to exceed the band (it grows
   with the noise and with a slow opening). A valve opening from its seat passes a flow
   that starts from zero; the model is a lift ramping linearly from 0 at ``t_d`` to full
   at ``t_d + t_open``, at a constant flow per lift (the pressure departs quadratically,
   then linearly). ``(t_d, t_open)`` are fitted by least squares (the flow scale profiled
   out) to the samples from the step to the one that first exceeds ``onset_bands`` bands;
   ``t_d`` is the *dead time* and ``t_open`` the *opening time*. Over so short a window
   the pressure change is small, so the flow per lift is about constant.

The dead time is the median over the steps (their spread is reported), the same for the
crossing and the opening time. The step time is the first sample at which the duty column is above 0, i.e. the
command; a driver that latches a new duty only at its next PWM period start adds its wait
(the bench procedure steps at a period start).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import optimize

from ..errors import IdentificationError, NotFittedError
from ..models.valve import ValveDelay
from .base import DEFAULT_SOURCE, Estimator, LogInput, as_frame


def _ramp_shape(tt: np.ndarray, td: np.ndarray, t_open: np.ndarray) -> np.ndarray:
    """Pressure change per unit flow rate of a lift ramping from 0 at ``td`` to 1 at
    ``td + t_open`` (then constant): the integral of ``min(max(t - td, 0) / t_open, 1)`` [s]."""
    x = np.maximum(tt - td, 0.0)
    return np.where(x < t_open, 0.5 * x * x / t_open, x - 0.5 * t_open)


def _ramp_onset(tt: np.ndarray, y: np.ndarray, crossing: float) -> tuple[float, float]:
    """Least-squares ``(t_d, t_open)`` [s] of ``y = c * _ramp_shape(t, t_d, t_open)``.

    ``c`` is linear and profiled out; a grid (0.1 ms in t_d up to the crossing, 0.25 ms in
    t_open up to 20 ms) is refined by Nelder-Mead.
    """
    def sse(td: np.ndarray, to: np.ndarray) -> np.ndarray:
        b = _ramp_shape(tt[:, None], td[None, :], to[None, :])
        c = (y @ b) / np.maximum(np.einsum("ij,ij->j", b, b), 1e-30)
        r = b * c - y[:, None]
        return np.einsum("ij,ij->j", r, r)

    g_td, g_to = np.meshgrid(np.arange(0.0, crossing + 1e-4, 1e-4), np.arange(2.5e-4, 0.02, 2.5e-4))
    cost = sse(g_td.ravel(), g_to.ravel())
    i = int(np.argmin(cost))
    x0 = np.array([g_td.ravel()[i], g_to.ravel()[i]])

    def f(x: np.ndarray) -> float:
        if not (0.0 <= x[0] <= crossing and 1e-5 <= x[1] <= 0.05):
            return math.inf
        return float(sse(np.array([x[0]]), np.array([x[1]]))[0])

    res = optimize.minimize(f, x0, method="Nelder-Mead",
                            options={"xatol": 1e-6, "fatol": 1e-12, "maxiter": 400})
    x = res.x if res.fun <= cost[i] else x0
    return float(x[0]), float(x[1])


class ValveDelayModel(Estimator[ValveDelay]):
    """Estimator of a valve's dead time from a step-test log: ``fit(frame)`` returns self.

    Parameters
    ----------
    valve : {"in", "out"}
        The valve stepped (its duty column ``duty_in_pct`` or ``duty_out_pct``).
    band_sigmas : float
        Half-width of the noise band in baseline standard deviations [-] (5: a noise
        sample outside it has odds of about 6e-7).
    persist : int
        Samples the pressure must stay outside the band [-].
    baseline_s : float
        Baseline window before the step [s].
    onset_bands : float
        The onset fit uses the samples up to the first beyond this many bands [-]; the
        window must reach past the end of the opening.

    Attributes
    ----------
    model_ : ValveDelay
        The fitted value.
    dead_time_s_, crossing_s_, dead_time_std_s_ : float
        Median dead time, median band crossing and the dead time's spread [s].
    opening_time_s_ : float
        Median opening time of the onset model [s].
    dead_times_s_, crossings_s_, opening_times_s_ : ndarray, shape (n_steps,)
        Per step [s].
    band_psi_ : float
        Median half-width of the noise band [psi].
    n_steps_ : int
        Steps used.
    """

    model_type = ValveDelay

    def __init__(self, valve: str = "in", *, band_sigmas: float = 5.0, persist: int = 3,
                 baseline_s: float = 0.1, onset_bands: float = 30.0) -> None:
        if valve not in ("in", "out"):
            raise IdentificationError(f"valve {valve!r}: expected in or out")
        self.valve = valve
        self.band_sigmas = band_sigmas
        self.persist = persist
        self.baseline_s = baseline_s
        self.onset_bands = onset_bands

    def __repr__(self) -> str:
        state = repr(self.model_) if "_model" in vars(self) else "not fitted"
        return (f"ValveDelayModel({self.valve!r}, band_sigmas={self.band_sigmas:g}, "
                f"persist={self.persist}, baseline_s={self.baseline_s:g}): {state}")

    def required_columns(self) -> list[str]:
        """Columns :meth:`fit` reads: ``time_s``, ``pressure_psi`` and the valve's duty."""
        return ["time_s", "pressure_psi", f"duty_{self.valve}_pct"]

    def _one(self, t: np.ndarray, p: np.ndarray, duty: np.ndarray,
             name: str) -> tuple[float, float, float, float]:
        on = np.flatnonzero(duty > 0)
        if on.size == 0:
            raise IdentificationError(f"{name}: column duty_{self.valve}_pct never rises above 0 "
                                      "(no step)")
        k = int(on[0])
        t_step = t[k]
        base = (t >= t_step - self.baseline_s) & (t < t_step)
        if base.sum() < 20:
            raise IdentificationError(f"{name}: {int(base.sum())} samples before the step; record "
                                      f"at least 20 (and {self.baseline_s:g} s) with the valves shut")
        pb = p[base]
        steps = np.diff(np.unique(pb))
        q = float(steps.min()) if steps.size else 0.0
        sigma = max(float(pb.std(ddof=1)), q / math.sqrt(12.0), 1e-9)
        mu = float(pb.mean())
        band = self.band_sigmas * sigma
        sign = 1.0 if self.valve == "in" else -1.0
        y = sign * (p[k:] - mu)
        outside = y > band
        run = np.convolve(outside.astype(int), np.ones(self.persist, int), "valid") == self.persist
        if not run.any():
            raise IdentificationError(
                f"{name}: the pressure never leaves the noise band (+-{band:.3g} psi) "
                f"{'upwards' if sign > 0 else 'downwards'} after the step; check the supply "
                "(inlet) or the starting pressure (outlet)")
        kc = int(np.argmax(run))
        crossing = float(t[k + kc] - t_step)
        beyond = np.flatnonzero(y > self.onset_bands * band)
        ke = int(beyond[0]) if beyond.size else y.size - 1
        ke = max(ke, kc + 3)
        td, t_open = _ramp_onset(t[k:k + ke + 1] - t_step, y[:ke + 1], crossing)
        return td, crossing, band, t_open

    def fit(self, frame: LogInput, *, source: str = DEFAULT_SOURCE) -> ValveDelayModel:
        """Measure the dead time of every step in a step-test log.

        Parameters
        ----------
        frame : pandas.DataFrame, BenchLog or path
            Columns ``time_s`` [s], ``pressure_psi`` [psi gauge] and ``duty_in_pct`` or
            ``duty_out_pct`` [%]; optional ``segment`` (one step each).
        source : str
            Name of the data in error messages.

        Returns
        -------
        ValveDelayModel
            self, fitted.
        """
        frame, source = as_frame(frame, source=source)
        missing = [c for c in self.required_columns() if c not in frame.columns]
        if missing:
            raise IdentificationError(f"{source}: missing column(s) {', '.join(missing)}; a step "
                                      "test log needs time_s, pressure_psi and the valve's duty")
        seg = frame["segment"].to_numpy() if "segment" in frame.columns else np.zeros(len(frame))
        rows = []
        for s in pd.unique(seg):
            part = frame[seg == s]
            t = part["time_s"].to_numpy(float)
            p = part["pressure_psi"].to_numpy(float)
            d = part[f"duty_{self.valve}_pct"].to_numpy(float)
            ok = np.isfinite(t) & np.isfinite(p) & np.isfinite(d)
            rows.append(self._one(t[ok], p[ok], d[ok], f"{source} segment {s}"))
        arr = np.array(rows)
        self.dead_times_s_, self.crossings_s_ = arr[:, 0], arr[:, 1]
        self.opening_times_s_ = arr[:, 3]
        std = float(arr[:, 0].std(ddof=1)) if len(rows) > 1 else math.nan
        self._model = ValveDelay(self.valve, float(np.median(arr[:, 0])), float(np.median(arr[:, 1])),
                                 std, float(np.median(arr[:, 2])), len(rows),
                                 float(np.median(arr[:, 3])))
        self.opening_time_s_ = self._model.opening_time_s
        self.dead_time_s_ = self._model.dead_time_s
        self.crossing_s_ = self._model.crossing_s
        self.dead_time_std_s_ = std
        self.band_psi_ = self._model.band_psi
        self.n_steps_ = len(rows)
        return self

    @property
    def model_(self) -> ValveDelay:
        """The fitted value (what the pressure controller's tuning consumes)."""
        if "_model" not in vars(self):
            raise NotFittedError("this ValveDelayModel is not fitted yet; call fit first")
        return self._model


__all__ = ["ValveDelayModel"]
