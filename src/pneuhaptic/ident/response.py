"""Frequency response estimation from a sweep's reference and output (see
:mod:`pneuhaptic.ident.sweep` for the methods): stepped-sine segments and their sine fits,
and the Welch estimate of a chirp."""

from __future__ import annotations

import numpy as np
from scipy import optimize, signal

from ..models.second_order import ResponsePoint

__all__ = ["chirp_response", "find_segments", "stepped_sine_response"]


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


def chirp_response(t: np.ndarray, ref: np.ndarray, out: np.ndarray, *,
                   min_coherence: float = 0.8) -> list[ResponsePoint]:
    """Welch estimate of the response of a broadband (chirp) test.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s], uniformly sampled.
    ref, out : ndarray, shape (n,)
        Reference and output (one unit for both).
    min_coherence : float
        Bins with a lower magnitude-squared coherence are dropped [-].

    Returns
    -------
    list of ResponsePoint
        One per kept frequency bin.
    """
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
