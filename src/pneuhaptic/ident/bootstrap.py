"""Uncertainty by resampling the experiment: a block bootstrap.

Bench samples at 1 kHz are serially correlated, so intervals from the residuals of one
fit (OLS covariance) are far too narrow. Instead the experiment's own repetition units are
resampled with replacement: compression cycles / pressure levels (force), duty steps /
levels (flow), frequencies (eq. 8). Each resample is refitted and the 2.5th and 97.5th
percentiles of the refitted values form the 95 % interval (percentile bootstrap). Blocks
are assumed independent of one another; the correlation within a block is kept intact.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["DEFAULT_RESAMPLES", "block_labels", "bootstrap", "bootstrap_counts", "percentile_intervals"]

DEFAULT_RESAMPLES = 200
"""Bootstrap resamples used by the estimators unless told otherwise."""


def block_labels(groups: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Unique block labels and the sample indices of each block.

    Parameters
    ----------
    groups : ndarray, shape (n,)
        Block label of every sample.

    Returns
    -------
    labels : ndarray, shape (k,)
        The unique labels.
    members : list of ndarray
        Indices of the samples in each block, in the order of ``labels``.
    """
    labels, inverse = np.unique(np.asarray(groups), return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    splits = np.cumsum(np.bincount(inverse, minlength=labels.size))[:-1]
    return labels, np.split(order, splits)


def bootstrap_counts(n_blocks: int, *, n_resamples: int = DEFAULT_RESAMPLES, seed: int = 0,
                     strata: Sequence[int] | None = None) -> np.ndarray:
    """How often each block is drawn in each resample (for refits that batch them).

    Parameters
    ----------
    n_blocks : int
        Number of blocks (>= 2).
    n_resamples : int
        Resamples drawn.
    seed : int
        Seed of the resampling.
    strata : sequence of int, optional
        Stratum of each block; blocks are then drawn within their stratum.

    Returns
    -------
    ndarray, shape (n_resamples, n_blocks)
        Counts; each row sums to ``n_blocks``.
    """
    if n_blocks < 2:
        raise ValueError(f"bootstrap needs at least 2 blocks, got {n_blocks}")
    rng = np.random.default_rng(seed)
    groups = ([np.arange(n_blocks)] if strata is None else
              [np.flatnonzero(np.asarray(strata) == s) for s in np.unique(strata)])
    counts = np.zeros((n_resamples, n_blocks))
    for i in range(n_resamples):
        for g in groups:
            counts[i, g] += np.bincount(rng.integers(0, g.size, size=g.size), minlength=g.size)
    return counts


def bootstrap(n_blocks: int, refit: Callable[[np.ndarray], np.ndarray | None], *,
              n_resamples: int = DEFAULT_RESAMPLES, seed: int = 0,
              strata: Sequence[int] | None = None) -> np.ndarray:
    """Refit on resamples of the blocks; returns the refitted values.

    Parameters
    ----------
    n_blocks : int
        Number of blocks (>= 2).
    refit : callable
        ``refit(counts)`` with ``counts`` of shape (n_blocks,), how often each block is
        drawn, returns the refitted values (shape (p,)) or None when the resample cannot
        be fitted (it is skipped).
    n_resamples : int
        Resamples drawn.
    seed : int
        Seed of the resampling (the intervals are reproducible).
    strata : sequence of int, optional
        Stratum of each block; blocks are then drawn within their stratum (for instance
        the cycles of one pressure level), keeping the design of the experiment.

    Returns
    -------
    ndarray, shape (r, p)
        The refitted values of the ``r <= n_resamples`` usable resamples.
    """
    out = []
    for counts in bootstrap_counts(n_blocks, n_resamples=n_resamples, seed=seed, strata=strata):
        v = refit(counts)
        if v is not None and np.all(np.isfinite(v)):
            out.append(np.asarray(v, float))
    if not out:
        return np.empty((0, 0))
    return np.vstack(out)


def percentile_intervals(names: Sequence[str], samples: np.ndarray, *, level: float = 0.95,
                         inflation: float = 1.0, center: np.ndarray | None = None,
                         positive: Sequence[bool] | None = None) -> dict[str, tuple[float, float]]:
    """Percentile intervals of bootstrap samples, by name.

    Parameters
    ----------
    names : sequence of str, length p
        Names of the columns of ``samples``.
    samples : ndarray, shape (r, p)
        Refitted values (:func:`bootstrap`).
    level : float
        Coverage of the interval (0.95 for 95 %) [-].
    inflation : float
        Widening of the interval about ``center`` (``sqrt(k / (k - 1))`` corrects the
        percentile bootstrap's small-sample narrowness for ``k`` blocks) [-].
    center : ndarray, shape (p,), optional
        The full-data fit; the interval is widened about it (default: the median).
    positive : sequence of bool, length p, optional
        Columns that are positive by nature (a damping, a frequency): widened on a log
        scale, so the interval stays above 0.

    Returns
    -------
    dict of str to (float, float)
        Empty when there are fewer than 20 usable resamples.
    """
    s = np.asarray(samples, float)
    if s.ndim != 2 or s.shape[0] < 20:
        return {}
    a = (1.0 - level) / 2.0
    lo, hi = np.percentile(s, [100 * a, 100 * (1 - a)], axis=0)
    c = np.median(s, axis=0) if center is None else np.asarray(center, float)
    pos = np.zeros(len(names), bool) if positive is None else np.asarray(positive, bool)
    pos &= (c > 0) & (lo > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(pos, c * (np.abs(lo) / np.abs(c)) ** inflation, c - inflation * (c - lo))
        hi = np.where(pos, c * (np.abs(hi) / np.abs(c)) ** inflation, c + inflation * (hi - c))
    return {n: (float(min(lo_, hi_)), float(max(lo_, hi_)))
            for n, lo_, hi_ in zip(names, lo, hi, strict=True)}
