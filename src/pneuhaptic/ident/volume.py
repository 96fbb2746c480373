"""Bladder volume V(z) and contact area A(z) from one sealed compression (polytropic shortcut).

With all valves closed the air mass is fixed, and a polytropic compression gives
``V(z) / V0 = (P0 / P(z))^(1/n)`` (absolute pressures; n = 1.4 for a compression much
faster than the gas's heat-transfer time, 1.0 for one much slower). It is an
approximation: the gas keeps gamma = 1.4 and exchanges heat with the walls, so between
those limits no single n is right (a 4 s compression with a 0.6 s heat-transfer time
overstates V0 by more than 10 % at n = 1.4). n is the user's assumption, a hyperparameter,
never the twin's value. With a log of compressions at two rates held at depth
(:func:`pneuhaptic.procedures.sealed.sealed_test`), :class:`pneuhaptic.ident.sealed.SealedChamberModel`
fits V0 and the heat-transfer time instead; ``reproduce`` uses that.

The pressure ratio fixes the volume only up to the scale V0. The scale comes from the
force model: the contact area is its pressure derivative
``A(z) = dF/dP``, so the swept volume ``V0 - V(z) = integral_0^z A`` is known in absolute
terms, and V0 is the least-squares solution of ``V0 (1 - r(z)) = swept(z)``. The area is
then also estimated from the data alone, ``A = -dV/dz`` of a cubic fit to V(z): agreement
with the force model's area checks both models.

The sliding-mode controller needs V_min and V_max over the workspace and an upper bound
A_b,u of the contact area (reported with a 10 % margin).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import integrate

from ..errors import IdentificationError, NotFittedError, ParameterError
from ..models.force import PAPER_EQ4, ForceModel
from ..models.volume import VolumeFit
from ..units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA
from .base import Estimator
from .force import check_range


class VolumeModel(Estimator[VolumeFit]):
    """Estimator of V(z) from a sealed compression: ``fit(z, p)`` returns self; then
    ``model_`` (a :class:`~pneuhaptic.models.volume.VolumeFit`), ``predict``, ``score``.

    Parameters
    ----------
    polytropic_exponent : float
        n of the compression, 1.0 (isothermal, slow) to 1.67; 1.4 for a fast, adiabatic
        compression of air [-].
    atmosphere_psia : float
        Local atmosphere [psia].
    force_model : ForceModel, optional
        Force model whose dF/dP is the contact area (default: the paper's eq. 4).
    area_margin : float
        Margin on the largest contact area for the controller's bound A_b,u [-].

    Attributes
    ----------
    model_ : VolumeFit
        The fitted value.
    v0_m3_ : float
        Volume at z = 0 [m^3].
    v_min_m3_, v_max_m3_ : float
        Smallest and largest volume over the compressed range [m^3].
    area_max_m2_ : float
        Bound A_b,u of the contact area (with the margin) [m^2].
    z_mm_ : ndarray, shape (41,)
        Compression grid [mm].
    volume_m3_, area_m2_, area_model_m2_ : ndarray, shape (41,)
        V(z) [m^3], A = -dV/dz from the data [m^2] and A = dF/dP of the force model [m^2].
    p0_psia_ : float
        Absolute pressure at z = 0 [psia].
    n_samples_ : int
        Samples in contact used.
    rmse_m3_ : float
        RMS residual of the V0 fit [m^3].
    """

    model_type = VolumeFit

    def __init__(self, *, polytropic_exponent: float = 1.4, atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA,
                 force_model: ForceModel | None = None, area_margin: float = 0.10) -> None:
        if not 1.0 <= polytropic_exponent <= 1.67:
            raise IdentificationError(
                f"polytropic_exponent={polytropic_exponent}: expected 1.0 (isothermal) to 1.67")
        self.polytropic_exponent = polytropic_exponent
        self.atmosphere_psia = atmosphere_psia
        self.force_model = PAPER_EQ4 if force_model is None else force_model
        self.area_margin = area_margin

    def __repr__(self) -> str:
        state = repr(self.model_) if hasattr(self, "v0_m3_") else "not fitted"
        return (f"VolumeModel(polytropic_exponent={self.polytropic_exponent:g}, "
                f"atmosphere_psia={self.atmosphere_psia:g}, area_margin={self.area_margin:g}, "
                f"force_model={self.force_model!r}): {state}")

    fit_columns = ("z_mm", "pressure_psi")

    def fit(self, z_mm: Any, p_psi: Any, *, source: str = "log") -> VolumeModel:
        """Fit from the samples of a sealed compression.

        Parameters
        ----------
        z_mm : array_like, shape (n,)
            Compression [mm].
        p_psi : array_like, shape (n,)
            Gauge pressure [psi].
        source : str
            Name of the data in error messages.

        Returns
        -------
        VolumeModel
            self, fitted.
        """
        z = np.asarray(z_mm, float)
        p = np.asarray(p_psi, float) + self.atmosphere_psia
        ok = np.isfinite(z) & np.isfinite(p)
        z, p = z[ok], p[ok]
        check_range(source, "z_mm", z, 200.0, "mm")
        check_range(source, "pressure_psi", p, 500.0, "psi")
        if z.size < 20:
            raise IdentificationError(f"{source}: {z.size} valid samples; a sealed compression "
                                      "needs at least 20")
        if np.ptp(z) < 2.0:
            raise IdentificationError(f"{source}: the compression spans {np.ptp(z):.3g} mm; "
                                      "compress the sealed bladder by several mm")
        if np.ptp(p) < 0.5:
            raise IdentificationError(
                f"{source}: the pressure changes by only {np.ptp(p):.3g} psi. Is the bladder "
                "sealed (all valves closed) during the compression?")
        if np.any(p <= 0):
            raise IdentificationError(
                f"{source}: absolute pressure <= 0 (gauge below -{self.atmosphere_psia} psi); "
                "check the pressure column and --p-atm-psia")
        p0 = float(np.median(p[z <= z.min() + 0.05]))
        contact = z > 0.05
        zc, pc = z[contact], p[contact]
        r = (p0 / pc) ** (1.0 / self.polytropic_exponent)
        fm = self.force_model
        grid = np.linspace(0.0, max(zc.max(), 1e-3), 401)
        area_n_psi = fm.d_dp(grid, 0.0)
        swept = integrate.cumulative_trapezoid(area_n_psi, grid, initial=0.0) / PA_PER_PSI * 1e-3
        swept_c = np.interp(zc, grid, swept)
        x = 1.0 - r
        denom = float(x @ x)
        if denom <= 0:
            raise IdentificationError(f"{source}: the pressure does not rise with compression")
        v0 = float(x @ swept_c) / denom
        if not v0 > 0:
            raise IdentificationError(f"{source}: the fitted volume is not positive ({v0:.3g} m^3)")
        v = v0 * r
        coef = np.polyfit(zc, v, 3)
        zg = np.linspace(0.0, float(zc.max()), 41)
        vg = np.polyval(coef, zg)
        ag = -np.polyval(np.polyder(coef), zg) * 1e3  # m^3/mm -> m^2
        area_m2 = np.maximum(ag, 0.0)
        area_model_m2 = fm.d_dp(zg, 0.0) / PA_PER_PSI
        try:
            model = VolumeFit(
                v0, float(v.min()), float(max(v0, vg.max())),
                float(max(area_m2.max(), area_model_m2.max()) * (1.0 + self.area_margin)),
                zg, vg, area_m2, area_model_m2, polytropic_exponent=self.polytropic_exponent,
                p0_psia=p0, n_samples=int(zc.size),
                rmse_m3=float(np.sqrt(np.mean((v0 * x - swept_c) ** 2))))
        except ParameterError as exc:
            raise IdentificationError(f"{source}: the fitted volume is not usable ({exc})") from None
        self._model = model
        self.p0_psia_ = p0
        self.v0_m3_ = v0
        self.v_max_m3_ = model.v_max_m3
        self.v_min_m3_ = model.v_min_m3
        self.z_mm_ = zg
        self.volume_m3_ = vg
        self.area_m2_ = area_m2
        self.area_model_m2_ = area_model_m2
        self.area_max_m2_ = model.area_max_m2
        self.n_samples_ = model.n_samples
        self.rmse_m3_ = model.rmse_m3
        return self

    @property
    def model_(self) -> VolumeFit:
        """The fitted value (what the force controller consumes)."""
        if "_model" not in vars(self):
            raise NotFittedError("this VolumeModel is not fitted yet; call fit first")
        return self._model

    def predict(self, z_mm: Any) -> np.ndarray:
        """Volume at compression (interpolated on the fitted curve).

        Parameters
        ----------
        z_mm : array_like
            Compression [mm].

        Returns
        -------
        ndarray
            Volume [m^3], same shape as ``z_mm``.
        """
        return self.model_.predict(z_mm)

    def score(self, z_mm: Any, p_psi: Any) -> float:
        """RMS volume error on another sealed compression.

        The data's volume is the gas law's ``V0 (P0 / P)^(1/n)`` with the fitted V0 and the
        data's own pressure at z = 0.

        Parameters
        ----------
        z_mm : array_like, shape (n,)
            Compression [mm].
        p_psi : array_like, shape (n,)
            Gauge pressure [psi].

        Returns
        -------
        float
            RMS difference to :meth:`predict` over the samples in contact [m^3].
        """
        m = self.model_
        z = np.asarray(z_mm, float)
        p = np.asarray(p_psi, float) + self.atmosphere_psia
        ok = np.isfinite(z) & np.isfinite(p) & (p > 0)
        z, p = z[ok], p[ok]
        if z.size == 0:
            raise IdentificationError("score: no finite samples with a positive absolute pressure")
        p0 = float(np.median(p[z <= z.min() + 0.05]))
        contact = z > 0.05
        v = m.v0_m3 * (p0 / p[contact]) ** (1.0 / self.polytropic_exponent)
        return float(np.sqrt(np.mean((v - m.predict(z[contact])) ** 2)))
