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

A supply shared by several bladders will replace ``P.P_SUP_PSIA`` in :func:`port_flows` by
the pressure of a supply state (see :mod:`pneuhaptic.sim.layouts`).
"""

from __future__ import annotations

from numba import njit

from ..physics.force import quasi_static_force_n
from ..physics.geometry import contact_area_m2, volume_m3
from ..physics.lee import lee_flow_coef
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
        q_in = xin * lee_flow_coef(prm[P.P_SUP_PSIA], p_psia, prm[P.LEE_IN])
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
def derivatives(p, m, h, meter, z_mm, zdot, xin, xo1, xo2, prm, setup):
    """Right-hand side of the state (layout ``STATE``).

    Parameters
    ----------
    p, m, h, meter : float
        Pressure [Pa abs], air mass [kg], hysteresis [-], flow meter reading [SLPM]; scalars
        so they stay in registers.
    z_mm : float
        Compression [mm].
    zdot : float
        Compression velocity [m/s].
    xin, xo1, xo2 : float
        Valve lifts [0-1].
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array (layout ``SETUP``).

    Returns
    -------
    tuple of 6 float
        Derivatives of (P, m, h, meter, cumulative mass in, cumulative mass out) [per s].
    """
    c3 = prm[P.C3]
    c5 = prm[P.C5]
    c6 = prm[P.C6]
    v = volume_m3(z_mm, prm[P.V0], c3, c5, c6)
    vdot = -contact_area_m2(z_mm, c3, c5, c6) * zdot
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
    if z_mm > 0.0:
        if zdot > 0.0:
            dh = zdot * prm[P.HYST_LEN_INV] * (1.0 - h)
        elif zdot < 0.0:
            dh = zdot * prm[P.HYST_LEN_INV] * (1.0 + h)
    port = setup[S.METER_PORT]
    q_meter = q_in if port == METER_INLET else (q_out if port == METER_OUTLET else 0.0)
    dmeter = (q_meter - meter) * prm[P.FLOW_TAU_INV]
    return dp, inflow - outflow, dh, dmeter, inflow, outflow


@njit(cache=True, inline="always")
def bladder_force_n(y, z_mm, zdot, prm) -> float:
    """True force on the AFS load cell [N]: quasi-static (eq. 4) + damping + hysteresis.

    Parameters
    ----------
    y : ndarray, shape (STATE.size,)
        State.
    z_mm : float
        Compression [mm].
    zdot : float
        Compression velocity [m/s].
    prm : ndarray, shape (PLANT.size,)
    """
    if z_mm <= 0.0:
        return 0.0
    pg_psi = (y[Y.PRESSURE_PA] - prm[P.P_ATM]) / PA_PER_PSI
    fqs = quasi_static_force_n(z_mm, pg_psi, prm[P.C1], prm[P.C2], prm[P.C3],
                               prm[P.C4], prm[P.C5], prm[P.C6])
    return (fqs + prm[P.DAMPING] * zdot
            + y[Y.HYSTERESIS] * (prm[P.HYST_OFF] + prm[P.HYST_RATIO] * abs(fqs)))


@njit(cache=True, inline="always")
def temperature_k(y, z_mm, prm) -> float:
    """Gas temperature T = P V / (m R) [K].

    Parameters
    ----------
    y : ndarray, shape (STATE.size,)
        State.
    z_mm : float
        Compression [mm].
    prm : ndarray, shape (PLANT.size,)
    """
    v = volume_m3(z_mm, prm[P.V0], prm[P.C3], prm[P.C5], prm[P.C6])
    return y[Y.PRESSURE_PA] * v / (y[Y.MASS_KG] * R_AIR_J_KG_K)
