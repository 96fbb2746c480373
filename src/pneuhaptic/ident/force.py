"""Estimator of the polynomial force model F(z, P) (paper eq. 4) by least squares.

The basis holds the terms ``z^i P^j`` with ``1 <= i``, ``j <= p_order`` and
``i + j <= z_order``: with the default orders (3, 1) that is the paper's
(z, z^2, zP, z^3, z^2 P). Every term contains z, so F(0, P) = 0: without contact there is
no force, which also gives the paper's constraint F(0, 0) = 0. Units are the paper's: z in
mm, P gauge in psi, F in N. The fitted value is a :class:`~pneuhaptic.models.force.ForceModel`
(``model_``).

Bounds for the sliding-mode controller: the paper's ``f_u`` and ``f_l`` bracket the true
force. They are taken as the fitted model scaled by ``1 +- delta``, with ``delta`` the
95th percentile of the relative residual ``|F - F_hat| / max(F_hat, 10 N)``, so their
partial derivatives are those of the fit scaled by the same factors.

Uncertainty by resampling the experiment (:mod:`pneuhaptic.ident.bootstrap`): the blocks
are the compression cycles (contiguous runs of contact, z > 0, unless ``groups`` are given),
drawn within their pressure level when every level has at least five cycles, else across
levels. Each resample's coefficients come from the blocks' summed normal equations; the
2.5-97.5 % percentiles, widened by ``sqrt(k / (k - 1))`` for ``k`` blocks (per level when
drawn within levels), are ``ci95_``.
With fewer than 4 blocks, or ``n_resamples=0``, the ordinary least-squares intervals are
given instead (``ci95_method_`` says which; they are optimistic on serially correlated
samples). The prediction band (:meth:`PolynomialForceModel.prediction_band`) adds the
bootstrap spread of the prediction to the 95th percentile of the absolute residual;
``prediction_fraction_`` is the 95th percentile of (bootstrap half-width + ``|residual|``) /
``max(F_hat, 10 N)`` on the fitting data, the delta that the controller's robustness
bounds should use (``bound_fraction`` widened by the parameters' uncertainty).

Guards (:mod:`pneuhaptic.ident.guards`): a rank-deficient design (a term the data do not
separate from the others) or a prediction below -max(10 N, 3 RMSE) within the measured
range refuse the fit unless ``allow_degenerate``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import IdentificationError, NotFittedError, ParameterError
from ..models.force import ForceModel, design_matrix, term_name
from .base import Estimator, fitted_value
from .bootstrap import DEFAULT_RESAMPLES
from .force_support import (
    TERM_HINT,
    basis_terms,
    check_range,
    contact_cycles,
    force_intervals,
    prediction_halfwidth,
)
from .guards import poor_fit, rank_deficient, resolve, resolve_poor_fit, unresolved_levels
from .tare import estimate_tare

__all__ = ["PolynomialForceModel", "basis_terms", "check_range", "contact_cycles"]

class PolynomialForceModel(Estimator[ForceModel]):
    """Estimator of F(z, P) (eq. 4): ``fit(z, p, f)`` returns self; then ``model_``,
    ``predict``, ``score``.

    Parameters
    ----------
    z_order : int
        Highest total degree of a term (>= 1; the paper's 3).
    p_order : int
        Highest power of P in a term (>= 0; the paper's 1).

    Attributes
    ----------
    model_ : ForceModel
        The fitted value (what controllers and the workspace consume).
    coef_ : dict of str to float
        Coefficients [N / (mm^i psi^j)].
    terms_ : list of (int, int)
        Exponent pairs of the basis.
    r2_ : float
        R^2 on the fitting data [-].
    rmse_n_, residual_p95_n_ : float
        RMS and 95th percentile of the absolute residual [N].
    n_samples_ : int
        Samples in contact (z > 0) the fit used.
    ci95_ : dict of str to (float, float)
        95 % interval per coefficient (block bootstrap over compression cycles).
    bound_fraction_ : float
        delta of the controller's bounds f_u, f_l = (1 +- delta) F_hat [-].
    z_range_mm_, p_range_psi_ : tuple of float
        Range of the data used [mm], [psi gauge].
    n_resamples : int
        Bootstrap resamples for ``ci95_`` (0: OLS intervals).
    allow_degenerate : bool
        Keep a degenerate fit with a warning instead of refusing it.
    allow_poor_fit : bool
        Keep a poor fit (R^2 < 0.8, or a prediction within the fitted domain beyond the data's
        force range by more than 20 % of it; :func:`~pneuhaptic.ident.guards.poor_fit`) with a
        warning instead of refusing it.
    seed : int
        Seed of the bootstrap.
    ci95_method_ : str
        ``"block-bootstrap"`` or ``"ols"``.
    n_blocks_ : int
        Compression cycles (blocks) found.
    coef_samples_ : ndarray, shape (r, n_terms)
        Bootstrap replicas of the coefficients (empty for OLS).
    prediction_fraction_ : float
        95th percentile of (bootstrap half-width of F_hat + ``|residual|``) / max(F_hat, 10 N) on
        the fitting data: ``bound_fraction_`` widened by the parameters' uncertainty [-].
    degenerate_ : tuple of str
        Why the fit is degenerate (empty when it is not).
    poor_fit_ : tuple of str
        Why the fit is poor (empty when it is not; kept only with ``allow_poor_fit``).
    subtract_tare : bool
        Subtract the load cell's offset at rest (``tare_``) from the force before fitting.
    tare_ : Tare
        The load cell's offset: the median force without contact (z <= 0) [N].
    """

    model_type = ForceModel
    model_: ForceModel  # set by fit (an attribute here, not a property)

    def __init__(self, z_order: int = 3, p_order: int = 1, *, n_resamples: int = DEFAULT_RESAMPLES,
                 allow_degenerate: bool = False, seed: int = 0, subtract_tare: bool = False,
                 allow_poor_fit: bool = False) -> None:
        self.z_order = z_order
        self.p_order = p_order
        self.n_resamples = n_resamples
        self.allow_degenerate = allow_degenerate
        self.seed = seed
        self.subtract_tare = subtract_tare
        self.allow_poor_fit = allow_poor_fit

    def __repr__(self) -> str:
        state = repr(self.model_) if hasattr(self, "model_") else "not fitted"
        return f"PolynomialForceModel(z_order={self.z_order}, p_order={self.p_order}): {state}"

    fit_columns = ("z_mm", "pressure_psi", "force_N")

    def fit(self, z_mm: Any, p_psi: Any, f_n: Any, *, groups: Any = None,
            source: str = "data") -> PolynomialForceModel:
        """Least-squares fit on the samples in contact (z > 0).

        Parameters
        ----------
        z_mm, p_psi, f_n : array_like, shape (n,)
            Compression [mm], gauge pressure [psi] and force [N].
        groups : array_like, shape (n,), optional
            Bootstrap block of every sample (default: :func:`contact_cycles`).
        source : str
            Name of the data in error messages.

        Returns
        -------
        PolynomialForceModel
            self, fitted.
        """
        z = np.asarray(z_mm, float)
        p = np.asarray(p_psi, float)
        f = np.asarray(f_n, float)
        if not (z.shape == p.shape == f.shape) or z.ndim != 1:
            raise IdentificationError(f"{source}: z, P and F must be 1-D arrays of equal length")
        blocks = contact_cycles(z) if groups is None else np.asarray(groups)
        if blocks.shape != z.shape:
            raise IdentificationError(f"{source}: groups must have one label per sample")
        self.tare_ = estimate_tare(f, np.isfinite(z) & (z <= 0), channel="force_N")
        if self.subtract_tare and np.isfinite(self.tare_.offset):
            f = f - self.tare_.offset
        contact = np.isfinite(z) & np.isfinite(p) & np.isfinite(f) & (z > 0)
        z, p, f, blocks = z[contact], p[contact], f[contact], blocks[contact]
        check_range(source, "z_mm", z, 200.0, "mm (is it in um, or m without the _m suffix?)")
        check_range(source, "pressure_psi", p, 500.0, "psi (is it in kPa or Pa without a suffix?)")
        check_range(source, "force_N", f, 1e5, "N")
        terms = basis_terms(self.z_order, self.p_order)
        if z.size < 3 * len(terms):
            raise IdentificationError(
                f"{source}: {z.size} samples in contact (z > 0); at least {3 * len(terms)} are "
                "needed. Record compressions with z_mm > 0")
        levels = unresolved_levels(p, blocks, z, order=self.z_order) if any(j > 0 for _, j in terms) else None
        if levels:
            raise IdentificationError(
                f"{source}: {levels}, so the pressure terms cannot be identified. Record compressions "
                "at several regulated pressures (the paper used 0-10 psi in 1 psi steps)")
        if np.ptp(z) < 1.0:
            raise IdentificationError(
                f"{source}: the compression spans only {np.ptp(z):.3g} mm (need >= 1 mm)")
        x = design_matrix(z, p, terms)
        try:
            coef, *_ = np.linalg.lstsq(x, f, rcond=None)
        except np.linalg.LinAlgError as exc:
            raise IdentificationError(f"{source}: the least-squares fit failed ({exc})") from None
        resid = f - x @ coef
        names = [term_name(i, j) for i, j in terms]
        ss_tot = float(np.sum((f - f.mean()) ** 2))
        fhat = x @ coef
        rmse = float(np.sqrt(np.mean(resid**2)))
        reasons = rank_deficient(names, x, dict.fromkeys(names, TERM_HINT), rcond=1e-9)
        floor = -max(10.0, 3 * rmse)
        if fhat.min() < floor:
            k = int(np.argmin(fhat))
            reasons.append(f"the fit predicts F = {fhat[k]:.3g} N at z = {z[k]:.3g} mm, P = {p[k]:.3g} psi "
                           f"(below {floor:.3g} N) within the measured range; {TERM_HINT}")
        self.degenerate_ = resolve(reasons, source=source, what="eq. 4 force model",
                                   allow_degenerate=self.allow_degenerate)
        self.poor_fit_ = self._gate(z, p, f, coef, terms, 1.0 - float(resid @ resid) / ss_tot
                                    if ss_tot > 0 else 0.0, source)
        ci, method, samples, n_blocks = force_intervals(x, f, coef, resid, blocks, p, names,
                                                        n_resamples=self.n_resamples, seed=self.seed)
        r95 = float(np.percentile(np.abs(resid), 95))
        self.coef_samples_ = samples
        self.ci95_method_ = method
        self.n_blocks_ = n_blocks
        thin = slice(None, None, max(1, f.size // 5000))  # the band on at most ~5,000 samples
        half = prediction_halfwidth(x[thin], samples)
        self.prediction_fraction_ = float(np.percentile(
            (half + np.abs(resid[thin])) / np.maximum(fhat[thin], 10.0), 95))
        try:
            model = ForceModel(
                dict(zip(names, map(float, coef), strict=True)),
                bound_fraction=float(np.percentile(np.abs(resid) / np.maximum(fhat, 10.0), 95)),
                r2=1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 0.0,
                rmse_n=rmse,
                n_samples=int(f.size),
                ci95=ci,
                residual_p95_n=r95,
                z_range_mm=(float(z.min()), float(z.max())),
                p_range_psi=(float(p.min()), float(p.max())),
                prediction_fraction=self.prediction_fraction_)
        except ParameterError as exc:  # e.g. residuals too large for the bounds' delta
            raise IdentificationError(f"{source}: the fitted model is not usable ({exc})") from None
        self.terms_ = terms
        self.model_ = model
        return self

    def _gate(self, z: np.ndarray, p: np.ndarray, f: np.ndarray, coef: np.ndarray,
              terms: list[tuple[int, int]], r2: float, source: str) -> tuple[str, ...]:
        """The fit-quality gates over the fitted domain (the data's z and P ranges, a 41 x 11
        grid), with the likely cause and the load cell's tare in the message."""
        zg, pg = np.meshgrid(np.linspace(z.min(), z.max(), 41), np.linspace(p.min(), p.max(), 11))
        grid = design_matrix(zg.ravel(), pg.ravel(), terms) @ coef
        reasons = poor_fit(r2, grid, f)
        tare = self.tare_
        tare_text = (f"the load cell reads {tare.offset:.3g} N at rest ({tare.noise:.2g} N noise, "
                     f"{tare.n_samples} samples{', subtracted' if self.subtract_tare else ''})"
                     if np.isfinite(tare.offset) else "no tare: fewer than 20 samples at rest (z <= 0)")
        cause = ("the force does not follow z and P alone: hysteresis, a drifting load cell, pressure "
                 "and force from different runs or clocks, or a column in the wrong unit; " + tare_text
                 if r2 < 0.8 else
                 "the data do not cover the fitted domain: record compressions at the lowest and "
                 "highest pressures over the full compression, or lower --z-order/--p-order; " + tare_text)
        return resolve_poor_fit(reasons, source=source, what="eq. 4 force model", cause=cause,
                                allow_poor_fit=self.allow_poor_fit, stacklevel=4)

    def prediction_band(self, z_mm: Any, p_psi: Any) -> tuple[np.ndarray, np.ndarray]:
        """95 % prediction band of a force measurement [N] at (z, P).

        The bootstrap interval of the fitted force widened by the 95th percentile of the
        absolute residual (the scatter of one measurement about the model).

        Parameters
        ----------
        z_mm, p_psi : array_like
            Compression [mm] and gauge pressure [psi], broadcast together.

        Returns
        -------
        lo, hi : ndarray
            Band limits [N] (0 without contact).
        """
        m = self._fitted()
        zz, pp = np.broadcast_arrays(np.asarray(z_mm, float), np.asarray(p_psi, float))
        x = design_matrix(zz.ravel(), pp.ravel(), m.terms)
        fhat = x @ m.coefficient_array
        half = prediction_halfwidth(x, self.coef_samples_) + m.residual_p95_n
        contact = zz.ravel() > 0
        lo = np.where(contact, fhat - half, 0.0).reshape(zz.shape)
        hi = np.where(contact, fhat + half, 0.0).reshape(zz.shape)
        return lo, hi

    def _fitted(self) -> ForceModel:
        if not hasattr(self, "model_"):
            raise NotFittedError("this PolynomialForceModel is not fitted yet; call fit first")
        return self.model_

    coef_ = fitted_value("coefficients", "Fitted coefficients by term name.")
    r2_ = fitted_value("r2", "R^2 on the fitting data.")
    rmse_n_ = fitted_value("rmse_n", "RMS residual on the fitting data [N].")
    n_samples_ = fitted_value("n_samples", "Samples used by the fit.")
    ci95_ = fitted_value("ci95", "95 % interval per coefficient (block bootstrap; ``ci95_method_``).")
    bound_fraction_ = fitted_value("bound_fraction", "delta of the controller's bounds.")
    residual_p95_n_ = fitted_value("residual_p95_n", "95th percentile of ``|residual|`` [N].")
    z_range_mm_ = fitted_value("z_range_mm", "Compression range of the data [mm].")
    p_range_psi_ = fitted_value("p_range_psi", "Pressure range of the data [psi gauge].")

    def predict(self, z_mm: Any, p_psi: Any) -> np.ndarray:
        """Force [N] at compression [mm] and gauge pressure [psi]; 0 without contact.

        Parameters
        ----------
        z_mm, p_psi : array_like
            Broadcast together.

        Returns
        -------
        ndarray
        """
        return self._fitted().predict(z_mm, p_psi)

    def score(self, z_mm: Any, p_psi: Any, f_n: Any) -> float:
        """R^2 on other data (samples in contact).

        Parameters
        ----------
        z_mm, p_psi, f_n : array_like, shape (n,)
            Compression [mm], gauge pressure [psi], force [N].

        Returns
        -------
        float
        """
        z, p, f = (np.asarray(a, float) for a in (z_mm, p_psi, f_n))
        k = z > 0
        r = f[k] - self.predict(z[k], p[k])
        return 1.0 - float(r @ r) / float(np.sum((f[k] - f[k].mean()) ** 2))

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify force --json`` object (the model's, with the interval method,
        the prediction band's fraction and the degenerate flags)."""
        d = self._fitted().to_json_dict()
        d.update({"ci95_method": self.ci95_method_, "n_blocks": self.n_blocks_,
                  "degenerate": list(self.degenerate_),
                  "poor_fit": list(getattr(self, "poor_fit_", ())),
                  "tare": {"force_N": {**self.tare_.to_json_dict(), "subtracted": self.subtract_tare}}})
        return d
