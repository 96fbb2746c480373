r"""The force-to-pressure cascade: inverse eq. 4, curve-slope feedforward, a pressure loop.

Why this controller (``docs/control.md``): the sliding-mode law closes the loop on the
load cell, whose reading goes through a 40 Hz filter and carries hysteresis and damping
that eq. 4 does not model; inside its boundary layer it is a proportional controller
whose error grows with the force rate the curve asks divided by a loop gain that the
PWM dead time caps. The cascade moves the fast loop to the pressure, which the
transducer measures without that filter, and supplies the flow the curve needs as a
feedforward, so the feedback only corrects model error:

1. **Reference**: the curve is looked up a dead time ahead, ``z_ref = z + z' T_d`` (the
   identified latch + valve delay; the valves act that much later), and a slow force
   integral ``F_i`` (gain ``k_i`` [rad/s], clamped, frozen while the pressure reference
   saturates) absorbs the model's bias: ``F_ref = F_des(z_ref) + F_i``.
2. **Inverse eq. 4** (:func:`pressure_for_force`): eq. 4 is affine in P,
   ``F = g(z) + h(z) P`` with ``h = dF/dP``, so ``P_des = (F_ref - g) / h``, clamped to
   0 .. the inflow limit.
3. **Feedforward** (:func:`pressure_rate`): along the curve
   ``dP_des/dt = (F_des'(z) - g'(z) - h'(z) P_des) / h * z'`` [psi/s].
4. **Pressure loop** (:func:`cascade_flow`): with the gas law
   ``dP/dt = (n P / V)(Q + A z')``, ``Q = V / (n P) (dP_des/dt + k_p dz(P_des - P)) - A z'``
   where V(z) and A(z) = dF/dP come from the identified force model and V0 (virtual
   work, :mod:`pneuhaptic.physics.geometry`) and ``dz`` is a dead zone of
   ``p_deadzone_n / h`` (the force dead zone carried to pressure). The loop is then an
   integrator of gain ``k_p`` [rad/s] in front of the dead time, which
   :mod:`pneuhaptic.control.design` sizes.

All functions are inline numba kernels composed into
:func:`.force_step.force_tracking_step`, so the cascade keeps every safeguard of that
kernel and of the actuator layer.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit
from .force_model import K


@njit(cache=True, inline="always")
def pressure_for_force(f_ref: float, z_mm: float, params: np.ndarray, base: int,
                       h_floor: float) -> tuple[float, float, float, float]:
    """Inverse eq. 4: the gauge pressure at which the model gives ``f_ref`` at ``z_mm``.

    Parameters
    ----------
    f_ref : float
        Force reference [N].
    z_mm : float
        Compression [mm].
    params : ndarray
        Array holding the eq. 4 coefficients (:data:`.force_model.COEF`) at ``base``.
    base : int
        Their offset.
    h_floor : float
        Floor of ``h = dF/dP`` [N/psi] (its value at the contact floor), > 0.

    Returns
    -------
    p_psi : float
        Pressure [psi gauge] (not clamped).
    h : float
        dF/dP used [N/psi] (>= ``h_floor``).
    dg_dz : float
        dF/dz at 0 psi [N/mm].
    dh_dz : float
        d(dF/dP)/dz [N/(psi mm)].
    """
    c_z = params[base + K.C_Z]
    c_z2 = params[base + K.C_Z2]
    c_zp = params[base + K.C_ZP]
    c_z3 = params[base + K.C_Z3]
    c_z2p = params[base + K.C_Z2P]
    z = max(z_mm, 0.0)
    g = c_z * z + c_z2 * z * z + c_z3 * z * z * z
    h = max(c_zp * z + c_z2p * z * z, h_floor)
    dg_dz = c_z + 2.0 * c_z2 * z + 3.0 * c_z3 * z * z
    dh_dz = c_zp + 2.0 * c_z2p * z
    return (f_ref - g) / h, h, dg_dz, dh_dz


@njit(cache=True, inline="always")
def pressure_rate(slope_n_mm: float, dg_dz: float, dh_dz: float, p_des_psi: float, h: float,
                  zdot_mm_s: float) -> float:
    """Feedforward rate of the pressure reference along the curve [psi/s].

    Parameters
    ----------
    slope_n_mm : float
        Curve slope dF_des/dz [N/mm].
    dg_dz : float
        dF/dz of eq. 4 at 0 psi [N/mm].
    dh_dz : float
        d(dF/dP)/dz [N/(psi mm)].
    p_des_psi : float
        Pressure reference [psi gauge].
    h : float
        dF/dP [N/psi], > 0.
    zdot_mm_s : float
        Compression rate [mm/s].

    Returns
    -------
    float
        dP_des/dt [psi/s].
    """
    return (slope_n_mm - dg_dz - dh_dz * p_des_psi) / h * zdot_mm_s


@njit(cache=True, inline="always")
def cascade_flow(p_des_pa: float, pdot_des_pa_s: float, p_pa: float, p_atm_pa: float, n: float,
                 v_m3: float, area_m2: float, zdot_m_s: float, kp_rad_s: float,
                 deadzone_pa: float) -> float:
    """Flow of the pressure loop with the gas-law feedforward [m^3/s, + into the bladder].

    Parameters
    ----------
    p_des_pa, p_pa : float
        Pressure reference and measured pressure [Pa gauge].
    pdot_des_pa_s : float
        Rate of the reference [Pa/s].
    p_atm_pa : float
        Atmosphere [Pa].
    n : float
        Polytropic exponent [-].
    v_m3 : float
        Gas volume [m^3].
    area_m2 : float
        Contact area A = -dV/dz [m^2].
    zdot_m_s : float
        Compression rate [m/s].
    kp_rad_s : float
        Pressure-loop gain [rad/s].
    deadzone_pa : float
        Half-width of the pressure dead zone [Pa] (subtracted, so the law stays continuous).

    Returns
    -------
    float
        Q_des [m^3/s at bladder conditions].
    """
    err = p_des_pa - p_pa
    if err > deadzone_pa:
        fb = err - deadzone_pa
    elif err < -deadzone_pa:
        fb = err + deadzone_pa
    else:
        fb = 0.0
    p_abs = max(p_pa + p_atm_pa, 1.0)
    return v_m3 / (n * p_abs) * (pdot_des_pa_s + kp_rad_s * fb) - area_m2 * zdot_m_s


@njit(cache=True, inline="always")
def force_integral(f_int: float, e: float, ki_rad_s: float, deadzone_n: float, limit_n: float,
                   frozen: bool, dt: float) -> float:
    """One step of the outer force integral ``dF_i/dt = -k_i e`` (clamped, conditional).

    Parameters
    ----------
    f_int : float
        Integral [N].
    e : float
        Force error F - F_des [N].
    ki_rad_s : float
        Gain [rad/s].
    deadzone_n : float
        Errors inside this band are not integrated [N].
    limit_n : float
        Clamp ``|F_i| <= limit_n`` [N].
    frozen : bool
        Hold the integral (the pressure reference saturates, or no contact).
    dt : float
        Sample period [s].

    Returns
    -------
    float
        Updated integral [N].
    """
    if frozen or abs(e) < deadzone_n:
        return f_int
    f_int -= ki_rad_s * e * dt
    return min(max(f_int, -limit_n), limit_n)


@njit(cache=True, inline="always")
def clamp_pressure(p_psi: float, p_max_psi: float) -> tuple[float, bool]:
    """Pressure reference clamped to 0 .. ``p_max_psi`` [psi gauge], and whether it was.

    Parameters
    ----------
    p_psi : float
        Reference [psi gauge].
    p_max_psi : float
        Largest reference (the inflow limit) [psi gauge].

    Returns
    -------
    p_psi : float
        Clamped reference [psi gauge].
    saturated : bool
        True when the clamp acted.
    """
    if p_psi < 0.0:
        return 0.0, True
    if p_psi > p_max_psi:
        return p_max_psi, True
    return p_psi, False

