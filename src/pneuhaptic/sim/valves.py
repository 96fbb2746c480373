"""PWM solenoid valves: coil current, armature and the PWM driver, as discrete events.

Each valve's lift x(t) in [0, 1] is piecewise linear in time (see
:class:`~pneuhaptic.sim.params.ValveParams`). The driver energises the coils at every PWM
period start for the latched duty; the coil current is exponential between switchings, so
pull-in and release times are known in closed form when the coil switches. All these times
are events the integrator (:mod:`pneuhaptic.sim.integrator`) lands on.

Valve ``i`` (0 inlet, 1-2 outlets) has parameters at ``P.INLET + i * V.SIZE`` and its state
in row ``vs[i]`` (layout ``VSTATE``); times are absolute [s], ``inf`` means none pending.
The PWM driver state is ``pwm`` (layout ``PWM``) and the duties come from the actuator's
drive vector (layout :data:`pneuhaptic.control.actuator.DRIVE`). A variable number of
valves replaces ``N_VALVES`` by a count in the plant array and the inlet/outlet choice of
the duty by a PWM channel index per valve (see :mod:`pneuhaptic.sim.layouts`).
"""

from __future__ import annotations

import math

import numpy as np

from ..control.actuator import D
from ..jit import njit
from .layouts import N_VALVES, PWM, VALVE_IN, VS, VSTATE, P, V, W
from .profiles import EPS_T

INF = math.inf
_N_VS, _N_PWM = int(VS.SIZE), int(W.SIZE)


@njit(cache=True, inline="always")
def valve_base(i):
    """Offset of valve ``i``'s parameters in the plant array.

    Parameters
    ----------
    i : int
        Valve index (0 inlet, 1-2 outlets).
    """
    return P.INLET + V.SIZE * i


@njit(cache=True, inline="always")
def lift_rate(x, armature, opening_rate, closing_rate) -> float:
    """Lift rate of a valve [1/s]: armature opening, closing, or at rest.

    Parameters
    ----------
    x : float
        Lift [0-1].
    armature : float
        Armature drive (1 pulled in, 0 released).
    opening_rate, closing_rate : float
        ``1 / opening_time_s`` and ``1 / closing_time_s`` of the valve [1/s].
    """
    if armature == 1.0 and x < 1.0:
        return opening_rate
    if armature == 0.0 and x > 0.0:
        return -closing_rate
    return 0.0


@njit(cache=True, inline="always")
def coil_current(vs, i, t, prm) -> float:
    """Coil current of valve ``i`` at time ``t`` [fraction of steady state].

    Parameters
    ----------
    vs : ndarray, shape (N_VALVES, VSTATE.size)
    i : int
    t : float
        Time [s].
    prm : ndarray, shape (PLANT.size,)
    """
    k = valve_base(i)
    dt = t - vs[i, VS.T_LAST_S]
    if vs[i, VS.COIL] == 1.0:
        return 1.0 - (1.0 - vs[i, VS.CURRENT]) * math.exp(-dt / prm[k + V.COIL_RISE_TIME_S])
    return vs[i, VS.CURRENT] * math.exp(-dt / prm[k + V.COIL_DECAY_TIME_S])


@njit(cache=True, inline="always")
def _energise(vs, i, t, fall_s, prm):
    """Switch valve ``i``'s coil on at ``t`` (if off) until ``fall_s`` [s]."""
    k = valve_base(i)
    if vs[i, VS.COIL] == 0.0:
        vs[i, VS.CURRENT] = coil_current(vs, i, t, prm)
        vs[i, VS.T_LAST_S] = t
        vs[i, VS.COIL] = 1.0
    if vs[i, VS.RELEASE_S] < INF:
        vs[i, VS.RELEASE_S] = INF  # re-energised before drop-out: stays held
    elif vs[i, VS.ARMATURE] == 0.0 and vs[i, VS.PULL_S] == INF:
        cur = vs[i, VS.CURRENT]
        pull = prm[k + V.PULL_IN_CURRENT_FRAC]
        delay = (prm[k + V.COIL_RISE_TIME_S] * math.log((1.0 - cur) / (1.0 - pull))
                 if cur < pull else 0.0)
        vs[i, VS.PULL_S] = t + delay
    vs[i, VS.FALL_S] = fall_s


@njit(cache=True, inline="always")
def _switch_on(vs, i, t, fall_s, prm):
    """Energise valve ``i`` at ``t`` until ``fall_s``, or, with a line between the valves and
    the bladder, schedule it a transport delay later (the valve's flow reaches the bladder
    that much later; event ``VS.RISE_S``)."""
    delay = prm[P.LINE_DELAY]
    if delay > 0.0:
        vs[i, VS.RISE_S] = t + delay
        vs[i, VS.RISE_FALL_S] = fall_s + delay
    else:
        _energise(vs, i, t, fall_s, prm)


