"""Gas dynamics of the bladder: port flows, the right-hand side, force and temperature.

Open-system energy balance with polytropic exponent n and the temperature from the state,
``T = P V / (m R)``:

    dm/dt = sum_k mdot_k
    dP/dt = n/V (R sum_k mdot_k T_k - P dV/dt) + (P/T)(T_amb - T)/tau_heat

with ``T_k`` the temperature of the air entering (supply temperature for inflow, bladder
temperature for outflow). For the paper's constant-temperature reading this is eq. 1/3,
``dP/dt = n P/V (Q - dV/dt)`` with ``Q = mdot R T / P``. Flows follow the Lee law
(:mod:`pneuhaptic.physics.lee`), the force eq. 4 (:mod:`pneuhaptic.physics.force`) plus
damping and a Dahl hysteresis, the volume the force model's contact area
(:mod:`pneuhaptic.physics.geometry`). Layouts: :mod:`pneuhaptic.sim.layouts`.

Wall heat exchange: the last term is ``dT/dt = (T_amb - T) / tau_heat`` at constant volume
and mass, the wall held at ambient temperature (``P.HEAT_RATE = 1 / tau_heat``). The gas
keeps n = gamma = 1.4 in the first term.

Bench mechanisms (each off by default, :mod:`pneuhaptic.sim.mechanisms`): the supply droops
with the inlet flow (:mod:`pneuhaptic.physics.supply`, a closed-form secant for the
flow-dependent supply pressure); the wall force has a Maxwell branch ``ds/dt = k_v
z-dot_p - s / tau_v``; a compliant robot puts a spring ``k`` and damper ``c`` between the
commanded compression z and the plate's ``z_p = z - d``: with a massless plate, ``k d + c
d-dot = F(z_p, z-dot_p)`` and ``F`` containing ``b z-dot_p``, so ``d-dot = (F_qs + b z-dot +
hysteresis + s - k d) / (c + b)``. A supply shared by several bladders sums their inlet
flows into one :func:`~pneuhaptic.physics.supply.supply_pressure_pa`.
"""

from __future__ import annotations

from ..jit import njit
from ..physics.force import quasi_static_force_n
from ..physics.geometry import contact_area_m2, volume_m3
from ..physics.lee import lee_flow_coef
from ..physics.supply import relax_supply_pa, supply_pressure_pa
from ..units import M3S_PER_LPM, PA_PER_PSI, R_AIR_J_KG_K, STD_DENSITY_KG_M3
from .layouts import METER_PORTS, P, S, Y

KG_S_PER_SLPM = M3S_PER_LPM * STD_DENSITY_KG_M3
"""Mass flow of one standard L/min [kg/s]."""
INV_PSI = 1.0 / PA_PER_PSI
METER_INLET = METER_PORTS["inlet"]
METER_OUTLET = METER_PORTS["outlet"]


