r"""The sliding-mode law of paper eqs. 10-13: the gain bound rho, the boundary layer and
the flow command.

Derivation of the gain rho (the sound bound used by default). With eq. 3,
``F = f(z, P)`` and the gas law ``dP/dt = (n P / V)(Q - dV/dt)``, ``dV/dt = -A dz/dt``::

    de/dt = f_z z' + f_P (n P / V)(Q + A z') - F_des'
          = a + b Q - F_des',      a = f_z z' + (n P / V) A f_P z',   b = (n P / V) f_P

(P absolute in the gas law, f_P = dF/dP > 0). With V = e^2 / 2 and ``|e| >> mu``, so that
tanh(e/mu) ~ sign(e), ``dV/dt = e (a - F_des') - b (rho + beta0)|e| < 0`` whenever
``rho >= |a - F_des'| / b``. Over the model uncertainty (f between the bounds f_l and f_u,
V between V_min and V_max, A below A_b,u) a sufficient choice is::

    rho = (|f_z|_u |z'| + n A_b,u |z'| P / V_min * f_P,u + |F_des'|) / b_min,
    b_min = n P / V_max * f_P,l.

The paper's eqs. 11-12 read ``rho = (a_max - F_des') / b_min`` with
``a_max = z f_z,u + A_b,u |z'| P / V_min f_P,u``: eq. 12 multiplies f_z by z where the
chain rule gives z', and without absolute values ``a_max - F_des'`` turns negative on a
steep curve, so rho + beta0 can change sign and the law would inflate when it should vent.
With this bladder's bounds a_max is about 700 N/s at 20 mm/s: C2's knee (562 N/s) stays
just short of it, C4's knee (1,124 N/s) crosses it (``tests/test_control.py``).
:func:`rho_paper` keeps that form (with the paper's b_min, without n) for comparison.

Without contact f_P = 0 and b = 0: the force cannot be changed by pressure. f_P,l is
therefore floored at its value at the controller's ``contact_floor_mm`` (1 mm), which
bounds rho; with no contact the error is F_des - 0 and the law keeps the bladder's
pressure where the curve will need it once contact is made.

Law (eq. 13): ``Q_des = -(rho + beta0) tanh(e / mu)``. The optional balance condition
widens the boundary layer so that the linear slope inside it, ``(rho + beta0) / mu`` times
the nominal b, does not exceed a bandwidth lambda [rad/s] (:func:`balance_boundary_layer`).

Units: Q in m^3/s, e in N, beta0 in m^3/s, mu in N (the paper's (1e-5, 5)); f_z,u in N/m,
f_P in N/Pa, pressures absolute [Pa], volumes [m^3], areas [m^2].
"""

from __future__ import annotations

import math

from numba import njit

from ..units import PA_PER_PSI


@njit(cache=True, inline="always")
def partial_bounds(dfdz: float, dfdp: float, delta: float,
                   dfdp_floor: float) -> tuple[float, float, float]:
    """Upper and lower bounds of the force model's partial derivatives.

    Parameters
    ----------
    dfdz : float
        Nominal dF/dz [N/mm].
    dfdp : float
        Nominal dF/dP [N/psi].
    delta : float
        Relative model uncertainty [-] (the force model's ``bound_fraction``).
    dfdp_floor : float
        Floor of dF/dP [N/psi] (its value at the contact floor), > 0.

    Returns
    -------
    dfdz_u : float
        Upper bound of ``|dF/dz|`` [N/m].
    dfdp_l, dfdp_u : float
        Lower and upper bounds of dF/dP [N/Pa], each at least the floor.
    """
    dfdp_l = max((1.0 - delta) * dfdp, dfdp_floor) / PA_PER_PSI  # N/Pa
    dfdp_u = max((1.0 + delta) * dfdp, dfdp_floor) / PA_PER_PSI
    dfdz_u = (1.0 + delta) * abs(dfdz) * 1e3  # N/m
    return dfdz_u, dfdp_l, dfdp_u


