"""Closed-loop bandwidth from a frequency sweep: frequency response and the eq. 8 fit.

Frequency response estimation from ``pressure_des_psi`` (input) and ``pressure_psi``
(output):

* **stepped sine**: segments of constant frequency are found from the reference itself
  (its zero crossings; at least three periods that agree within 1 % form one segment). In
  each segment, after discarding the first third as the transient, both signals are fitted
  by least squares with ``A sin + B cos + C`` at the segment's frequency (refined to the
  reference's own peak), which removes offsets; the ratio of the complex amplitudes is the
  response, and the share of the output's variance the sinusoid explains is reported as
  the coherence.
* **chirp** (no constant-frequency segments): Welch cross-spectral estimate
  ``H = P_ur / P_rr`` with the magnitude-squared coherence, on 50 % overlapping segments;
  bins with coherence below 0.8 are dropped.

Eq. 8, ``G(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)``, is fitted to the gain in dB by
nonlinear least squares (``scipy.optimize.least_squares``), as the paper fits the magnitude
plot (Fig. 8): PWM sample-and-hold adds dead time whose phase a second-order model cannot
carry. The bandwidth is the -3 dB frequency of the fitted transfer function by
``control.bandwidth``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, get_args

import control
import numpy as np
from scipy import optimize

from ..errors import IdentificationError, NotFittedError, ParameterError
from ..models.second_order import ResponsePoint, SecondOrderModel, gain_db, second_order
from .base import Estimator
from .response import chirp_response, find_segments, stepped_sine_response

__all__ = ["MIN_FREQUENCIES", "ResponsePoint", "SecondOrderFit", "SecondOrderModel", "SweepMethod",
           "chirp_response", "find_segments", "second_order", "stepped_sine_response"]

MIN_FREQUENCIES = 3
"""Fewest response points eq. 8 is fitted to."""

SweepMethod = Literal["auto", "stepped", "chirp"]
"""How the response is estimated: from constant-frequency segments, by Welch, or either."""


def _check_method(method: str) -> None:
    if method not in get_args(SweepMethod):
        raise IdentificationError(f"method={method!r}: expected one of {list(get_args(SweepMethod))}")


class SecondOrderFit(Estimator):
    """Estimator of eq. 8 from a closed-loop sweep: ``fit(t, ref, out)`` returns self; then
    ``model_`` (a :class:`~pneuhaptic.models.second_order.SecondOrderModel`), ``predict``,
    ``score``.

    Parameters
    ----------
    method : {"auto", "stepped", "chirp"}
        How the response is estimated (see the module doc); "auto" uses the stepped sine
        when the reference has at least ``MIN_FREQUENCIES`` constant-frequency segments.
    min_coherence : float
        Chirp bins below this coherence are dropped [-].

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
    points_ : tuple of ResponsePoint
        Measured response points.
    method_ : str
        ``"stepped-sine"``, ``"chirp"`` or ``"points"`` (:meth:`fit_points`).
    rmse_db_ : float
        RMS gain error at the points [dB].
    """

    def __init__(self, method: SweepMethod = "auto", *, min_coherence: float = 0.8) -> None:
        _check_method(method)
        self.method = method
        self.min_coherence = min_coherence

    def __repr__(self) -> str:
        state = repr(self.model_) if hasattr(self, "_model") else "not fitted"
        return f"SecondOrderFit(method={self.method!r}, min_coherence={self.min_coherence:g}): {state}"

    def fit_points(self, points: list[ResponsePoint]) -> SecondOrderFit:
        """Fit eq. 8 to measured response points (``method_`` is ``"points"``).

        Parameters
        ----------
        points : list of ResponsePoint
            At least ``MIN_FREQUENCIES`` measured points.

        Returns
        -------
        SecondOrderFit
            self, fitted.
        """
        return self._fit_points(points, "points", "points")

    def _fit_points(self, points: list[ResponsePoint], method: str, source: str) -> SecondOrderFit:
        if len(points) < MIN_FREQUENCIES:
            raise IdentificationError(
                f"{source}: the sweep has {len(points)} usable frequencies; at least {MIN_FREQUENCIES} "
                "are needed to fit eq. 8. Record more frequencies, up to where the gain falls "
                "below -10 dB")
        f = np.array([p.freq_hz for p in points])
        g = np.array([p.gain_db for p in points])
        w = 2 * np.pi * f
        # start: wn where the gain first falls to -3 dB, zeta 0.7
        below = np.flatnonzero(g < -3.0)
        wn0 = w[below[0]] if below.size else w[-1]

        def resid(x: np.ndarray) -> np.ndarray:
            return gain_db(x[0], x[1], w) - g

        if not np.all(np.isfinite(g)):
            raise IdentificationError(f"{source}: the measured gain is not finite (no output motion?)")
        wn0 = float(min(max(wn0, 0.2), 9e3))
        res = optimize.least_squares(resid, x0=[0.7, wn0], bounds=([0.05, 0.1], [10.0, 1e4]))
        zeta, wn = float(res.x[0]), float(res.x[1])
        try:
            self._model = SecondOrderModel(
                zeta, wn, float(control.bandwidth(second_order(zeta, wn)) / (2 * np.pi)),
                tuple(points), method, float(np.sqrt(np.mean(res.fun**2))))
        except ParameterError as exc:
            raise IdentificationError(f"{source}: the fitted eq. 8 is not usable ({exc})") from None
        return self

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
        if method == "stepped" or (method == "auto" and len(segments) >= MIN_FREQUENCIES):
            return self._fit_points(stepped_sine_response(t, ref, out, segments), "stepped-sine", source)
        return self._fit_points(chirp_response(t, ref, out, min_coherence=self.min_coherence), "chirp",
                                source)

    @property
    def model_(self) -> SecondOrderModel:
        """The fitted value (:class:`SecondOrderModel`)."""
        if not hasattr(self, "_model"):
            raise NotFittedError("this SecondOrderFit is not fitted yet; call fit first")
        return self._model

    @property
    def zeta_(self) -> float:
        """Damping ratio [-]."""
        return self.model_.zeta

    @property
    def wn_rad_s_(self) -> float:
        """Natural frequency [rad/s]."""
        return self.model_.wn_rad_s

    @property
    def bandwidth_hz_(self) -> float:
        """-3 dB frequency of the fit [Hz]."""
        return self.model_.bandwidth_hz

    @property
    def points_(self) -> tuple[ResponsePoint, ...]:
        """Measured response points the fit used."""
        return self.model_.points

    @property
    def method_(self) -> str:
        """How the points were estimated (``"stepped-sine"``, ``"chirp"``, ``"points"``)."""
        return self.model_.method

    @property
    def rmse_db_(self) -> float:
        """RMS gain error of the fit at the measured points [dB]."""
        return self.model_.rmse_db

    def transfer_function(self) -> control.TransferFunction:
        """The fitted eq. 8 as a python-control transfer function."""
        return self.model_.transfer_function()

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

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify bandwidth --json`` object."""
        return self.model_.to_json_dict()

    def save(self, path: str | Path) -> None:
        """Write the fit as JSON (:meth:`load` reads it back).

        Parameters
        ----------
        path : str or Path
            File to write.
        """
        self.model_.save(path)

    @classmethod
    def load(cls, path: str | Path) -> SecondOrderModel:
        """Read a fit written by :meth:`save` (the fitted value, :class:`SecondOrderModel`).

        Parameters
        ----------
        path : str or Path
            Model JSON file.

        Returns
        -------
        SecondOrderModel
        """
        return SecondOrderModel.load(path)
