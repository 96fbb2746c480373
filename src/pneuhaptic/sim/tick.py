"""The one control tick of the twin, used by every loop (single, batch, Python prototype).

Each tick: sample the sensors -> call the controller kernel -> the actuator layer
(:func:`pneuhaptic.control.actuator.actuate`) -> integrate to the next tick -> record the
log row. :mod:`pneuhaptic.sim.loops` compiles it per controller kernel (both loops run
chunks of ticks per call), and
:func:`pneuhaptic.sim.simulate.simulate_python` calls its ``py_func`` with a Python
controller (the pieces it calls stay compiled). No other copy of the tick body exists.

The working arrays of a run are one tuple made by :func:`scratch`, so every loop allocates
them the same way.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.actuator import D, actuate
from ..jit import njit
from ..units import M3S_PER_LPM, PA_PER_PSI
from .gas import KG_S_PER_SLPM
from .integrator import advance
from .layouts import N_VALVES, C, L, M, P, T, W, Y
from .sensors import sample_sensors

_N_MEAS, _N_TRUTH, _N_CMD, _N_DRIVE = int(M.SIZE), int(T.SIZE), int(C.SIZE), int(D.SIZE)
MEAS_, TRUTH_, CMD_, DRIVE_, SEG_INTEGRATOR, SEG_SENSORS, RATES = range(7)
"""Positions of the working arrays in the :func:`scratch` tuple."""
NO_ROW = -1
"""``row`` value of :func:`tick` that records nothing."""
NO_FAILURE = -1
"""``k_fail`` of :func:`tick` when every tick was integrated."""


@njit(cache=True, inline="always")
def record(log, row, t, meas, truth, out, m_in0, m_out0, y, dt_ctrl, cmd_in, cmd_out):
    """Write one log row (layout ``LOG``).

    The readings are written as the controller got them (float64; with ``age_s`` and
    ``time_s`` a log can be replayed through a controller, e.g. the exported C), with the
    controller's own duties (``cmd_duty_*_pct``) beside the ones applied (``duty_*_pct``).

    Parameters
    ----------
    log : ndarray, shape (n_rows, LOG.size)
        The log.
    row : int
        Row to write.
    t : float
        Sample time [s].
    meas : ndarray, shape (MEAS.size,)
        Readings at ``t``.
    truth : ndarray, shape (TRUTH.size,)
        Exact values at ``t``.
    out : ndarray, shape (CMD.size,)
        The sanitised command.
    m_in0, m_out0 : float
        Cumulative mass in and out at ``t`` [kg].
    y : ndarray, shape (STATE.size,)
        State at ``t + dt_ctrl``.
    dt_ctrl : float
        Control period [s].
    cmd_in, cmd_out : float
        The duties the controller commanded, before the actuator layer [0-1].
    """
    log[row, L.TIME_S] = t
    log[row, L.Z_MM] = meas[M.Z_M] * 1e3
    log[row, L.FORCE_N] = meas[M.FORCE_N]
    log[row, L.PRESSURE_PSI] = meas[M.PRESSURE_PA] / PA_PER_PSI
    log[row, L.FLOW_LPM] = meas[M.FLOW_SLPM]
    log[row, L.DUTY_IN_PCT] = out[C.DUTY_IN] * 100.0
    log[row, L.DUTY_OUT_PCT] = out[C.DUTY_OUT] * 100.0
    log[row, L.Q_DES_LPM] = out[C.Q_DES_M3S] / M3S_PER_LPM
    log[row, L.FORCE_DES_N] = out[C.FORCE_DES_N]
    log[row, L.Z_TRUE_MM] = truth[T.Z_M] * 1e3
    log[row, L.FORCE_TRUE_N] = truth[T.FORCE_N]
    log[row, L.PRESSURE_TRUE_PSI] = truth[T.PRESSURE_PA] / PA_PER_PSI
    log[row, L.FLOW_IN_LPM] = (y[Y.MASS_IN_KG] - m_in0) / dt_ctrl / KG_S_PER_SLPM
    log[row, L.FLOW_OUT_LPM] = (y[Y.MASS_OUT_KG] - m_out0) / dt_ctrl / KG_S_PER_SLPM
    log[row, L.TEMPERATURE_K] = truth[T.TEMPERATURE_K]
    log[row, L.STATUS] = out[C.STATUS]
    log[row, L.AGE_S] = meas[M.AGE_S]
    log[row, L.CMD_DUTY_IN_PCT] = cmd_in * 100.0
    log[row, L.CMD_DUTY_OUT_PCT] = cmd_out * 100.0


@njit(cache=True, inline="always")
def scratch():
    """The working arrays of one run.

    Returns
    -------
    meas : ndarray, shape (MEAS.size,)
    truth : ndarray, shape (TRUTH.size,)
    out : ndarray, shape (CMD.size,)
    drive : ndarray, shape (DRIVE.size,)
    seg, seg_s : ndarray of int64, shape (1,)
        Profile segment caches of the integrator and of the sensors.
    rates : ndarray, shape (N_VALVES,)
    """
    return (np.zeros(_N_MEAS), np.zeros(_N_TRUTH), np.zeros(_N_CMD), np.zeros(_N_DRIVE),
            np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(N_VALVES))


@njit(cache=True, inline="always")
def tick(k0, n, prm, setup, aprm, kt, kz, y, vs, pwm, ctrl, cparams, cstate, rng, work, log,
         row0, decimate):
    """Run n control periods from k0, each: sense, control, actuate, integrate, record.

    The one tick of the twin; ``n`` runs that many in a row (the single loop and the batch
    loop each run chunks of ticks). The loop over ticks lives here rather than in the
    callers because inlining a one-tick function into their loops costs about 20 % of the
    single-run speed (numba reference-counts each array argument per inlined call).

    Parameters
    ----------
    k0 : int
        First tick; tick ``k`` runs from ``k * dt`` to ``(k + 1) * dt`` with ``dt =
        prm[P.CTRL_DT]`` [s].
    n : int
        Number of ticks.
    prm : ndarray, shape (PLANT.size,)
        Plant parameters.
    setup : ndarray
        Setup array with fault rows.
    aprm : ndarray, shape (ACTUATOR.size,)
        Actuator parameters.
    kt, kz : ndarray, shape (n_knots,)
        Profile knot times [s] and compressions [m].
    y, vs, pwm : ndarray
        Plant, valve and PWM state (updated, so consecutive calls continue a run).
    ctrl : callable
        ``ctrl(t, meas, cparams, cstate, out)``: a compiled kernel, or in the Python path
        (``tick.py_func``) any Python callable.
    cparams, cstate : ndarray
        The controller's parameters and state (updated).
    rng : ndarray of uint64, shape (1,)
        Noise generator state.
    work : tuple
        :func:`scratch`.
    log : ndarray, shape (n_rows, LOG.size)
        The log.
    row0 : int
        Row of ``log`` for tick ``k0``, or :data:`NO_ROW` to record nothing.
    decimate : int
        Record ticks ``k0, k0 + decimate, ...`` in consecutive rows (1: every tick).

    Returns
    -------
    k_fail : int
        :data:`NO_FAILURE`, or the tick whose integration failed (the run stops there: that
        tick is not recorded, ``y`` holds the last finite state, inside that tick).
    bad : int
        0, or the bits ``1 << Y.<field>`` of the failed state fields
        (:func:`~pneuhaptic.sim.integrator.advance`).
    """
    meas, truth, out, drive, seg, seg_s, rates = work
    dt = prm[P.CTRL_DT]
    row = row0
    skip = 0
    for k in range(k0, k0 + n):
        t = k * dt
        sample_sensors(t, y, prm, setup, kt, kz, seg_s, rng, meas, truth)
        for j in range(_N_CMD):
            out[j] = 0.0
        out[C.DUTY_IN] = math.nan  # a duty the controller does not write is missing
        out[C.DUTY_OUT] = math.nan
        ctrl(t, meas, cparams, cstate, out)
        cmd_in = out[C.DUTY_IN]
        cmd_out = out[C.DUTY_OUT]
        actuate(t, meas, out, aprm, pwm, W.ACTUATOR, drive)
        m_in0 = y[Y.MASS_IN_KG]
        m_out0 = y[Y.MASS_OUT_KG]
        bad = advance(t, (k + 1) * dt, y, vs, pwm, drive, prm, setup, kt, kz, seg, rates)[1]
        if bad != 0:  # a numerical failure: the state stays finite, the run stops here
            return k, bad
        if row0 >= 0:
            if skip == 0:
                record(log, row, t, meas, truth, out, m_in0, m_out0, y, dt, cmd_in, cmd_out)
                row += 1
                skip = decimate
            skip -= 1
    return NO_FAILURE, 0
