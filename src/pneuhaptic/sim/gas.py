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

from collections import namedtuple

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

GasConstants = namedtuple("GasConstants", [
    "p_atm", "t_amb", "n_poly", "heat_rate", "v0", "c1", "c2", "c3", "c4", "c5", "c6",
    "damping", "hyst_off", "hyst_ratio", "hyst_len_inv", "flow_tau_inv", "lee_in",
    "lee_out1", "lee_out2", "p_exh_psia", "p_atm_psia", "relief_crack_psia",
    "relief_span_inv", "lee_relief", "lee_dump", "sup_on", "sup_lin", "sup_quad", "visco_k",
    "visco_tau_inv", "robot_on", "robot_k", "robot_cb_inv", "p_sup_psia", "lee_leak",
    "dump_open", "reg_psia", "reg_lee", "meter_port"])
"""The plant and setup values the right-hand side reads, as one tuple of floats.

Fields are the ``PLANT`` fields of the same (lower-case) name, the supply, leak, dump and
relief valve as active plant faults leave them, and the setup's regulator port and flow meter.
The kernels take this tuple rather than the arrays: an array passed to an inlined helper
costs numba a reference-count increment and decrement per call, more than the helper's
arithmetic in the integrator's inner loop (:func:`gas_constants` builds it).
"""


@njit(cache=True, inline="always")
def gas_constants(prm, setup, p_sup_psia, lee_leak, dump_open, lee_relief):
    """The :data:`GasConstants` of a plant and setup.

    Parameters
    ----------
    prm : ndarray, shape (PLANT.size,)
        Plant parameters.
    setup : ndarray
        Setup array (layout ``SETUP``).
    p_sup_psia, lee_leak, dump_open, lee_relief : float
        Supply [psia], leak ``2 K f_T / L`` [SLPM/psi], dump valve state (1 open) and
        relief valve ``2 K f_T / L`` [SLPM/psi] as the active plant faults leave them
        (``prm``'s own values without faults).
    """
    return GasConstants(
        p_atm=prm[P.P_ATM], t_amb=prm[P.T_AMB], n_poly=prm[P.N_POLY],
        heat_rate=prm[P.HEAT_RATE], v0=prm[P.V0], c1=prm[P.C1], c2=prm[P.C2], c3=prm[P.C3],
        c4=prm[P.C4], c5=prm[P.C5], c6=prm[P.C6], damping=prm[P.DAMPING],
        hyst_off=prm[P.HYST_OFF], hyst_ratio=prm[P.HYST_RATIO],
        hyst_len_inv=prm[P.HYST_LEN_INV], flow_tau_inv=prm[P.FLOW_TAU_INV],
        lee_in=prm[P.LEE_IN], lee_out1=prm[P.LEE_OUT1], lee_out2=prm[P.LEE_OUT2],
        p_exh_psia=prm[P.P_EXH_PSIA], p_atm_psia=prm[P.P_ATM_PSIA],
        relief_crack_psia=prm[P.RELIEF_CRACK_PSIA], relief_span_inv=prm[P.RELIEF_SPAN_INV],
        lee_relief=lee_relief, lee_dump=prm[P.LEE_DUMP], sup_on=prm[P.SUP_ON],
        sup_lin=prm[P.SUP_LIN], sup_quad=prm[P.SUP_QUAD], visco_k=prm[P.VISCO_K],
        visco_tau_inv=prm[P.VISCO_TAU_INV], robot_on=prm[P.ROBOT_ON], robot_k=prm[P.ROBOT_K],
        robot_cb_inv=prm[P.ROBOT_CB_INV], p_sup_psia=p_sup_psia, lee_leak=lee_leak,
        dump_open=dump_open, reg_psia=setup[S.REG_PSIA], reg_lee=setup[S.REG_LEE],
        meter_port=setup[S.METER_PORT])


@njit(cache=True, inline="always")
def plant_constants(prm, setup):
    """:func:`gas_constants` without plant faults (``prm``'s own supply, leak and dump valve).

    Parameters
    ----------
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array (layout ``SETUP``).
    """
    return gas_constants(prm, setup, prm[P.P_SUP_PSIA], prm[P.LEE_LEAK], prm[P.DUMP_OPEN],
                         prm[P.LEE_RELIEF])


