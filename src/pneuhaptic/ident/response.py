"""Frequency response estimation from a sweep's reference and output.

* **stepped sine**: constant-frequency segments of the reference and their sine fits
  (:func:`find_segments`, :func:`stepped_sine_response`).
* **chirp** (:func:`chirp_response`): the ratio of the whole record's transforms,
  ``H = sum(Y R*) / sum(|R|^2)`` over the DFT bins of log-spaced bands (H1 estimate
  averaged in frequency rather than over time segments, so it is right for a
  non-stationary chirp whose every frequency is visited once), with the magnitude-squared
  coherence of each band ``|sum(Y R*)|^2 / (sum |R|^2 sum |Y|^2)``. When a model of the
  response is given, the bins are divided by it before averaging and the band's average is
  multiplied back by its value at the band's centre, so the curvature of the response
  (and a delay's phase slope) within a band neither biases the estimate nor lowers the
  coherence. Bands with too little reference power, fewer than ``min_bins`` bins, above
  ``max_freq_hz`` (half the PWM frequency: above it the sample-and-hold folds the
  reference) or with coherence below ``min_coherence`` are dropped.

:func:`to_frd` returns points as a python-control ``FrequencyResponseData``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal, get_args

import control
import numpy as np
from scipy import optimize

from ..errors import IdentificationError
from ..models.second_order import ResponsePoint

__all__ = ["CHIRP_MIN_COHERENCE", "MIN_FREQUENCIES", "SweepMethod", "check_method", "chirp_response",
           "find_segments", "is_stepped", "measured_bandwidth_hz", "point_response", "stepped_sine_response",
           "to_frd"]

CHIRP_MIN_COHERENCE = 0.6
"""Default coherence threshold of a chirp band [-]."""

MIN_FREQUENCIES = 3
"""Fewest response points eq. 8 is fitted to."""

SweepMethod = Literal["auto", "stepped", "chirp"]
"""How the response is estimated: from constant-frequency segments, a chirp, or either."""


def is_stepped(segments: list[tuple[int, int, float]]) -> bool:
    """Whether constant-frequency segments come from a stepped sine rather than a chirp.

    A slow chirp also holds its period within 1 % over a few cycles, but its successive
    segments follow each other in frequency; a stepped sine jumps (by 5 % or more).

    Parameters
    ----------
    segments : list of (int, int, float)
        From :func:`find_segments`.

    Returns
    -------
    bool
    """
    if len(segments) < MIN_FREQUENCIES:
        return False
    f = np.array([s[2] for s in segments])
    return bool(np.median(np.abs(np.diff(np.log(f)))) >= np.log(1.05))


def check_method(method: str) -> None:
    """Refuse an unknown sweep method, naming it.

    Parameters
    ----------
    method : str
        ``"auto"``, ``"stepped"`` or ``"chirp"``.
    """
    if method not in get_args(SweepMethod):
        raise IdentificationError(f"method={method!r}: expected one of {list(get_args(SweepMethod))}")


def _sine_fit(t: np.ndarray, y: np.ndarray, freq: float) -> tuple[complex, float]:
    w = 2 * np.pi * freq
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    fit = basis @ coef
    resid = y - fit
    var = np.var(y)
    explained = 1.0 - np.var(resid) / var if var > 0 else 0.0
    # complex amplitude of sin(w t + phi): A sin + B cos = Re{(B + jA)... } -> use A - jB
    return complex(coef[0], coef[1]), float(explained)


def find_segments(t: np.ndarray, ref: np.ndarray, *, tol: float = 0.01,
                  min_cycles: int = 3) -> list[tuple[int, int, float]]:
    """Constant-frequency segments of a stepped-sine reference.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s].
    ref : ndarray, shape (n,)
        Reference signal (any unit).
    tol : float
        Relative agreement of successive periods within one segment [-].
    min_cycles : int
        Fewest periods that form a segment.

    Returns
    -------
    list of (int, int, float)
        ``(start, stop, freq_hz)``: sample indices of the segment and its frequency [Hz].
    """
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


def _refine_frequency(t: np.ndarray, r: np.ndarray, f0: float) -> float:
    def neg_power(f: float) -> float:
        b = np.exp(-2j * np.pi * f * t)
        return -abs(np.dot(r - r.mean(), b))
    res = optimize.minimize_scalar(neg_power, bounds=(0.97 * f0, 1.03 * f0), method="bounded",
                                   options={"xatol": 1e-6 * f0})
    return float(res.x)


def stepped_sine_response(t: np.ndarray, ref: np.ndarray, out: np.ndarray,
                          segments: list[tuple[int, int, float]]) -> list[ResponsePoint]:
    """Frequency response at each segment of a stepped sine (see the module doc).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s].
    ref, out : ndarray, shape (n,)
        Reference and output (one unit for both).
    segments : list of (int, int, float)
        From :func:`find_segments`.

    Returns
    -------
    list of ResponsePoint
        One per segment.
    """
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


def _detrend(x: np.ndarray) -> np.ndarray:
    n = np.arange(x.size, dtype=float)
    a, b = np.polyfit(n, x, 1)
    return x - (a * n + b)


def chirp_response(t: np.ndarray, ref: np.ndarray, out: np.ndarray, *,
                   min_coherence: float = CHIRP_MIN_COHERENCE, max_freq_hz: float | None = None,
                   bands_per_decade: int = 12, min_bins: int = 4,
                   model: Callable[[np.ndarray], np.ndarray] | None = None) -> list[ResponsePoint]:
    """Band-averaged whole-record response of a chirp (or any broadband) test.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s], uniformly sampled.
    ref, out : ndarray, shape (n,)
        Reference and output (one unit for both).
    min_coherence : float
        Bands with a lower magnitude-squared coherence are dropped [-].
    max_freq_hz : float, optional
        Highest band edge [Hz] (half the PWM frequency for a PWM-driven loop); default
        the Nyquist frequency.
    bands_per_decade : int
        Log-spaced bands per decade of frequency.
    min_bins : int
        Fewest DFT bins in a band (narrower low bands are merged upwards).
    model : callable, optional
        ``model(freq_hz) -> complex response``: a previous fit that the bins are divided
        by before averaging (see the module doc).

    Returns
    -------
    list of ResponsePoint
        One per kept band, at the band's reference-power-weighted mean frequency; its
        ``coherence`` is the band's magnitude-squared coherence.
    """
    t = np.asarray(t, float)
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    r = _detrend(np.asarray(ref, float))
    y = _detrend(np.asarray(out, float))
    rf, yf = np.fft.rfft(r), np.fft.rfft(y)
    f = np.fft.rfftfreq(r.size, dt)
    prr = np.abs(rf) ** 2
    top = min(fs / 2, max_freq_hz if max_freq_hz is not None else fs / 2)
    live = (f > 0) & (f <= top) & (prr > 1e-6 * prr[1:].max())
    if not live.any():
        return []
    f_lo, f_hi = f[live].min(), f[live].max()
    n_edges = max(2, int(np.ceil(np.log10(f_hi / f_lo) * bands_per_decade)) + 1)
    edges = np.geomspace(f_lo, f_hi * (1 + 1e-9), n_edges)
    corr = np.ones_like(rf)
    if model is not None:
        g = np.asarray(model(f[live]), complex)
        corr[live] = np.where(np.abs(g) > 0, g, 1.0)
    points = []
    start = edges[0]
    for stop in edges[1:]:
        k = np.flatnonzero(live & (f >= start) & (f < stop))
        if k.size < min_bins and stop < edges[-1]:
            continue  # merge with the next band
        start = stop
        if k.size < min_bins:
            continue
        w = prr[k]
        yc = yf[k] / corr[k]
        syr = np.sum(yc * np.conj(rf[k]))
        srr, syy = np.sum(w), np.sum(np.abs(yc) ** 2)
        if srr <= 0 or syy <= 0:
            continue
        fc = float(np.sum(f[k] * w) / srr)
        h = syr / srr
        if model is not None:
            h = h * complex(np.asarray(model(np.array([fc])), complex)[0])
        coh = float(abs(syr) ** 2 / (srr * syy))
        if coh < min_coherence or h == 0:
            continue
        points.append(ResponsePoint(fc, float(20 * np.log10(abs(h))), float(np.degrees(np.angle(h))),
                                    min(coh, 1.0)))
    return points


def point_response(points: Sequence[ResponsePoint]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies, complex responses and coherences of response points.

    Parameters
    ----------
    points : sequence of ResponsePoint
        Measured points.

    Returns
    -------
    freq_hz : ndarray, shape (m,)
        Frequencies [Hz].
    response : ndarray of complex, shape (m,)
        ``10^(gain_db / 20) exp(j phase)``.
    coherence : ndarray, shape (m,)
        Coherence of each point [-].
    """
    f = np.array([p.freq_hz for p in points], float)
    h = np.array([10 ** (p.gain_db / 20) * np.exp(1j * np.radians(p.phase_deg)) for p in points],
                 complex)
    c = np.array([p.coherence for p in points], float)
    return f, h, c


