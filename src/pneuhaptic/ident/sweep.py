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

import json
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
from scipy import optimize, signal

from ..errors import IdentificationError, NotFittedError

MIN_FREQUENCIES = 3


@dataclass(frozen=True)
class ResponsePoint:
    """One measured point of the frequency response."""

    freq_hz: float
    gain_db: float
    phase_deg: float
    coherence: float


def _sine_fit(t, y, freq):
    w = 2 * np.pi * freq
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    fit = basis @ coef
    resid = y - fit
    var = np.var(y)
    explained = 1.0 - np.var(resid) / var if var > 0 else 0.0
    # complex amplitude of sin(w t + phi): A sin + B cos = Re{(B + jA)... } -> use A - jB
    return complex(coef[0], coef[1]), explained


def find_segments(t: np.ndarray, ref: np.ndarray, *, tol: float = 0.01,
                  min_cycles: int = 3) -> list[tuple[int, int, float]]:
    """Constant-frequency segments of a stepped-sine reference: (start, stop, freq_hz)."""
    x = ref - np.median(ref)
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if up.size < min_cycles + 1:
        return []
    # sub-sample crossing times
    frac = -x[up] / (x[up + 1] - x[up])
    tc = t[up] + frac * (t[up + 1] - t[up])
    periods = np.diff(tc)
    segments = []
    i = 0
    while i < periods.size:
        j = i + 1
        while j < periods.size and abs(periods[j] - periods[i]) <= tol * periods[i]:
            j += 1
        if j - i >= min_cycles:
            start, stop = up[i], up[j]
            segments.append((int(start), int(stop), float(1.0 / np.mean(periods[i:j]))))
        i = j
    return segments


def _refine_frequency(t, r, f0):
    def neg_power(f):
        b = np.exp(-2j * np.pi * f * t)
        return -abs(np.dot(r - r.mean(), b))
    res = optimize.minimize_scalar(neg_power, bounds=(0.97 * f0, 1.03 * f0), method="bounded",
                                   options={"xatol": 1e-6 * f0})
    return float(res.x)


def stepped_sine_response(t, ref, out, segments) -> list[ResponsePoint]:
    """Frequency response at each segment of a stepped sine (see module doc)."""
    points = []
    for start, stop, f0 in segments:
        n = stop - start
        a = start + n // 3
        ts, rs, ys = t[a:stop], ref[a:stop], out[a:stop]
        f = _refine_frequency(ts, rs, f0)
        cr, _ = _sine_fit(ts, rs, f)
        cy, coh = _sine_fit(ts, ys, f)
        h = cy / cr
        points.append(ResponsePoint(f, 20 * np.log10(abs(h)), float(np.degrees(np.angle(h))),
                                    float(max(0.0, coh))))
    return points


