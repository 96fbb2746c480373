"""Helpers of the force estimator (:mod:`pneuhaptic.ident.force`): the polynomial basis,
the range check against unit mistakes and the compression cycles that the bootstrap
resamples."""

from __future__ import annotations

import numpy as np

from ..errors import IdentificationError

__all__ = ["TERM_HINT", "basis_terms", "check_range", "contact_cycles"]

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