@njit(cache=True, inline="always")
def port_flows(p, prm, setup, xin, xo1, xo2):
    """Standard flows [SLPM] at bladder pressure ``p`` [Pa abs].

    Parameters
    ----------
    p : float
        Bladder pressure [Pa abs].
    prm : ndarray, shape (PLANT.size,)
        Plant parameters.
    setup : ndarray
        Setup array (layout ``SETUP``).
    xin, xo1, xo2 : float
        Lifts of the inlet and the two outlets [0-1].

    Returns
    -------
    q_in, q_reg, q_out, q_leak : float
        Inlet valve (into the bladder), regulator port (into), outlet valves (out of), leak,
        relief valve and open dump valve (out of, to atmosphere); each signed [SLPM]. The
        spring relief valve's lift grows linearly from 0 at its cracking pressure to 1 at
        its full-open pressure (Lee law at that lift).
    """
    p_psia = p * INV_PSI
    q_in = 0.0
    if xin > 0.0:
        c_in = xin * prm[P.LEE_IN]
        q_in = lee_flow_coef(prm[P.P_SUP_PSIA], p_psia, c_in)
        if prm[P.SUP_ON] > 0.0 and q_in > 0.0:  # the regulator droops with the flow
            set_pa = prm[P.P_SUP_PSIA] * PA_PER_PSI
            lin = prm[P.SUP_LIN]
            quad = prm[P.SUP_QUAD]
            probe = supply_pressure_pa(set_pa, q_in * KG_S_PER_SLPM, lin, quad, prm[P.P_ATM])
            q_probe = lee_flow_coef(probe * INV_PSI, p_psia, c_in)
            p1 = relax_supply_pa(set_pa, set_pa, q_in * KG_S_PER_SLPM, probe,
                                 q_probe * KG_S_PER_SLPM, lin, quad, prm[P.P_ATM])
            q1 = lee_flow_coef(p1 * INV_PSI, p_psia, c_in)
            p_sup = relax_supply_pa(set_pa, probe, q_probe * KG_S_PER_SLPM, p1,
                                    q1 * KG_S_PER_SLPM, lin, quad, prm[P.P_ATM])
            q_in = lee_flow_coef(p_sup * INV_PSI, p_psia, c_in)
    q_reg = 0.0
    if setup[S.REG_LEE] > 0.0:
        q_reg = lee_flow_coef(setup[S.REG_PSIA], p_psia, setup[S.REG_LEE])
    g = xo1 * prm[P.LEE_OUT1] + xo2 * prm[P.LEE_OUT2]
    q_out = 0.0
    if g > 0.0:
        q_out = lee_flow_coef(p_psia, prm[P.P_EXH_PSIA], g)
    q_leak = 0.0
    if prm[P.LEE_LEAK] > 0.0:
        q_leak = lee_flow_coef(p_psia, prm[P.P_ATM_PSIA], prm[P.LEE_LEAK])
    if prm[P.LEE_RELIEF] > 0.0 and p_psia > prm[P.RELIEF_CRACK_PSIA]:
        lift = min((p_psia - prm[P.RELIEF_CRACK_PSIA]) * prm[P.RELIEF_SPAN_INV], 1.0)
        q_leak += lift * lee_flow_coef(p_psia, prm[P.P_ATM_PSIA], prm[P.LEE_RELIEF])
    if prm[P.DUMP_OPEN] > 0.0 and prm[P.LEE_DUMP] > 0.0:
        q_leak += lee_flow_coef(p_psia, prm[P.P_ATM_PSIA], prm[P.LEE_DUMP])
    return q_in, q_reg, q_out, q_leak


@njit(cache=True, inline="always")
def _enthalpy_term(q, t_amb, temp):
    return q * (t_amb if q > 0.0 else temp)


@njit(cache=True, inline="always")
def plate(p, h, s_visco, defl, z_mm, zdot, prm):
    """Plate compression, its velocity and the bladder's force, with the robot's compliance.

    Parameters
    ----------
    p : float
        Pressure [Pa abs].
    h : float
        Hysteresis variable [-].
    s_visco : float
        Force of the wall's Maxwell branch [N].
    defl : float
        Robot deflection (commanded minus plate compression) [m]; 0 for a rigid robot.
    z_mm : float
        Commanded compression [mm].
    zdot : float
        Commanded velocity [m/s].
    prm : ndarray, shape (PLANT.size,)

    Returns
    -------
    zp_mm : float
        Compression of the bladder [mm].
    zdp : float
        Its velocity [m/s].
    force : float
        Force of the bladder on the plate (= the load cell's true force) [N].
    ddefl : float
        Rate of the deflection [m/s]; 0 for a rigid robot.
    """
    zp_mm = z_mm
    if prm[P.ROBOT_ON] > 0.0:
        zp_mm = z_mm - defl * 1e3
    fqs = 0.0
    fel = 0.0
    if zp_mm > 0.0:
        pg_psi = (p - prm[P.P_ATM]) * INV_PSI
        fqs = quasi_static_force_n(zp_mm, pg_psi, prm[P.C1], prm[P.C2], prm[P.C3],
                                   prm[P.C4], prm[P.C5], prm[P.C6])
        fel = fqs + h * (prm[P.HYST_OFF] + prm[P.HYST_RATIO] * abs(fqs)) + s_visco
    ddefl = 0.0
    zdp = zdot
    if prm[P.ROBOT_ON] > 0.0:
        if zp_mm > 0.0:
            ddefl = (fel + prm[P.DAMPING] * zdot - prm[P.ROBOT_K] * defl) * prm[P.ROBOT_CB_INV]
        else:  # out of contact: the spring relaxes through the robot's damping alone
            ddefl = -prm[P.ROBOT_K] * defl * prm[P.ROBOT_CB_INV]
        zdp = zdot - ddefl
    force = 0.0
    if zp_mm > 0.0:
        force = fel + prm[P.DAMPING] * zdp
    return zp_mm, zdp, force, ddefl


