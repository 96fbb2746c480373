"""One calibration stage: fit a few knobs so the twin's replays match their logs.

The residual is the twin's run minus the log, over the replays of the stage's
experiments, each channel divided by its typical noise
(:data:`~pneuhaptic.workflows.calibrate_replay.CHANNEL_SIGMA`). The twin runs with
noise-free sensors (:func:`~pneuhaptic.workflows.calibrate_sim.quiet`), so residuals are
deterministic in the parameters. The Jacobian is a forward difference with a large step
(valve edges make the residual a staircase in the switching times at small steps), all
perturbed twins of one replay run in one batch. Stages whose residual is non-smooth
(the valves) first take a derivative-free Nelder-Mead pass, then
:func:`scipy.optimize.least_squares` polishes.

Uncertainty: the Gauss-Newton covariance ``s^2 (J^T J)^-1`` at the solution, with ``s^2``
the residual variance inflated for the residuals' lag-1 autocorrelation; model error
(what the replay cannot reproduce) is not in it, so these standard deviations are lower
bounds. A knob is *identified* when its standard
deviation is below :data:`IDENTIFIED_REL` of its value (log knobs) or of its scale, and
a change of that size moves the sum of squares by more than :data:`MIN_EFFECT` of it.

Confounding: two knobs whose estimates correlate above :data:`CONFOUND_CORR` in magnitude
(from ``(J^T J)^-1``, i.e. their effects on the residual are nearly collinear) are
*confounded* when a 10 % change of one, with the other moved to compensate it (the
least-squares compensation along their two Jacobian columns), moves the sum of squares by
less than :data:`MIN_EFFECT`: the logs then determine a combination of the two, not each.
A confounded knob is not identified, whatever its formal standard deviation (which treats
the residual floor as white noise and so is far too small when model error dominates, as
for the line length against V0: both set one gas volume).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize

from ..errors import ParameterError
from ..sim.params import TwinParams
from .calibrate_replay import CHANNEL_SIGMA, Replay
from .calibrate_sim import quiet, run_replay
from .calibrate_space import Knob, Space

IDENTIFIED_REL = 0.1
"""Largest relative standard deviation of an identified knob [-]."""
CORR_MAX = 0.99
"""Correlations of two knobs' estimates above this are reported (``correlated``): the logs
determine mostly a combination of them (e.g. damping and hysteresis offset at one
compression rate) [-]."""
CONFOUND_CORR = 0.95
"""Correlation of two knobs' estimates above which their compensated effect is tested
(``confounded``) [-]. 0.95 means the two Jacobian columns are within ~18 deg of collinear:
the logs' information on their difference is below 10 % of that on each; tighter pairs
that still pass the effect test (V0 against the heat-transfer time in the sealed
compression) stay identified."""
DIFF_STEP = 0.04
"""Forward-difference step of the Jacobian in search units (4 % of a log knob) [-]."""
PENALTY = 30.0
"""Whitened residual of every sample of an invalid twin (refused by the dataclasses) [-]."""
MIN_EFFECT = 0.01
"""Smallest relative change of the sum of squares that a 10 % change of an identified knob
makes (linearised) [-]."""
GRID_STARTS = 3
"""Best grid points from which local searches start [-]."""
STRIDE = 4
"""Every STRIDE-th masked sample of a replay enters the residual [-]."""


@dataclass
class StageResult:
    """What one stage fitted and how well.

    Attributes
    ----------
    name : str
        Stage name (``force``, ``volume``, ``inlet``, ``outlet``, ``step``, ``sweep``).
    values : dict
        Knob -> fitted value [its unit].
    start : dict
        Knob -> value the stage started from [its unit].
    std : dict
        Knob -> standard deviation [its unit] (inf when not determined).
    identified : dict
        Knob -> whether the stage's logs determine it.
    correlated : dict
        Knob -> knobs whose estimates correlate with its own above :data:`CORR_MAX`.
    confounded : dict
        Knob -> knobs it is confounded with (see the module docstring); such a knob is
        not identified.
    cov : dict
        (knob, knob) -> covariance of their estimates [product of their units] (a lower
        bound, as ``std``; inf/NaN where undetermined).
    rmse : dict
        Experiment -> RMS of the twin's run minus the log [unit of its channel].
    n_sim : int
        Replays run on candidate twins [-].
    """

    name: str
    values: dict[str, float] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    std: dict[str, float] = field(default_factory=dict)
    identified: dict[str, bool] = field(default_factory=dict)
    correlated: dict[str, list[str]] = field(default_factory=dict)
    confounded: dict[str, list[str]] = field(default_factory=dict)
    cov: dict[tuple[str, str], float] = field(default_factory=dict)
    rmse: dict[str, float] = field(default_factory=dict)
    n_sim: int = 0


class _Residual:
    """Whitened residuals of a set of replays, for one or many search vectors."""

    def __init__(self, space: Space, replays: list[Replay]) -> None:
        self.space = space
        self.replays = replays
        self.idx = [np.flatnonzero(r.mask)[::STRIDE] for r in replays]
        self.m = int(sum(i.size for i in self.idx))
        self.n_sim = 0

    def many(self, xs: list[np.ndarray]) -> np.ndarray:
        """Residual vectors, shape (len(xs), m); invalid twins get PENALTY."""
        twins: list[TwinParams | None] = []
        for x in xs:
            try:
                twins.append(quiet(self.space.params(x)))
            except ParameterError:
                twins.append(None)
        ok = [t for t in twins if t is not None]
        out = np.full((len(xs), self.m), PENALTY)
        if not ok:
            return out
        rows = [i for i, t in enumerate(twins) if t is not None]
        col = 0
        for rep, idx in zip(self.replays, self.idx, strict=True):
            y = run_replay(rep, ok)
            self.n_sim += len(ok)
            res = (y[:, idx] - rep.target[idx]) / CHANNEL_SIGMA[rep.channel]
            out[rows, col:col + idx.size] = res
            col += idx.size
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.many([x])[0]

    def jac(self, x: np.ndarray) -> np.ndarray:
        k = x.size
        lo, hi = self.space.bounds()
        steps = np.where(x + DIFF_STEP <= hi, DIFF_STEP, -DIFF_STEP)
        xs = [x] + [x + steps[j] * np.eye(k)[j] for j in range(k)]
        r = self.many(xs)
        return ((r[1:] - r[0]) / steps[:, None]).T

    def rmse(self, x: np.ndarray) -> dict[str, float]:
        """Per-experiment RMS of run minus log over the masked samples [channel unit]."""
        twin = quiet(self.space.params(x))
        acc: dict[str, list[float]] = {}
        for rep in self.replays:
            y = run_replay(rep, [twin])[0]
            e = (y - rep.target)[rep.mask]
            acc.setdefault(rep.experiment, []).extend([float(np.sum(e**2)), float(e.size)])
        return {k: float(np.sqrt(sum(v[0::2]) / max(sum(v[1::2]), 1.0))) for k, v in acc.items()}


def fit_stage(name: str, knobs: list[Knob], replays: list[Replay], start: TwinParams, *,
              derivative_free: bool = False, grid: dict[str, np.ndarray] | None = None,
              max_nfev: int = 25) -> tuple[TwinParams, StageResult]:
    """Fit ``knobs`` so that the twin reproduces ``replays``.

    Parameters
    ----------
    name : str
        Stage name.
    knobs : list of Knob
        The parameters this stage's experiments are sensitive to.
    replays : list of Replay
        Log segments of the stage's experiments.
    start : TwinParams
        The twin before the stage (earlier stages' results in it).
    derivative_free : bool
        Run a Nelder-Mead pass on the sum of squares first (valve edges).
    grid : dict, optional
        Knob -> values [its unit] of a coarse grid evaluated first (all its points in
        batches); the best :data:`GRID_STARTS` points start local searches, the best
        result is kept.
    max_nfev : int
        Residual evaluations of least_squares.

    Returns
    -------
    tuple
        ``(twin after the stage, StageResult)``.
    """
    space = Space(knobs, start)
    fun = _Residual(space, replays)
    lo, hi = space.bounds()
    starts = [np.clip(np.zeros(len(knobs)), lo, hi)]
    if grid:
        axes = [np.log(np.asarray(grid[k.name], float) / v0) if k.name in grid and k.log
                else (np.asarray(grid[k.name], float) - v0) / k.scale if k.name in grid
                else np.zeros(1) for k, v0 in zip(knobs, space.x0_values, strict=True)]
        pts = np.clip(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(knobs)),
                      lo, hi)
        sse = np.sum(fun.many(list(pts)) ** 2, axis=1)
        # the best grid points start local searches (valleys hold several local minima)
        starts = [pts[i] for i in np.argsort(sse)[:GRID_STARTS]]
    sol = None
    for x in starts:
        if derivative_free:
            x = _nelder_mead(fun, x, lo, hi)
        got = least_squares(fun, x, jac=fun.jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                            max_nfev=max_nfev, xtol=1e-4, ftol=1e-5)
        if sol is None or got.cost < sol.cost:
            sol = got
    assert sol is not None
    x = sol.x
    twin = space.params(x)
    res = StageResult(name, start=dict(zip(space.names, space.x0_values.tolist(), strict=True)))
    res.values = dict(zip(space.names, space.values(x).tolist(), strict=True))
    jac = fun.jac(x)
    std_x, corr = _std(jac, sol.fun)
    with np.errstate(invalid="ignore"):  # inf x 0: an undetermined knob's covariance is NaN
        cov_x = np.outer(std_x, std_x) * corr
    np.fill_diagonal(cov_x, std_x**2)
    scale = space.dvalue_dx(x)
    sse = max(float(np.sum(sol.fun**2)), 1e-300)
    for i, (k, sx, dv) in enumerate(zip(knobs, std_x, scale, strict=True)):
        res.std[k.name] = float(abs(dv) * sx) if np.isfinite(sx) else float("inf")
        unit = 1.0 if k.log else max(abs(res.values[k.name]), k.scale) / k.scale
        rel = sx / unit
        # a 10 % change must move the misfit by 1 %: below that the residual's floor (what
        # the replay cannot reproduce) hides the parameter, whatever its formal std
        effect = float(np.sum((jac[:, i] * IDENTIFIED_REL * unit) ** 2)) / sse
        res.identified[k.name] = bool(np.isfinite(sx) and rel < IDENTIFIED_REL
                                      and effect > MIN_EFFECT)
        res.correlated[k.name] = [knobs[j].name for j in range(len(knobs))
                                  if j != i and abs(corr[i, j]) > CORR_MAX]
        res.confounded[k.name] = [knobs[j].name for j in range(len(knobs))
                                  if j != i and abs(corr[i, j]) > CONFOUND_CORR
                                  and _compensated(fun, x, jac, i, j, IDENTIFIED_REL * unit)
                                  < MIN_EFFECT * sse]
        if res.confounded[k.name]:
            res.identified[k.name] = False
    for i, a in enumerate(knobs):
        for j, b in enumerate(knobs):
            res.cov[(a.name, b.name)] = float(scale[i] * scale[j] * cov_x[i, j])
    res.rmse = fun.rmse(x)
    res.n_sim = fun.n_sim
    return twin, res


def _nelder_mead(fun: _Residual, x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Derivative-free pass on the sum of squares (inside the bounds)."""
    k = x.size

    def sse(v: np.ndarray) -> float:
        return float(np.sum(fun(np.clip(v, lo, hi)) ** 2))

    nm = minimize(sse, x, method="Nelder-Mead",
                  options={"maxfev": 30 * k, "xatol": 1e-3, "fatol": 1e-6,
                           "initial_simplex": np.vstack([x, x + 0.15 * np.eye(k)])})
    return np.clip(nm.x, lo, hi)


def _compensated(fun: _Residual, x: np.ndarray, jac: np.ndarray, i: int, j: int,
                 dx: float) -> float:
    """Change of the sum of squares when knob ``i`` moves by ``dx`` (search units, either
    way, inside the bounds) and knob ``j`` moves to cancel its effect.

    Simulated, not linearised: the forward-difference Jacobian of a staircase residual
    misjudges a small compensated change. ``j``'s compensation is the Jacobian's
    least-squares one scaled by 0.5-1.5 (one batch), the best kept; the larger change of
    the two sides is returned.
    """
    a, b = jac[:, i], jac[:, j]
    bb = float(b @ b)
    ratio = -float(a @ b) / bb if bb > 0 else 0.0
    lo, hi = fun.space.bounds()
    base = float(np.sum(fun(x) ** 2))
    worst = 0.0
    for side in (1.0, -1.0):
        xs = []
        for c in np.linspace(0.5, 1.5, 11):
            v = x.copy()
            v[i] += side * dx
            v[j] += side * dx * ratio * c
            if lo[i] <= v[i] <= hi[i]:
                xs.append(np.clip(v, lo, hi))
        if xs:
            sse = np.sum(fun.many(xs) ** 2, axis=1)
            worst = max(worst, float(sse.min()) - base)
    return worst


def _std(jac: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviation of each search coordinate (inf for a direction the data miss) and
    their correlation matrix (NaN where undetermined).

    The residual variance is inflated by ``(1 + rho) / (1 - rho)``, rho the lag-1
    autocorrelation of the residuals (the effective sample size of AR(1) errors).
    """
    m, k = jac.shape
    rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], 0.0, 0.99)) if m > 3 else 0.0
    if not np.isfinite(rho):
        rho = 0.0
    s2 = float(np.sum(r**2)) / max(m - k, 1) * (1.0 + rho) / (1.0 - rho)
    norms = np.linalg.norm(jac, axis=0)
    out = np.full(k, np.inf)
    corr = np.full((k, k), np.nan)
    live = norms > 1e-9 * max(float(norms.max(initial=0.0)), 1e-300)
    if not live.any():
        return out, corr
    j = jac[:, live] / norms[live]
    u, sv, vt = np.linalg.svd(j, full_matrices=False)
    keep = sv > 1e-8 * sv[0]
    inv = (vt[keep].T / sv[keep] ** 2) @ vt[keep]
    var = np.diag(inv) * s2 / norms[live] ** 2
    # a direction below the cut has no information: its knobs are not determined
    null = (np.abs(vt[~keep]) > 1e-3).any(axis=0) if (~keep).any() else np.zeros(live.sum(), bool)
    var[null] = np.inf
    out[live] = np.sqrt(var)
    d = np.sqrt(np.diag(inv))
    li = np.flatnonzero(live)
    corr[np.ix_(li, li)] = inv / np.outer(d, d)
    return out, corr


__all__ = ["CONFOUND_CORR", "CORR_MAX", "DIFF_STEP", "IDENTIFIED_REL", "StageResult", "fit_stage"]
