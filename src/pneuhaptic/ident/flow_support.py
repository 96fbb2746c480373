"""Helpers of the flow estimator (:mod:`pneuhaptic.ident.flow`): the bounded power-law
fit, its degenerate-fit guards, the bootstrap blocks and intervals."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from scipy import optimize

from ..errors import IdentificationError
from .bootstrap import bootstrap_counts, percentile_intervals
from .guards import at_bounds, rank_deficient

__all__ = ["FLOW_HINTS", "duty_band", "fit_power", "flow_blocks", "flow_guards", "flow_intervals",
           "settling_mask"]

FLOW_HINTS: dict[str, str] = {
    "log_a": "record flows over a wider range of duties",
    "b": "record duties from the valve's opening threshold up to 100 % so the curvature shows",
    "c": "record duties near the valve's opening threshold (for instance 5-30 % in steps of "
         "5 %) so the dead band is measured",
}
"""What data pins each parameter of ``DC = a L^(-b) + c`` (quoted by the guards)."""

LOWER = np.array([-np.inf, 0.05, 0.0])
"""Bounds of (ln a, b, c): a positive exponent and a dead band within 0-99 %."""
UPPER = np.array([np.inf, 3.0, 99.0])


def fit_power(duty: np.ndarray, lohm: np.ndarray, start: np.ndarray | None = None
              ) -> optimize.OptimizeResult:
    """Bounded least-squares fit of ``DC = a L^(-b) + c`` in (ln a, b, c).

    Parameters
    ----------
    duty : ndarray, shape (m,)
        Duty [%].
    lohm : ndarray, shape (m,)
        Effective resistance [Lohm].
    start : ndarray, shape (3,), optional
        Start in (ln a, b, c); default: the best of a grid over b with linear solves.

    Returns
    -------
    scipy.optimize.OptimizeResult
        ``x`` (ln a, b, c), ``jac``, ``fun``.
    """
    if start is None:
        best: tuple[float, float, float, float] | None = None
        for b in np.linspace(0.3, 1.6, 27):
            basis = np.column_stack([lohm ** (-b), np.ones_like(lohm)])
            coef, *_ = np.linalg.lstsq(basis, duty, rcond=None)
            sse = float(np.sum((basis @ coef - duty) ** 2))
            if coef[0] > 0 and (best is None or sse < best[0]):
                best = (sse, coef[0], b, coef[1])
        if best is None:
            raise IdentificationError("flow fit: the duty does not rise with flow; check the duty "
                                      "and flow columns belong to the same valve")
        _, a0, b0, c0 = best
        start = np.array([np.log(a0), min(max(b0, 0.06), 2.9), min(max(c0, 0.0), 98.0)])

    def resid(x: np.ndarray) -> np.ndarray:
        return np.exp(x[0]) * lohm ** (-x[1]) + x[2] - duty

    def jac(x: np.ndarray) -> np.ndarray:
        t = np.exp(x[0]) * lohm ** (-x[1])
        return np.column_stack([t, -t * np.log(lohm), np.ones_like(lohm)])

    return optimize.least_squares(resid, np.clip(start, LOWER + 1e-9, UPPER - 1e-9), jac=jac,
                                  bounds=(LOWER, UPPER), method="trf")


def flow_guards(res: optimize.OptimizeResult, lohm: np.ndarray, duty: np.ndarray) -> list[str]:
    """Why a flow fit is degenerate (see :mod:`pneuhaptic.ident.guards`): a parameter on
    its bound, a rank-deficient Jacobian, or predicted duties at the measured samples
    outside 0-100 % (their 2nd-98th percentiles, by more than three times the RMS residual
    and at least 3 points).

    Parameters
    ----------
    res : scipy.optimize.OptimizeResult
        From :func:`fit_power`.
    lohm, duty : ndarray, shape (m,)
        The samples fitted [Lohm], [%].

    Returns
    -------
    list of str
    """
    names = ("log_a", "b", "c")
    reasons = at_bounds(names, res.x, list(LOWER), list(UPPER), FLOW_HINTS)
    reasons = [r.replace("c sits on its lower bound 0;",
                         f"c (the dead band) sits on its lower bound 0 % (duties recorded: "
                         f"{duty.min():.0f}-{duty.max():.0f} %);") for r in reasons]
    reasons += rank_deficient(names, res.jac, FLOW_HINTS)
    pred = np.exp(res.x[0]) * lohm ** (-res.x[1]) + res.x[2]
    d_lo, d_hi = np.percentile(pred, [2, 98])
    tol = max(3.0, 3 * float(np.sqrt(np.mean(res.fun**2))))
    if d_lo < -tol or d_hi > 100 + tol:
        reasons.append(f"the fitted map gives duties of {d_lo:.3g}-{d_hi:.3g} % (2nd-98th percentiles) at "
                       f"the measured {lohm.min():.4g}-{lohm.max():.4g} Lohm, outside 0-100 % by more "
                       f"than {tol:.2g} points (three times the residual); {FLOW_HINTS['b']}")
    return reasons


def flow_blocks(frame: pd.DataFrame, duty: np.ndarray) -> np.ndarray:
    """Bootstrap block of every sample of a flow log.

    The ``segment`` column (a level or a step of the protocol) when it has at least 4
    values, else the duty steps (changes of more than 5 points) when there are at least 4,
    else ten contiguous stretches of the log.

    Parameters
    ----------
    frame : DataFrame, shape (n, ...)
        The flow log.
    duty : ndarray, shape (n,)
        The valve's duty [%].

    Returns
    -------
    ndarray, shape (n,)
    """
    if "segment" in frame.columns and frame["segment"].nunique() >= 4:
        return frame["segment"].to_numpy()
    steps = np.r_[0, np.cumsum(np.abs(np.diff(duty)) > 5.0)]
    if steps.max() >= 3:
        return steps
    return np.minimum(np.arange(duty.size) * 10 // max(duty.size, 1), 9)


def flow_intervals(duty: np.ndarray, lohm: np.ndarray, blocks: np.ndarray, x: np.ndarray, *,
                   n_resamples: int, seed: int = 0) -> tuple[dict[str, tuple[float, float]], np.ndarray]:
    """95 % block-bootstrap intervals of a, b, c and of the duty at three measured Lohm.

    Each resample draws the blocks with replacement and is refitted from the full fit
    (:func:`refit_batch`, all resamples at once, on at most ~2,000 evenly thinned samples). The
    percentile intervals are widened by ``sqrt(k / (k - 3))`` for ``k`` blocks and the
    three parameters (HC1, as for eq. 8: few blocks and a nonlinear fit) and kept
    within the fit's bounds (c in 0-99 %, b in 0.05-3).

    Parameters
    ----------
    duty, lohm : ndarray, shape (m,)
        The samples fitted [%], [Lohm].
    blocks : ndarray, shape (m,)
        Block label of each sample (:func:`flow_blocks`).
    x : ndarray, shape (3,)
        The full fit in (ln a, b, c).
    n_resamples : int
        Resamples (0: no intervals).
    seed : int
        Seed of the resampling.

    Returns
    -------
    ci95 : dict of str to (float, float)
        ``a``, ``b``, ``c`` and ``duty_pct@<L>Lohm`` for L at the 10th, 50th, 90th
        percentiles of the measured Lohm; empty without intervals.
    samples : ndarray, shape (r, 3)
        Replicas of (a, b, c).
    """
    labels, inverse = np.unique(blocks, return_inverse=True)
    k = labels.size
    if n_resamples <= 0 or k < 4:
        return {}, np.empty((0, 3))
    step = max(1, duty.size // 2000)  # the refits on at most ~2,000 samples, thinned evenly
    draws = bootstrap_counts(k, n_resamples=n_resamples, seed=seed)
    xb = refit_batch(duty[::step], lohm[::step], draws[:, inverse[::step]], x)
    samples = np.column_stack([np.exp(xb[:, 0]), xb[:, 1], xb[:, 2]])
    if samples.shape[0] < 20:
        return {}, np.empty((0, 3))
    at = np.percentile(lohm, [10, 50, 90])
    duties = samples[:, 0, None] * at[None, :] ** (-samples[:, 1, None]) + samples[:, 2, None]
    center = np.r_[np.exp(x[0]), x[1], x[2]]
    center_d = center[0] * at ** (-center[1]) + center[2]
    names = ["a", "b", "c"] + [f"duty_pct@{v:.4g}Lohm" for v in at]
    ci: dict[str, Any] = percentile_intervals(names, np.column_stack([samples, duties]),
                                              center=np.r_[center, center_d],
                                              inflation=float(np.sqrt(k / max(k - 3, 1))),
                                              positive=[True, True, False, True, True, True])
    if "c" in ci:  # within the fit's bounds: a dead band of 0-99 %, an exponent of 0.05-3
        ci["c"] = (max(ci["c"][0], LOWER[2]), min(ci["c"][1], UPPER[2]))
        ci["b"] = (max(ci["b"][0], LOWER[1]), min(ci["b"][1], UPPER[1]))
    return ci, samples


def settling_mask(frame: pd.DataFrame, duty: np.ndarray, settle_s: float) -> np.ndarray:
    """Samples closer than ``settle_s`` after a step of the duty (> 5 points).

    Parameters
    ----------
    frame : DataFrame, shape (n, ...)
        Flow log (its ``time_s``; without it nothing is excluded).
    duty : ndarray, shape (n,)
        The valve's duty [%].
    settle_s : float
        The flow meter's settling time [s].

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    if "time_s" not in frame.columns or settle_s <= 0:
        return np.zeros(duty.size, dtype=bool)
    t = frame["time_s"].to_numpy(float)
    steps = np.flatnonzero(np.abs(np.diff(duty)) > 5.0) + 1
    out = np.zeros(duty.size, dtype=bool)
    if steps.size:
        last = np.searchsorted(steps, np.arange(duty.size), side="right") - 1
        has = last >= 0
        since = np.full(duty.size, np.inf)
        since[has] = t[has] - t[steps[last[has]]]
        out = since < settle_s
    return out


