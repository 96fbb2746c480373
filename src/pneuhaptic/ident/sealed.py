"""V0, the heat-transfer time and the volume curve from sealed compressions (the gas ODE).

The log is :func:`pneuhaptic.procedures.sealed.sealed_test`'s: sealed compressions at two rates,
each held at depth. The gas keeps its heat-capacity ratio gamma = 1.4
(:data:`~pneuhaptic.models.volume.AIR_HEAT_CAPACITY_RATIO`) and exchanges heat with walls
at ambient temperature with a time constant tau (:mod:`.sealed_ode`); what the compressions
identify is therefore V0 and tau, not a polytropic exponent.

Model. The volume is ``V(z) = V0 - S(z)`` with ``S`` the volume swept by the contact area
of the force model, ``A = dF/dP`` (virtual work; :mod:`pneuhaptic.physics.geometry`): the
pressure ratios fix only ``S / V0``, so the force model gives the absolute scale. For
trial (V0, tau) each segment is simulated from its logged z(t), starting at rest from its
own baseline pressure P0 (the median over the rest before the first contact), and
``scipy.optimize.least_squares`` matches the logged pressure. The fast compression and the
relaxation during the holds pin tau; the relaxed (isothermal) pressures pin V0. Standard
errors come from the Jacobian at the solution assuming white pressure noise (a lower
bound when the model is not exact). Then the data alone give the volume: with the fitted
tau, eq. (2) of :mod:`.sealed_ode` turns the logged pressure into the gas temperature and
``V = V0 theta P0 / P``; a cubic in z fitted to it gives ``A = -dV/dz``, which should agree
with the force model's area (a check of both models).

The volume curve and its bounds span the workspace: the compressed range of the log and,
beyond it, the force model's range (its swept volume; :attr:`z_measured_mm_` says where
the data end). The sliding-mode controller needs V_min, V_max and a bound A_b,u of the
contact area (with a margin); the pressure controller needs V0.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
from scipy import integrate, optimize

from ..errors import IdentificationError, NotFittedError, ParameterError, PneuhapticWarning
from ..models.force import PAPER_EQ4, ForceModel
from ..models.volume import AIR_HEAT_CAPACITY_RATIO, VolumeFit
from ..units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA
from .base import DEFAULT_SOURCE, Estimator, LogInput, as_frame
from .force_support import check_range
from .sealed_ode import theta_from_pressure, theta_from_volume

CONTACT_MM = 0.05
"""Compression above which the bladder is in contact [mm] (beyond the z noise)."""
TAU_BOUNDS_S = (0.01, 1000.0)
"""Search range of the heat-transfer time [s]."""


class _Segment:
    """One sealed compression: samples, baseline and swept volume."""

    def __init__(self, t: np.ndarray, z: np.ndarray, p_pa: np.ndarray, swept: np.ndarray) -> None:
        self.t, self.z, self.p, self.swept = t, z, p_pa, swept
        self.p0 = float(np.median(p_pa[: int(np.argmax(z > CONTACT_MM))]))

    def pressure(self, v0: float, tau: float) -> np.ndarray:
        v = np.maximum(v0 - self.swept, 1e-3 * v0)
        theta = theta_from_volume(self.t, np.log(v), AIR_HEAT_CAPACITY_RATIO, 1.0 / tau)
        return self.p0 * theta * v0 / v


class SealedChamberModel(Estimator[VolumeFit]):
    """Estimator of V0, the heat-transfer time and V(z) from sealed compressions.

    ``fit(frame)`` returns self; then ``model_`` (a :class:`~pneuhaptic.models.volume.VolumeFit`
    with ``method="sealed-ode"``), ``predict`` (the pressure of a log) and ``score``.

    Parameters
    ----------
    atmosphere_psia : float
        Local atmosphere [psia] (a bench setting: the barometer).
    force_model : ForceModel, optional
        Force model whose dF/dP is the contact area (default: the paper's eq. 4).
    area_margin : float
        Margin on the largest contact area for the controller's bound A_b,u [-].

    Attributes
    ----------
    model_ : VolumeFit
        The fitted value.
    v0_m3_, v0_std_m3_ : float
        Volume at z = 0 and its standard error [m^3].
    heat_transfer_time_s_, heat_transfer_time_std_s_ : float
        Heat-transfer time constant and its standard error [s].
    rmse_psi_ : float
        RMS pressure residual [psi].
    v_min_m3_, v_max_m3_ : float
        Smallest and largest volume over the workspace [m^3].
    area_max_m2_ : float
        Bound A_b,u of the contact area (with the margin) [m^2].
    z_mm_ : ndarray, shape (41,)
        Grid over the workspace [mm].
    volume_m3_, area_m2_, area_model_m2_ : ndarray, shape (41,)
        V(z) [m^3], A = -dV/dz from the data (the force model's beyond the data) [m^2] and
        A = dF/dP of the force model [m^2].
    z_measured_mm_ : float
        Deepest compression in the log [mm].
    p0_psia_ : float
        Baseline pressure of the first segment [psia].
    n_segments_, n_samples_ : int
        Segments and samples used.
    """

    model_type = VolumeFit

    required_columns = ("time_s", "z_mm", "pressure_psi")

    def __init__(self, *, atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA,
                 force_model: ForceModel | None = None, area_margin: float = 0.10) -> None:
        self.atmosphere_psia = atmosphere_psia
        self.force_model = PAPER_EQ4 if force_model is None else force_model
        self.area_margin = area_margin

    def __repr__(self) -> str:
        state = repr(self.model_) if "_model" in vars(self) else "not fitted"
        return (f"SealedChamberModel(atmosphere_psia={self.atmosphere_psia:g}, "
                f"area_margin={self.area_margin:g}, force_model={self.force_model!r}): {state}")

    # -------------------------------------------------------------------- data
    def _grid(self, z_max_mm: float) -> tuple[np.ndarray, np.ndarray]:
        zg = np.linspace(0.0, z_max_mm, 801)
        area = self.force_model.d_dp(zg, 0.0) / PA_PER_PSI  # m^2
        return zg, integrate.cumulative_trapezoid(area, zg * 1e-3, initial=0.0)

    def _segments(self, frame: pd.DataFrame, source: str, z_max_mm: float) -> list[_Segment]:
        missing = [c for c in self.required_columns if c not in frame.columns]
        if missing:
            raise IdentificationError(f"{source}: missing column(s) {', '.join(missing)}; a sealed "
                                      "compression log needs time_s, z_mm, pressure_psi")
        for col in ("duty_in_pct", "duty_out_pct"):
            if col in frame.columns and float(np.nanmax(np.abs(frame[col].to_numpy(float)))) > 0:
                raise IdentificationError(f"{source}: column {col} is not 0: the valves must stay "
                                          "closed during a sealed compression (if a pressure limit "
                                          "vented it, compress less deep)")
        seg = frame["segment"].to_numpy() if "segment" in frame.columns else np.zeros(len(frame))
        zg, sg = self._grid(z_max_mm)
        out = []
        for s in pd.unique(seg):
            part = frame[seg == s]
            t = part["time_s"].to_numpy(float)
            z = part["z_mm"].to_numpy(float)
            p = part["pressure_psi"].to_numpy(float) + self.atmosphere_psia
            ok = np.isfinite(t) & np.isfinite(z) & np.isfinite(p)
            t, z, p = t[ok], z[ok], p[ok]
            name = f"{source} segment {s}"
            check_range(name, "z_mm", z, 200.0, "mm")
            check_range(name, "pressure_psi", p, 500.0, "psi")
            if t.size < 50 or np.any(np.diff(t) <= 0):
                raise IdentificationError(f"{name}: expected at least 50 samples with increasing "
                                          "time_s")
            if np.any(p <= 0):
                raise IdentificationError(f"{name}: absolute pressure <= 0 (gauge below "
                                          f"-{self.atmosphere_psia} psi); check pressure_psi and "
                                          "the atmosphere")
            first = int(np.argmax(z > CONTACT_MM))
            if not np.any(z > CONTACT_MM) or first < 20:
                raise IdentificationError(f"{name}: expected a rest of at least 20 samples at z = 0 "
                                          "before the compression (the baseline pressure)")
            if np.ptp(z) < 2.0 or np.ptp(p) < 0.5:
                raise IdentificationError(
                    f"{name}: compression {np.ptp(z):.3g} mm, pressure change {np.ptp(p):.3g} psi; "
                    "compress the sealed bladder (all valves closed) by several mm")
            swept = np.interp(np.maximum(z, 0.0), zg, sg)
            out.append(_Segment(t, z, p * PA_PER_PSI, swept))
        return out

    # --------------------------------------------------------------------- fit
    def fit(self, frame: LogInput, *, source: str = DEFAULT_SOURCE) -> SealedChamberModel:
        """Fit V0 and the heat-transfer time to a sealed-compression log.

        Parameters
        ----------
        frame : pandas.DataFrame, BenchLog or path
            Columns ``time_s`` [s], ``z_mm`` [mm], ``pressure_psi`` [psi gauge]; optional
            ``segment`` (one sealed compression each, each starting at rest at z = 0) and
            ``duty_in_pct``/``duty_out_pct`` [%] (must be 0: sealed).
        source : str
            Name of the data in error messages.

        Returns
        -------
        SealedChamberModel
            self, fitted.
        """
        frame, source = as_frame(frame, source=source)
        z_all = frame["z_mm"].to_numpy(float) if "z_mm" in frame.columns else np.zeros(0)
        z_meas = float(np.nanmax(z_all)) if z_all.size else 0.0
        z_ws = max(z_meas, float(self.force_model.z_range_mm[1]))
        segs = self._segments(frame, source, z_ws)
        zg, sg = self._grid(z_ws)
        s_max = float(np.interp(z_meas, zg, sg))
        if not s_max > 0:
            raise IdentificationError(f"{source}: the force model's contact area sweeps no volume "
                                      f"up to {z_meas:.3g} mm")
        v0_init = self._initial_v0(segs, s_max)

        def residual(x: np.ndarray) -> np.ndarray:
            v0, tau = x[0] * 1e-6, math.exp(x[1])
            return np.concatenate([(s.pressure(v0, tau) - s.p) / PA_PER_PSI for s in segs])

        lo = 1.02 * s_max * 1e6
        x0 = np.array([max(v0_init * 1e6, 1.05 * lo), math.log(2.0)])
        bounds = ([lo, math.log(TAU_BOUNDS_S[0])], [max(50.0 * lo, 10 * x0[0]), math.log(TAU_BOUNDS_S[1])])
        sol = optimize.least_squares(residual, x0, bounds=bounds, x_scale=np.array([1.0, 0.1]),
                                     diff_step=1e-4)
        if not sol.success:
            raise IdentificationError(f"{source}: the sealed-chamber fit did not converge ({sol.message})")
        v0, tau = sol.x[0] * 1e-6, math.exp(sol.x[1])
        n = sol.fun.size
        s2 = float(sol.fun @ sol.fun) / max(n - 2, 1)
        try:
            cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
            v0_std, tau_std = math.sqrt(cov[0, 0]) * 1e-6, tau * math.sqrt(cov[1, 1])
        except np.linalg.LinAlgError:
            v0_std = tau_std = math.nan
        if not (tau_std < 0.5 * tau) or sol.x[1] >= bounds[1][1] - 1e-6:
            warnings.warn(f"{source}: the heat-transfer time is poorly determined ({tau:.3g} +- "
                          f"{tau_std:.3g} s); hold the compression for several time constants and "
                          "compress at two rates", PneuhapticWarning, stacklevel=2)
        self._finish(segs, v0, tau, v0_std, tau_std, float(np.sqrt(np.mean(sol.fun ** 2))),
                     z_meas, z_ws, source)
        return self

    @staticmethod
    def _initial_v0(segs: list[_Segment], s_max: float) -> float:
        """Isothermal guess from the end of the hold: ``V0 (1 - P0/P_end) = S``."""
        s = segs[-1]
        deep = np.flatnonzero(s.swept >= 0.99 * s.swept.max())
        p_end = float(np.median(s.p[deep[-max(deep.size // 10, 1):]]))
        ratio = 1.0 - s.p0 / p_end
        return float(s.swept.max()) / ratio if ratio > 0 else 2.0 * s_max

    def _finish(self, segs: list[_Segment], v0: float, tau: float, v0_std: float,
                tau_std: float, rmse_psi: float, z_meas: float, z_ws: float, source: str) -> None:
        zs, vs, resid = [], [], []
        for s in segs:
            theta = theta_from_pressure(s.t, np.log(s.p), AIR_HEAT_CAPACITY_RATIO, 1.0 / tau)
            contact = s.z > CONTACT_MM
            v_data = v0 * theta[contact] * s.p0 / s.p[contact]
            zs.append(s.z[contact])
            vs.append(v_data)
            resid.append(v_data - (v0 - s.swept[contact]))
        z_c, v_c = np.concatenate(zs), np.concatenate(vs)
        coef = np.polyfit(z_c, v_c, 3)
        zg = np.linspace(0.0, z_ws, 41)
        zf, sf = self._grid(z_ws)
        volume = v0 - np.interp(zg, zf, sf)
        area_model = np.asarray(self.force_model.d_dp(zg, 0.0), float) / PA_PER_PSI
        area_data = np.maximum(-np.polyval(np.polyder(coef), zg) * 1e3, 0.0)  # m^3/mm -> m^2
        area = np.where(zg <= z_meas, area_data, area_model)
        try:
            model = VolumeFit(
                v0, float(volume.min()), float(volume.max()),
                float(max(area.max(), area_model.max()) * (1.0 + self.area_margin)),
                zg, volume, area, area_model, polytropic_exponent=AIR_HEAT_CAPACITY_RATIO,
                p0_psia=segs[0].p0 / PA_PER_PSI, n_samples=int(sum(s.t.size for s in segs)),
                rmse_m3=float(np.sqrt(np.mean(np.concatenate(resid) ** 2))),
                heat_transfer_time_s=tau, v0_std_m3=v0_std, heat_transfer_time_std_s=tau_std,
                rmse_psi=rmse_psi, method="sealed-ode")
        except ParameterError as exc:
            raise IdentificationError(f"{source}: the fitted volume is not usable ({exc})") from None
        self._model = model
        self.v0_m3_, self.v0_std_m3_ = v0, v0_std
        self.heat_transfer_time_s_, self.heat_transfer_time_std_s_ = tau, tau_std
        self.rmse_psi_ = rmse_psi
        self.v_min_m3_, self.v_max_m3_ = model.v_min_m3, model.v_max_m3
        self.area_max_m2_ = model.area_max_m2
        self.z_mm_, self.volume_m3_ = zg, volume
        self.area_m2_, self.area_model_m2_ = area, area_model
        self.z_measured_mm_ = z_meas
        self.p0_psia_ = model.p0_psia
        self.n_segments_, self.n_samples_ = len(segs), model.n_samples

    # ------------------------------------------------------------------- use
    @property
    def model_(self) -> VolumeFit:
        """The fitted value (what the force and pressure controllers consume)."""
        if "_model" not in vars(self):
            raise NotFittedError("this SealedChamberModel is not fitted yet; call fit first")
        return self._model

    def predict(self, frame: pd.DataFrame) -> np.ndarray:
        """Pressure of a sealed-compression log simulated with the fitted V0 and tau.

        Parameters
        ----------
        frame : pandas.DataFrame
            A log as for :meth:`fit` (its baseline pressures and z(t) are used).

        Returns
        -------
        ndarray, shape (n_valid,)
            Gauge pressure [psi] at the log's finite samples, segment by segment.
        """
        m = self.model_
        segs = self._segments(frame, "predict", float(m.z_mm[-1]))
        p = np.concatenate([s.pressure(m.v0_m3, m.heat_transfer_time_s) for s in segs])
        return p / PA_PER_PSI - self.atmosphere_psia

    def score(self, frame: pd.DataFrame) -> float:
        """RMS pressure error on another sealed-compression log [psi].

        Parameters
        ----------
        frame : pandas.DataFrame
            A log as for :meth:`fit`.

        Returns
        -------
        float
        """
        m = self.model_
        segs = self._segments(frame, "score", float(m.z_mm[-1]))
        err = np.concatenate([s.pressure(m.v0_m3, m.heat_transfer_time_s) - s.p for s in segs])
        return float(np.sqrt(np.mean(err ** 2))) / PA_PER_PSI


__all__ = ["CONTACT_MM", "TAU_BOUNDS_S", "SealedChamberModel"]
