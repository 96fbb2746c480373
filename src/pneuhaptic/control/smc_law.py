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

    rho = (abs(f_z)_u abs(z') + n A_b,u abs(z') P / V_min * f_P,u + abs(F_des')) / b_min,
    b_min = n P / V_max * f_P,l.

The paper's eqs. 11-12 read ``rho = (a_max - F_des') / b_min`` with
``a_max = z f_z,u + A_b,u abs(z') P / V_min f_P,u``: eq. 12 multiplies f_z by z where the
chain rule gives z' (a typo; :func:`rho_paper` uses ``|z'|``, as the second term does), and
without absolute values ``a_max - F_des'`` turns negative on a steep curve, so rho + beta0
can change sign and the law would inflate when it should vent. With this bladder's bounds
a_max is about 700 N/s at 20 mm/s: C2's knee (562 N/s) stays just short of it, C4's knee
(1,124 N/s) crosses it (``tests/test_control.py``). :func:`rho_paper` keeps that form
(with the paper's b_min, without n) as the like-for-like ``smc-paper`` row.

The sound form (``docs/control.md``) takes the bounds locally: V within ``(1 +- delta_V)``
of the force model's V(z), the area and f_P within ``(1 +- delta_P)``, f_z within
``(1 + delta_z)``, and divides by ``1 - epsilon`` for the allocation's relative flow
error epsilon (:func:`rho_allocation`); rho + beta0 is then clipped at what the valve in
the commanded direction can deliver (:func:`valve_capacity_m3s`), where the reaching
condition no longer holds (status bit ``rho_clipped``).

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

from ..jit import njit
from ..physics.lee import lohm_drive
from ..units import PA_PER_PSI, STD_PRESSURE_PA
from .allocation import A, map_flow_std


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
    """The paper's eqs. 11-12 as printed (z -> ``|z'|`` fixed): ``(a_max - F_des') / b_min``, can be < 0.

    Parameters
    ----------
    z : float
        Compression [m] (eq. 12's typo; unused since the fix, kept for the call's form).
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
    a_max = abs(zdot) * dfdz_u + area_max * abs(zdot) * p_abs / v_min * dfdp_u
    return (a_max - fdes_dot) / b_min


@njit(cache=True, inline="always")
def balance_boundary_layer(mu: float, gain: float, bandwidth: float, b_upper: float) -> float:
    """Boundary layer widened so that the linear loop gain inside it stays at ``bandwidth``.

    Inside the layer eq. 13 is linear, ``Q = -(gain / phi) e``, and the force loop is an
    integrator ``de/dt = b Q`` with gain ``b gain / phi``; the balance condition
    ``phi = b_u gain / lambda`` keeps that gain at or below lambda for every b up to b_u.

    Parameters
    ----------
    mu : float
        Configured (smallest) boundary layer [N].
    gain : float
        rho + beta0 [m^3/s].
    bandwidth : float
        lambda [rad/s]; 0 or less keeps ``mu``.
    b_upper : float
        Upper bound of the input gain b = (n P / V) dF/dP [N per m^3].

    Returns
    -------
    float
        Boundary layer [N], >= ``mu``.
    """
    if bandwidth > 0.0:
        phi = b_upper * gain / bandwidth
        if phi > mu:
            mu = phi
    return mu


@njit(cache=True, inline="always")
def rho_allocation(rho: float, alloc_error: float) -> float:
    """rho widened for a relative flow error ``epsilon`` of the allocation: ``rho / (1 - epsilon)``.

    The valves deliver ``(1 + eps) Q_des`` with ``|eps| <= epsilon``; the reaching condition
    needs ``(1 - epsilon)(rho + beta0) b >= |a - F_des'|``.

    Parameters
    ----------
    rho : float
        Gain bound for exact allocation [m^3/s].
    alloc_error : float
        epsilon [-], 0 <= epsilon < 1 (clipped at 0.9).

    Returns
    -------
    float
        rho [m^3/s].
    """
    eps = min(max(alloc_error, 0.0), 0.9)
    return rho / (1.0 - eps)


@njit(cache=True, inline="always")
def valve_capacity_m3s(inflate: bool, p_abs: float, ap, offset: int) -> float:
    """Largest flow [m^3/s at bladder conditions] the valve of a direction delivers at 100 %.

    From the identified map at 100 % duty and the Lee drive at the present pressures
    (:mod:`.allocation`); 0 when the drop is reversed (the inlet at the supply pressure).

    Parameters
    ----------
    inflate : bool
        True: the inlet from the supply; False: the outlets to the exhaust.
    p_abs : float
        Absolute bladder pressure [Pa].
    ap : ndarray
        Array holding the packed allocation parameters (:data:`.allocation.ALLOC`).
    offset : int
        Their offset in ``ap``.

    Returns
    -------
    float
        Capacity [m^3/s], >= 0.
    """
    p_psia = max(p_abs, 1.0) / PA_PER_PSI
    k = ap[offset + A.LEE_K]
    ft = ap[offset + A.F_T]
    if inflate:
        drive = lohm_drive(ap[offset + A.P_SUPPLY_PA] / PA_PER_PSI, p_psia, k, ft)
        q_std = map_flow_std(1.0, ap[offset + A.IN_A], ap[offset + A.IN_B], ap[offset + A.IN_C],
                             drive)
    else:
        drive = lohm_drive(p_psia, ap[offset + A.P_EXHAUST_PA] / PA_PER_PSI, k, ft)
        q_std = map_flow_std(1.0, ap[offset + A.OUT_A], ap[offset + A.OUT_B],
                             ap[offset + A.OUT_C], drive)
    return q_std * STD_PRESSURE_PA / max(p_abs, 1.0)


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
