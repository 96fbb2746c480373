"""The sealed chamber's gas temperature, as compiled loops over logged samples.

With the valves closed the air mass is fixed, ``P V = m R T``, and the energy balance of the
gas (heat-capacity ratio gamma, Newtonian exchange with walls at ambient temperature,
time constant tau) reads, in theta = T / T_amb,

    d ln(theta)/dt = -(gamma - 1) d ln(V)/dt + (1/theta - 1) / tau            (1)

and, eliminating V with ``P V = P0 V0 theta`` (rest at ambient temperature at the start),

    gamma d ln(theta)/dt = (gamma - 1) d ln(P)/dt + (1/theta - 1) / tau       (2)

:func:`theta_from_volume` integrates (1) for a volume history (the forward model: the
pressure is then ``P0 theta V0 / V``); :func:`theta_from_pressure` integrates (2) for a
measured pressure history (the inverse: the volume is then ``V0 theta P0 / P``). Both use
Heun's method on the sample grid (tau is seconds, the samples milliseconds). With
``tau = inf`` (1) is the adiabatic ``P V^gamma = const`` and with ``tau -> 0`` the
isothermal ``P V = const``.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit


@njit(cache=True)
def theta_from_volume(t_s: np.ndarray, ln_v: np.ndarray, gamma: float,
                      inv_tau: float) -> np.ndarray:
    """Gas temperature over ambient for a volume history, eq. (1) of the module doc.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Sample times [s], increasing.
    ln_v : ndarray, shape (n,)
        Natural log of the gas volume [ln m^3].
    gamma : float
        Heat-capacity ratio [-].
    inv_tau : float
        1 / heat-transfer time [1/s] (0: adiabatic walls).

    Returns
    -------
    ndarray, shape (n,)
        theta = T / T_amb [-], 1 at the first sample.
    """
    n = t_s.size
    out = np.empty(n)
    u = 0.0
    out[0] = 1.0
    for k in range(n - 1):
        dt = t_s[k + 1] - t_s[k]
        work = -(gamma - 1.0) * (ln_v[k + 1] - ln_v[k])
        f0 = (math.exp(-u) - 1.0) * inv_tau
        u1 = u + work + dt * f0
        f1 = (math.exp(-u1) - 1.0) * inv_tau
        u = u + work + 0.5 * dt * (f0 + f1)
        out[k + 1] = math.exp(u)
    return out


@njit(cache=True)
def theta_from_pressure(t_s: np.ndarray, ln_p: np.ndarray, gamma: float,
                        inv_tau: float) -> np.ndarray:
    """Gas temperature over ambient for a measured pressure history, eq. (2) of the module doc.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Sample times [s], increasing.
    ln_p : ndarray, shape (n,)
        Natural log of the absolute pressure [ln Pa].
    gamma : float
        Heat-capacity ratio [-].
    inv_tau : float
        1 / heat-transfer time [1/s] (0: adiabatic walls).

    Returns
    -------
    ndarray, shape (n,)
        theta = T / T_amb [-], 1 at the first sample.
    """
    n = t_s.size
    out = np.empty(n)
    u = 0.0
    out[0] = 1.0
    g = (gamma - 1.0) / gamma
    for k in range(n - 1):
        dt = t_s[k + 1] - t_s[k]
        work = g * (ln_p[k + 1] - ln_p[k])
        f0 = (math.exp(-u) - 1.0) * inv_tau / gamma
        u1 = u + work + dt * f0
        f1 = (math.exp(-u1) - 1.0) * inv_tau / gamma
        u = u + work + 0.5 * dt * (f0 + f1)
        out[k + 1] = math.exp(u)
    return out


__all__ = ["theta_from_pressure", "theta_from_volume"]