@njit(cache=True, inline="always")
def port_flows(p, g, xin, xo1, xo2):
    """Standard flows [SLPM] at bladder pressure ``p`` [Pa abs].

    Parameters
    ----------
    p : float
        Bladder pressure [Pa abs].
    g : GasConstants
        Plant and setup values (:func:`gas_constants`).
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
        c_in = xin * g.lee_in
        q_in = lee_flow_coef(g.p_sup_psia, p_psia, c_in)
        if g.sup_on > 0.0 and q_in > 0.0:  # the regulator droops with the flow
            set_pa = g.p_sup_psia * PA_PER_PSI
            lin = g.sup_lin
            quad = g.sup_quad
            probe = supply_pressure_pa(set_pa, q_in * KG_S_PER_SLPM, lin, quad, g.p_atm)
            q_probe = lee_flow_coef(probe * INV_PSI, p_psia, c_in)
            p1 = relax_supply_pa(set_pa, set_pa, q_in * KG_S_PER_SLPM, probe,
                                 q_probe * KG_S_PER_SLPM, lin, quad, g.p_atm)
            q1 = lee_flow_coef(p1 * INV_PSI, p_psia, c_in)
            p_sup = relax_supply_pa(set_pa, probe, q_probe * KG_S_PER_SLPM, p1,
                                    q1 * KG_S_PER_SLPM, lin, quad, g.p_atm)
            q_in = lee_flow_coef(p_sup * INV_PSI, p_psia, c_in)
    q_reg = 0.0
    if g.reg_lee > 0.0:
        q_reg = lee_flow_coef(g.reg_psia, p_psia, g.reg_lee)
    c_out = xo1 * g.lee_out1 + xo2 * g.lee_out2
    q_out = 0.0
    if c_out > 0.0:
        q_out = lee_flow_coef(p_psia, g.p_exh_psia, c_out)
    q_leak = 0.0
    if g.lee_leak > 0.0:
        q_leak = lee_flow_coef(p_psia, g.p_atm_psia, g.lee_leak)
    if g.lee_relief > 0.0 and p_psia > g.relief_crack_psia:
        lift = min((p_psia - g.relief_crack_psia) * g.relief_span_inv, 1.0)
        q_leak += lift * lee_flow_coef(p_psia, g.p_atm_psia, g.lee_relief)
    if g.dump_open > 0.0 and g.lee_dump > 0.0:
        q_leak += lee_flow_coef(p_psia, g.p_atm_psia, g.lee_dump)
    return q_in, q_reg, q_out, q_leak


@njit(cache=True, inline="always")
def _enthalpy_term(q, t_amb, temp):
    return q * (t_amb if q > 0.0 else temp)


@njit(cache=True, inline="always")
def plate(p, h, s_visco, defl, z_mm, zdot, g):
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
    g : GasConstants
        Plant values (:func:`gas_constants`).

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
    if g.robot_on > 0.0:
        zp_mm = z_mm - defl * 1e3
    fqs = 0.0
    fel = 0.0
    if zp_mm > 0.0:
        pg_psi = (p - g.p_atm) * INV_PSI
        fqs = quasi_static_force_n(zp_mm, pg_psi, g.c1, g.c2, g.c3,
                                   g.c4, g.c5, g.c6)
        fel = fqs + h * (g.hyst_off + g.hyst_ratio * abs(fqs)) + s_visco
    ddefl = 0.0
    zdp = zdot
    if g.robot_on > 0.0:
        if zp_mm > 0.0:
            ddefl = (fel + g.damping * zdot - g.robot_k * defl) * g.robot_cb_inv
        else:  # out of contact: the spring relaxes through the robot's damping alone
            ddefl = -g.robot_k * defl * g.robot_cb_inv
        zdp = zdot - ddefl
    force = 0.0
    if zp_mm > 0.0:
        force = fel + g.damping * zdp
    return zp_mm, zdp, force, ddefl


@njit(cache=True, inline="always")
def derivatives(p, m, h, meter, s_visco, defl, z_mm, zdot, xin, xo1, xo2, g):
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
    g : GasConstants
        Plant and setup values (:func:`gas_constants`).

    Returns
    -------
    tuple of 8 float
        Derivatives of (P, m, h, meter, cumulative mass in, cumulative mass out, viscoelastic
        force, robot deflection) [per s].
    """
    c3 = g.c3
    c5 = g.c5
    c6 = g.c6
    zp_mm, zdp, _f, ddefl = plate(p, h, s_visco, defl, z_mm, zdot, g)
    v = volume_m3(zp_mm, g.v0, c3, c5, c6)
    vdot = -contact_area_m2(zp_mm, c3, c5, c6) * zdp
    temp = p * v / (m * R_AIR_J_KG_K)
    t_amb = g.t_amb
    q_in, q_reg, q_out, q_leak = port_flows(p, g, xin, xo1, xo2)
    # enthalpy carried in: inflow at ambient temperature, outflow at the bladder's
    enthalpy = (_enthalpy_term(q_in, t_amb, temp) + _enthalpy_term(q_reg, t_amb, temp)
                + _enthalpy_term(-q_out, t_amb, temp) + _enthalpy_term(-q_leak, t_amb, temp))
    dp = g.n_poly / v * (R_AIR_J_KG_K * KG_S_PER_SLPM * enthalpy - p * vdot)
    if g.heat_rate > 0.0:
        dp += p * (t_amb - temp) / temp * g.heat_rate
    inflow = (q_in + q_reg) * KG_S_PER_SLPM
    outflow = (q_out + q_leak) * KG_S_PER_SLPM
    dh = 0.0
    if zp_mm > 0.0:
        if zdp > 0.0:
            dh = zdp * g.hyst_len_inv * (1.0 - h)
        elif zdp < 0.0:
            dh = zdp * g.hyst_len_inv * (1.0 + h)
    ds = 0.0
    if g.visco_k > 0.0:
        ds = -s_visco * g.visco_tau_inv
        if zp_mm > 0.0:
            ds += g.visco_k * zdp
    port = g.meter_port
    q_meter = q_in if port == METER_INLET else (q_out if port == METER_OUTLET else 0.0)
    dmeter = (q_meter - meter) * g.flow_tau_inv
    return dp, inflow - outflow, dh, dmeter, inflow, outflow, ds, ddefl