def to_frd(points: Sequence[ResponsePoint]) -> control.FrequencyResponseData:
    """Response points as a python-control ``FrequencyResponseData`` (sorted by frequency).

    Parameters
    ----------
    points : sequence of ResponsePoint
        Measured points (at least one).

    Returns
    -------
    control.FrequencyResponseData
        Frequencies in rad/s, as python-control expects.
    """
    f, h, _ = point_response(points)
    order = np.argsort(f)
    return control.FrequencyResponseData(h[order], 2 * np.pi * f[order])


def measured_bandwidth_hz(points: Sequence[ResponsePoint], *, drop_db: float = -3.0,
                          static_gain_db: float = 0.0) -> float:
    """The closed loop's bandwidth read off measured response points, without a model.

    The bandwidth is the first frequency where the gain falls ``drop_db`` below the loop's
    static gain (0 dB for a loop with integral action, as the pressure loop), interpolated
    linearly in (log frequency, dB) between that point and the one before. The static gain
    is given rather than taken from the lowest point: a sweep's first frequency need not be
    far below the bandwidth. Eq. 8's bandwidth (:class:`~pneuhaptic.ident.sweep.SecondOrderFit`) is the same
    -3 dB frequency of the fitted model; this one needs no model, so it exists also where
    eq. 8 cannot describe the loop (an overdamped or delay-dominated loop whose fit ends on
    its bounds).

    Parameters
    ----------
    points : sequence of ResponsePoint
        Measured points (any order).
    drop_db : float
        Gain drop that defines the bandwidth [dB] (negative).
    static_gain_db : float
        The loop's gain at zero frequency [dB].

    Returns
    -------
    float
        The bandwidth [Hz]; NaN when fewer than two points, when none is below ``drop_db``
        (the bandwidth lies above the highest frequency measured), or when the lowest point
        already is (it lies below the lowest).
    """
    pts = sorted((p for p in points if np.isfinite(p.gain_db)), key=lambda p: p.freq_hz)
    if len(pts) < 2:
        return float("nan")
    f = np.array([p.freq_hz for p in pts])
    g = np.array([p.gain_db for p in pts]) - static_gain_db
    below = np.flatnonzero(g < drop_db)
    if below.size == 0 or below[0] == 0:
        return float("nan")
    k = int(below[0])
    x0, x1 = np.log(f[k - 1]), np.log(f[k])
    return float(np.exp(x0 + (drop_db - g[k - 1]) * (x1 - x0) / (g[k] - g[k - 1])))
