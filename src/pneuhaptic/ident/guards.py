"""Degenerate-fit guards shared by the estimators.

A fit is *degenerate* when a parameter sits on a bound of the optimiser, when the Jacobian
of the residuals is rank-deficient at the solution (a direction of the parameters the data
do not constrain), or when its prediction leaves the physically possible range. Each
estimator collects the reasons, each naming the parameter and what data would pin it,
and hands them to :func:`resolve`: by default the fit is refused with an
:class:`~pneuhaptic.errors.IdentificationError`; with ``allow_degenerate=True`` it is kept
with a :class:`~pneuhaptic.errors.PneuhapticWarning` and the reasons are stored as the
estimator's ``degenerate_`` (and in its JSON as ``"degenerate"``).

:func:`unresolved_levels` is a hard precondition instead: it refuses data whose second
input (the force test's pressure) does not take levels the data can tell apart.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import IdentificationError, PneuhapticWarning

__all__ = ["LEVEL_RESOLUTION", "at_bounds", "rank_deficient", "resolve", "unresolved_levels"]

LEVEL_RESOLUTION = 3.0
"""How many times its ripple within a cycle the spread of a signal's cycle medians must
exceed for its levels to count as distinct [-]."""


def at_bounds(names: Sequence[str], x: np.ndarray, lower: Sequence[float], upper: Sequence[float],
              hints: Mapping[str, str], *, rtol: float = 1e-6) -> list[str]:
    """Reasons for every parameter that sits on (or within ``rtol`` of) a bound.

    Parameters
    ----------
    names : sequence of str, length p
        Parameter names, in the order of ``x``.
    x : ndarray, shape (p,)
        Solution (in the optimiser's coordinates).
    lower, upper : sequence of float, length p
        Bounds (``-inf``/``inf`` for none).
    hints : mapping of str to str
        Parameter name -> what data would pin it (quoted in the reason).
    rtol : float
        Distance to a bound counted as "on it", relative to the bound's span (or to 1
        for an unbounded side) [-].

    Returns
    -------
    list of str
        One reason per parameter on a bound (empty when none is).
    """
    out = []
    for name, v, lo, hi in zip(names, np.asarray(x, float), lower, upper, strict=True):
        span = (hi - lo) if np.isfinite(hi - lo) else 1.0
        for bound, side in ((lo, "lower"), (hi, "upper")):
            if np.isfinite(bound) and abs(v - bound) <= rtol * max(span, 1e-12):
                hint = hints.get(name, "record more data")
                out.append(f"{name} sits on its {side} bound {bound:g}; {hint}")
    return out


def rank_deficient(names: Sequence[str], jac: np.ndarray, hints: Mapping[str, str], *,
                   rcond: float = 1e-7) -> list[str]:
    """Reasons for every direction the Jacobian does not constrain.

    The columns are scaled to unit norm first (so parameters of different units compare);
    a singular value below ``rcond`` times the largest marks a deficient direction, named
    by the parameter that dominates its singular vector.

    Parameters
    ----------
    names : sequence of str, length p
        Parameter names, one per column of ``jac``.
    jac : ndarray, shape (m, p)
        Jacobian of the residuals at the solution.
    hints : mapping of str to str
        Parameter name -> what data would pin it.
    rcond : float
        Relative singular-value threshold [-].

    Returns
    -------
    list of str
    """
    j = np.asarray(jac, float)
    if j.ndim != 2 or j.shape[1] != len(names):
        raise ValueError(f"jacobian shape {j.shape} does not match {len(names)} parameters")
    norms = np.linalg.norm(j, axis=0)
    out = []
    for k in map(int, np.flatnonzero(norms == 0)):
        out.append(f"{names[k]} does not affect the fit (zero Jacobian column); "
                   f"{hints.get(names[k], 'record more data')}")
    live = norms > 0
    if live.sum() < 2:
        return out
    js = j[:, live] / norms[live]
    _, sv, vt = np.linalg.svd(js, full_matrices=False)
    live_names = [n for n, keep in zip(names, live, strict=True) if keep]
    for s, v in zip(sv, vt, strict=True):
        if s < rcond * sv[0]:
            kk = int(np.argmax(np.abs(v)))
            out.append(f"{live_names[kk]} is not identifiable from these data (rank-deficient "
                       f"Jacobian, singular value ratio {s / sv[0]:.1e}); "
                       f"{hints.get(live_names[kk], 'record more data')}")
    return out


def resolve(reasons: Sequence[str], *, source: str, what: str, allow_degenerate: bool,
            stacklevel: int = 3) -> tuple[str, ...]:
    """Refuse a degenerate fit, or warn and return its reasons.

    Parameters
    ----------
    reasons : sequence of str
        What makes the fit degenerate (empty: it is not).
    source : str
        File or data name for the message.
    what : str
        The model, for the message (``"eq. 7 flow map"``).
    allow_degenerate : bool
        Keep the fit with a warning instead of refusing it.
    stacklevel : int
        Passed to :func:`warnings.warn`.

    Returns
    -------
    tuple of str
        The reasons (the estimator's ``degenerate_``).

    Raises
    ------
    IdentificationError
        When there are reasons and ``allow_degenerate`` is False.
    """
    reasons = tuple(reasons)
    if not reasons:
        return ()
    text = "; ".join(reasons)
    if not allow_degenerate:
        raise IdentificationError(f"{source}: degenerate {what}: {text} (pass allow_degenerate=True "
                                  "/ --allow-degenerate to keep it marked as degenerate)")
    warnings.warn(f"{source}: degenerate {what} kept: {text}", PneuhapticWarning, stacklevel=stacklevel)
    return reasons


def unresolved_levels(values: np.ndarray, blocks: np.ndarray, covariate: np.ndarray, *,
                      name: str = "pressures", unit: str = "psi", order: int = 3) -> str | None:
    """Why a signal's levels cannot identify its terms, or None when they can.

    The rule (no absolute span, so a 0-0.8 psi actuator passes; not fooled by a regulator's
    ripple, which stays within a cycle):

    * with two or more cycles (``blocks``), the median of each cycle is its level and the
      ripple is the median over the cycles of the robust scatter within one
      (1.4826 x the median absolute deviation); the levels must span more than
      :data:`LEVEL_RESOLUTION` times the ripple (and more than 0);
    * with one cycle, the part of the signal that a polynomial of degree ``order`` in the
      covariate (the compression) does not explain must span more than 1 % of the
      signal's span (a pressure that only follows the compression identifies nothing).

    Parameters
    ----------
    values : ndarray, shape (n,)
        The signal (pressure [psi]) at the samples fitted.
    blocks : ndarray of int, shape (n,)
        Cycle label of each sample.
    covariate : ndarray, shape (n,)
        The other input (compression [mm]).
    name : str
        The signal in the message (plural).
    unit : str
        Its unit, for the message.
    order : int
        Degree of the covariate's polynomial (the model's order in it).

    Returns
    -------
    str or None
        The reason, starting ``"the {name} span only ..."``.

    Examples
    --------
    >>> z = np.tile(np.linspace(0.1, 20, 100), 3)
    >>> cycles = np.repeat([0, 1, 2], 100)
    >>> unresolved_levels(np.repeat([0.0, 0.4, 0.8], 100), cycles, z) is None
    True
    >>> ripple = 5.0 + 0.6 * np.sin(np.linspace(0, 60, 300))
    >>> unresolved_levels(ripple, cycles, z)[:37]
    'the pressures span only 0.0414 psi be'
    """
    v = np.asarray(values, float)
    b = np.asarray(blocks)
    x = np.asarray(covariate, float)
    labels = [k for k in np.unique(b) if np.sum(b == k) >= 3]
    if len(labels) >= 2:
        medians = np.array([np.median(v[b == k]) for k in labels])
        ripple = float(np.median([1.4826 * np.median(np.abs(v[b == k] - m))
                                  for k, m in zip(labels, medians, strict=True)]))
        spread = float(np.ptp(medians))
        if spread > LEVEL_RESOLUTION * ripple and spread > 0:
            return None
        return (f"the {name} span only {spread:.3g} {unit} between cycles (the spread of their medians), "
                f"not more than {LEVEL_RESOLUTION:g} x their ripple within a cycle ({ripple:.3g} {unit})")
    span = float(np.ptp(v)) if v.size else 0.0
    if v.size > order + 1 and span > 0:
        design = np.vander(x, order + 1)
        coef, *_ = np.linalg.lstsq(design, v, rcond=None)
        free = float(np.ptp(v - design @ coef))
        if free > 0.01 * span:
            return None
        return (f"the {name} span only {span:.3g} {unit} in one cycle, and follow the compression "
                f"(only {free:.3g} {unit} of it is independent of it)")
    return f"the {name} span only {span:.3g} {unit}"
