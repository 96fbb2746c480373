"""Degenerate-fit guards shared by the estimators.

A fit is *degenerate* when a parameter sits on a bound of the optimiser, when the Jacobian
of the residuals is rank-deficient at the solution (a direction of the parameters the data
do not constrain), or when its prediction leaves the physically possible range. Each
estimator collects the reasons, each naming the parameter and what data would pin it,
and hands them to :func:`resolve`: by default the fit is refused with an
:class:`~pneuhaptic.errors.IdentificationError`; with ``allow_degenerate=True`` it is kept
with a :class:`~pneuhaptic.errors.PneuhapticWarning` and the reasons are stored as the
estimator's ``degenerate_`` (and in its JSON as ``"degenerate"``).

A *poor* fit (:func:`poor_fit`) explains less than :data:`POOR_FIT_R2` of its data's
variance or predicts, within its fitted domain, beyond the data's range by more than
:data:`POOR_FIT_OVERSHOOT` of it; :func:`resolve_poor_fit` refuses it with its R^2 and the
likely cause unless ``allow_poor_fit=True`` (``--allow-poor-fit``) keeps it, marked.

:func:`unresolved_levels` is a hard precondition instead: it refuses data whose second
input (the force test's pressure) does not take levels the data can tell apart.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..errors import IdentificationError, PneuhapticWarning

__all__ = ["LEVEL_RESOLUTION", "POOR_FIT_OVERSHOOT", "POOR_FIT_R2", "at_bounds", "poor_fit",
           "rank_deficient", "resolve", "resolve_poor_fit", "unresolved_levels"]

POOR_FIT_R2 = 0.8
"""Smallest fraction of its data's variance a fit must explain (R^2) [-]."""

POOR_FIT_OVERSHOOT = 0.2
"""How far, as a fraction of the data's range, a fit's prediction within its fitted domain
may leave that range [-]."""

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
    return _refuse_or_keep(
        tuple(reasons), allow=allow_degenerate, kept=f"{source}: degenerate {what} kept",
        refused=lambda text: (f"{source}: degenerate {what}: {text} (pass allow_degenerate=True "
                              "/ --allow-degenerate to keep it marked as degenerate)"),
        stacklevel=stacklevel + 1)


def _refuse_or_keep(reasons: tuple[str, ...], *, allow: bool, kept: str,
                    refused: Callable[[str], str], stacklevel: int) -> tuple[str, ...]:
    """Raise ``refused(text)`` for a flawed fit, or warn ``kept: text`` when it is allowed."""
    if not reasons:
        return ()
    text = "; ".join(reasons)
    if not allow:
        raise IdentificationError(refused(text))
    warnings.warn(f"{kept}: {text}", PneuhapticWarning, stacklevel=stacklevel)
    return reasons