@njit(cache=True, inline="always")
def force_constants(prm):
    """The :data:`GasConstants` that :func:`plate` and :func:`gas_temperature_k` read, from
    the plant array alone (the fields neither reads are zero).

    Parameters
    ----------
    prm : ndarray, shape (PLANT.size,)
    """
    return GasConstants(
        p_atm=prm[P.P_ATM], t_amb=0.0, n_poly=0.0, heat_rate=0.0, v0=prm[P.V0], c1=prm[P.C1],
        c2=prm[P.C2], c3=prm[P.C3], c4=prm[P.C4], c5=prm[P.C5], c6=prm[P.C6],
        damping=prm[P.DAMPING], hyst_off=prm[P.HYST_OFF], hyst_ratio=prm[P.HYST_RATIO],
        hyst_len_inv=0.0, flow_tau_inv=0.0, lee_in=0.0, lee_out1=0.0, lee_out2=0.0,
        p_exh_psia=0.0, p_atm_psia=0.0, relief_crack_psia=0.0, relief_span_inv=0.0,
        lee_relief=0.0, lee_dump=0.0, sup_on=0.0, sup_lin=0.0, sup_quad=0.0, visco_k=0.0,
        visco_tau_inv=0.0, robot_on=prm[P.ROBOT_ON], robot_k=prm[P.ROBOT_K],
        robot_cb_inv=prm[P.ROBOT_CB_INV], p_sup_psia=0.0, lee_leak=0.0, dump_open=0.0,
        reg_psia=0.0, reg_lee=0.0, meter_port=0.0)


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
                 force_constants(prm))[2]


@njit(cache=True, inline="always")
def gas_temperature_k(p, m, zp_mm, g) -> float:
    """Gas temperature T = P V / (m R) [K] at the plate's compression.

    Parameters
    ----------
    p, m : float
        Pressure [Pa abs] and air mass [kg].
    zp_mm : float
        Compression of the bladder (the plate's) [mm].
    g : GasConstants
        Plant values (:func:`gas_constants`).
    """
    return p * volume_m3(zp_mm, g.v0, g.c3, g.c5, g.c6) / (m * R_AIR_J_KG_K)

