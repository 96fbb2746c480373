"""The bench's sensors on the twin: random numbers, sampling, quantisation, sensor faults.

:func:`sample_sensors` fills the measurement vector (layout
:data:`~pneuhaptic.control.signals.MEAS`) from the state and the profile, and the truth
vector (layout ``TRUTH``) with the exact values. Active sensor faults (rows of the setup
array, layout ``FAULT``) modify the readings; the pressure reading saturates at the
sensor's range (``P.P_MIN``, ``P.P_MAX``); a stale fault keeps the last readings and
lets their age grow. The load cell can be a second-order sensor (``P.LC_ON``; its state
``Y.LC_FORCE_N``, ``Y.LC_RATE_N_S`` advances once per sample); the encoder reads the
commanded compression, the truth vector the plate's (they differ with a compliant
robot).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit
from .gas import force_constants, gas_temperature_k, plate
from .layouts import (
    F_FORCE_DRIFT,
    F_FORCE_DROPOUT,
    F_FORCE_NOISE,
    F_FORCE_STUCK,
    F_PRESSURE_DRIFT,
    F_PRESSURE_DROPOUT,
    F_PRESSURE_NOISE,
    F_PRESSURE_STUCK,
    F_STALE,
    F,
    M,
    P,
    S,
    T,
    Y,
)
from .profiles import EPS_T, profile_at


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
    """Two independent standard normal samples (Box-Muller).

    Parameters
    ----------
    rng : ndarray of uint64, shape (1,)
        Generator state (updated; see :func:`seed_rng`).
    """
    u1 = ((_next_u64(rng) >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740993.0)
    u2 = (_next_u64(rng) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    r = math.sqrt(-2.0 * math.log(u1))
    a = 2.0 * math.pi * u2
    return r * math.cos(a), r * math.sin(a)


def seed_rng(seed: int) -> np.ndarray:
    """Generator state for ``seed``.

    Parameters
    ----------
    seed : int
        Any int; 0 is remapped (xorshift needs a non-zero state).

    Returns
    -------
    ndarray of uint64, shape (1,)
    """
    s = (int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % (1 << 64)
    return np.array([s or 1], dtype=np.uint64)


@njit(cache=True, inline="always")
def _quantise(value, step):
    if step > 0.0:
        return round(value / step) * step
    return value


@njit(cache=True, inline="always")
def sample_sensors(t, y, prm, setup, kt, kz, seg, rng, meas, truth):
    """Noisy, quantised readings at ``t``, and the exact values.

    Parameters
    ----------
    t : float
        Sample time [s].
    y : ndarray, shape (STATE.size,)
        Plant state (the load cell's sampled state in it is advanced by one sample).
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array with fault rows (the stuck faults' memory is updated).
    kt, kz : ndarray, shape (n_knots,)
        Profile knot times [s] and compressions [m].
    seg : ndarray of int64, shape (1,)
        Profile segment cache of the sensors.
    rng : ndarray of uint64, shape (1,)
        Noise generator state.
    meas : ndarray, shape (MEAS.size,)
        Receives the readings (unchanged while stale, except the age).
    truth : ndarray, shape (TRUTH.size,)
        Receives the plate's z [m] and zdot [m/s], force [N], gauge pressure [Pa],
        temperature [K].
    """
    z, zd = profile_at(t, kt, kz, seg)
    zmm = z * 1e3
    g = force_constants(prm)
    zp_mm, zdp, f, _dd = plate(y[Y.PRESSURE_PA], y[Y.HYSTERESIS], y[Y.VISCO_N], y[Y.DEFL_M],
                               zmm, zd, g)
    pg = y[Y.PRESSURE_PA] - prm[P.P_ATM]
    truth[T.Z_M] = zp_mm * 1e-3
    truth[T.ZDOT_M_S] = zdp
    truth[T.FORCE_N] = f
    truth[T.PRESSURE_PA] = pg
    truth[T.TEMPERATURE_K] = gas_temperature_k(y[Y.PRESSURE_PA], y[Y.MASS_KG], zp_mm, g)
    f_cell = f
    if prm[P.LC_ON] > 0.0:
        # second-order load cell, exact discretisation at the sample rate with the input
        # held at the mean of the last two samples (no half-sample lead or lag on a ramp)
        if y[Y.LC_READY] == 0.0:
            y[Y.LC_FORCE_N] = f
            y[Y.LC_RATE_N_S] = 0.0
            y[Y.LC_READY] = 1.0
        else:
            f0 = y[Y.LC_FORCE_N]
            r0 = y[Y.LC_RATE_N_S]
            u = 0.5 * (f + y[Y.LC_INPUT_N])
            y[Y.LC_FORCE_N] = prm[P.LC_A11] * f0 + prm[P.LC_A12] * r0 + prm[P.LC_B1] * u
            y[Y.LC_RATE_N_S] = prm[P.LC_A21] * f0 + prm[P.LC_A22] * r0 + prm[P.LC_B2] * u
        y[Y.LC_INPUT_N] = f
        f_cell = y[Y.LC_FORCE_N]
    n_f, n_p = randn2(rng)
    noise_f = prm[P.F_NOISE] * n_f
    noise_p = prm[P.P_NOISE] * n_p
    noise_z = 0.0
    noise_q = 0.0
    if prm[P.Z_NOISE] > 0.0 or (prm[P.FLOW_NOISE] > 0.0 and y[Y.METER_SLPM] != 0.0):
        n_z, n_q = randn2(rng)
        noise_z = prm[P.Z_NOISE] * n_z
        noise_q = prm[P.FLOW_NOISE] * n_q
    z_r = _quantise(z + noise_z, prm[P.Z_RES])
    f_r = _quantise(f_cell + noise_f, prm[P.F_RES])
    p_r = min(max(_quantise(pg + noise_p, prm[P.P_RES]), prm[P.P_MIN]), prm[P.P_MAX])
    q_r = min(max(y[Y.METER_SLPM] + noise_q, 0.0), prm[P.FLOW_FS])
    stale_since = -1.0
    for i in range(int(setup[S.N_FAULT])):
        b = S.SIZE + F.SIZE * i
        kind = int(setup[b + F.KIND])
        if not (setup[b + F.START_S] <= t + EPS_T < setup[b + F.END_S]):
            continue
        par = setup[b + F.VALUE]
        if kind == F_FORCE_NOISE:
            f_r += par * randn2(rng)[0]
        elif kind == F_PRESSURE_NOISE:
            p_r += par * randn2(rng)[0]
        elif kind == F_FORCE_DROPOUT:
            f_r = math.nan
        elif kind == F_PRESSURE_DROPOUT:
            p_r = math.nan
        elif kind == F_FORCE_STUCK or kind == F_PRESSURE_STUCK:
            mem = b + F.MEMORY
            if not (setup[mem] == setup[mem]):  # first faulty sample: freeze it
                setup[mem] = f_r if kind == F_FORCE_STUCK else p_r
            if kind == F_FORCE_STUCK:
                f_r = setup[mem]
            else:
                p_r = setup[mem]
        elif kind == F_FORCE_DRIFT:
            f_r += par * (t - setup[b + F.START_S])
        elif kind == F_PRESSURE_DRIFT:
            p_r += par * (t - setup[b + F.START_S])
        elif kind == F_STALE:
            stale_since = setup[b + F.START_S]
    if stale_since >= 0.0:
        meas[M.AGE_S] = t - stale_since  # readings keep their last values
    else:
        meas[M.Z_M] = z_r
        meas[M.FORCE_N] = f_r
        meas[M.PRESSURE_PA] = p_r
        meas[M.FLOW_SLPM] = q_r
        meas[M.AGE_S] = 0.0
