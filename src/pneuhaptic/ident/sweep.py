"""Closed-loop bandwidth from a frequency sweep: frequency response and the eq. 8 fit.

Frequency response estimation from ``pressure_des_psi`` (input) and ``pressure_psi``
(output), see :mod:`pneuhaptic.ident.response`:

* **stepped sine**: constant-frequency segments found from the reference itself, each
  fitted with ``A sin + B cos + C`` after its first third; the share of the output's
  variance the sinusoid explains is the coherence.
* **chirp**: the ratio of the whole record's transforms averaged into log-spaced bands,
  with the coherence of each band. The estimate is made twice: the second pass divides
  the bins by the first fit before averaging (no curvature or delay bias within a band).

Only points below half the PWM frequency (``pwm_hz``; above it the sample-and-hold folds
the reference) and with coherence at or above ``min_coherence`` (0.6 by default) are
kept. Eq. 8 is then fitted (:mod:`pneuhaptic.ident.frf_fit`): by default (``"auto"``) to the complex
response with the DC gain K and the delay tau fitted, the known PWM sample-and-hold
modelled when asked (``model_hold``), and the points weighted by their coherence; or, with
``fit="magnitude"``, as the paper fits Fig. 8 (gain in dB, K = 1, no delay). The result
is a python-control transfer function ``K G(s)`` (the delay separate, or as a Pade
approximant) and the measured points as ``control.FrequencyResponseData``; the bandwidth
is ``control.bandwidth`` of the transfer function.

Uncertainty: :func:`~pneuhaptic.ident.frf_fit.response_intervals` (``ci95_``); degenerate
fits (:func:`~pneuhaptic.ident.frf_fit.response_guards`) are refused unless allowed.
"""

from __future__ import annotations

import warnings
from typing import Any

import control
import numpy as np

from ..errors import IdentificationError, NotFittedError, ParameterError, PneuhapticWarning
from ..models.second_order import ResponsePoint, SecondOrderModel, second_order
from .base import Estimator, fitted_value
from .bootstrap import DEFAULT_RESAMPLES
from .frf_fit import (
    DELAY_ON_ZERO,
    LEAD_DELAY_S,
    FitKind,
    check_kind,
    delay_on_zero,
    fit_response,
    model_response,
    response_guards,
    response_intervals,
)
from .guards import resolve
from .response import (
    CHIRP_MIN_COHERENCE,
    MIN_FREQUENCIES,
    SweepMethod,
    chirp_response,
    find_segments,
    is_stepped,
    point_response,
    stepped_sine_response,
    to_frd,
)
from .response import check_method as _check_method

__all__ = ["MIN_FREQUENCIES", "ResponsePoint", "SecondOrderFit", "SecondOrderModel", "SweepMethod",
           "chirp_response", "find_segments", "second_order", "stepped_sine_response"]

