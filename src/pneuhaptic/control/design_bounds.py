"""The bounds of the design procedure (``docs/control.md``), each from an identified fit.

:func:`model_bounds` gives the relative bounds of dF/dz, dF/dP (and the contact area) and
V(z) that the sound gain rho uses, and the allocation's relative and additive flow error,
from the force model's coefficient intervals and residual bound, the sealed
compression's volume and area, and the flow maps' duty RMS error.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..physics.geometry import volume_m3
from ..physics.lee import lohm_drive
from ..units import M3S_PER_LPM, PA_PER_PSI, STD_PRESSURE_PA

DFDZ_BOUND_MAX = 0.95
"""Largest relative bound of dF/dz the design writes [-] (:func:`model_bounds` says why a
bound at or above 1 is clipped)."""

if TYPE_CHECKING:
    from .design import DesignInputs


def _rel_box(values: np.ndarray, terms: list[tuple[np.ndarray, float]]) -> float:
    """Largest change of ``values`` over a box of coefficient half-widths, relative to the
    largest ``|values|`` (a derivative that crosses zero has no useful pointwise ratio)."""
    dev = sum(np.abs(basis) * half for basis, half in terms)
    scale = float(np.max(np.abs(values)))
    return float(np.max(dev)) / scale if scale > 0 else 0.0


def model_bounds(inp: DesignInputs) -> dict[str, float]:
    """Relative bounds of dF/dz, dF/dP, V(z) and the allocation error, from the fits.

    * dF/dP and the area: the coefficient intervals (a box) plus the largest relative
      difference between the sealed compression's area -dV/dz and the model's dF/dP;
    * V(z): the largest relative difference of the measured volume from V0 minus the
      model's swept volume;
    * dF/dz: the coefficient box (relative to the largest ``|dF/dz|``) plus the model's
      relative residual bound (its form error), clipped to :data:`DFDZ_BOUND_MAX` (the
      unclipped sum is returned as ``dfdz_bound_frac_raw``). Why the clip is physical: the
      bound is used as ``|dF/dz| <= (1 + delta) |dF/dz_model|`` and, in the controller's
      field, must be a fraction in [0, 1). A sum >= 1 says the fit's error is as large as
      the stiffness itself, i.e. that the fit does not know even the sign of dF/dz. The
      sign is known without a fit: a passive bladder pressed at fixed pressure gains
      contact area (eq. 4's z-terms), and a compliant robot or load cell in series only
      lowers the stiffness the bench sees (series springs), never raises or inverts it.
      So the measured stiffness lies between 0 and the model's upper cover, and a
      relative error beyond 1 carries no information the sign does not. What the clip
      gives up: a true stiffness above 1.95 times the model's is not covered;
    * allocation: relative flow error ``2 rmse / (b (50 - c))`` of the worse map at half
      duty, and the additive flow ``beta0`` the map cannot resolve near its dead band (the
      flow at ``c + 2 rmse`` at half the supply; at least one duty percent when the
      error is unknown).

    Parameters
    ----------
    inp : DesignInputs
        Identified models.

    Returns
    -------
    dict
        ``dfdz_bound_frac`` (clipped), ``dfdz_bound_frac_raw`` (before the clip),
        ``dfdp_bound_frac``, ``volume_bound_frac``, ``alloc_error_frac`` [-] and
        ``beta0_m3_s`` [m^3/s].
    """
    m = inp.models
    f = m.force
    z = np.linspace(2.0, 20.0, 37)
    ci = f.ci95

    def half(name: str) -> float:
        lo, hi = ci.get(name, (np.nan, np.nan))
        return 0.5 * (hi - lo) if np.isfinite(lo) and np.isfinite(hi) else 0.0

    p = np.full_like(z, 0.5 * m.allocation.supply_psig)
    dfdp = f.d_dp(z, p)
    dfdz = f.d_dz(z, p)
    d_p = _rel_box(dfdp, [(z, half("zP")), (z * z, half("z2P"))])
    d_z = _rel_box(dfdz, [(np.ones_like(z), half("z")), (2 * z, half("z2")), (p, half("zP")),
                          (3 * z * z, half("z3")), (2 * z * p, half("z2P"))])
    d_z += f.bound_fraction
    d_v = 0.0
    vol = inp.volume
    c = f.paper_form()
    if vol is not None and vol.z_mm.size:
        zz = np.asarray(vol.z_mm)
        inside = zz >= 2.0
        if vol.area_m2.size == zz.size and vol.area_model_m2.size == zz.size and np.any(inside):
            am = np.asarray(vol.area_model_m2)[inside]
            ad = np.asarray(vol.area_m2)[inside]
            d_p += float(np.max(np.abs(ad - am) / np.maximum(np.abs(am), 1e-9)))
        vm = np.array([volume_m3(float(zi), vol.v0_m3, c[2], c[4], 0.0) for zi in zz])
        d_v = float(np.max(np.abs(np.asarray(vol.volume_m3) - vm) / vm))
    a = m.allocation
    eps = max(2.0 * r / (mp.b * max(50.0 - mp.c, 1.0))
              for r, mp in zip(inp.duty_rmse_pct, (a.inlet, a.outlet), strict=True))
    p_mid = a.atmosphere_psia + 0.5 * a.supply_psig
    beta0 = np.inf
    for r, mp, up, down in ((inp.duty_rmse_pct[0], a.inlet, a.atmosphere_psia + a.supply_psig,
                             p_mid),
                            (inp.duty_rmse_pct[1], a.outlet, p_mid,
                             a.atmosphere_psia + a.exhaust_psig)):
        lohm = float(mp.lohm(mp.c + max(2.0 * r, 1.0)))  # at least one duty percent
        q_std = lohm_drive(up, down, a.lee_k, a.f_t) / lohm * M3S_PER_LPM
        beta0 = min(beta0, q_std * STD_PRESSURE_PA / (p_mid * PA_PER_PSI))
    return {"dfdz_bound_frac": float(min(d_z, DFDZ_BOUND_MAX)), "dfdz_bound_frac_raw": float(d_z),
            "dfdp_bound_frac": float(d_p),
            "volume_bound_frac": float(d_v), "alloc_error_frac": float(min(eps, 0.9)),
            "beta0_m3_s": float(beta0)}
