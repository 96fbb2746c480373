"""The fitted bladder volume V(z) and contact area bound: a frozen value that the volume
estimators (:mod:`pneuhaptic.ident.sealed`, the sealed-chamber fit with heat transfer, and
:mod:`pneuhaptic.ident.volume`, the polytropic approximation) produce and the force and
pressure controllers consume."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..io.atomic import write_json_atomic
from ..io.models import load_json
from ..units import STANDARD_ATMOSPHERE_PSIA

AIR_HEAT_CAPACITY_RATIO = 1.4
"""gamma = c_p / c_v of dry air [-]: a property of the gas, not of the bladder; with heat
transfer to the walls the gas keeps it (the walls' heat exchange is a separate term)."""


def _opt(v: float) -> float | None:
    """NaN (unknown) as JSON null."""
    return None if not np.isfinite(v) else float(v)


@dataclass(frozen=True)
class VolumeFit:
    """Volume over the workspace from a sealed compression.

    Attributes
    ----------
    v0_m3 : float
        Volume at z = 0 [m^3].
    v_min_m3, v_max_m3 : float
        Smallest and largest volume over the compressed range [m^3].
    area_max_m2 : float
        Upper bound A_b,u of the contact area (with the estimator's margin) [m^2].
    z_mm : ndarray, shape (n,)
        Compression grid [mm].
    volume_m3 : ndarray, shape (n,)
        V(z) on the grid [m^3].
    area_m2 : ndarray, shape (n,)
        A(z) = -dV/dz from the data alone [m^2] (may be empty).
    area_model_m2 : ndarray, shape (n,)
        A(z) = dF/dP of the force model [m^2] (may be empty).
    polytropic_exponent : float
        Exponent of the gas law the estimator assumed [-]: for the sealed-chamber fit the
        heat-capacity ratio of air (:data:`AIR_HEAT_CAPACITY_RATIO`), the walls' heat
        exchange being a separate term; for the polytropic approximation its n.
    p0_psia : float
        Absolute pressure of the sealed bladder at z = 0 [psia].
    n_samples : int
        Samples used.
    rmse_m3 : float
        RMS residual of the V0 fit [m^3] (NaN if unknown).
    heat_transfer_time_s : float
        Time constant of the gas temperature relaxing to the walls' (ambient) temperature
        [s] (NaN if the estimator does not identify it).
    v0_std_m3, heat_transfer_time_std_s : float
        Standard errors of V0 [m^3] and of the heat-transfer time [s] (NaN if unknown).
    rmse_psi : float
        RMS pressure residual of the sealed-chamber fit [psi] (NaN if unknown).
    method : str
        ``"sealed-ode"`` (sealed-chamber ODE fit with heat transfer) or ``"polytropic"``.
    """

    v0_m3: float
    v_min_m3: float
    v_max_m3: float
    area_max_m2: float
    z_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    volume_m3: np.ndarray = field(default_factory=lambda: np.zeros(0))
    area_m2: np.ndarray = field(default_factory=lambda: np.zeros(0))
    area_model_m2: np.ndarray = field(default_factory=lambda: np.zeros(0))
    polytropic_exponent: float = 1.4
    p0_psia: float = STANDARD_ATMOSPHERE_PSIA
    n_samples: int = 0
    rmse_m3: float = float("nan")
    heat_transfer_time_s: float = float("nan")
    v0_std_m3: float = float("nan")
    heat_transfer_time_std_s: float = float("nan")
    rmse_psi: float = float("nan")
    method: str = "polytropic"

    def __post_init__(self) -> None:
        for name in ("v0_m3", "v_min_m3", "v_max_m3", "area_max_m2"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v > 0):
                raise ParameterError(f"VolumeFit.{name}={v!r}: expected a finite number > 0")
        if self.v_min_m3 > self.v_max_m3:
            raise ParameterError(f"VolumeFit: v_min_m3={self.v_min_m3} exceeds v_max_m3={self.v_max_m3}")
        if self.method not in ("sealed-ode", "polytropic"):
            raise ParameterError(f"VolumeFit.method={self.method!r}: expected sealed-ode or polytropic")
        tau = self.heat_transfer_time_s
        if not (np.isnan(tau) or tau > 0):
            raise ParameterError(f"VolumeFit.heat_transfer_time_s={tau!r}: expected > 0 s (or NaN)")

    def __repr__(self) -> str:
        heat = ("" if np.isnan(self.heat_transfer_time_s)
                else f", heat-transfer time {self.heat_transfer_time_s:.3g} s")
        return (f"VolumeFit(V0={self.v0_m3 * 1e6:.2f} mL, V in [{self.v_min_m3 * 1e6:.2f}, "
                f"{self.v_max_m3 * 1e6:.2f}] mL, A_max={self.area_max_m2 * 1e6:.0f} mm^2{heat})")

    def predict(self, z_mm: Any) -> np.ndarray:
        """Volume [m^3] at compression [mm] (interpolated on the fitted curve).

        Parameters
        ----------
        z_mm : array_like
            Compression [mm].

        Returns
        -------
        ndarray
        """
        return np.interp(z_mm, self.z_mm, self.volume_m3)

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify volume --json`` object (volumes in mL, areas in mm^2; unknown
        values are null)."""
        return {"V0_mL": self.v0_m3 * 1e6, "V_min_mL": self.v_min_m3 * 1e6,
                "V_max_mL": self.v_max_m3 * 1e6, "A_max_mm2": self.area_max_m2 * 1e6,
                "polytropic_exponent": self.polytropic_exponent, "p0_psia": self.p0_psia,
                "n_samples": self.n_samples, "rmse_mL": self.rmse_m3 * 1e6,
                "method": self.method,
                "heat_transfer_time_s": _opt(self.heat_transfer_time_s),
                "heat_transfer_time_std_s": _opt(self.heat_transfer_time_std_s),
                "V0_std_mL": _opt(self.v0_std_m3 * 1e6), "rmse_psi": _opt(self.rmse_psi),
                "z_mm": np.asarray(self.z_mm).tolist(),
                "volume_mL": (np.asarray(self.volume_m3) * 1e6).tolist(),
                "area_mm2": (np.asarray(self.area_m2) * 1e6).tolist(),
                "area_force_model_mm2": (np.asarray(self.area_model_m2) * 1e6).tolist()}

    def save(self, path: str | Path) -> None:
        """Write the fit as JSON.

        Parameters
        ----------
        path : str or Path
            File to write.
        """
        write_json_atomic(path, self.to_json_dict())

    @classmethod
    def load(cls, path: str | Path) -> VolumeFit:
        """Read a fit written by :meth:`save`; errors name the file and the key.

        Parameters
        ----------
        path : str or Path
            Model JSON file.
        """
        d = load_json(path, ("V0_mL", "V_min_mL", "V_max_mL", "A_max_mm2", "z_mm", "volume_mL"))

        def num(key: str, default: float | None = None) -> float:
            v = d.get(key, default)
            if v is None and default is not None:
                v = default  # null: unknown
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{path}: {key!r}={v!r}: expected a number")
            return float(v)

        def arr(key: str) -> np.ndarray:
            v = d.get(key, [])
            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                raise ParameterError(f"{path}: {key!r}: expected an array of numbers") from None
            if a.ndim != 1 or not np.all(np.isfinite(a)):
                raise ParameterError(f"{path}: {key!r}: expected a 1-D array of finite numbers")
            return a

        try:
            return cls(num("V0_mL") * 1e-6, num("V_min_mL") * 1e-6, num("V_max_mL") * 1e-6,
                       num("A_max_mm2") * 1e-6, arr("z_mm"), arr("volume_mL") * 1e-6,
                       arr("area_mm2") * 1e-6, arr("area_force_model_mm2") * 1e-6,
                       polytropic_exponent=num("polytropic_exponent", 1.4),
                       p0_psia=num("p0_psia", STANDARD_ATMOSPHERE_PSIA),
                       n_samples=int(num("n_samples", 0)),
                       rmse_m3=num("rmse_mL", float("nan")) * 1e-6,
                       heat_transfer_time_s=num("heat_transfer_time_s", float("nan")),
                       v0_std_m3=num("V0_std_mL", float("nan")) * 1e-6,
                       heat_transfer_time_std_s=num("heat_transfer_time_std_s", float("nan")),
                       rmse_psi=num("rmse_psi", float("nan")),
                       method=str(d.get("method", "polytropic")))
        except ParameterError as exc:
            raise ParameterError(str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}") from None
