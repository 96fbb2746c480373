"""Compiled (numba) kernels of the twin: gas dynamics, PWM valves, sensors and the loop.

State vector ``y`` (SI):

====  ==================================================================
0     bladder pressure P [Pa absolute]
1     air mass in the bladder m [kg]
2     hysteresis variable h in [-1, 1] (Dahl model) [-]
3     flow meter's filtered reading [SLPM]
4     cumulative mass in through the inlet valve and the regulator port [kg]
5     cumulative mass out through the outlet valves and the leak [kg]
====  ==================================================================

Gas dynamics (open-system energy balance, polytropic exponent n, temperature from the
state, ``T = P V / (m R)``):

    dm/dt = sum_k mdot_k
    dP/dt = n/V (R sum_k mdot_k T_k - P dV/dt) + (P/T)(T_amb - T)/tau_heat

with ``T_k`` the temperature of the air entering (supply temperature for inflow, bladder
temperature for outflow). For the paper's constant-temperature reading this is eq. 1/3,
``dP/dt = n P/V (Q - dV/dt)`` with ``Q = mdot R T / P``.

Valves: each valve's lift x(t) in [0, 1] is piecewise linear in time (see
:class:`~pneuhaptic.plant.params.ValveParams`). All corners of x(t), all PWM period starts,
all control ticks and all knots of the compression profile are events, and the integrator
(classical RK4, at most ``max_step_s``) lands exactly on each. Between events the
right-hand side is smooth, so large steps stay accurate.

Valve state ``vs[i]`` (i = 0 inlet, 1-2 outlets): lift x, armature drive a (0/1), coil
switch-off time, pending pull-in time, pending release time, coil state, coil current at
the last switching and that time. Times are absolute [s]; ``inf`` means none pending. The
coil current is exponential between switchings, so pull-in and release times are known
in closed form when the coil switches.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..physics.force import quasi_static_force_n
from ..physics.geometry import contact_area_m2, volume_m3
from ..physics.lee import lee_flow_coef
from ..units import M3S_PER_LPM, PA_PER_PSI, R_AIR_J_KG_K, STD_DENSITY_KG_M3
from .params import VALVE_SIZE, P

N_STATE = 6
N_VALVES = 3
V_X, V_A, V_FALL, V_PULL, V_RELEASE, V_COIL, V_I, V_TL = range(8)
N_VSTATE = 8

# setup array: experiment wiring (not twin parameters)
S_REG_PSIA = 0  # regulator port set pressure [psia]
S_REG_LEE = 1  # regulator port 2 K f_T / L [SLPM/psi]; 0 = not connected
S_METER_PORT = 2  # 0 none, 1 meter in the supply line (inlet), 2 on the outlet port
S_NFAULT = 3  # number of injected faults
S_FAULTS = 4  # then one row of FAULT_W per fault: kind, start [s], end [s], parameter, memory
FAULT_W = 5
S_SIZE = 4

# fault kinds (see pneuhaptic.sim.faults for names, parameters and units)
F_FORCE_NOISE, F_PRESSURE_NOISE, F_FORCE_DROPOUT, F_PRESSURE_DROPOUT = 1, 2, 3, 4
F_FORCE_STUCK, F_PRESSURE_STUCK, F_FORCE_DRIFT, F_PRESSURE_DRIFT, F_STALE = 5, 6, 7, 8, 9
F_INLET_OPEN, F_INLET_CLOSED, F_OUTLETS_OPEN, F_OUTLETS_CLOSED = 10, 11, 12, 13
F_SUPPLY_LOSS, F_LEAK = 14, 15

# measurement vector handed to controllers
M_Z = 0  # measured compression [m]
M_F = 1  # measured force [N]
M_P = 2  # measured gauge pressure [Pa]
M_FLOW = 3  # flow meter reading [SLPM]
M_AGE = 4  # age of the readings [s] (0 when fresh; grows while the sensors are stale)
M_SIZE = 5

# controller output vector
O_DUTY_IN = 0  # inlet duty [0-1]
O_DUTY_OUT = 1  # outlet duty [0-1]
O_Q_DES = 2  # desired flow [m^3/s at bladder conditions], + into the bladder
O_F_DES = 3  # desired force [N]
O_STATUS = 4  # controller status flags (bit field, 0 = nominal)
O_SIZE = 5

# log channels
CHANNELS = (
    "time_s", "z_mm", "force_N", "pressure_psi", "flow_lpm", "duty_in_pct", "duty_out_pct",
    "q_des_lpm", "force_des_N", "z_true_mm", "force_true_N", "pressure_true_psi",
    "flow_in_lpm", "flow_out_lpm", "temperature_K", "status",
)
N_CH = len(CHANNELS)
KG_S_PER_SLPM = M3S_PER_LPM * STD_DENSITY_KG_M3
INV_PSI = 1.0 / PA_PER_PSI
INF = math.inf
EPS_T = 1e-12


# --------------------------------------------------------------------------- random numbers
@njit(cache=True, inline="always")
def _next_u64(rng):
    """xorshift64* step; ``rng`` is a uint64 array of length 1 (thread-local state)."""
    x = rng[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    rng[0] = x
    return x * np.uint64(2685821657736338717)


@njit(cache=True, inline="always")
def randn2(rng):
    """Two independent standard normal samples (Box-Muller) from the generator ``rng``."""
    u1 = ((_next_u64(rng) >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740993.0)
    u2 = (_next_u64(rng) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    r = math.sqrt(-2.0 * math.log(u1))
    a = 2.0 * math.pi * u2
    return r * math.cos(a), r * math.sin(a)


def seed_rng(seed: int) -> np.ndarray:
    """Generator state for ``seed`` (any int; 0 is remapped, xorshift needs a non-zero state)."""
    s = (int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % (1 << 64)
    return np.array([s or 1], dtype=np.uint64)


# --------------------------------------------------------------------------- physics
@njit(cache=True, inline="always")
def port_flows(p, prm, setup, xin, xo1, xo2):
    """Standard flows [SLPM] at bladder pressure ``p`` [Pa abs]: inlet valve (into the
    bladder), regulator port (into), outlet valves (out of), leak (out of); each signed."""
    p_psia = p * INV_PSI
    q_in = 0.0
    if xin > 0.0:
        q_in = xin * lee_flow_coef(prm[P.P_SUP_PSIA], p_psia, prm[P.LEE_IN])
    q_reg = 0.0
    if setup[S_REG_LEE] > 0.0:
        q_reg = lee_flow_coef(setup[S_REG_PSIA], p_psia, setup[S_REG_LEE])
    g = xo1 * prm[P.LEE_OUT1] + xo2 * prm[P.LEE_OUT2]
    q_out = 0.0
    if g > 0.0:
        q_out = lee_flow_coef(p_psia, prm[P.P_EXH_PSIA], g)
    q_leak = 0.0
    if prm[P.LEE_LEAK] > 0.0:
        q_leak = lee_flow_coef(p_psia, prm[P.P_ATM_PSIA], prm[P.LEE_LEAK])
    return q_in, q_reg, q_out, q_leak


@njit(cache=True, inline="always")
def _enthalpy_term(q, t_amb, temp):
    return q * (t_amb if q > 0.0 else temp)


@njit(cache=True, inline="always")
def derivatives(p, m, h, meter, z_mm, zdot, xin, xo1, xo2, prm, setup):
    """Right-hand side at compression ``z_mm`` [mm], velocity ``zdot`` [m/s] and valve
    lifts ``xin, xo1, xo2`` [-]. Returns the derivatives of (P, m, h, meter, cumulative
    mass in, cumulative mass out); the states are scalars so they stay in registers."""
    c3 = prm[P.C1 + 2]
    c5 = prm[P.C1 + 4]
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
    port = setup[S_METER_PORT]
    q_meter = q_in if port == 1.0 else (q_out if port == 2.0 else 0.0)
    dmeter = (q_meter - meter) * prm[P.FLOW_TAU_INV]
    return dp, inflow - outflow, dh, dmeter, inflow, outflow


@njit(cache=True, inline="always")
def bladder_force_n(y, z_mm, zdot, prm) -> float:
    """True force on the AFS load cell [N]: quasi-static + damping + hysteresis."""
    if z_mm <= 0.0:
        return 0.0
    pg_psi = (y[0] - prm[P.P_ATM]) / PA_PER_PSI
    fqs = quasi_static_force_n(z_mm, pg_psi, prm[P.C1], prm[P.C1 + 1], prm[P.C1 + 2],
                               prm[P.C1 + 3], prm[P.C1 + 4], prm[P.C6])
    return fqs + prm[P.DAMPING] * zdot + y[2] * (prm[P.HYST_OFF] + prm[P.HYST_RATIO] * abs(fqs))


@njit(cache=True, inline="always")
def temperature_k(y, z_mm, prm) -> float:
    """Gas temperature T = P V / (m R) [K]."""
    v = volume_m3(z_mm, prm[P.V0], prm[P.C1 + 2], prm[P.C1 + 4], prm[P.C6])
    return y[0] * v / (y[1] * R_AIR_J_KG_K)


# --------------------------------------------------------------------------- profile
@njit(cache=True, inline="always")
def profile_at(t, kt, kz, seg):
    """Compression [m] and velocity [m/s] at time ``t`` of the piecewise-linear profile
    (knot times ``kt`` [s], positions ``kz`` [m]). ``seg[0]`` caches the current segment
    and only moves forward. Before the first knot and after the last the robot holds."""
    n = kt.shape[0]
    i = seg[0]
    while i + 1 < n and kt[i + 1] <= t + EPS_T:
        i += 1
    seg[0] = i
    if t < kt[0] or i + 1 >= n:
        return (kz[0] if t < kt[0] else kz[n - 1]), 0.0
    dt = kt[i + 1] - kt[i]
    vel = (kz[i + 1] - kz[i]) / dt
    return kz[i] + vel * (t - kt[i]), vel


# --------------------------------------------------------------------------- valves
@njit(cache=True, inline="always")
def _valve_rate(vs, i, prm) -> float:
    k = P.VALVES + VALVE_SIZE * i
    if vs[i, V_A] == 1.0 and vs[i, V_X] < 1.0:
        return 1.0 / prm[k + 5]
    if vs[i, V_A] == 0.0 and vs[i, V_X] > 0.0:
        return -1.0 / prm[k + 6]
    return 0.0


@njit(cache=True, inline="always")
def _coil_current(vs, i, t, prm) -> float:
    k = P.VALVES + VALVE_SIZE * i
    dt = t - vs[i, V_TL]
    if vs[i, V_COIL] == 1.0:
        return 1.0 - (1.0 - vs[i, V_I]) * math.exp(-dt / prm[k + 1])
    return vs[i, V_I] * math.exp(-dt / prm[k + 2])


@njit(cache=True, inline="always")
def _process_events(t, vs, pwm, cmd, prm):
    """Apply every valve/PWM event due at ``t``: coil switch-offs, the PWM period start
    (latching the commanded duties ``cmd`` and switching coils on), pull-ins, releases."""
    tt = t + EPS_T
    for i in range(N_VALVES):
        if vs[i, V_FALL] <= tt:
            k = P.VALVES + VALVE_SIZE * i
            cur = _coil_current(vs, i, t, prm)
            vs[i, V_I] = cur
            vs[i, V_TL] = t
            vs[i, V_FALL] = INF
            vs[i, V_COIL] = 0.0
            if vs[i, V_PULL] < INF:
                vs[i, V_PULL] = INF  # switched off before the pull-in current: no lift
            elif vs[i, V_A] == 1.0:
                hold = prm[k + 4]
                delay = prm[k + 2] * math.log(cur / hold) if cur > hold else 0.0
                vs[i, V_RELEASE] = t + delay
    if pwm[0] <= tt:
        period = prm[P.PWM_PERIOD]
        pwm[1] = cmd[0]
        pwm[2] = cmd[1]
        for i in range(N_VALVES):
            d = pwm[1] if i == 0 else pwm[2]
            if d > 0.0:
                k = P.VALVES + VALVE_SIZE * i
                if vs[i, V_COIL] == 0.0:
                    vs[i, V_I] = _coil_current(vs, i, t, prm)
                    vs[i, V_TL] = t
                    vs[i, V_COIL] = 1.0
                if vs[i, V_RELEASE] < INF:
                    vs[i, V_RELEASE] = INF  # re-energised before drop-out: stays held
                elif vs[i, V_A] == 0.0 and vs[i, V_PULL] == INF:
                    cur = vs[i, V_I]
                    pull = prm[k + 3]
                    delay = prm[k + 1] * math.log((1.0 - cur) / (1.0 - pull)) if cur < pull else 0.0
                    vs[i, V_PULL] = t + delay
                vs[i, V_FALL] = t + min(d, 1.0) * period
        pwm[3] += 1.0
        pwm[0] = pwm[3] * period
    for i in range(N_VALVES):
        if vs[i, V_PULL] <= tt:
            vs[i, V_PULL] = INF
            vs[i, V_A] = 1.0
        if vs[i, V_RELEASE] <= tt:
            vs[i, V_RELEASE] = INF
            vs[i, V_A] = 0.0


# --------------------------------------------------------------------------- integrator
# Fast-math without the no-NaN/no-inf assumptions: events use inf for "none pending" and
# the safeguards test for NaN, so only reassociation, contraction, reciprocal and
# approximate-function flags are allowed.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def advance(t, t_end, y, vs, pwm, cmd, prm, setup, kt, kz, seg, work):
    """Integrate from ``t`` to ``t_end`` [s] with the commanded duties ``cmd`` (latched at
    PWM period starts). Steps land on every event. ``work`` is scratch of shape (8, 6)."""
    hmax = prm[P.H_MAX]
    rk4 = prm[P.METHOD] == 4.0
    rates = work[6]
    n_fault = int(setup[S_NFAULT])
    pe = prm.copy() if n_fault > 0 else prm  # parameters as modified by active plant faults
    while t < t_end - EPS_T:
        _process_events(t, vs, pwm, cmd, prm)
        tn = t_end
        force_in = -1.0  # lift override of the inlet (-1: none)
        force_out = -1.0
        if n_fault > 0:
            pe[P.P_SUP_PSIA] = prm[P.P_SUP_PSIA]
            pe[P.LEE_LEAK] = prm[P.LEE_LEAK]
            for i in range(n_fault):
                b = S_FAULTS + FAULT_W * i
                t0 = setup[b + 1]
                t1 = setup[b + 2]
                if t + EPS_T < t0:
                    if t0 < tn:
                        tn = t0
                    continue
                if t + EPS_T >= t1:
                    continue
                if t1 < tn:
                    tn = t1
                kind = int(setup[b])
                if kind == F_INLET_OPEN:
                    force_in = 1.0
                elif kind == F_INLET_CLOSED:
                    force_in = 0.0
                elif kind == F_OUTLETS_OPEN:
                    force_out = 1.0
                elif kind == F_OUTLETS_CLOSED:
                    force_out = 0.0
                elif kind == F_SUPPLY_LOSS:
                    pe[P.P_SUP_PSIA] = prm[P.P_ATM_PSIA]
                elif kind == F_LEAK:
                    pe[P.LEE_LEAK] = 2.0 * prm[P.K_GAS] * prm[P.F_T] / setup[b + 3]
        if pwm[0] < tn:
            tn = pwm[0]
        for i in range(N_VALVES):
            for j in (V_FALL, V_PULL, V_RELEASE):
                if vs[i, j] < tn:
                    tn = vs[i, j]
            r = _valve_rate(vs, i, prm)
            rates[i] = r
            if r > 0.0:
                ts = t + (1.0 - vs[i, V_X]) / r
                if ts < tn:
                    tn = ts
            elif r < 0.0:
                ts = t - vs[i, V_X] / r
                if ts < tn:
                    tn = ts
        z0, zd = profile_at(t, kt, kz, seg)
        i_seg = seg[0]
        if i_seg + 1 < kt.shape[0] and kt[i_seg + 1] < tn:
            tn = kt[i_seg + 1]
        h = tn - t
        if h > hmax:
            h = hmax
            tn = t + h
        # classical RK4 with lifts and compression linear over the step
        x0 = vs[0, V_X]
        x1 = vs[1, V_X]
        x2 = vs[2, V_X]
        r0 = rates[0]
        r1 = rates[1]
        r2 = rates[2]
        if force_in >= 0.0:
            x0 = force_in
            r0 = 0.0
        if force_out >= 0.0:
            x1 = force_out
            x2 = force_out
            r1 = 0.0
            r2 = 0.0
        hh = 0.5 * h
        p0 = y[0]
        m0 = y[1]
        h0 = y[2]
        q0 = y[3]
        zm0 = z0 * 1e3
        zmh = (z0 + zd * hh) * 1e3
        zm1 = (z0 + zd * h) * 1e3
        a0, a1, a2, a3, a4, a5 = derivatives(p0, m0, h0, q0, zm0, zd, x0, x1, x2, pe, setup)
        if rk4:
            b0, b1, b2, b3, b4, b5 = derivatives(
                p0 + hh * a0, m0 + hh * a1, h0 + hh * a2, q0 + hh * a3, zmh, zd,
                x0 + r0 * hh, x1 + r1 * hh, x2 + r2 * hh, pe, setup)
            c0, c1, c2, c3, c4, c5 = derivatives(
                p0 + hh * b0, m0 + hh * b1, h0 + hh * b2, q0 + hh * b3, zmh, zd,
                x0 + r0 * hh, x1 + r1 * hh, x2 + r2 * hh, pe, setup)
            d0, d1, d2, d3, d4, d5 = derivatives(
                p0 + h * c0, m0 + h * c1, h0 + h * c2, q0 + h * c3, zm1, zd,
                x0 + r0 * h, x1 + r1 * h, x2 + r2 * h, pe, setup)
            w = h / 6.0
            y[0] = p0 + w * (a0 + 2.0 * (b0 + c0) + d0)
            y[1] = m0 + w * (a1 + 2.0 * (b1 + c1) + d1)
            y[2] = h0 + w * (a2 + 2.0 * (b2 + c2) + d2)
            y[3] = q0 + w * (a3 + 2.0 * (b3 + c3) + d3)
            y[4] += w * (a4 + 2.0 * (b4 + c4) + d4)
            y[5] += w * (a5 + 2.0 * (b5 + c5) + d5)
        else:  # Heun (explicit trapezoidal, RK2)
            d0, d1, d2, d3, d4, d5 = derivatives(
                p0 + h * a0, m0 + h * a1, h0 + h * a2, q0 + h * a3, zm1, zd,
                x0 + r0 * h, x1 + r1 * h, x2 + r2 * h, pe, setup)
            y[0] = p0 + hh * (a0 + d0)
            y[1] = m0 + hh * (a1 + d1)
            y[2] = h0 + hh * (a2 + d2)
            y[3] = q0 + hh * (a3 + d3)
            y[4] += hh * (a4 + d4)
            y[5] += hh * (a5 + d5)
        for i in range(N_VALVES):
            x = vs[i, V_X] + rates[i] * h
            vs[i, V_X] = min(1.0, max(0.0, x))
            if rates[i] > 0.0 and x > 1.0 - 1e-9:
                vs[i, V_X] = 1.0
            elif rates[i] < 0.0 and x < 1e-9:
                vs[i, V_X] = 0.0
        t = tn
    return t_end


# --------------------------------------------------------------------------- sensors
@njit(cache=True, inline="always")
def _quantise(value, step):
    if step > 0.0:
        return round(value / step) * step
    return value


@njit(cache=True, inline="always")
def sample_sensors(t, y, prm, setup, kt, kz, seg, rng, meas, truth):
    """Fill ``meas`` (see M_*) with noisy, quantised readings at ``t``; ``truth`` receives
    (z [m], zdot [m/s], force [N], gauge pressure [Pa], temperature [K])."""
    z, zd = profile_at(t, kt, kz, seg)
    zmm = z * 1e3
    f = bladder_force_n(y, zmm, zd, prm)
    pg = y[0] - prm[P.P_ATM]
    truth[0] = z
    truth[1] = zd
    truth[2] = f
    truth[3] = pg
    truth[4] = temperature_k(y, zmm, prm)
    n_f, n_p = randn2(rng)
    noise_f = prm[P.F_NOISE] * n_f
    noise_p = prm[P.P_NOISE] * n_p
    noise_z = 0.0
    noise_q = 0.0
    if prm[P.Z_NOISE] > 0.0 or (prm[P.FLOW_NOISE] > 0.0 and y[3] != 0.0):
        n_z, n_q = randn2(rng)
        noise_z = prm[P.Z_NOISE] * n_z
        noise_q = prm[P.FLOW_NOISE] * n_q
    z_r = _quantise(z + noise_z, prm[P.Z_RES])
    f_r = _quantise(f + noise_f, prm[P.F_RES])
    p_r = _quantise(pg + noise_p, prm[P.P_RES])
    q_r = min(max(y[3] + noise_q, 0.0), prm[P.FLOW_FS])
    stale_since = -1.0
    for i in range(int(setup[S_NFAULT])):
        b = S_FAULTS + FAULT_W * i
        kind = int(setup[b])
        if not (setup[b + 1] <= t + EPS_T < setup[b + 2]):
            continue
        par = setup[b + 3]
        if kind == F_FORCE_NOISE:
            f_r += par * randn2(rng)[0]
        elif kind == F_PRESSURE_NOISE:
            p_r += par * randn2(rng)[0]
        elif kind == F_FORCE_DROPOUT:
            f_r = math.nan
        elif kind == F_PRESSURE_DROPOUT:
            p_r = math.nan
        elif kind == F_FORCE_STUCK or kind == F_PRESSURE_STUCK:
            if not (setup[b + 4] == setup[b + 4]):  # first faulty sample: freeze it
                setup[b + 4] = f_r if kind == F_FORCE_STUCK else p_r
            if kind == F_FORCE_STUCK:
                f_r = setup[b + 4]
            else:
                p_r = setup[b + 4]
        elif kind == F_FORCE_DRIFT:
            f_r += par * (t - setup[b + 1])
        elif kind == F_PRESSURE_DRIFT:
            p_r += par * (t - setup[b + 1])
        elif kind == F_STALE:
            stale_since = setup[b + 1]
    if stale_since >= 0.0:
        meas[M_AGE] = t - stale_since  # readings keep their last values
    else:
        meas[M_Z] = z_r
        meas[M_F] = f_r
        meas[M_P] = p_r
        meas[M_FLOW] = q_r
        meas[M_AGE] = 0.0


@njit(cache=True, inline="always")
def _record(log, k, t, meas, truth, out, y_prev4, y_prev5, y, dt_ctrl):
    log[k, 0] = t
    log[k, 1] = meas[M_Z] * 1e3
    log[k, 2] = meas[M_F]
    log[k, 3] = meas[M_P] / PA_PER_PSI
    log[k, 4] = meas[M_FLOW]
    log[k, 5] = out[O_DUTY_IN] * 100.0
    log[k, 6] = out[O_DUTY_OUT] * 100.0
    log[k, 7] = out[O_Q_DES] / M3S_PER_LPM
    log[k, 8] = out[O_F_DES]
    log[k, 9] = truth[0] * 1e3
    log[k, 10] = truth[2]
    log[k, 11] = truth[3] / PA_PER_PSI
    log[k, 12] = (y[4] - y_prev4) / dt_ctrl / KG_S_PER_SLPM
    log[k, 13] = (y[5] - y_prev5) / dt_ctrl / KG_S_PER_SLPM
    log[k, 14] = truth[4]
    log[k, 15] = out[O_STATUS]


@njit(cache=True, inline="always")
def sanitize_command(out):
    """Clip duties to [0, 1]; a NaN duty becomes 0 (valve closed) and sets status bit 1."""
    for j in (O_DUTY_IN, O_DUTY_OUT):
        d = out[j]
        if not (d == d):
            out[j] = 0.0
            out[O_STATUS] = float(int(out[O_STATUS]) | 1)
        elif d < 0.0:
            out[j] = 0.0
        elif d > 1.0:
            out[j] = 1.0


# --------------------------------------------------------------------------- loops
def initial_state(prm: np.ndarray, z0_m: float = 0.0, p0_pa: float | None = None) -> np.ndarray:
    """State at rest: pressure ``p0_pa`` (default atmospheric) at ambient temperature."""
    p0 = prm[P.P_ATM] if p0_pa is None else p0_pa
    v = volume_m3(z0_m * 1e3, prm[P.V0], prm[P.C1 + 2], prm[P.C1 + 4], prm[P.C6])
    y = np.zeros(N_STATE)
    y[0] = p0
    y[1] = p0 * v / (R_AIR_J_KG_K * prm[P.T_AMB])
    return y


def initial_valves() -> tuple[np.ndarray, np.ndarray]:
    """Closed valves and a PWM whose first period starts at t = 0."""
    vs = np.zeros((N_VALVES, N_VSTATE))
    vs[:, V_FALL] = INF
    vs[:, V_PULL] = INF
    vs[:, V_RELEASE] = INF
    pwm = np.zeros(4)  # next period start, latched in, latched out, period count
    return vs, pwm


@njit(cache=True, inline="always")
def run_loop(prm, setup, kt, kz, y, vs, pwm, ctrl, cparams, cstate, k0, n_ticks, rng, log):
    """Closed loop over ticks ``k0 .. k0 + n_ticks - 1``: at each tick sample the sensors,
    call ``ctrl(t, meas, cparams, cstate, out)``, log (row ``k - k0``), and integrate to the
    next tick. Mutates ``y, vs, pwm, cstate, rng``, so consecutive calls continue a run."""
    dt = prm[P.CTRL_DT]
    meas = np.zeros(M_SIZE)
    truth = np.zeros(5)
    out = np.zeros(O_SIZE)
    cmd = np.zeros(2)
    seg = np.zeros(1, dtype=np.int64)
    seg_s = np.zeros(1, dtype=np.int64)
    work = np.zeros((8, N_STATE))
    for k in range(k0, k0 + n_ticks):
        t = k * dt
        sample_sensors(t, y, prm, setup, kt, kz, seg_s, rng, meas, truth)
        for j in range(O_SIZE):
            out[j] = 0.0
        ctrl(t, meas, cparams, cstate, out)
        sanitize_command(out)
        cmd[0] = out[O_DUTY_IN]
        cmd[1] = out[O_DUTY_OUT]
        m4 = y[4]
        m5 = y[5]
        advance(t, (k + 1) * dt, y, vs, pwm, cmd, prm, setup, kt, kz, seg, work)
        _record(log, k - k0, t, meas, truth, out, m4, m5, y, dt)


@njit(cache=True, parallel=True, inline="always")
def run_batch(prm2, setup, kt, kz, y0s, ctrl, cparams2, cstate2, n_ticks, seeds, decimate,
              force_out, pressure_out):
    """Many bladders at once (parallel over rows of ``prm2``): records the measured force
    [N] and true gauge pressure [psi] every ``decimate`` ticks."""
    nb = prm2.shape[0]
    for b in prange(nb):
        prm = prm2[b]
        y = y0s[b].copy()
        vs = np.zeros((N_VALVES, N_VSTATE))
        for i in range(N_VALVES):
            vs[i, V_FALL] = INF
            vs[i, V_PULL] = INF
            vs[i, V_RELEASE] = INF
        pwm = np.zeros(4)
        rng = np.zeros(1, dtype=np.uint64)
        rng[0] = seeds[b]
        cstate = cstate2[b].copy()
        cparams = cparams2[b]
        dt = prm[P.CTRL_DT]
        meas = np.zeros(M_SIZE)
        truth = np.zeros(5)
        out = np.zeros(O_SIZE)
        cmd = np.zeros(2)
        seg = np.zeros(1, dtype=np.int64)
        seg_s = np.zeros(1, dtype=np.int64)
        work = np.zeros((8, N_STATE))
        for k in range(n_ticks):
            t = k * dt
            sample_sensors(t, y, prm, setup, kt, kz, seg_s, rng, meas, truth)
            for j in range(O_SIZE):
                out[j] = 0.0
            ctrl(t, meas, cparams, cstate, out)
            sanitize_command(out)
            cmd[0] = out[O_DUTY_IN]
            cmd[1] = out[O_DUTY_OUT]
            if k % decimate == 0:
                force_out[b, k // decimate] = meas[M_F]
                pressure_out[b, k // decimate] = truth[3] / PA_PER_PSI
            advance(t, (k + 1) * dt, y, vs, pwm, cmd, prm, setup, kt, kz, seg, work)
