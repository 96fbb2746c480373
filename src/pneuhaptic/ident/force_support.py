"""Helpers of the force estimator (:mod:`pneuhaptic.ident.force`): the polynomial basis,
the range check against unit mistakes and the compression cycles that the bootstrap
resamples."""

from __future__ import annotations

import numpy as np
from scipy import stats

from ..errors import IdentificationError
from .bootstrap import block_labels, bootstrap_counts, percentile_intervals

__all__ = ["TERM_HINT", "basis_terms", "check_range", "contact_cycles", "force_intervals",
           "prediction_halfwidth"]

TERM_HINT = ("record compressions over the whole depth (0-20 mm) at several regulated pressures "
             "(the paper used 0-10 psi in 1 psi steps)")
"""What data pins every force term (quoted by the guards)."""


def contact_cycles(z_mm: np.ndarray, *, threshold: float = 0.1) -> np.ndarray:
    """Label of the compression cycle of every sample.

    A cycle starts where the compression rises above ``threshold`` times its largest value
    (so sensor noise about z = 0 does not split a cycle); every sample up to the next
    such start, in contact or not, belongs to it.

    Parameters
    ----------
    z_mm : ndarray, shape (n,)
        Compression [mm].
    threshold : float
        Fraction of the largest compression that marks a cycle's start [-].

    Returns
    -------
    ndarray of int, shape (n,)
        Cycle number (0, 1, ...); samples before the first cycle belong to cycle 0.
    """
    z = np.asarray(z_mm, float)
    if not z.size:
        return np.zeros(0, dtype=int)
    finite = np.where(np.isfinite(z), z, 0.0)
    deep = finite > threshold * max(float(finite.max()), 0.0)
    starts = np.r_[deep[:1], deep[1:] & ~deep[:-1]]
    return np.maximum(np.cumsum(starts) - 1, 0)


def check_range(source: str, column: str, values: np.ndarray, limit: float, unit: str) -> None:
    """Refuse magnitudes beyond ``limit`` (a unit mistake, not a bladder).

    Parameters
    ----------
    source : str
        File or data name for the message.
    column : str
        Column name for the message.
    values : ndarray
        Values to check.
    limit : float
        Largest plausible magnitude, in ``unit``.
    unit : str
        Unit text (with a hint) for the message.
    """
    if values.size and float(np.max(np.abs(values))) > limit:
        raise IdentificationError(
            f"{source}: column {column} reaches {float(np.max(np.abs(values))):.4g}; expected "
            f"magnitudes below {limit:g} {unit}")


def basis_terms(z_order: int = 3, p_order: int = 1) -> list[tuple[int, int]]:
    """Exponents (i, j) of the basis, ordered as in the paper for the defaults.

    Parameters
    ----------
    z_order : int
        Highest total degree (>= 1).
    p_order : int
        Highest power of P (>= 0).

    Returns
    -------
    list of (int, int)
    """
    if z_order < 1 or p_order < 0:
        raise IdentificationError(f"z_order={z_order}, p_order={p_order}: expected >= 1 and >= 0")
    terms = [(i, j) for d in range(1, z_order + 1) for i in range(d, 0, -1)
             for j in [d - i] if j <= p_order]
    # paper order: z, z2, zP, z3, z2P ... sort by (total degree of z first), stable
    order = {(1, 0): 0, (2, 0): 1, (1, 1): 2, (3, 0): 3, (2, 1): 4}
    return sorted(terms, key=lambda ij: (order.get(ij, 100), ij[0] + ij[1], -ij[0]))


def force_intervals(x: np.ndarray, f: np.ndarray, coef: np.ndarray, resid: np.ndarray, blocks: np.ndarray,
                    p: np.ndarray, names: list[str], *, n_resamples: int, seed: int = 0
                    ) -> tuple[dict[str, tuple[float, float]], str, np.ndarray, int]:
    """95 % intervals of the force coefficients: block bootstrap, or OLS with few blocks.

    Parameters
    ----------
    x : ndarray, shape (n, p)
        Design matrix of the samples in contact.
    f : ndarray, shape (n,)
        Force [N].
    coef : ndarray, shape (p,)
        The full fit.
    resid : ndarray, shape (n,)
        Its residuals [N].
    blocks : ndarray, shape (n,)
        Compression cycle of each sample.
    p : ndarray, shape (n,)
        Pressure [psi] (the level of each cycle).
    names : list of str
        Term names.
    n_resamples : int
        Resamples (0: OLS).
    seed : int
        Seed of the resampling.

    Returns
    -------
    ci95 : dict of str to (float, float)
    method : str
        ``"block-bootstrap"`` or ``"ols"``.
    samples : ndarray, shape (r, p)
        Coefficient replicas (empty for OLS).
    n_blocks : int
        Cycles found.
    """
    labels, members = block_labels(blocks)
    k = labels.size
    if n_resamples > 0 and k >= 4:
        xtx = np.stack([x[m].T @ x[m] for m in members])
        xtf = np.stack([x[m].T @ f[m] for m in members])
        level = np.array([np.round(np.median(p[m]) * 2) / 2 for m in members])
        _, counts = np.unique(level, return_counts=True)
        # within-level resampling only with enough cycles per level (2 of 2 would halve
        # the variance); otherwise across all cycles
        strata = list(np.unique(level, return_inverse=True)[1]) if counts.min() >= 5 else None
        m_min = int(counts.min()) if strata is not None else k

        draws = bootstrap_counts(k, n_resamples=n_resamples, seed=seed, strata=strata)
        a = np.einsum("bk,kij->bij", draws, xtx)  # every resample's normal equations at once
        ok = np.linalg.cond(a) < 1e12
        samples = np.linalg.solve(a[ok], (draws[ok] @ xtf)[..., None])[..., 0]
        ci = percentile_intervals(names, samples, center=coef,
                                  inflation=float(np.sqrt(m_min / (m_min - 1))))
        if ci:
            return ci, "block-bootstrap", samples, k
    dof = max(1, f.size - len(names))
    cov = float(resid @ resid) / dof * np.linalg.pinv(x.T @ x)
    half = stats.t.ppf(0.975, dof) * np.sqrt(np.diag(cov))
    return ({n: (float(c - h), float(c + h)) for n, c, h in zip(names, coef, half, strict=True)},
            "ols", np.empty((0, len(names))), k)

def prediction_halfwidth(x: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """Half-width of the 95 % bootstrap interval of the fitted force at each row of ``x``.

    Parameters
    ----------
    x : ndarray, shape (n, p)
        Design matrix.
    samples : ndarray, shape (r, p)
        Coefficient replicas (zeros are returned with fewer than 20).

    Returns
    -------
    ndarray, shape (n,)
        [N].
    """
    if samples.shape[0] < 20:
        return np.zeros(x.shape[0])
    pred = x @ samples.T
    lo, hi = np.percentile(pred, [2.5, 97.5], axis=1)
    return (hi - lo) / 2
