"""The fitted force model F(z, P) (paper eq. 4): a frozen value that estimators produce and
controllers, the workspace and the volume estimator consume.

The basis holds the terms ``z^i P^j`` (exponent pairs ``terms``); the paper's basis is
(z, z^2, zP, z^3, z^2 P). Units are the paper's: z in mm, P gauge in psi, F in N. Every
term contains z, so F(0, P) = 0 (no contact, no force), which also gives the paper's
constraint F(0, 0) = 0.

The bounds ``f_u = (1 + delta) F_hat`` and ``f_l = (1 - delta) F_hat`` of the sliding-mode
controller use ``bound_fraction`` = delta.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import paper
from ..errors import ParameterError
from ..io.atomic import write_json_atomic
from ..io.models import load_json

PAPER_BASIS: tuple[str, ...] = ("z", "z2", "zP", "z3", "z2P")
"""Term names of the paper's eq. 4 basis, in the paper's order."""


def term_name(i: int, j: int) -> str:
    """Name of the term z^i P^j (``z``, ``z2``, ``zP``, ``z2P``, ...).

    Parameters
    ----------
    i, j : int
        Exponents of z and P.

    Returns
    -------
    str
    """
    z = "z" if i == 1 else f"z{i}"
    p = "" if j == 0 else ("P" if j == 1 else f"P{j}")
    return z + p


def parse_term(name: str) -> tuple[int, int]:
    """Exponents (i, j) of a term name such as ``z2P``.

    Parameters
    ----------
    name : str
        Term name as written by :func:`term_name`.

    Returns
    -------
    tuple of int
    """
    mt = re.fullmatch(r"z(\d*)(P(\d*))?", name)
    if not mt:
        raise ParameterError(f"unknown force term {name!r}; expected names like z, z2, zP, z2P")
    i = int(mt.group(1) or 1)
    j = 0 if mt.group(2) is None else int(mt.group(3) or 1)
    return i, j


def design_matrix(z_mm: Any, p_psi: Any, terms: list[tuple[int, int]] | tuple[tuple[int, int], ...]
                  ) -> np.ndarray:
    """Columns z^i P^j for each term.

    Parameters
    ----------
    z_mm, p_psi : array_like, shape (n,)
        Compression [mm] and gauge pressure [psi].
    terms : sequence of (int, int)
        Exponent pairs.

    Returns
    -------
    ndarray, shape (n, n_terms)
    """
    z = np.asarray(z_mm, float)
    p = np.asarray(p_psi, float)
    return np.column_stack([z**i * p**j for i, j in terms])


@dataclass(frozen=True)
class ForceModel:
    """A fitted polynomial F(z, P) with its fit statistics.

    Attributes
    ----------
    coefficients : dict of str to float
        Term name -> coefficient [N / (mm^i psi^j)].
    bound_fraction : float
        delta of the controller's bounds f_u, f_l = (1 +- delta) F_hat [-].
    r2 : float
        Coefficient of determination on the fitting data (NaN if unknown) [-].
    rmse_n : float
        RMS residual on the fitting data [N] (NaN if unknown).
    n_samples : int
        Samples the fit used (0 if unknown).
    ci95 : dict of str to (float, float)
        95 % interval per coefficient (empty if unknown).
    residual_p95_n : float
        95th percentile of the absolute residual [N] (NaN if unknown).
    z_range_mm, p_range_psi : tuple of float
        Range of the fitting data [mm], [psi gauge].
    prediction_fraction : float
        Half-width of the 95 % prediction band relative to max(F_hat, 10 N) (95th
        percentile on the fitting data): ``bound_fraction`` widened by the coefficients'
        bootstrap uncertainty, the delta robustness bounds should use [-] (NaN if unknown).
    """

    coefficients: dict[str, float]
    bound_fraction: float = 0.05
    r2: float = math.nan
    rmse_n: float = math.nan
    n_samples: int = 0
    ci95: dict[str, tuple[float, float]] = field(default_factory=dict)
    residual_p95_n: float = math.nan
    z_range_mm: tuple[float, float] = (0.0, 20.0)
    p_range_psi: tuple[float, float] = (0.0, 10.0)
    prediction_fraction: float = math.nan

    def __post_init__(self) -> None:
        if not isinstance(self.coefficients, dict) or not self.coefficients:
            raise ParameterError(f"ForceModel.coefficients={self.coefficients!r}: expected a "
                                 "non-empty mapping of term names to numbers")
        for name, v in self.coefficients.items():
            parse_term(name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"ForceModel.coefficients[{name!r}]={v!r}: expected a finite number")
        if not (isinstance(self.bound_fraction, (int, float)) and 0 <= self.bound_fraction < 1):
            raise ParameterError(f"ForceModel.bound_fraction={self.bound_fraction!r}: expected "
                                 "a fraction in [0, 1)")
        object.__setattr__(self, "coefficients", {k: float(v) for k, v in self.coefficients.items()})

    def __repr__(self) -> str:
        terms = " ".join(f"{'-' if v < 0 else '+'} {abs(v):.4g}*{k}"
                         for k, v in self.coefficients.items())
        terms = terms[2:] if terms.startswith("+") else "-" + terms[2:]
        return f"ForceModel(F = {terms}; delta={self.bound_fraction:.3g}, R2={self.r2:.4g})"

    @classmethod
    def from_paper(cls) -> ForceModel:
        """The paper's eq. 4 (R^2 0.988; bounds at +-5 %)."""
        return cls(dict(paper.EQ4_COEFFICIENTS), r2=paper.EQ4_R2)

    @property
    def terms(self) -> tuple[tuple[int, int], ...]:
        """Exponent pairs (i, j) in coefficient order."""
        return tuple(parse_term(n) for n in self.coefficients)

    @property
    def coefficient_array(self) -> np.ndarray:
        """Coefficients in basis order."""
        return np.array(list(self.coefficients.values()))

    def predict(self, z_mm: Any, p_psi: Any) -> np.ndarray:
        """Force [N] at compression ``z_mm`` [mm] and gauge pressure ``p_psi`` [psi].

        Parameters
        ----------
        z_mm, p_psi : array_like
            Broadcast together; no contact (z <= 0) gives 0.

        Returns
        -------
        ndarray
        """
        zz, pp = np.broadcast_arrays(np.asarray(z_mm, float), np.asarray(p_psi, float))
        f = design_matrix(zz.ravel(), pp.ravel(), self.terms) @ self.coefficient_array
        return np.where(zz.ravel() > 0, f, 0.0).reshape(zz.shape)

    def d_dz(self, z_mm: Any, p_psi: Any) -> np.ndarray:
        """Partial derivative dF/dz [N/mm] (0 without contact).

        Parameters
        ----------
        z_mm, p_psi : array_like
            Compression [mm] and gauge pressure [psi].

        Returns
        -------
        ndarray
        """
        z, p = np.broadcast_arrays(np.asarray(z_mm, float), np.asarray(p_psi, float))
        out = sum(c * i * z ** (i - 1) * p**j
                  for (i, j), c in zip(self.terms, self.coefficient_array, strict=True))
        return np.where(z > 0, out, 0.0)

    def d_dp(self, z_mm: Any, p_psi: Any) -> np.ndarray:
        """Partial derivative dF/dP [N/psi], the contact area in N/psi (0 without contact).

        Parameters
        ----------
        z_mm, p_psi : array_like
            Compression [mm] and gauge pressure [psi].

        Returns
        -------
        ndarray
        """
        z, p = np.broadcast_arrays(np.asarray(z_mm, float), np.asarray(p_psi, float))
        out = sum(c * j * z**i * p ** (j - 1)
                  for (i, j), c in zip(self.terms, self.coefficient_array, strict=True) if j > 0)
        return np.where(z > 0, out + 0.0 * z, 0.0)

    def paper_form(self) -> tuple[float, float, float, float, float]:
        """Coefficients in the paper's basis (z, z2, zP, z3, z2P); missing terms are 0."""
        c = self.coefficients
        return (c.get("z", 0.0), c.get("z2", 0.0), c.get("zP", 0.0), c.get("z3", 0.0),
                c.get("z2P", 0.0))

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify force --json`` object."""
        return {"basis": list(self.coefficients), "coefficients": dict(self.coefficients),
                "r2": self.r2, "rmse_N": self.rmse_n, "n_samples": self.n_samples,
                "ci95": {k: list(v) for k, v in self.ci95.items()},
                "bound_fraction": self.bound_fraction,
                "residual_p95_N": self.residual_p95_n,
                "z_range_mm": list(self.z_range_mm), "p_range_psi": list(self.p_range_psi),
                "prediction_fraction": None if math.isnan(self.prediction_fraction)
                else self.prediction_fraction,
                "units": {"z": "mm", "P": "psi gauge", "F": "N"}}

    def save(self, path: str | Path) -> None:
        """Write the model as JSON.

        Parameters
        ----------
        path : str or Path
            File to write.
        """
        write_json_atomic(path, self.to_json_dict())

    @classmethod
    def load(cls, path: str | Path) -> ForceModel:
        """Read a model written by :meth:`save`; errors name the file and the key.

        Parameters
        ----------
        path : str or Path
            Model JSON file.
        """
        d = load_json(path, ("coefficients",))
        coefs = d["coefficients"]
        if not isinstance(coefs, dict) or not coefs or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in coefs.values()):
            raise ParameterError(f"{path}: 'coefficients' must map term names to finite numbers")

        def num(key: str, default: float) -> float:
            v = d.get(key, default)
            if v is None:
                return math.nan
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{path}: {key!r}={v!r}: expected a number")
            return float(v)

        def pair(key: str, v: Any) -> tuple[float, float]:
            if not (isinstance(v, (list, tuple)) and len(v) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise ParameterError(f"{path}: {key!r}={v!r}: expected two numbers")
            if key in ("z_range_mm", "p_range_psi") and not float(v[0]) <= float(v[1]):
                raise ParameterError(f"{path}: {key!r}={v!r}: expected [low, high] with low <= high")
            return float(v[0]), float(v[1])

        ci = d.get("ci95", {})
        if not isinstance(ci, dict):
            raise ParameterError(f"{path}: 'ci95': expected a mapping of term names to intervals")
        try:
            return cls(coefs, bound_fraction=num("bound_fraction", 0.05), r2=num("r2", math.nan),
                       rmse_n=num("rmse_N", math.nan), n_samples=int(num("n_samples", 0)),
                       ci95={str(k): pair(f"ci95.{k}", v) for k, v in ci.items()},
                       residual_p95_n=num("residual_p95_N", math.nan),
                       z_range_mm=pair("z_range_mm", d.get("z_range_mm", (0.0, 20.0))),
                       p_range_psi=pair("p_range_psi", d.get("p_range_psi", (0.0, 10.0))),
                       prediction_fraction=num("prediction_fraction", math.nan))
        except ParameterError as exc:
            raise ParameterError(str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}") from None


PAPER_EQ4: ForceModel = ForceModel.from_paper()
"""The paper's eq. 4 as a model (bounds at +-5 %)."""