def unresolved_levels(values: np.ndarray, blocks: np.ndarray, covariate: np.ndarray, *,
                      name: str = "pressures", unit: str = "psi", order: int = 3) -> str | None:
    """Why a signal's levels cannot identify its terms, or None when they can.

    The rule (no absolute span, so a 0-0.8 psi actuator passes; not fooled by a regulator's
    ripple, which stays within a cycle). The signal's free part is what a polynomial of
    degree ``order`` in the covariate (the compression) does not explain:

    * a signal that does not vary, or whose free part spans at most 1 % of the signal's
      span (a pressure that only follows the compression), is refused;
    * with two or more cycles (``blocks``, more than ``order + 1`` samples each), the median
      of each cycle is its level and the ripple is the median over the cycles of the robust
      scatter (1.4826 x the median absolute deviation) of a cycle about its own polynomial
      in the covariate (so a pressure that rises with the compression within a cycle is
      not ripple); the levels must span more than :data:`LEVEL_RESOLUTION` times the
      ripple. One cycle cannot tell levels from ripple and passes.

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
    span = float(np.ptp(v)) if v.size else 0.0
    if not span > 0 or v.size <= order + 1:
        return f"the {name} span only {span:.3g} {unit}"
    design = np.vander(x, order + 1)
    coef, *_ = np.linalg.lstsq(design, v, rcond=None)
    free = v - design @ coef
    if not float(np.ptp(free)) > 0.01 * span:
        return (f"the {name} span only {span:.3g} {unit}, all but {float(np.ptp(free)):.2g} {unit} of it "
                "following the compression (not identifiable apart from it)")
    labels = [k for k in np.unique(b) if np.sum(b == k) > order + 1]
    if len(labels) < 2:
        return None
    levels = np.array([np.median(v[b == k]) for k in labels])
    ripple = float(np.median([_scatter_about_z(v[b == k], x[b == k], order) for k in labels]))
    spread = float(np.ptp(levels))
    if spread > LEVEL_RESOLUTION * ripple:
        return None
    return (f"the {name} span only {spread:.3g} {unit} between cycles (the spread of their medians), "
            f"not more than {LEVEL_RESOLUTION:g} x their ripple within a cycle ({ripple:.3g} {unit})")


def _scatter_about_z(v: np.ndarray, x: np.ndarray, order: int) -> float:
    """Robust scatter (1.4826 x MAD) of one cycle's signal about its own polynomial in x."""
    design = np.vander(x, order + 1)
    coef, *_ = np.linalg.lstsq(design, v, rcond=None)
    r = v - design @ coef
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def poor_fit(r2: float, predicted: np.ndarray, observed: np.ndarray, *, quantity: str = "F",
             unit: str = "N") -> list[str]:
    """Why a fit is poor: R^2 below :data:`POOR_FIT_R2`, or a prediction within the fitted
    domain beyond the data's range by more than :data:`POOR_FIT_OVERSHOOT` of that range.

    Parameters
    ----------
    r2 : float
        Coefficient of determination on the fitting data [-].
    predicted : ndarray, shape (m,)
        The fit's predictions over its fitted domain (a grid over the data's input ranges).
    observed : ndarray, shape (n,)
        The data fitted, in ``unit``.
    quantity : str
        The predicted quantity's symbol, for the message.
    unit : str
        Its unit.

    Returns
    -------
    list of str
        One reason per failed gate (empty for a good fit).

    Examples
    --------
    >>> poor_fit(0.95, np.array([0.0, 100.0]), np.array([0.0, 100.0]))
    []
    >>> print(poor_fit(0.5, np.array([0.0, 130.0]), np.array([0.0, 100.0]))[1])
    it predicts F = 130 N within the fitted domain, beyond the data's range 0..100 N by more than 20 % of it
    """
    out = []
    if not r2 >= POOR_FIT_R2:
        out.append(f"R^2 = {r2:.3f}: it explains {100 * max(r2, 0.0):.0f} % of the data's variance "
                   f"(at least {100 * POOR_FIT_R2:.0f} % expected)")
    obs = np.asarray(observed, float)
    pred = np.asarray(predicted, float)
    obs, pred = obs[np.isfinite(obs)], pred[np.isfinite(pred)]
    if obs.size and pred.size:
        lo, hi = float(obs.min()), float(obs.max())
        margin = POOR_FIT_OVERSHOOT * (hi - lo)
        worst = float(pred.max()) if pred.max() - hi >= lo - pred.min() else float(pred.min())
        if worst > hi + margin or worst < lo - margin:
            pct = 100 * POOR_FIT_OVERSHOOT
            out.append(f"it predicts {quantity} = {worst:.4g} {unit} within the fitted domain, beyond the "
                       f"data's range {lo:.4g}..{hi:.4g} {unit} by more than {pct:.0f} % of it")
    return out


def resolve_poor_fit(reasons: Sequence[str], *, source: str, what: str, cause: str,
                     allow_poor_fit: bool, stacklevel: int = 3) -> tuple[str, ...]:
    """Refuse a poor fit with its likely cause, or warn and return its reasons.

    Parameters
    ----------
    reasons : sequence of str
        From :func:`poor_fit` (empty: the fit is good).
    source : str
        File or data name for the message.
    what : str
        The model, for the message.
    cause : str
        The likely cause and what to record instead.
    allow_poor_fit : bool
        Keep the fit with a warning instead of refusing it.
    stacklevel : int
        Passed to :func:`warnings.warn`.

    Returns
    -------
    tuple of str
        The reasons (the estimator's ``poor_fit_``).

    Raises
    ------
    IdentificationError
        When there are reasons and ``allow_poor_fit`` is False.
    """
    return _refuse_or_keep(
        tuple(reasons), allow=allow_poor_fit, kept=f"{source}: poor {what} kept",
        refused=lambda text: (f"{source}: poor {what}: {text}. Likely cause: {cause} (pass "
                              "allow_poor_fit=True / --allow-poor-fit to keep it, marked as poor)"),
        stacklevel=stacklevel + 1)