@njit(cache=True, inline="always")
def rho_sound(zdot: float, fdes_dot: float, p_abs: float, n: float, v_min: float,
              v_max: float, area_max: float, dfdz_u: float, dfdp_l: float,
              dfdp_u: float) -> float:
    """The sound gain bound (module doc): ``(|f_z|_u |z'| + n A P / V_min f_P,u + |F_des'|) / b_min``.

    Parameters
    ----------
    zdot : float
        Compression rate [m/s].
    fdes_dot : float
        Rate of the desired force [N/s].
    p_abs : float
        Absolute bladder pressure [Pa].
    n : float
        Polytropic exponent [-].
    v_min, v_max : float
        Volume bounds [m^3].
    area_max : float
        Upper bound of the contact area A_b,u [m^2].
    dfdz_u : float
        Upper bound of ``|dF/dz|`` [N/m].
    dfdp_l, dfdp_u : float
        Bounds of dF/dP [N/Pa].

    Returns
    -------
    float
        rho [m^3/s], >= 0.
    """
    b_min = n * p_abs / v_max * dfdp_l
    a_bound = (dfdz_u * abs(zdot)
               + n * area_max * abs(zdot) * p_abs / v_min * dfdp_u)
    return (a_bound + abs(fdes_dot)) / b_min


@njit(cache=True, inline="always")
def rho_paper(z: float, zdot: float, fdes_dot: float, p_abs: float, v_min: float,
              v_max: float, area_max: float, dfdz_u: float, dfdp_l: float,
              dfdp_u: float) -> float:
    """The paper's eqs. 11-12 as printed: ``(a_max - F_des') / b_min``, which can be < 0.

    Parameters
    ----------
    z : float
        Compression [m] (where the chain rule gives z'; see module doc).
    zdot : float
        Compression rate [m/s].
    fdes_dot : float
        Rate of the desired force [N/s].
    p_abs : float
        Absolute bladder pressure [Pa].
    v_min, v_max : float
        Volume bounds [m^3].
    area_max : float
        Upper bound of the contact area A_b,u [m^2].
    dfdz_u : float
        Upper bound of ``|dF/dz|`` [N/m].
    dfdp_l, dfdp_u : float
        Bounds of dF/dP [N/Pa].

    Returns
    -------
    float
        rho [m^3/s (with the paper's unit mix)].
    """
    b_min = p_abs / v_max * dfdp_l
    a_max = z * dfdz_u + area_max * abs(zdot) * p_abs / v_min * dfdp_u
    return (a_max - fdes_dot) / b_min


@njit(cache=True, inline="always")
def balance_boundary_layer(mu: float, gain: float, bandwidth: float, n: float, p_abs: float,
                           v_min: float, v_max: float, dfdp: float, dfdp_floor: float) -> float:
    """Boundary layer widened so that the linearised loop inside it stays at ``bandwidth``.

    Parameters
    ----------
    mu : float
        Configured boundary layer [N].
    gain : float
        rho + beta0 [m^3/s].
    bandwidth : float
        lambda [rad/s]; 0 or less keeps ``mu``.
    n : float
        Polytropic exponent [-].
    p_abs : float
        Absolute bladder pressure [Pa].
    v_min, v_max : float
        Volume bounds [m^3] (their mean is the nominal volume).
    dfdp : float
        Nominal dF/dP [N/psi].
    dfdp_floor : float
        Floor of dF/dP [N/psi].

    Returns
    -------
    float
        Boundary layer [N], >= ``mu``.
    """
    if bandwidth > 0.0:
        # balance condition: the linear slope (gain / phi) times the nominal b stays at lambda
        b_nom = n * p_abs / (0.5 * (v_min + v_max)) * max(dfdp, dfdp_floor) / PA_PER_PSI
        phi = b_nom * gain / bandwidth
        if phi > mu:
            mu = phi
    return mu


@njit(cache=True, inline="always")
def sliding_mode_flow(e: float, gain: float, mu: float) -> float:
    """Eq. 13 with the tanh boundary layer: ``Q_des = -gain tanh(e / mu)``.

    Parameters
    ----------
    e : float
        Force error F - F_des [N].
    gain : float
        rho + beta0 [m^3/s].
    mu : float
        Boundary layer [N], > 0.

    Returns
    -------
    float
        Desired flow [m^3/s], + into the bladder.
    """
    return -gain * math.tanh(e / mu)
