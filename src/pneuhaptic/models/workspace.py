"""The haptic workspace (paper Figs. 1 and 11): the force band a bladder can display.

At compression z the bladder's quasi-static force ranges from the wall force alone
(0 psi gauge, the bladder vented) to the force at the supply pressure. A desired curve is
displayable where ``force_min(z) <= F_des(z) <= force_max(z)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .force import PAPER_EQ4, ForceModel


class Curve(Protocol):
    """Anything with a force at a compression (a terrain curve)."""

    def force_at(self, z_mm: Any) -> Any:
        """Desired force [N] at compression [mm].

        Parameters
        ----------
        z_mm : array_like
            Compression [mm].
        """


@dataclass(frozen=True)
class Workspace:
    """Force band over a compression grid.

    Attributes
    ----------
    z_mm, force_min_n, force_max_n : ndarray, shape (n,)
        Grid [mm] and the lower (0 psi) and upper (supply) force [N].
    supply_psi : float
        Supply pressure of the upper force [psi gauge].
    model : ForceModel
        The force model the band comes from.
    """

    z_mm: np.ndarray
    force_min_n: np.ndarray
    force_max_n: np.ndarray
    supply_psi: float
    model: ForceModel

    @classmethod
    def from_model(cls, model: ForceModel | None = None, *, supply_psi: float = 10.0,
                   z_max_mm: float = 20.0, n_points: int = 81) -> Workspace:
        """Band of a force model between 0 psi and ``supply_psi``.

        Parameters
        ----------
        model : ForceModel, optional
            Fitted force model (default: the paper's eq. 4).
        supply_psi : float
            Supply pressure [psi gauge].
        z_max_mm : float
            Largest compression of the grid [mm].
        n_points : int
            Grid points (at least 41).

        Returns
        -------
        Workspace
        """
        model = PAPER_EQ4 if model is None else model
        z = np.linspace(0.0, z_max_mm, max(41, n_points))
        lo = model.predict(z, np.zeros_like(z))
        hi = model.predict(z, np.full_like(z, supply_psi))
        return cls(z, np.minimum(lo, hi), np.maximum(lo, hi), supply_psi, model)

    def bounds_at(self, z_mm: Any) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper force at compressions, from the model itself.

        Parameters
        ----------
        z_mm : array_like
            Compression [mm].

        Returns
        -------
        lower, upper : ndarray
            Force [N] at 0 psi and at the supply, same shape as ``z_mm``.
        """
        z = np.asarray(z_mm, float)
        lo = self.model.predict(z, np.zeros_like(z))
        hi = self.model.predict(z, np.full_like(z, self.supply_psi))
        return np.minimum(lo, hi), np.maximum(lo, hi)

    def contains(self, z_mm: Any, force_n: Any, *, tol_n: float = 0.0) -> np.ndarray:
        """Which (z, F) pairs lie inside the band.

        Parameters
        ----------
        z_mm, force_n : array_like
            Compression [mm] and force [N], broadcast together.
        tol_n : float
            Tolerance beyond the band [N].

        Returns
        -------
        ndarray of bool
        """
        lo, hi = self.bounds_at(z_mm)
        f = np.asarray(force_n, float)
        return (f >= lo - tol_n) & (f <= hi + tol_n)

    def outside_ranges(self, curve: Curve, *, z_max_mm: float | None = None,
                       step_mm: float = 0.05) -> list[dict[str, Any]]:
        """Compression intervals where a curve leaves the band, with the side it leaves.

        Parameters
        ----------
        curve : Curve
            Anything with ``force_at(z_mm)`` (a terrain curve).
        z_max_mm : float, optional
            Largest compression checked [mm] (default: the grid's end).
        step_mm : float
            Resolution of the check [mm].

        Returns
        -------
        list of dict
            ``{"from_mm", "to_mm", "side"}`` with side ``"above"`` or ``"below"``.
        """
        z_max = float(self.z_mm[-1]) if z_max_mm is None else z_max_mm
        z = np.arange(0.0, z_max + step_mm / 2, step_mm)
        f = curve.force_at(z)
        lo, hi = self.bounds_at(z)
        side = np.where(f > hi + 1e-9, 1, np.where(f < lo - 1e-9, -1, 0))
        out = []
        start = None
        for i, s in enumerate(side):
            if s != 0 and start is None:
                start = i
            if start is not None and (i == len(side) - 1 or side[i + 1] != side[start]):
                if side[start] != 0:
                    out.append({"from_mm": float(z[start]), "to_mm": float(z[i]),
                                "side": "above" if side[start] > 0 else "below"})
                start = None
        return out

    def to_json_dict(self) -> dict[str, Any]:
        """The ``workspace --json`` object."""
        return {"z_mm": self.z_mm.tolist(), "force_min_N": self.force_min_n.tolist(),
                "force_max_N": self.force_max_n.tolist(), "supply_psi": self.supply_psi}
