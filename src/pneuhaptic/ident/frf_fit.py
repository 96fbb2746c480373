"""Fitting eq. 8 to a measured frequency response.

Long module: the two fits, their guards (with the delay's physical bound) and their
bootstrap intervals share one fit's parameters, bounds and Jacobian.

Two fits (``kind``):

* ``"complex"`` (default): the complex response
  ``H(s) = K wn^2 exp(-s tau) / (s^2 + 2 zeta wn s + wn^2) * Z(s)`` with the DC gain ``K``
  and the delay ``tau`` fitted. ``Z(s) = (1 - exp(-s T)) / (s T)`` is the known PWM
  sample-and-hold of period ``T = 1 / hold_hz`` when one is given (its magnitude droop
  and half-period delay are then not attributed to zeta, wn or tau), else 1. The residual
  of each point is the relative complex error ``H_model / H - 1`` weighted by
  ``sqrt(gamma^2 / (1 - gamma^2))`` of its coherence ``gamma^2`` (the inverse of the
  estimate's relative standard error), so a low-coherence point counts less.
* ``"magnitude"``: the paper's fit of the gain in dB with the DC gain fixed at 1 and no
  delay (Fig. 8).

Both use ``scipy.optimize.least_squares`` within bounds (:data:`BOUNDS`), started from
the best points of a coarse grid. The bandwidth of eq. 8 (relative to its DC gain) does
not depend on ``K`` or ``tau``: :func:`bandwidth_rad_s` is its closed form, which agrees
with ``control.bandwidth``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from scipy import optimize

from ..errors import IdentificationError
from ..models.second_order import gain_db
from .bootstrap import bootstrap_counts, percentile_intervals
from .guards import at_bounds, rank_deficient

__all__ = ["BOUNDS", "DELAY_ON_ZERO", "LEAD_DELAY_S", "FitKind", "ResponseFit", "bandwidth_rad_s",
           "delay_on_zero", "fit_response", "model_response", "response_guards", "response_intervals"]

FitKind = Literal["complex", "magnitude", "auto"]
"""The eq. 8 fit: complex response with gain and delay, the paper's dB magnitude, or the
complex fit unless the phase leads (then the magnitude fit, with a warning)."""

BOUNDS: dict[str, tuple[float, float]] = {
    "gain": (0.1, 10.0), "zeta": (0.02, 10.0), "wn_rad_s": (0.1, 1e4), "delay_s": (0.0, 0.25)}
"""Bounds of the complex fit's parameters (DC gain [-], damping [-], wn [rad/s], delay [s]).
The delay of eq. 8 is a dead time: 0 is its physical lower bound (:data:`DELAY_ON_ZERO`
says what a fit on it means)."""

DELAY_ON_ZERO = (
    "the phase leads eq. 8: the fit sits on its physical bound delay_s = 0 (a dead time cannot be "
    "negative) and fits gain, zeta and wn with no delay. A PWM pressure loop whose flow maps "
    "jump from 0 to the dead band gives every error at least the valves' minimum air pulse: it "
    "tracks like a high-gain relay, with little lag at low frequency, then its gain falls "
    "steeply as the flow saturates, a phase curve no second order with a positive delay "
    "follows (measured on the zoo's fast-valves 10 Hz sweep: -6 to +3 deg at 0.5-2 Hz where "
    "the linear PI design with its 52 ms dead time lags 18-81 deg); fast valves add the least "
    "lag of their own, so their loop leads most")
"""Why an eq. 8 fit sits on ``delay_s = 0`` (a note, not a degeneracy)."""

LEAD_DELAY_S = -0.002
"""A fit on ``delay_s = 0`` counts as a leading phase (``fit="auto"`` then fits the gain
in dB) when the same fit with the delay free down to -50 ms puts it below this [s]: a
true delay of 0 sits on the bound too, and its free fit stays within noise of 0."""

HINTS: dict[str, str] = {
    "gain": "record down to a frequency well below the bandwidth (the DC gain)",
    "zeta": "record frequencies around and above the resonance, up to where the gain falls "
            "below -10 dB",
    "wn_rad_s": "record frequencies up to where the gain falls below -10 dB",
    "delay_s": "record the phase at frequencies where the delay shows (above the bandwidth, "
               "below half the PWM frequency)",
}
"""What data pins each parameter (quoted by the degenerate-fit guards)."""


def check_kind(kind: str) -> None:
    """Refuse an unknown fit kind, naming it.

    Parameters
    ----------
    kind : str
        ``"complex"`` or ``"magnitude"``.
    """
    if kind not in get_args(FitKind):
        raise IdentificationError(f"fit={kind!r}: expected one of {list(get_args(FitKind))}")


def bandwidth_rad_s(zeta: float | np.ndarray, wn_rad_s: float | np.ndarray) -> np.ndarray:
    """-3 dB frequency of eq. 8 [rad/s] (closed form of ``control.bandwidth``'s -3 dB drop).

    Parameters
    ----------
    zeta : float or ndarray
        Damping ratio [-].
    wn_rad_s : float or ndarray
        Natural frequency [rad/s].

    Returns
    -------
    ndarray
    """
    a = 1 - 2 * np.asarray(zeta, float) ** 2
    return np.asarray(wn_rad_s, float) * np.sqrt(a + np.sqrt(a**2 - 1 + 10**0.3))


def model_response(freq_hz: np.ndarray, gain: float, zeta: float, wn_rad_s: float, delay_s: float,
                   hold_hz: float | None = None) -> np.ndarray:
    """Complex response of eq. 8 with gain, delay and (optionally) the PWM hold.

    Parameters
    ----------
    freq_hz : ndarray, shape (m,)
        Frequencies [Hz].
    gain : float
        DC gain K [-].
    zeta : float
        Damping ratio [-].
    wn_rad_s : float
        Natural frequency [rad/s].
    delay_s : float
        Pure delay [s].
    hold_hz : float, optional
        Rate of a zero-order hold in the path [Hz] (None: no hold).

    Returns
    -------
    ndarray of complex, shape (m,)
    """
    s = 2j * np.pi * np.asarray(freq_hz, float)
    h = gain * wn_rad_s**2 / (s**2 + 2 * zeta * wn_rad_s * s + wn_rad_s**2) * np.exp(-s * delay_s)
    if hold_hz:
        period = 1.0 / hold_hz
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(s == 0, 1.0, (1 - np.exp(-s * period)) / (s * period))
        h = h * z
    return np.asarray(h)


@dataclass(frozen=True)
class ResponseFit:
    """Result of :func:`fit_response`.

    Attributes
    ----------
    gain : float
        DC gain K [-] (1 for the magnitude fit).
    zeta : float
        Damping ratio [-].
    wn_rad_s : float
        Natural frequency [rad/s].
    delay_s : float
        Delay [s] (0 for the magnitude fit).
    rmse_db : float
        RMS gain error at the points [dB].
    names : tuple of str
        Names of the fitted parameters (the optimiser's coordinates).
    x : ndarray, shape (p,)
        Solution in the optimiser's coordinates.
    lower, upper : ndarray, shape (p,)
        Their bounds.
    jac : ndarray, shape (q, p)
        Jacobian of the residuals at the solution (``q = 2 m`` for the complex fit: real
        parts, then imaginary parts; ``q = m`` for the magnitude fit).
    fun : ndarray, shape (q,)
        Residuals at the solution.
    """

    gain: float
    zeta: float
    wn_rad_s: float
    delay_s: float
    rmse_db: float
    names: tuple[str, ...]
    x: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    jac: np.ndarray
    fun: np.ndarray


def _weights(coh: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(coh, float), 0.05, 0.999)
    w = np.sqrt(c / (1 - c))
    return w / w.mean()


def fit_response(freq_hz: np.ndarray, response: np.ndarray, coherence: np.ndarray, *,
                 kind: FitKind = "complex", hold_hz: float | None = None,
                 start: tuple[float, float, float, float] | None = None,
                 delay_min_s: float | None = None) -> ResponseFit:
    """Fit eq. 8 to measured points (see the module doc).

    Parameters
    ----------
    freq_hz : ndarray, shape (m,)
        Frequencies [Hz] (> 0).
    response : ndarray of complex, shape (m,)
        Measured output / reference.
    coherence : ndarray, shape (m,)
        Coherence of each point, 0-1 [-].
    kind : {"complex", "magnitude"}
        The fit ("auto" is resolved by the estimator).
    hold_hz : float, optional
        Known zero-order hold in the path [Hz] (complex fit only).
    start : tuple of float, optional
        ``(gain, zeta, wn_rad_s, delay_s)`` to start from instead of the grid (for the
        bootstrap's refits).
    delay_min_s : float, optional
        Lower bound of the delay [s] (default: its physical bound 0; a negative one only
        to measure how far the phase leads, :data:`LEAD_DELAY_S`).

    Returns
    -------
    ResponseFit
    """
    check_kind(kind)
    f = np.asarray(freq_hz, float)
    h = np.asarray(response, complex)
    w = 2 * np.pi * f
    if kind == "magnitude":
        g = 20 * np.log10(np.abs(h))
        below = np.flatnonzero(g < -3.0)
        wn0 = float(min(max(w[below[0]] if below.size else w[-1], 0.2), 9e3))
        x0 = [0.7, wn0] if start is None else [start[1], start[2]]
        lo, hi = np.array([0.05, 0.1]), np.array([10.0, 1e4])
        res = optimize.least_squares(lambda x: gain_db(x[0], x[1], w) - g, x0=np.clip(x0, lo, hi),
                                     bounds=(lo, hi))
        return ResponseFit(1.0, float(res.x[0]), float(res.x[1]), 0.0,
                           float(np.sqrt(np.mean(res.fun**2))), ("zeta", "wn_rad_s"), res.x, lo, hi,
                           res.jac, res.fun)
    wt = _weights(coherence)
    names = ("gain", "zeta", "wn_rad_s", "delay_s")
    lo = np.array([np.log(BOUNDS["gain"][0]), BOUNDS["zeta"][0], np.log(BOUNDS["wn_rad_s"][0]),
                   BOUNDS["delay_s"][0] if delay_min_s is None else delay_min_s])
    hi = np.array([np.log(BOUNDS["gain"][1]), BOUNDS["zeta"][1], np.log(BOUNDS["wn_rad_s"][1]),
                   BOUNDS["delay_s"][1]])

    def resid(x: np.ndarray) -> np.ndarray:
        e = model_response(f, np.exp(x[0]), x[1], np.exp(x[2]), x[3], hold_hz) / h - 1.0
        return np.concatenate([wt * e.real, wt * e.imag])

    starts: list[np.ndarray]
    if start is not None:
        x_given = np.array([np.log(start[0]), start[1], np.log(start[2]), start[3]])
        starts = [np.clip(x_given, lo, hi)]
    else:
        starts = _grid_starts(f, h, wt, hold_hz, lo, hi)
    best = None
    for x_start in starts:
        res = optimize.least_squares(resid, x_start, bounds=(lo, hi), x_scale=[0.1, 0.1, 0.1, 0.005])
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    x = best.x
    gain, zeta, wn, tau = float(np.exp(x[0])), float(x[1]), float(np.exp(x[2])), float(x[3])
    gm = 20 * np.log10(np.abs(model_response(f, gain, zeta, wn, tau, hold_hz)))
    rmse = float(np.sqrt(np.mean((gm - 20 * np.log10(np.abs(h))) ** 2)))
    return ResponseFit(gain, zeta, wn, tau, rmse, names, x, lo, hi, best.jac, best.fun)


def _grid_starts(f: np.ndarray, h: np.ndarray, wt: np.ndarray, hold_hz: float | None,
                 lo: np.ndarray, hi: np.ndarray, n_best: int = 3) -> list[np.ndarray]:
    k0 = float(np.clip(np.abs(h[np.argmin(f)]), np.exp(lo[0]) * 1.01, np.exp(hi[0]) * 0.99))
    zeta, wn, tau = np.meshgrid(np.array([0.2, 0.4, 0.7, 1.0, 1.6, 3.0]),
                                2 * np.pi * np.geomspace(max(f.min(), 0.05), 3 * f.max(), 14),
                                np.array([0.0, 0.005, 0.01, 0.02, 0.04, 0.08]), indexing="ij")
    zeta, wn, tau = zeta.ravel()[:, None], wn.ravel()[:, None], tau.ravel()[:, None]
    s = 2j * np.pi * f[None, :]
    hm = k0 * wn**2 / (s**2 + 2 * zeta * wn * s + wn**2) * np.exp(-s * tau)
    if hold_hz:
        hm = hm * (1 - np.exp(-s / hold_hz)) / (s / hold_hz)
    cost = np.sum(wt[None, :] ** 2 * np.abs(hm / h[None, :] - 1.0) ** 2, axis=1)
    best = np.argsort(cost)[:n_best]
    return [np.clip([np.log(k0), zeta[i, 0], np.log(wn[i, 0]), tau[i, 0]], lo, hi) for i in best]


def response_guards(r: ResponseFit, freq_hz: np.ndarray) -> list[str]:
    """Why an eq. 8 fit is degenerate (see :mod:`pneuhaptic.ident.guards`).

    A parameter on its bound, a rank-deficient Jacobian, or a natural frequency beyond three
    times the highest measured frequency. The delay on its lower bound 0 is not a reason: it
    is the physical bound of a dead time, and :data:`DELAY_ON_ZERO` says why a fit sits there
    (:func:`delay_on_zero` tells).

    Parameters
    ----------
    r : ResponseFit
        The fit.
    freq_hz : ndarray, shape (m,)
        The measured frequencies [Hz].

    Returns
    -------
    list of str
        Empty when the fit is not degenerate.
    """
    reasons = [x for x in at_bounds(r.names, r.x, list(r.lower), list(r.upper), HINTS)
               if not x.startswith("delay_s sits on its lower bound")]
    live = [k for k, n in enumerate(r.names) if not (n == "delay_s" and delay_on_zero(r))]
    reasons += rank_deficient([r.names[k] for k in live], np.asarray(r.jac)[:, live], HINTS)
    if r.wn_rad_s > 3 * 2 * np.pi * float(np.max(freq_hz)):
        reasons.append(f"wn_rad_s = {r.wn_rad_s:.4g} rad/s lies beyond three times the highest "
                       f"measured frequency ({float(np.max(freq_hz)):.3g} Hz); {HINTS['wn_rad_s']}")
    return reasons


def delay_on_zero(r: ResponseFit) -> bool:
    """Whether a complex eq. 8 fit sits on its delay's physical bound 0 (:data:`DELAY_ON_ZERO`).

    Parameters
    ----------
    r : ResponseFit
        The fit.

    Returns
    -------
    bool
    """
    k = list(r.names).index("delay_s") if "delay_s" in r.names else -1
    return k >= 0 and bool(abs(r.x[k] - r.lower[k]) <= 1e-6 * (r.upper[k] - r.lower[k]))


def _values(kind: FitKind, x: np.ndarray) -> np.ndarray:
    """(zeta, wn, bandwidth [Hz], gain, delay) from the optimiser's coordinates."""
    if kind == "magnitude":
        zeta, wn, gain, tau = x[0], x[1], 1.0, 0.0
    else:
        gain, zeta, wn, tau = np.exp(x[0]), x[1], np.exp(x[2]), x[3]
    return np.array([zeta, wn, float(bandwidth_rad_s(zeta, wn)) / (2 * np.pi), gain, tau])


def response_intervals(freq_hz: np.ndarray, r: ResponseFit, *, kind: FitKind, n_resamples: int,
                       seed: int = 0) -> dict[str, tuple[float, float]]:
    """95 % intervals of an eq. 8 fit by resampling its frequencies.

    Each resample draws the measured points with replacement; its fit is the one-step
    (linearised) bootstrap of Davidson and MacKinnon: one Gauss-Newton step from the full
    fit with the full fit's Jacobian and residuals, the rows of each point counted as often
    as it is drawn. The percentile intervals are widened by ``sqrt(m / (m - p))`` for
    ``m`` points and ``p`` parameters (the HC1 small-sample correction: a fit's residuals
    are smaller than its errors), on a log scale for the positive zeta, wn, bandwidth
    and K.

    Parameters
    ----------
    freq_hz : ndarray, shape (m,)
        Frequencies [Hz] of the points fitted.
    r : ResponseFit
        The fit on all points.
    kind : {"complex", "magnitude"}
        The fit.
    n_resamples : int
        Resamples (0: no intervals).
    seed : int
        Seed of the resampling.

    Returns
    -------
    dict of str to (float, float)
        ``zeta``, ``wn_rad_s``, ``bandwidth_hz`` and (complex fit) ``gain``, ``delay_s``;
        empty without resamples.
    """
    m = np.asarray(freq_hz).size
    if n_resamples <= 0 or m < r.x.size + 2:
        return {}
    rows = np.tile(np.arange(m), r.jac.shape[0] // m)
    draws = bootstrap_counts(m, n_resamples=n_resamples, seed=seed)
    draws = draws[np.count_nonzero(draws, axis=1) >= 3]
    c = draws[:, rows]  # every resample's row weights; its normal equations at once
    a = np.einsum("bq,qi,qj->bij", c, r.jac, r.jac)
    ok = np.linalg.cond(a) < 1e12
    step = np.linalg.solve(a[ok], -np.einsum("bq,qi,q->bi", c[ok], r.jac, r.fun)[..., None])[..., 0]
    samples = np.array([_values(kind, np.clip(r.x + st, r.lower, r.upper)) for st in step])
    names = ["zeta", "wn_rad_s", "bandwidth_hz"] + (["gain", "delay_s"] if kind == "complex" else [])
    if samples.shape[0] < 20:
        return {}
    p = len(names)
    return percentile_intervals(names, samples[:, :p], center=_values(kind, r.x)[:p],
                                inflation=float(np.sqrt(m / (m - r.x.size))),
                                positive=[True, True, True, True, False][:p])
