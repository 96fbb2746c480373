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

Confidence intervals use the ordinary least-squares covariance; bench samples at 1 kHz
are serially correlated, so these intervals are optimistic (they are for comparison, not
a guarantee).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ..errors import IdentificationError, NotFittedError, ParameterError
from ..models.force import ForceModel, design_matrix, term_name
from .base import Estimator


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


class PolynomialForceModel(Estimator):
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
        95 % interval per coefficient (OLS; optimistic on correlated samples).
    bound_fraction_ : float
        delta of the controller's bounds f_u, f_l = (1 +- delta) F_hat [-].
    z_range_mm_, p_range_psi_ : tuple of float
        Range of the data used [mm], [psi gauge].
    """

    def __init__(self, z_order: int = 3, p_order: int = 1) -> None:
        self.z_order = z_order
        self.p_order = p_order

    def __repr__(self) -> str:
        state = repr(self.model_) if hasattr(self, "model_") else "not fitted"
        return f"PolynomialForceModel(z_order={self.z_order}, p_order={self.p_order}): {state}"

    def fit(self, z_mm: Any, p_psi: Any, f_n: Any, *, source: str = "data") -> PolynomialForceModel:
        """Least-squares fit on the samples in contact (z > 0).

        Parameters
        ----------
        z_mm, p_psi, f_n : array_like, shape (n,)
            Compression [mm], gauge pressure [psi] and force [N].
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
        contact = np.isfinite(z) & np.isfinite(p) & np.isfinite(f) & (z > 0)
        z, p, f = z[contact], p[contact], f[contact]
        check_range(source, "z_mm", z, 200.0, "mm (is it in um, or m without the _m suffix?)")
        check_range(source, "pressure_psi", p, 500.0, "psi (is it in kPa or Pa without a suffix?)")
        check_range(source, "force_N", f, 1e5, "N")
        terms = basis_terms(self.z_order, self.p_order)
        if z.size < 3 * len(terms):
            raise IdentificationError(
                f"{source}: {z.size} samples in contact (z > 0); at least {3 * len(terms)} are "
                "needed. Record compressions with z_mm > 0")
        if any(j > 0 for _, j in terms) and np.ptp(p) < 1.0:
            raise IdentificationError(
                f"{source}: the pressures span only {np.ptp(p):.3g} psi (need >= 1 psi), so the "
                "pressure terms cannot be identified. Record compressions at several regulated "
                "pressures (the paper used 0-10 psi in 1 psi steps)")
        if np.ptp(z) < 1.0:
            raise IdentificationError(
                f"{source}: the compression spans only {np.ptp(z):.3g} mm (need >= 1 mm)")
        x = design_matrix(z, p, terms)
        try:
            coef, *_ = np.linalg.lstsq(x, f, rcond=None)
        except np.linalg.LinAlgError as exc:
            raise IdentificationError(f"{source}: the least-squares fit failed ({exc})") from None
        resid = f - x @ coef
        dof = max(1, f.size - len(terms))
        sigma2 = float(resid @ resid) / dof
        cov = sigma2 * np.linalg.pinv(x.T @ x)
        half = stats.t.ppf(0.975, dof) * np.sqrt(np.diag(cov))
        names = [term_name(i, j) for i, j in terms]
        ss_tot = float(np.sum((f - f.mean()) ** 2))
        fhat = x @ coef
        try:
            model = ForceModel(
                dict(zip(names, map(float, coef), strict=True)),
                bound_fraction=float(np.percentile(np.abs(resid) / np.maximum(fhat, 10.0), 95)),
                r2=1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 0.0,
                rmse_n=float(np.sqrt(np.mean(resid**2))),
                n_samples=int(f.size),
                ci95={n: (float(c - h), float(c + h)) for n, c, h in zip(names, coef, half, strict=True)},
                residual_p95_n=float(np.percentile(np.abs(resid), 95)),
                z_range_mm=(float(z.min()), float(z.max())),
                p_range_psi=(float(p.min()), float(p.max())))
        except ParameterError as exc:  # e.g. residuals too large for the bounds' delta
            raise IdentificationError(f"{source}: the fitted model is not usable ({exc})") from None
        self.terms_ = terms
        self.model_ = model
        return self

    def _fitted(self) -> ForceModel:
        if not hasattr(self, "model_"):
            raise NotFittedError("this PolynomialForceModel is not fitted yet; call fit first")
        return self.model_

    @property
    def coef_(self) -> dict[str, float]:
        """Fitted coefficients by term name."""
        return self._fitted().coefficients

    @property
    def r2_(self) -> float:
        """R^2 on the fitting data."""
        return self._fitted().r2

    @property
    def rmse_n_(self) -> float:
        """RMS residual on the fitting data [N]."""
        return self._fitted().rmse_n

    @property
    def n_samples_(self) -> int:
        """Samples used by the fit."""
        return self._fitted().n_samples

    @property
    def ci95_(self) -> dict[str, tuple[float, float]]:
        """95 % interval per coefficient (OLS; optimistic on correlated samples)."""
        return self._fitted().ci95

    @property
    def bound_fraction_(self) -> float:
        """delta of the controller's bounds."""
        return self._fitted().bound_fraction

    @property
    def residual_p95_n_(self) -> float:
        """95th percentile of |residual| [N]."""
        return self._fitted().residual_p95_n

    @property
    def z_range_mm_(self) -> tuple[float, float]:
        """Compression range of the data [mm]."""
        return self._fitted().z_range_mm

    @property
    def p_range_psi_(self) -> tuple[float, float]:
        """Pressure range of the data [psi gauge]."""
        return self._fitted().p_range_psi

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
        """The ``identify force --json`` object."""
        return self._fitted().to_json_dict()

    def save(self, path: str | Path) -> None:
        """Write the fitted model as JSON (:meth:`ForceModel.load` reads it back).

        Parameters
        ----------
        path : str or Path
            File to write.
        """
        self._fitted().save(path)

    @classmethod
    def load(cls, path: str | Path) -> ForceModel:
        """Read a saved model (the fitted value, :class:`ForceModel`).

        Parameters
        ----------
        path : str or Path
            Model JSON file.

        Returns
        -------
        ForceModel
        """
        return ForceModel.load(path)