class SecondOrderFit(Estimator[SecondOrderModel]):
    """Estimator of eq. 8 from a closed-loop sweep: ``fit(t, ref, out)`` returns self; then
    ``model_`` (a :class:`~pneuhaptic.models.second_order.SecondOrderModel`), ``predict``,
    ``score``.

    Parameters
    ----------
    method : {"auto", "stepped", "chirp"}
        How the response is estimated (see the module doc); "auto" uses the stepped sine
        when the reference has at least ``MIN_FREQUENCIES`` constant-frequency segments.
    min_coherence : float
        Points (chirp bands, stepped-sine segments) below this coherence are dropped [-].
    fit : {"auto", "complex", "magnitude"}
        "complex": the complex fit with gain and delay; "magnitude": the paper's dB fit;
        "auto" (default): the complex fit unless its only fault is a negative delay (a phase
        lead, as a closed-loop zero gives, that eq. 8 cannot carry), then the magnitude fit
        with a warning.
    pwm_hz : float, optional
        PWM frequency of the loop [Hz]: points at or above ``pwm_hz / 2`` are dropped and
        (with ``model_hold``) its sample-and-hold is part of the fitted response.
    model_hold : bool
        Model the PWM sample-and-hold ``(1 - exp(-s T)) / (s T)`` in the complex fit. Right
        when the hold acts on the path from the logged reference to the output (a
        reference sampled at the PWM rate); inside a closed pressure loop it is not a
        factor of the closed-loop response (the fitted delay absorbs its lag), so the
        default is False.
    n_resamples : int
        Bootstrap resamples for ``ci95_`` (0: no intervals).
    allow_degenerate : bool
        Keep a degenerate fit with a warning (``degenerate_``) instead of refusing it.
    seed : int
        Seed of the bootstrap.

    Attributes
    ----------
    model_ : SecondOrderModel
        The fitted value.
    zeta_ : float
        Damping ratio [-].
    wn_rad_s_ : float
        Natural frequency [rad/s].
    bandwidth_hz_ : float
        -3 dB frequency of the fit [Hz].
    gain_ : float
        DC gain K [-].
    delay_s_ : float
        Delay tau [s].
    points_ : tuple of ResponsePoint
        Measured response points.
    method_ : str
        ``"stepped-sine"``, ``"chirp"`` or ``"points"`` (:meth:`fit_points`).
    rmse_db_ : float
        RMS gain error at the points [dB].
    ci95_ : dict of str to (float, float)
        95 % bootstrap intervals.
    degenerate_ : tuple of str
        Reasons the fit is degenerate (empty when it is not).
    """

    model_type = SecondOrderModel

    def __init__(self, method: SweepMethod = "auto", *, min_coherence: float = CHIRP_MIN_COHERENCE,
                 fit: FitKind = "auto", pwm_hz: float | None = None, model_hold: bool = False,
                 n_resamples: int = DEFAULT_RESAMPLES, allow_degenerate: bool = False,
                 seed: int = 0) -> None:
        _check_method(method)
        check_kind(fit)
        if pwm_hz is not None and not pwm_hz > 0:
            raise IdentificationError(f"pwm_hz={pwm_hz!r}: expected a PWM frequency > 0 Hz")
        self.method = method
        self.min_coherence = min_coherence
        self.fit_kind: FitKind = fit
        self.pwm_hz = pwm_hz
        self.model_hold = model_hold
        self.n_resamples = n_resamples
        self.allow_degenerate = allow_degenerate
        self.seed = seed

    def __repr__(self) -> str:
        state = repr(self.model_) if hasattr(self, "_model") else "not fitted"
        return (f"SecondOrderFit(method={self.method!r}, min_coherence={self.min_coherence:g}, "
                f"fit={self.fit_kind!r}, pwm_hz={self.pwm_hz}): {state}")

    @property
    def _hold(self) -> float | None:
        return self.pwm_hz if (self.model_hold and self.fit_kind != "magnitude") else None

    def fit_points(self, points: list[ResponsePoint], *, source: str = "points") -> SecondOrderFit:
        """Fit eq. 8 to measured response points (``method_`` is ``"points"``).

        Parameters
        ----------
        points : list of ResponsePoint
            At least ``MIN_FREQUENCIES`` measured points.
        source : str
            Name of the data in error messages.

        Returns
        -------
        SecondOrderFit
            self, fitted.
        """
        return self._fit_points(points, "points", source)

    def _select(self, points: list[ResponsePoint]) -> list[ResponsePoint]:
        top = np.inf if self.pwm_hz is None else self.pwm_hz / 2
        return [p for p in points if p.freq_hz < top and p.coherence >= self.min_coherence
                and np.isfinite(p.gain_db)]

    def _fit_points(self, points: list[ResponsePoint], method: str, source: str,
                    start: tuple[float, float, float, float] | None = None) -> SecondOrderFit:
        points = self._select(points)
        if len(points) < MIN_FREQUENCIES:
            raise IdentificationError(
                f"{source}: the sweep has {len(points)} usable frequencies (below "
                f"{'pwm_hz/2' if self.pwm_hz else 'Nyquist'}, coherence >= {self.min_coherence:g}); "
                f"at least {MIN_FREQUENCIES} are needed to fit eq. 8. Record more frequencies, up to "
                "where the gain falls below -10 dB")
        f, h, coh = point_response(points)
        if not np.all(np.isfinite(h)) or np.any(h == 0):
            raise IdentificationError(f"{source}: the measured gain is not finite (no output motion?)")
        kind: FitKind = "complex" if self.fit_kind == "auto" else self.fit_kind
        r = fit_response(f, h, coh, kind=kind, hold_hz=self._hold, start=start)
        reasons = response_guards(r, f)
        leads = delay_on_zero(r) and fit_response(
            f, h, coh, kind=kind, hold_hz=self._hold, start=start,
            delay_min_s=-0.05).delay_s < LEAD_DELAY_S
        if self.fit_kind == "auto" and (leads or reasons) and all(
                x.startswith("delay_s") for x in reasons):
            mag = fit_response(f, h, coh, kind="magnitude")
            if not response_guards(mag, f):
                warnings.warn(f"{source}: the phase leads eq. 8 (delay {1e3 * r.delay_s:.3g} ms); fitted "
                              "the gain in dB as the paper does", PneuhapticWarning, stacklevel=3)
                kind, r, reasons = "magnitude", mag, []
        degenerate = resolve(reasons, source=source, what="eq. 8 fit",
                             allow_degenerate=self.allow_degenerate, stacklevel=4)
        if kind == "complex" and leads:  # on the bound because the phase leads
            warnings.warn(f"{source}: {DELAY_ON_ZERO}", PneuhapticWarning, stacklevel=3)
        ci = response_intervals(f, r, kind=kind, n_resamples=self.n_resamples, seed=self.seed)
        try:
            bw = float(control.bandwidth(second_order(r.zeta, r.wn_rad_s)) / (2 * np.pi))
            self._model = SecondOrderModel(
                r.zeta, r.wn_rad_s, bw, tuple(points), method, r.rmse_db, gain=r.gain,
                delay_s=r.delay_s, fit=kind, hold_hz=float(self._hold or 0.0) if kind == "complex" else 0.0,
                ci95=ci,
                degenerate=degenerate)
        except ParameterError as exc:
            raise IdentificationError(f"{source}: the fitted eq. 8 is not usable ({exc})") from None
        return self

    fit_columns = ("time_s", "pressure_des_psi", "pressure_psi")

    def fit(self, t: Any, ref: Any, out: Any, *, method: SweepMethod | None = None,
            source: str = "sweep") -> SecondOrderFit:
        """Estimate the response from time series and fit eq. 8.

        Parameters
        ----------
        t : array_like, shape (n,)
            Time [s].
        ref, out : array_like, shape (n,)
            Desired and measured pressure (any one unit).
        method : {"auto", "stepped", "chirp"}, optional
            Overrides the constructor's ``method`` for this fit.
        source : str
            Name of the data in error messages.

        Returns
        -------
        SecondOrderFit
            self, fitted.
        """
        method = self.method if method is None else method
        _check_method(method)
        t = np.asarray(t, float)
        ref = np.asarray(ref, float)
        out = np.asarray(out, float)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(ref)) and np.all(np.isfinite(out))):
            raise IdentificationError(f"{source}: time, reference and output must be finite")
        if t.size < 100 or np.ptp(ref) <= 0:
            raise IdentificationError(
                f"{source}: {t.size} samples with a reference spanning {np.ptp(ref) if t.size else 0:.3g}; "
                "record a sinusoidal pressure reference over several cycles per frequency")
        segments = find_segments(t, ref) if method in ("auto", "stepped") else []
        if method == "stepped" or (method == "auto" and is_stepped(segments)):
            return self._fit_points(stepped_sine_response(t, ref, out, segments), "stepped-sine", source)
        top = None if self.pwm_hz is None else self.pwm_hz / 2
        first = chirp_response(t, ref, out, min_coherence=0.0, max_freq_hz=top)
        sel = self._select(first)
        start = None
        if len(sel) >= MIN_FREQUENCIES:  # second pass: bins divided by the first fit
            f, h, coh = point_response(sel)
            r = fit_response(f, h, coh, kind="magnitude" if self.fit_kind == "magnitude" else "complex",
                             hold_hz=self._hold)
            hold, start = self._hold, (r.gain, r.zeta, r.wn_rad_s, r.delay_s)

            def prior(ff: np.ndarray) -> np.ndarray:
                return model_response(ff, r.gain, r.zeta, r.wn_rad_s, r.delay_s, hold)
            first = chirp_response(t, ref, out, min_coherence=0.0, max_freq_hz=top, model=prior)
        return self._fit_points(first, "chirp", source, start=start)

    def frd(self) -> control.FrequencyResponseData:
        """The measured points as a python-control ``FrequencyResponseData``."""
        return to_frd(self.points_)

    @property
    def model_(self) -> SecondOrderModel:
        """The fitted value (:class:`SecondOrderModel`)."""
        if not hasattr(self, "_model"):
            raise NotFittedError("this SecondOrderFit is not fitted yet; call fit first")
        return self._model

    zeta_ = fitted_value("zeta", "Damping ratio [-].")
    wn_rad_s_ = fitted_value("wn_rad_s", "Natural frequency [rad/s].")
    bandwidth_hz_ = fitted_value("bandwidth_hz", "-3 dB frequency of the fit [Hz].")
    gain_ = fitted_value("gain", "DC gain K [-].")
    delay_s_ = fitted_value("delay_s", "Delay tau [s].")
    ci95_ = fitted_value("ci95", "95 % bootstrap intervals (zeta, wn_rad_s, bandwidth_hz; gain, "
                                "delay_s).")
    degenerate_ = fitted_value("degenerate", "Why the fit is degenerate (empty when it is not).")
    points_ = fitted_value("points", "Measured response points the fit used.")
    rmse_db_ = fitted_value("rmse_db", "RMS gain error of the fit at the measured points [dB].")

    @property
    def method_(self) -> str:
        """How the points were estimated (``"stepped-sine"``, ``"chirp"``, ``"points"``)."""
        return self.model_.method

    def transfer_function(self, pade_order: int | None = None) -> control.TransferFunction:
        """The fitted ``K G(s)`` (delay as a Pade approximant with ``pade_order``).

        Parameters
        ----------
        pade_order : int, optional
            Order of the delay's Pade approximant; default: the delay is left out.

        Returns
        -------
        control.TransferFunction
        """
        return self.model_.transfer_function(pade_order)

    def predict(self, freq_hz: Any) -> np.ndarray:
        """Gain of the fit [dB] at ``freq_hz``.

        Parameters
        ----------
        freq_hz : array_like
            Frequencies [Hz].

        Returns
        -------
        ndarray
        """
        return self.model_.predict(freq_hz)

    def score(self, points: list[ResponsePoint] | None = None) -> float:
        """RMS gain error of the fit [dB] at response points.

        Parameters
        ----------
        points : list of ResponsePoint, optional
            Measured points (for instance from another sweep); default the fitted ones.

        Returns
        -------
        float
        """
        m = self.model_
        if points is None:
            return m.rmse_db
        f = np.array([p.freq_hz for p in points], float)
        g = np.array([p.gain_db for p in points], float)
        return float(np.sqrt(np.mean((m.predict(f) - g) ** 2)))
