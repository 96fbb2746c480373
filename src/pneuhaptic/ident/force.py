"""Polynomial force model F(z, P) (paper eq. 4) by least squares.

The basis holds the terms ``z^i P^j`` with ``1 <= i``, ``j <= p_order`` and
``i + j <= z_order``: with the default orders (3, 1) that is the paper's
(z, z^2, zP, z^3, z^2 P). Every term contains z, so F(0, P) = 0: without contact there is
no force, which also gives the paper's constraint F(0, 0) = 0. Units are the paper's: z in
mm, P gauge in psi, F in N.

Bounds for the sliding-mode controller: the paper's ``f_u`` and ``f_l`` bracket the true
force. They are taken as the fitted model scaled by ``1 +- delta``, with ``delta`` the
95th percentile of the relative residual ``|F - F_hat| / max(F_hat, 10 N)``, so their
partial derivatives are those of the fit scaled by the same factors.

Confidence intervals use the ordinary least-squares covariance; bench samples at 1 kHz
are serially correlated, so these intervals are optimistic (they are for comparison, not
a guarantee).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy import stats

from ..errors import IdentificationError
from ..io.models import load_json

PAPER_BASIS = ("z", "z2", "zP", "z3", "z2P")


def check_range(source: str, column: str, values: np.ndarray, limit: float, unit: str) -> None:
    """Refuse magnitudes beyond ``limit`` (a unit mistake, not a bladder)."""
    if values.size and float(np.max(np.abs(values))) > limit:
        raise IdentificationError(
            f"{source}: column {column} reaches {float(np.max(np.abs(values))):.4g}; expected "
            f"magnitudes below {limit:g} {unit}")


def basis_terms(z_order: int = 3, p_order: int = 1) -> list[tuple[int, int]]:
    """Exponents (i, j) of the basis, ordered as in the paper for the defaults."""
    if z_order < 1 or p_order < 0:
        raise IdentificationError(f"z_order={z_order}, p_order={p_order}: expected >= 1 and >= 0")
    terms = [(i, j) for d in range(1, z_order + 1) for i in range(d, 0, -1)
             for j in [d - i] if j <= p_order]
    # paper order: z, z2, zP, z3, z2P ... sort by (total degree of z first), stable
    order = {(1, 0): 0, (2, 0): 1, (1, 1): 2, (3, 0): 3, (2, 1): 4}
    return sorted(terms, key=lambda ij: (order.get(ij, 100), ij[0] + ij[1], -ij[0]))


def term_name(i: int, j: int) -> str:
    """Name of z^i P^j as in the JSON output (``z``, ``z2``, ``zP``, ``z2P``, ...)."""
    z = "z" if i == 1 else f"z{i}"
    p = "" if j == 0 else ("P" if j == 1 else f"P{j}")
    return z + p


def design_matrix(z_mm, p_psi, terms) -> np.ndarray:
    """Columns z^i P^j for each term, shape (n_samples, n_terms)."""
    z = np.asarray(z_mm, float)
    p = np.asarray(p_psi, float)
    return np.column_stack([z**i * p**j for i, j in terms])


class PolynomialForceModel:
    """Estimator of F(z, P) (eq. 4); ``fit(z, p, f)`` then ``predict``, ``score``.

    Parameters
    ----------
    z_order, p_order : int
        Orders of the basis (default: the paper's 3 and 1).

    Fitted attributes: ``coef_`` (dict name -> value, N/mm^i/psi^j), ``terms_``, ``r2_``,
    ``rmse_n_``, ``ci95_``, ``n_samples_``, ``bound_fraction_``, ``residual_p95_n_``.
    """

    def __init__(self, z_order: int = 3, p_order: int = 1) -> None:
        self.z_order = z_order
        self.p_order = p_order

    def fit(self, z_mm, p_psi, f_n, *, source: str = "data") -> PolynomialForceModel:
        """Least-squares fit on samples in contact (z > 0)."""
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
        self.terms_ = terms
        self.coef_ = dict(zip(names, map(float, coef), strict=True))
        self.ci95_ = {n: (float(c - h), float(c + h)) for n, c, h in zip(names, coef, half, strict=True)}
        ss_tot = float(np.sum((f - f.mean()) ** 2))
        self.r2_ = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 0.0
        self.rmse_n_ = float(np.sqrt(np.mean(resid**2)))
        self.n_samples_ = int(f.size)
        fhat = x @ coef
        self.bound_fraction_ = float(np.percentile(np.abs(resid) / np.maximum(fhat, 10.0), 95))
        self.residual_p95_n_ = float(np.percentile(np.abs(resid), 95))
        self.z_range_mm_ = (float(z.min()), float(z.max()))
        self.p_range_psi_ = (float(p.min()), float(p.max()))
        return self

    def _check(self) -> None:
        if not hasattr(self, "coef_"):
            raise IdentificationError("this PolynomialForceModel is not fitted yet; call fit first")

    @property
    def coefficients(self) -> np.ndarray:
        """Coefficients in basis order."""
        self._check()
        return np.array(list(self.coef_.values()))

    def predict(self, z_mm, p_psi):
        """Force [N] at compression [mm] and gauge pressure [psi]; 0 without contact."""
        self._check()
        z = np.asarray(z_mm, float)
        p = np.asarray(p_psi, float)
        zz, pp = np.broadcast_arrays(z, p)
        f = design_matrix(zz.ravel(), pp.ravel(), self.terms_) @ self.coefficients
        return np.where(zz.ravel() > 0, f, 0.0).reshape(zz.shape)

    def d_dz(self, z_mm, p_psi):
        """Partial derivative dF/dz [N/mm]."""
        self._check()
        z, p = np.broadcast_arrays(np.asarray(z_mm, float), np.asarray(p_psi, float))
        pairs = zip(self.terms_, self.coefficients, strict=True)
        out = sum(c * i * z ** (i - 1) * p**j for (i, j), c in pairs)
        return np.where(z > 0, out, 0.0)

    def d_dp(self, z_mm, p_psi):
        """Partial derivative dF/dP [N/psi] (the contact area in N/psi)."""
        self._check()
        z, p = np.broadcast_arrays(np.asarray(z_mm, float), np.asarray(p_psi, float))
        pairs = zip(self.terms_, self.coefficients, strict=True)
        out = sum(c * j * z**i * p ** (j - 1) for (i, j), c in pairs if j > 0)
        return np.where(z > 0, out + 0.0 * z, 0.0)

    def score(self, z_mm, p_psi, f_n) -> float:
        """R^2 on other data (samples in contact)."""
        z, p, f = (np.asarray(a, float) for a in (z_mm, p_psi, f_n))
        k = z > 0
        r = f[k] - self.predict(z[k], p[k])
        return 1.0 - float(r @ r) / float(np.sum((f[k] - f[k].mean()) ** 2))

    def paper_form(self) -> tuple[float, float, float, float, float]:
        """Coefficients in the paper's basis (z, z2, zP, z3, z2P); missing terms are 0."""
        self._check()
        return tuple(self.coef_.get(n, 0.0) for n in PAPER_BASIS)  # type: ignore[return-value]

    # -- JSON ---------------------------------------------------------------------------
    def to_json_dict(self) -> dict:
        """The ``identify force --json`` object."""
        self._check()
        return {"basis": list(self.coef_), "coefficients": self.coef_, "r2": self.r2_,
                "rmse_N": self.rmse_n_, "n_samples": self.n_samples_,
                "ci95": {k: list(v) for k, v in self.ci95_.items()},
                "bound_fraction": self.bound_fraction_,
                "residual_p95_N": self.residual_p95_n_,
                "z_range_mm": list(self.z_range_mm_), "p_range_psi": list(self.p_range_psi_),
                "units": {"z": "mm", "P": "psi gauge", "F": "N"}}

    def save(self, path: str | Path) -> None:
        """Write the model as JSON."""
        Path(path).write_text(json.dumps(self.to_json_dict(), indent=2))

    @classmethod
    def from_coefficients(cls, coefficients: dict[str, float], *, bound_fraction: float = 0.05,
                          r2: float = float("nan")) -> PolynomialForceModel:
        """A model with given coefficients (e.g. the paper's eq. 4)."""
        terms = []
        for name in coefficients:
            terms.append(_parse_term(name))
        m = cls(max(i + j for i, j in terms), max(j for _, j in terms))
        m.terms_ = terms
        m.coef_ = {k: float(v) for k, v in coefficients.items()}
        m.ci95_ = {k: (float(v), float(v)) for k, v in m.coef_.items()}
        m.r2_ = r2
        m.rmse_n_ = float("nan")
        m.n_samples_ = 0
        m.bound_fraction_ = bound_fraction
        m.residual_p95_n_ = float("nan")
        m.z_range_mm_ = (0.0, 20.0)
        m.p_range_psi_ = (0.0, 10.0)
        return m

    @classmethod
    def load(cls, path: str | Path) -> PolynomialForceModel:
        """Read a model written by :meth:`save`."""
        d = load_json(path, ("coefficients",))
        coefs = d["coefficients"]
        if not isinstance(coefs, dict) or not coefs or not all(
                isinstance(v, (int, float)) and np.isfinite(v) for v in coefs.values()):
            raise IdentificationError(f"{path}: 'coefficients' must map term names to finite numbers")
        try:
            m = cls.from_coefficients(coefs, bound_fraction=float(d.get("bound_fraction", 0.05)),
                                      r2=float(d.get("r2", np.nan)))
        except ValueError as exc:
            raise IdentificationError(f"{path}: {exc}") from None
        m.rmse_n_ = float(d.get("rmse_N", np.nan))
        m.n_samples_ = int(d.get("n_samples", 0))
        return m


def _parse_term(name: str) -> tuple[int, int]:
    import re

    mt = re.fullmatch(r"z(\d*)(P(\d*))?", name)
    if not mt:
        raise ValueError(f"unknown force term {name!r}; expected names like z, z2, zP, z2P")
    i = int(mt.group(1) or 1)
    j = 0 if mt.group(2) is None else int(mt.group(3) or 1)
    return i, j


PAPER_EQ4 = PolynomialForceModel.from_coefficients(
    {"z": 21.52, "z2": -2.245, "zP": 3.028, "z3": 0.07648, "z2P": -0.1165}, r2=0.988)
"""The paper's eq. 4 as a model (bounds at +-5 %)."""
