"""Event-landing integration of the twin from one control tick to the next.

All corners of the valve lifts, all PWM period starts, all control ticks, fault starts and
ends and all knots of the compression profile are events, and the integrator (classical
RK4 or Heun, steps of at most ``P.H_MAX``) lands exactly on each. Between events the
right-hand side is smooth, so large steps stay accurate. A step whose new state is not finite (or
has a pressure or mass that is not positive, or a hysteresis variable far outside [-1, 1])
is not taken: :func:`advance` returns where it
stopped and which fields failed, so no NaN or inf ever enters the state. Plant faults (valves stuck, supply
loss, a leak, a power loss that de-energises every valve: the normally closed ones seal
the bladder and an optional normally-open dump valve opens, the relief valve stuck shut or
passing a fraction of its flow) act here; sensor faults in
:mod:`pneuhaptic.sim.sensors`.

With the compression as a plant state (planned, see :mod:`pneuhaptic.sim.layouts`),
``z0, zd`` come from the state and its own dynamics instead of :func:`profile_at`.

:func:`advance` is cached on disk and compiles in the gas law, the valves and the physics
from other files; :mod:`pneuhaptic.codecache` keys that cache on every source this module
imports, so an edit of any of them recompiles it.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit
from ..physics.geometry import volume_m3
from ..physics.lee import lee_coefficient
from ..units import R_AIR_J_KG_K
from .gas import derivatives, gas_constants, plant_constants
from .layouts import (
    F_INLET_CLOSED,
    F_INLET_OPEN,
    F_LEAK,
    F_OUTLETS_CLOSED,
    F_OUTLETS_OPEN,
    F_POWER_LOSS,
    F_RELIEF_CLOSED,
    F_RELIEF_REDUCED,
    F_SUPPLY_LOSS,
    N_VALVES,
    STATE,
    VALVE_IN,
    VALVE_OUT1,
    VALVE_OUT2,
    VS,
    F,
    P,
    S,
    V,
    W,
    Y,
)
from .profiles import EPS_T, profile_at
from .valves import lift_rate, process_events, valve_base

# Fast-math without the no-NaN/no-inf assumptions: events use inf for "none pending" and
# the safeguards test for NaN, so only reassociation, contraction, reciprocal and
# approximate-function flags are allowed.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
RK4 = 4.0
INF = math.inf
H_BOUND = 1.5
"""Largest magnitude of the hysteresis variable a step may leave (its exact range is
[-1, 1], which a stable RK4 or Heun step does not overshoot: their stability functions are
positive on the real axis; beyond it the step is unstable, e.g. a 40 Hz sine compression,
and the state would grow to inf)."""


@njit(cache=True, inline="always")
def bad_fields(p, m, h, q, d_in, d_out, s, e):
    """Bit mask of the state fields of one step that are not finite (or not positive).

    Parameters
    ----------
    p, m : float
        New pressure [Pa abs] and air mass [kg]: bad unless finite and positive.
    h : float
        New hysteresis variable: bad unless within :data:`H_BOUND`.
    q, d_in, d_out, s, e : float
        New meter reading, increments of the cumulative masses, Maxwell force and robot
        deflection: bad unless finite.

    Returns
    -------
    int
        ``1 << Y.<field>`` for each bad field (0: none).
    """
    bad = 0
    if not (math.isfinite(p) and p > 0.0):
        bad |= 1 << Y.PRESSURE_PA
    if not (math.isfinite(m) and m > 0.0):
        bad |= 1 << Y.MASS_KG
    if not (math.isfinite(h) and abs(h) <= H_BOUND):
        bad |= 1 << Y.HYSTERESIS
    if not math.isfinite(q):
        bad |= 1 << Y.METER_SLPM
    if not math.isfinite(d_in):
        bad |= 1 << Y.MASS_IN_KG
    if not math.isfinite(d_out):
        bad |= 1 << Y.MASS_OUT_KG
    if not math.isfinite(s):
        bad |= 1 << Y.VISCO_N
    if not math.isfinite(e):
        bad |= 1 << Y.DEFL_M
    return bad


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def advance(t, t_end, y, vs, pwm, drive, prm, setup, kt, kz, seg, rates):
    """Integrate from ``t`` to ``t_end``, landing on every event.

    Parameters
    ----------
    t, t_end : float
        Start and end [s].
    y : ndarray, shape (STATE.size,)
        Plant state (updated).
    vs : ndarray, shape (N_VALVES, VSTATE.size)
        Valve state (updated).
    pwm : ndarray, shape (PWM.size,)
        PWM driver (updated).
    drive : ndarray, shape (DRIVE.size,)
        Duties from the actuator, latched at PWM period starts.
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array with fault rows.
    kt, kz : ndarray, shape (n_knots,)
        Profile knot times [s] and compressions [m].
    seg : ndarray of int64, shape (1,)
        Profile segment cache of the integrator.
    rates : ndarray, shape (N_VALVES,)
        Scratch for the lift rates.

    Returns
    -------
    t_reached : float
        ``t_end``, or on a numerical failure the start of the step that failed [s].
    bad : int
        0, or on a failure the bits ``1 << Y.<field>`` of the state fields the step made
        non-finite (or, for the pressure and the mass, not positive); the state is left at
        ``t_reached``, finite (:func:`bad_fields`).
    """
    hmax = prm[P.H_MAX]
    rk4 = prm[P.METHOD] == RK4
    n_fault = int(setup[S.N_FAULT])
    g = plant_constants(prm, setup)  # as modified by active plant faults (below)
    # each valve's armature opening and closing rates [1/s]
    k0 = valve_base(VALVE_IN)
    k1 = valve_base(VALVE_OUT1)
    k2 = valve_base(VALVE_OUT2)
    opening = (1.0 / prm[k0 + V.OPENING_TIME_S], 1.0 / prm[k1 + V.OPENING_TIME_S],
               1.0 / prm[k2 + V.OPENING_TIME_S])
    closing = (1.0 / prm[k0 + V.CLOSING_TIME_S], 1.0 / prm[k1 + V.CLOSING_TIME_S],
               1.0 / prm[k2 + V.CLOSING_TIME_S])
    t_due = -INF  # earliest pending valve or PWM event (-inf: look at once)
    while t < t_end - EPS_T:
        if t_due <= t + EPS_T:  # nothing can be due before it (the drive is fixed here)
            process_events(t, vs, pwm, drive, prm)
        tn = t_end
        force_in = -1.0  # lift override of the inlet (-1: none)
        force_out = -1.0
        if n_fault > 0:
            p_sup = prm[P.P_SUP_PSIA]
            lee_leak = prm[P.LEE_LEAK]
            dump_open = 0.0
            lee_relief = prm[P.LEE_RELIEF]
            for i in range(n_fault):
                b = S.SIZE + F.SIZE * i
                t0 = setup[b + F.START_S]
                t1 = setup[b + F.END_S]
                if t + EPS_T < t0:
                    if t0 < tn:
                        tn = t0
                    continue
                if t + EPS_T >= t1:
                    continue
                if t1 < tn:
                    tn = t1
                kind = int(setup[b + F.KIND])
                if kind == F_INLET_OPEN:
                    force_in = 1.0
                elif kind == F_INLET_CLOSED:
                    force_in = 0.0
                elif kind == F_OUTLETS_OPEN:
                    force_out = 1.0
                elif kind == F_OUTLETS_CLOSED:
                    force_out = 0.0
                elif kind == F_POWER_LOSS:  # every coil de-energised
                    force_in = 0.0
                    force_out = 0.0
                    dump_open = 1.0  # a normally-open dump valve opens
                elif kind == F_SUPPLY_LOSS:
                    p_sup = prm[P.P_ATM_PSIA]
                elif kind == F_LEAK:
                    lee_leak = lee_coefficient(setup[b + F.VALUE], prm[P.K_GAS], prm[P.F_T])
                elif kind == F_RELIEF_CLOSED:
                    lee_relief = 0.0
                elif kind == F_RELIEF_REDUCED:  # VALUE: the fraction of its flow it passes
                    lee_relief = min(lee_relief, prm[P.LEE_RELIEF] * setup[b + F.VALUE])
            g = gas_constants(prm, setup, p_sup, lee_leak, dump_open, lee_relief)
        t_due = pwm[W.NEXT_START_S]
        for i in range(N_VALVES):
            for j in (VS.FALL_S, VS.PULL_S, VS.RELEASE_S, VS.RISE_S):
                if vs[i, j] < t_due:
                    t_due = vs[i, j]
            r = lift_rate(vs[i, VS.X], vs[i, VS.ARMATURE], opening[i], closing[i])
            rates[i] = r
            if r > 0.0:
                ts = t + (1.0 - vs[i, VS.X]) / r
                if ts < tn:
                    tn = ts
            elif r < 0.0:
                ts = t - vs[i, VS.X] / r
                if ts < tn:
                    tn = ts
        if t_due < tn:
            tn = t_due
        z0, zd = profile_at(t, kt, kz, seg)
        i_seg = seg[0]
        if i_seg + 1 < kt.shape[0] and kt[i_seg + 1] < tn:
            tn = kt[i_seg + 1]
        h = tn - t
        if h > hmax:
            h = hmax
            tn = t + h
        # lifts and compression linear over the step
        x0 = vs[VALVE_IN, VS.X]
        x1 = vs[VALVE_OUT1, VS.X]
        x2 = vs[VALVE_OUT2, VS.X]
        r0 = rates[VALVE_IN]
        r1 = rates[VALVE_OUT1]
        r2 = rates[VALVE_OUT2]
        if force_in >= 0.0:
            x0 = force_in
            r0 = 0.0
        if force_out >= 0.0:
            x1 = force_out
            x2 = force_out
            r1 = 0.0
            r2 = 0.0
        hh = 0.5 * h
        p0 = y[Y.PRESSURE_PA]
        m0 = y[Y.MASS_KG]
        h0 = y[Y.HYSTERESIS]
        q0 = y[Y.METER_SLPM]
        s0 = y[Y.VISCO_N]
        e0 = y[Y.DEFL_M]
        zm0 = z0 * 1e3
        zmh = (z0 + zd * hh) * 1e3
        zm1 = (z0 + zd * h) * 1e3
        a0, a1, a2, a3, a4, a5, a6, a7 = derivatives(p0, m0, h0, q0, s0, e0, zm0, zd, x0, x1,
                                                     x2, g)
        if rk4:
            b0, b1, b2, b3, b4, b5, b6, b7 = derivatives(
                p0 + hh * a0, m0 + hh * a1, h0 + hh * a2, q0 + hh * a3, s0 + hh * a6,
                e0 + hh * a7, zmh, zd, x0 + r0 * hh, x1 + r1 * hh, x2 + r2 * hh, g)
            c0, c1, c2, c3, c4, c5, c6, c7 = derivatives(
                p0 + hh * b0, m0 + hh * b1, h0 + hh * b2, q0 + hh * b3, s0 + hh * b6,
                e0 + hh * b7, zmh, zd, x0 + r0 * hh, x1 + r1 * hh, x2 + r2 * hh, g)
            d0, d1, d2, d3, d4, d5, d6, d7 = derivatives(
                p0 + h * c0, m0 + h * c1, h0 + h * c2, q0 + h * c3, s0 + h * c6, e0 + h * c7,
                zm1, zd, x0 + r0 * h, x1 + r1 * h, x2 + r2 * h, g)
            w = h / 6.0
            pn = p0 + w * (a0 + 2.0 * (b0 + c0) + d0)
            mn = m0 + w * (a1 + 2.0 * (b1 + c1) + d1)
            hn = h0 + w * (a2 + 2.0 * (b2 + c2) + d2)
            qn = q0 + w * (a3 + 2.0 * (b3 + c3) + d3)
            din = w * (a4 + 2.0 * (b4 + c4) + d4)
            dout = w * (a5 + 2.0 * (b5 + c5) + d5)
            sn = s0 + w * (a6 + 2.0 * (b6 + c6) + d6)
            en = e0 + w * (a7 + 2.0 * (b7 + c7) + d7)
        else:  # Heun (explicit trapezoidal, RK2)
            d0, d1, d2, d3, d4, d5, d6, d7 = derivatives(
                p0 + h * a0, m0 + h * a1, h0 + h * a2, q0 + h * a3, s0 + h * a6, e0 + h * a7,
                zm1, zd, x0 + r0 * h, x1 + r1 * h, x2 + r2 * h, g)
            pn = p0 + hh * (a0 + d0)
            mn = m0 + hh * (a1 + d1)
            hn = h0 + hh * (a2 + d2)
            qn = q0 + hh * (a3 + d3)
            din = hh * (a4 + d4)
            dout = hh * (a5 + d5)
            sn = s0 + hh * (a6 + d6)
            en = e0 + hh * (a7 + d7)
        # a numerical failure never enters the state: one sum is non-finite if any term is
        if not (math.isfinite(pn + mn + hn + qn + din + dout + sn + en) and pn > 0.0
                and mn > 0.0 and abs(hn) <= H_BOUND):
            return t, bad_fields(pn, mn, hn, qn, din, dout, sn, en)
        y[Y.PRESSURE_PA] = pn
        y[Y.MASS_KG] = mn
        y[Y.HYSTERESIS] = hn
        y[Y.METER_SLPM] = qn
        y[Y.MASS_IN_KG] += din
        y[Y.MASS_OUT_KG] += dout
        y[Y.VISCO_N] = sn
        y[Y.DEFL_M] = en
        for i in range(N_VALVES):
            x = vs[i, VS.X] + rates[i] * h
            vs[i, VS.X] = min(1.0, max(0.0, x))
            if rates[i] > 0.0 and x > 1.0 - 1e-9:
                vs[i, VS.X] = 1.0
            elif rates[i] < 0.0 and x < 1e-9:
                vs[i, VS.X] = 0.0
        t = tn
    return t_end, 0


def initial_state(prm: np.ndarray, z0_m: float = 0.0, p0_pa: float | None = None) -> np.ndarray:
    """The plant at rest at ambient temperature.

    Parameters
    ----------
    prm : ndarray, shape (PLANT.size,)
        Plant parameters.
    z0_m : float
        Initial compression [m].
    p0_pa : float, optional
        Initial pressure [Pa abs]; default atmospheric.

    Returns
    -------
    ndarray, shape (STATE.size,)
    """
    p0 = prm[P.P_ATM] if p0_pa is None else p0_pa
    v = volume_m3(z0_m * 1e3, prm[P.V0], prm[P.C3], prm[P.C5], prm[P.C6])
    return STATE.pack(pressure_pa=p0, mass_kg=p0 * v / (R_AIR_J_KG_K * prm[P.T_AMB]))