def duty_band(samples: np.ndarray, lohm: Any) -> tuple[np.ndarray, np.ndarray]:
    """95 % band of the duty [%] of bootstrap replicas of (a, b, c) at ``lohm``.

    Parameters
    ----------
    samples : ndarray, shape (r, 3)
        Replicas of (a, b, c) (NaN bands with fewer than 20).
    lohm : array_like
        Effective resistance [Lohm].

    Returns
    -------
    lo, hi : ndarray
        Same shape as ``lohm``.
    """
    x = np.asarray(lohm, float)
    if samples.shape[0] < 20:
        return np.full(x.shape, np.nan), np.full(x.shape, np.nan)
    d = samples[:, 0, None] * x.ravel()[None, :] ** (-samples[:, 1, None]) + samples[:, 2, None]
    lo, hi = np.percentile(d, [2.5, 97.5], axis=0)
    return lo.reshape(x.shape), hi.reshape(x.shape)


def refit_batch(duty: np.ndarray, lohm: np.ndarray, weights: np.ndarray, x0: np.ndarray, *,
                iterations: int = 15) -> np.ndarray:
    """Weighted bounded refits of ``DC = a L^(-b) + c``, one per row of ``weights``, at once.

    Levenberg-Marquardt iterations from ``x0`` in (ln a, b, c), each resample with its own
    damping, steps kept within the bounds of :func:`fit_power` and accepted only when they
    lower that resample's weighted sum of squares.

    Parameters
    ----------
    duty, lohm : ndarray, shape (n,)
        Samples [%], [Lohm].
    weights : ndarray, shape (r, n)
        How often each sample counts in each resample.
    x0 : ndarray, shape (3,)
        Start (the full fit) in (ln a, b, c).
    iterations : int
        Iterations.

    Returns
    -------
    ndarray, shape (r, 3)
        The refitted (ln a, b, c).
    """
    r = weights.shape[0]
    x = np.tile(np.asarray(x0, float), (r, 1))
    lam = np.full(r, 1e-3)
    log_l = np.log(lohm)

    def sse(xx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.exp(xx[:, :1]) * lohm[None, :] ** (-xx[:, 1:2])
        res = t + xx[:, 2:3] - duty[None, :]
        return np.sum(weights * res**2, axis=1), t, res

    cost, t, res = sse(x)
    for _ in range(iterations):
        wt = weights * t
        wtl = wt * log_l[None, :]
        a = np.empty((r, 3, 3))
        a[:, 0, 0] = np.sum(wt * t, axis=1)
        a[:, 0, 1] = a[:, 1, 0] = -np.sum(wtl * t, axis=1)
        a[:, 0, 2] = a[:, 2, 0] = np.sum(wt, axis=1)
        a[:, 1, 1] = np.sum(wtl * t * log_l[None, :], axis=1)
        a[:, 1, 2] = a[:, 2, 1] = -np.sum(wtl, axis=1)
        a[:, 2, 2] = np.sum(weights, axis=1)
        g = np.column_stack([np.sum(wt * res, axis=1), -np.sum(wtl * res, axis=1),
                             np.sum(weights * res, axis=1)])
        damp = a + lam[:, None, None] * (np.eye(3)[None] * np.diagonal(a, axis1=1, axis2=2)[:, None, :]
                                          + 1e-12 * np.eye(3)[None])
        try:
            step = np.linalg.solve(damp, -g[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        trial = np.clip(x + step, LOWER, UPPER)
        c_new, t_new, r_new = sse(trial)
        better = c_new < cost
        x[better], cost[better] = trial[better], c_new[better]
        t[better], res[better] = t_new[better], r_new[better]
        lam = np.where(better, lam / 3, lam * 5)
    return x
