"""The float32 build's error bound: how far its duties may differ from the double kernel's.

:func:`float32_bound` derives, at each step, a bound from the allocation's sensitivity and
the float32 errors of the force error and the gain (docstring), evaluated at the double
kernel's own operating point; :func:`~pneuhaptic.export.verify.verify` fails a step
outside branch ties that exceeds it.
"""

from __future__ import annotations

import numpy as np

from ..control.allocation import A as AL
from ..control.force_model import K as FK
from ..control.force_step import LAW_PD, RHO_PAPER, P
from ..control.force_step import S as FS
from ..control.signals import ST_RHO_CLIPPED
from ..units import PA_PER_PSI

U32 = 2.0 ** -24
"""Unit roundoff of float32 [-]."""


def float32_bound(params: np.ndarray, z_mm: np.ndarray, pressure_psi: np.ndarray,
                  force_n: np.ndarray, res: np.ndarray, states: np.ndarray) -> np.ndarray:
    r"""Bound on ``|duty_f32 - duty_f64|`` [%] at each step that is not a branch tie.

    Derivation (u = 2^-24, the float32 unit roundoff). Where the double kernel commands a
    duty, ``DC = a L^{-b} + c`` [%] with ``L = drive / Q_std``, so
    ``d DC / d ln Q = b (DC - c)``: a relative error ``eps_Q`` of the flow moves the duty by
    at most ``b (DC - c) eps_Q``. Where it commands 0 or 100 % (dead zone, safe state,
    overpressure, saturation) the float32 build must give the same. The flow's error:

    * the force error ``e = F_filt - F_des``: the filter state carries the rounding of its
      updates, each within ``2 u |F|``, as a geometric sum ``2 u F_max / alpha``; the
      lookup and the rate limit add ``4 u F_max``: ``de = (2 / alpha + 4) u F_max``, and
      ``d ln tanh(x) / d ln x <= 1``, so ``eps_e = de / |e|`` (``|e| >=`` the dead zone);
    * the gain ``rho + beta0``: rho grows with ``|z'|`` at the rate
      ``c = (f_z,u + n A_u P / V_l f_P,u + |dF_des/dz|) / b_min`` (:mod:`.smc_law`; the
      sound form with its local bounds ``V_l``, ``A_u`` about the model's V(z) and divided
      by ``1 - epsilon`` of the allocation, the paper's form with the workspace bounds and
      without n), and z' is a backward difference of float32 compressions,
      ``dz' = 4 u z_max / dt`` (the filter averages it), so ``eps_gain = c dz' / gain``
      with ``gain >= |Q|``. Clipped at the valve capacity, the gain is the capacity
      (within the ``32 u`` below), less sensitive, so the bound stays an upper bound; the
      commanded flow is then the valve's flow at 100 %, so its duty sits on the map's
      saturation at 100 % by construction and a rounding moves it below: at a clipped step
      (status ``rho_clipped``) a 100 % duty gets the same bound as an unsaturated one;
    * the balance-condition boundary layer (sound form, ``lambda > 0``): ``mu = b_u gain /
      lambda`` carries the gain's error into ``e / mu``, so the gain term counts twice;
    * PD: ``eps = (kp de + kd 2 de / dt) / |Q|``;
    * the pressures, the gas-law conversion and the map: ``32 u``.

    The bound is evaluated at each step from the double kernel's own values (e, z', Q,
    the readings), so it follows the operating point; F_max is the largest force of the
    log and the table, z_max the table's last compression.

    Parameters
    ----------
    params : ndarray
        The controller's parameter array.
    z_mm, pressure_psi, force_n : ndarray, shape (n,)
        The readings replayed.
    res, states : ndarray
        :func:`python_replay`'s outputs.

    Returns
    -------
    ndarray, shape (n, 2)
        Bound on the inlet and outlet duty difference [% duty].
    """
    n = int(params[P.CURVE])
    zs = params[P.CURVE + 1: P.CURVE + 1 + n]
    fs = params[P.CURVE + 1 + n: P.CURVE + 1 + 2 * n]
    finite_f = np.abs(force_n[np.isfinite(force_n)])
    f_max = max(float(np.max(np.abs(fs))), float(finite_f.max()) if finite_f.size else 0.0)
    de = (2.0 / float(params[P.ALPHA_FORCE]) + 4.0) * U32 * f_max
    dt = float(params[P.DT_S])
    dzdot = 4.0 * U32 * float(np.max(np.abs(zs))) / dt
    e = np.abs(states[:, FS.E_PREV_N])
    q = np.abs(res[:, 3])
    with np.errstate(divide="ignore", invalid="ignore"):
        eps_e = np.where(e > 0, de / e, np.inf)
        if params[P.LAW] == LAW_PD:
            eps_law = (float(params[P.KP_M3_S_N]) * de + float(params[P.KD_M3_N]) * 2.0 * de / dt) / q
        else:
            c = [float(params[P.COEF + i]) for i in (FK.C_Z, FK.C_Z2, FK.C_ZP, FK.C_Z3, FK.C_Z2P)]
            zm = np.where(np.isfinite(z_mm), z_mm, 0.0)
            pp = np.where(np.isfinite(pressure_psi), pressure_psi, 0.0)
            dfdz = c[0] + zm * (2.0 * c[1] + 3.0 * c[3] * zm) + pp * (c[2] + zm * 2.0 * c[4])
            dfdp = zm * (c[2] + zm * c[4])
            floor = float(params[P.DFDP_FLOOR_N_PSI])
            p_abs = pp * PA_PER_PSI + float(params[P.P_ATM_PA])
            npoly, vmin, vmax = (float(params[i]) for i in (P.N_POLY, P.V_MIN_M3, P.V_MAX_M3))
            idx = np.clip(np.searchsorted(zs, zm * 1e-3) - 1, 0, n - 2)
            slope = np.abs((fs[idx + 1] - fs[idx]) / (zs[idx + 1] - zs[idx]))
            area_u = np.full_like(zm, float(params[P.AREA_MAX_M2]))
            if params[P.RHO_FORM] == RHO_PAPER:
                dz_delta = dp_delta = float(params[P.BOUND_FRACTION])
            else:
                dz_delta, dp_delta = float(params[P.DELTA_DFDZ]), float(params[P.DELTA_DFDP])
            dfdp_l = np.maximum((1.0 - dp_delta) * dfdp, floor) / PA_PER_PSI
            dfdp_u = np.maximum((1.0 + dp_delta) * dfdp, floor) / PA_PER_PSI
            dfdz_u = (1.0 + dz_delta) * np.abs(dfdz) * 1e3
            if params[P.RHO_FORM] == RHO_PAPER:
                rate = (dfdz_u + area_u * p_abs / vmin * dfdp_u + slope) / (p_abs / vmax * dfdp_l)
                layer = 1.0
            else:
                v_l, v_u = np.full_like(zm, vmin), np.full_like(zm, vmax)
                dv = float(params[P.DELTA_VOLUME])
                if dv >= 0.0:  # local bounds about the model's V(z)
                    zc = np.maximum(zm, 0.0)
                    swept = (c[2] * zc ** 2 / 2.0 + c[4] * zc ** 3 / 3.0) * 1e-3 / PA_PER_PSI
                    v_nom = np.maximum(vmax - swept, vmin)
                    v_l, v_u, area_u = v_nom * (1.0 - dv), v_nom * (1.0 + dv), dfdp_u
                eps_alloc = min(max(float(params[P.ALLOC_ERROR]), 0.0), 0.9)
                rate = ((dfdz_u + npoly * area_u * p_abs / v_l * dfdp_u + slope)
                        / (npoly * p_abs / v_u * dfdp_l) / (1.0 - eps_alloc))
                layer = 2.0 if params[P.BANDWIDTH_RAD_S] > 0.0 else 1.0
            eps_law = eps_e + layer * rate * dzdot / q
    eps_q = eps_law + 32.0 * U32
    al = P.ALLOC
    out = np.zeros((res.shape[0], 2))
    clipped = (res[:, 2].astype(np.int64) & ST_RHO_CLIPPED) != 0
    for j, (ib, ic) in enumerate(((al + AL.IN_B, al + AL.IN_C), (al + AL.OUT_B, al + AL.OUT_C))):
        dc = res[:, j]
        active = (dc > 0.0) & ((dc < 100.0) | clipped) & np.isfinite(eps_q)
        out[:, j] = np.where(active, float(params[ib]) * np.abs(dc - float(params[ic])) * eps_q, 0.0)
    return out