def chirp_response(t, ref, out, *, min_coherence: float = 0.8) -> list[ResponsePoint]:
    """Welch estimate of the response of a broadband (chirp) test."""
    fs = 1.0 / np.median(np.diff(t))
    nper = int(min(len(t) // 8, 4 * fs))
    nper = max(nper, 64)
    r = ref - ref.mean()
    y = out - out.mean()
    f, p_rr = signal.welch(r, fs, nperseg=nper)
    _, p_ry = signal.csd(r, y, fs, nperseg=nper)
    _, coh = signal.coherence(r, y, fs, nperseg=nper)
    h = p_ry / np.where(p_rr > 0, p_rr, np.inf)
    keep = (f > 0) & (coh >= min_coherence) & (p_rr > 1e-6 * p_rr.max())
    return [ResponsePoint(float(fi), float(20 * np.log10(abs(hi))),
                          float(np.degrees(np.angle(hi))), float(ci))
            for fi, hi, ci in zip(f[keep], h[keep], coh[keep], strict=True)]


def second_order(zeta: float, wn_rad_s: float) -> control.TransferFunction:
    """Eq. 8 as a python-control transfer function."""
    return control.tf([wn_rad_s**2], [1.0, 2 * zeta * wn_rad_s, wn_rad_s**2])


def _gain_db(zeta, wn, w):
    s = 1j * w
    return 20 * np.log10(np.abs(wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)))


class SecondOrderFit:
    """Estimator of eq. 8 from a closed-loop sweep (``fit`` / ``predict`` / ``score``).

    Fitted attributes: ``zeta_``, ``wn_rad_s_``, ``bandwidth_hz_``, ``points_``, ``method_``.
    """

    def fit_points(self, points: list[ResponsePoint]) -> SecondOrderFit:
        """Fit eq. 8 to measured response points."""
        if len(points) < MIN_FREQUENCIES:
            raise IdentificationError(
                f"the sweep has {len(points)} usable frequencies; at least {MIN_FREQUENCIES} "
                "are needed to fit eq. 8. Record more frequencies, up to where the gain falls "
                "below -10 dB")
        f = np.array([p.freq_hz for p in points])
        g = np.array([p.gain_db for p in points])
        w = 2 * np.pi * f
        # start: wn where the gain first falls to -3 dB, zeta 0.7
        below = np.flatnonzero(g < -3.0)
        wn0 = w[below[0]] if below.size else w[-1]

        def resid(x):
            return _gain_db(x[0], x[1], w) - g

        if not np.all(np.isfinite(g)):
            raise IdentificationError("sweep: the measured gain is not finite (no output motion?)")
        wn0 = float(min(max(wn0, 0.2), 9e3))
        res = optimize.least_squares(resid, x0=[0.7, wn0], bounds=([0.05, 0.1], [10.0, 1e4]))
        self.zeta_ = float(res.x[0])
        self.wn_rad_s_ = float(res.x[1])
        self.points_ = points
        self.rmse_db_ = float(np.sqrt(np.mean(res.fun**2)))
        self.bandwidth_hz_ = float(control.bandwidth(self.transfer_function()) / (2 * np.pi))
        return self

    def fit(self, t, ref, out, *, method: str = "auto") -> SecondOrderFit:
        """Estimate the response from time series and fit eq. 8.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Time [s].
        ref, out : ndarray, shape (n,)
            Desired and measured pressure (any one unit).
        method : {"auto", "stepped", "chirp"}
        """
        t = np.asarray(t, float)
        ref = np.asarray(ref, float)
        out = np.asarray(out, float)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(ref)) and np.all(np.isfinite(out))):
            raise IdentificationError("sweep: time, reference and output must be finite")
        if t.size < 100 or np.ptp(ref) <= 0:
            raise IdentificationError(
                f"sweep: {t.size} samples with a reference spanning {np.ptp(ref) if t.size else 0:.3g}; "
                "record a sinusoidal pressure reference over several cycles per frequency")
        segments = find_segments(t, ref) if method in ("auto", "stepped") else []
        if method == "stepped" or (method == "auto" and len(segments) >= MIN_FREQUENCIES):
            points = stepped_sine_response(t, ref, out, segments)
            self.method_ = "stepped-sine"
        else:
            points = chirp_response(t, ref, out)
            self.method_ = "chirp"
        return self.fit_points(points)

    def transfer_function(self) -> control.TransferFunction:
        """The fitted eq. 8."""
        self._check()
        return second_order(self.zeta_, self.wn_rad_s_)

    def predict(self, freq_hz):
        """Gain [dB] of the fit at ``freq_hz``."""
        self._check()
        return _gain_db(self.zeta_, self.wn_rad_s_, 2 * np.pi * np.asarray(freq_hz, float))

    def score(self) -> float:
        """RMS gain error of the fit at the measured points [dB]."""
        self._check()
        return self.rmse_db_

    def _check(self) -> None:
        if not hasattr(self, "zeta_"):
            raise NotFittedError("this SecondOrderFit is not fitted yet; call fit first")

    def to_json_dict(self) -> dict:
        """The ``identify bandwidth --json`` object."""
        self._check()
        return {"zeta": self.zeta_, "wn_rad_s": self.wn_rad_s_,
                "bandwidth_hz": self.bandwidth_hz_, "method": self.method_,
                "rmse_db": self.rmse_db_,
                "points": [{"freq_hz": p.freq_hz, "gain_db": p.gain_db,
                            "phase_deg": p.phase_deg, "coherence": p.coherence}
                           for p in self.points_]}

    def save(self, path: str | Path) -> None:
        """Write the fit as JSON."""
        Path(path).write_text(json.dumps(self.to_json_dict(), indent=2))