@njit(cache=True, inline="always")
def derivatives(p, m, h, meter, s_visco, defl, z_mm, zdot, xin, xo1, xo2, prm, setup):
    """Right-hand side of the state (layout ``STATE``).

    Parameters
    ----------
    p, m, h, meter : float
        Pressure [Pa abs], air mass [kg], hysteresis [-], flow meter reading [SLPM]; scalars
        so they stay in registers.
    s_visco : float
        Force of the wall's Maxwell branch [N].
    defl : float
        Robot deflection [m].
    z_mm : float
        Commanded compression [mm].
    zdot : float
        Commanded compression velocity [m/s].
    xin, xo1, xo2 : float
        Valve lifts [0-1].
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array (layout ``SETUP``).

    Returns
    -------
    tuple of 8 float
        Derivatives of (P, m, h, meter, cumulative mass in, cumulative mass out, viscoelastic
        force, robot deflection) [per s].
    """
    c3 = prm[P.C3]
    c5 = prm[P.C5]
    c6 = prm[P.C6]
    zp_mm, zdp, _f, ddefl = plate(p, h, s_visco, defl, z_mm, zdot, prm)
    v = volume_m3(zp_mm, prm[P.V0], c3, c5, c6)
    vdot = -contact_area_m2(zp_mm, c3, c5, c6) * zdp
    temp = p * v / (m * R_AIR_J_KG_K)
    t_amb = prm[P.T_AMB]
    q_in, q_reg, q_out, q_leak = port_flows(p, prm, setup, xin, xo1, xo2)
    # enthalpy carried in: inflow at ambient temperature, outflow at the bladder's
    enthalpy = (_enthalpy_term(q_in, t_amb, temp) + _enthalpy_term(q_reg, t_amb, temp)
                + _enthalpy_term(-q_out, t_amb, temp) + _enthalpy_term(-q_leak, t_amb, temp))
    dp = prm[P.N_POLY] / v * (R_AIR_J_KG_K * KG_S_PER_SLPM * enthalpy - p * vdot)
    if prm[P.HEAT_RATE] > 0.0:
        dp += p * (t_amb - temp) / temp * prm[P.HEAT_RATE]
    inflow = (q_in + q_reg) * KG_S_PER_SLPM
    outflow = (q_out + q_leak) * KG_S_PER_SLPM
    dh = 0.0
    if zp_mm > 0.0:
        if zdp > 0.0:
            dh = zdp * prm[P.HYST_LEN_INV] * (1.0 - h)
        elif zdp < 0.0:
            dh = zdp * prm[P.HYST_LEN_INV] * (1.0 + h)
    ds = 0.0
    if prm[P.VISCO_K] > 0.0:
        ds = -s_visco * prm[P.VISCO_TAU_INV]
        if zp_mm > 0.0:
            ds += prm[P.VISCO_K] * zdp
    port = setup[S.METER_PORT]
    q_meter = q_in if port == METER_INLET else (q_out if port == METER_OUTLET else 0.0)
    dmeter = (q_meter - meter) * prm[P.FLOW_TAU_INV]
    return dp, inflow - outflow, dh, dmeter, inflow, outflow, ds, ddefl


@njit(cache=True, inline="always")
def bladder_force_n(y, z_mm, zdot, prm) -> float:
    """True force on the AFS load cell [N]: quasi-static (eq. 4) + damping + hysteresis.

    With the viscoelastic branch and the robot's compliance when they are on (see
    :func:`plate`).

    Parameters
    ----------
    y : ndarray, shape (STATE.size,)
        State.
    z_mm : float
        Commanded compression [mm].
    zdot : float
        Commanded compression velocity [m/s].
    prm : ndarray, shape (PLANT.size,)
    """
    return plate(y[Y.PRESSURE_PA], y[Y.HYSTERESIS], y[Y.VISCO_N], y[Y.DEFL_M], z_mm, zdot,
                 prm)[2]


@njit(cache=True, inline="always")
def temperature_k(y, z_mm, prm) -> float:
    """Gas temperature T = P V / (m R) [K].

    Parameters
    ----------
    y : ndarray, shape (STATE.size,)
        State.
    z_mm : float
        Commanded compression [mm] (the plate's is ``z_mm`` less the robot's deflection).
    prm : ndarray, shape (PLANT.size,)
    """
    v = volume_m3(z_mm - y[Y.DEFL_M] * 1e3, prm[P.V0], prm[P.C3], prm[P.C5], prm[P.C6])
    return y[Y.PRESSURE_PA] * v / (y[Y.MASS_KG] * R_AIR_J_KG_K)