@njit(cache=True, inline="always")
def _override(t, vs, pwm, drive, prm):
    """Latch the drive's duties now, cutting the PWM period: a valve whose new duty is over
    for this period switches its coil off at ``t``, one that should be on switches on at
    ``t`` until the new duty's end of this period (both a line's transport delay later)."""
    period = prm[P.PWM_PERIOD]
    delay = prm[P.LINE_DELAY]
    start = pwm[W.NEXT_START_S] - period
    pwm[W.DUTY_IN] = drive[D.DUTY_IN]
    pwm[W.DUTY_OUT] = drive[D.DUTY_OUT]
    for i in range(N_VALVES):
        d = pwm[W.DUTY_IN] if i == VALVE_IN else pwm[W.DUTY_OUT]
        fall = start + min(d, 1.0) * period
        if d <= 0.0 or fall <= t + EPS_T:
            vs[i, VS.RISE_S] = INF  # a delayed switch-on still in the line is cancelled
            if vs[i, VS.COIL] == 1.0:
                vs[i, VS.FALL_S] = t + delay  # processed by the switch-off loop right after
        else:
            _switch_on(vs, i, t, fall, prm)


@njit(cache=True, inline="always")
def process_events(t, vs, pwm, drive, prm):
    """Apply every valve/PWM event due at ``t``.

    An override of the drive (``D.OVERRIDE``, set by the actuator layer for vents, shuts
    and safe states) whose duties differ from the latched ones is latched at once, cutting
    the PWM period; then coil switch-offs, the PWM period start (latching the drive's
    duties and switching coils on), switch-ons delayed by a line, pull-ins and releases.

    Parameters
    ----------
    t : float
        Time [s].
    vs : ndarray, shape (N_VALVES, VSTATE.size)
        Valve state (updated).
    pwm : ndarray, shape (PWM.size,)
        PWM driver state (updated).
    drive : ndarray, shape (DRIVE.size,)
        Inlet and outlet duty [0-1] from the actuator.
    prm : ndarray, shape (PLANT.size,)
    """
    tt = t + EPS_T
    if drive[D.OVERRIDE] > 0.0 and (pwm[W.DUTY_IN] != drive[D.DUTY_IN]
                                    or pwm[W.DUTY_OUT] != drive[D.DUTY_OUT]):
        _override(t, vs, pwm, drive, prm)
    for i in range(N_VALVES):
        if vs[i, VS.FALL_S] <= tt:
            k = valve_base(i)
            cur = coil_current(vs, i, t, prm)
            vs[i, VS.CURRENT] = cur
            vs[i, VS.T_LAST_S] = t
            vs[i, VS.FALL_S] = INF
            vs[i, VS.COIL] = 0.0
            if vs[i, VS.PULL_S] < INF:
                vs[i, VS.PULL_S] = INF  # switched off before the pull-in current: no lift
            elif vs[i, VS.ARMATURE] == 1.0:
                hold = prm[k + V.RELEASE_CURRENT_FRAC]
                delay = prm[k + V.COIL_DECAY_TIME_S] * math.log(cur / hold) if cur > hold else 0.0
                vs[i, VS.RELEASE_S] = t + delay
    if pwm[W.NEXT_START_S] <= tt:
        period = prm[P.PWM_PERIOD]
        pwm[W.DUTY_IN] = drive[D.DUTY_IN]
        pwm[W.DUTY_OUT] = drive[D.DUTY_OUT]
        for i in range(N_VALVES):
            d = pwm[W.DUTY_IN] if i == VALVE_IN else pwm[W.DUTY_OUT]
            if d > 0.0:
                _switch_on(vs, i, t, t + min(d, 1.0) * period, prm)
        pwm[W.PERIODS] += 1.0
        pwm[W.NEXT_START_S] = pwm[W.PERIODS] * period
    for i in range(N_VALVES):
        if vs[i, VS.RISE_S] <= tt:
            vs[i, VS.RISE_S] = INF
            _energise(vs, i, t, vs[i, VS.RISE_FALL_S], prm)
        if vs[i, VS.PULL_S] <= tt:
            vs[i, VS.PULL_S] = INF
            vs[i, VS.ARMATURE] = 1.0
        if vs[i, VS.RELEASE_S] <= tt:
            vs[i, VS.RELEASE_S] = INF
            vs[i, VS.ARMATURE] = 0.0


def initial_valves() -> tuple[np.ndarray, np.ndarray]:
    """Closed valves and a PWM whose first period starts at t = 0.

    Returns
    -------
    vs : ndarray, shape (N_VALVES, VSTATE.size)
    pwm : ndarray, shape (PWM.size,)
    """
    vs = np.zeros((N_VALVES, VSTATE.size))
    vs[:, VS.FALL_S] = INF
    vs[:, VS.PULL_S] = INF
    vs[:, VS.RELEASE_S] = INF
    vs[:, VS.RISE_S] = INF
    vs[:, VS.RISE_FALL_S] = INF
    return vs, PWM.zeros()


@njit(cache=True, inline="always")
def reset_valves(vs, pwm):
    """Set ``vs`` and ``pwm`` in place to :func:`initial_valves` (for compiled loops).

    Parameters
    ----------
    vs : ndarray, shape (N_VALVES, VSTATE.size)
    pwm : ndarray, shape (PWM.size,)
    """
    for i in range(N_VALVES):
        for j in range(_N_VS):
            vs[i, j] = 0.0
        vs[i, VS.FALL_S] = INF
        vs[i, VS.PULL_S] = INF
        vs[i, VS.RELEASE_S] = INF
        vs[i, VS.RISE_S] = INF
        vs[i, VS.RISE_FALL_S] = INF
    for j in range(_N_PWM):
        pwm[j] = 0.0
