r"""Gas temperature and wall heat term of the mass-balance check (:mod:`.mass_balance`).

The mass-balance check predicts the pressure change from the commanded valves and the
compression; with finite wall heat transfer (the identified heat-transfer time ``tau``,
:attr:`.ControllerModels.heat_transfer_time_s`) the gas also relaxes towards the walls'
temperature, which moves the pressure with no valve flow. The energy balance of an open
chamber of air (gamma = c_p / c_v, ``R`` the gas constant, inflow at the supply's
temperature ``T_in``, walls at ambient ``T_amb`` exchanging ``hA (T_amb - T)``), with
``P V = m R T``:

    dP/dt = gamma / V (R T_in mdot_in - R T mdot_out - P dV/dt)
            + (gamma - 1) / V hA (T_amb - T)

and with ``tau = m c_v / (hA)`` (the gas's relaxation at constant volume and mass, the
twin's and :mod:`pneuhaptic.ident.sealed`'s definition), ``(gamma - 1) c_v m / (V tau) =
P / T``, so the walls add

    dP_th = P (T_amb / T - 1) dt / tau

to the gas law's change. Relaxing towards ambient after a compression or a fill, with no
valve flow, this is up to ~4 psi/s, beyond ``eps_pa`` in a window. The check estimates
``theta = T / T_amb`` (state ``theta``) from the same balance: dividing ``m c_v dT/dt`` by
``m c_v T`` and subtracting ``(gamma - 1) / gamma dP/P`` of the measured pressure,

    d ln theta = (gamma - 1) / gamma d ln P
                 + (1 / theta - 1) dt / (gamma tau)
                 + mdot_in / m (T_in / T - 1) dt

(the gas that stays changes isentropically with the measured pressure; the part of the
wall heat that does not show in the pressure; the mixing of inflow). Inflow is taken at
ambient temperature and ``T_amb`` at standard temperature, so ``mdot_in / m (T_in / T - 1)
= P_std Q (1 - theta) / (P V)`` with ``Q`` the mean of the map's low and high inlet flow
(forward flow only). Each sample adds ``P (1 / theta - 1) dt / tau`` (theta before the
sample) to the period's thermal sum; the period's interval gets it times ``[heat_lo,
heat_hi]`` (0.5, 1.5: the estimate's uncertainty -- the map flow in the mixing term is off
by -50 % to +100 %, the heat-transfer time's standard error, a restart taking ``theta = 1``).
``theta`` starts at 1 (gas at ambient) when the window restarts and is clipped to [0.5, 2].
The outflow term keeps ``R T mdot_out`` at the standard temperature (the flow bounds'
width covers ``theta`` within 20 %).
"""

from __future__ import annotations

import numpy as np

from ..jit import njit
from ..units import STD_PRESSURE_PA

THETA_BOUNDS = (0.5, 2.0)
"""Clip of the estimated temperature ratio ``T / T_amb`` [-] (a wrong reading cannot drive
it to 0 or infinity)."""


@njit(cache=True, inline="always")
def thermal_step(pa: float, pa_last: float, theta: float, v: float, gamma: float, q_in: float,
                 dt: float, inv_tau: float) -> tuple[float, float]:
    """One sample of the wall heat term and of the temperature estimate.

    Parameters
    ----------
    pa, pa_last : float
        Measured absolute pressure at this and the last sample [Pa].
    theta : float
        Estimated gas temperature over ambient before the sample [-].
    v : float
        Estimated volume [m^3].
    gamma : float
        Heat-capacity ratio of the gas [-].
    q_in : float
        Estimated inlet flow [standard m^3/s] (reverse flow, < 0, does not mix).
    dt : float
        Sample period [s].
    inv_tau : float
        1 / heat-transfer time [1/s] (> 0).

    Returns
    -------
    dp_th : float
        The walls' pressure change over the sample, ``P (1 / theta - 1) dt / tau`` [Pa].
    theta : float
        The estimate after the sample [-], clipped to :data:`THETA_BOUNDS`.
    """
    heat = (1.0 / theta - 1.0) * dt * inv_tau
    dp_th = pa * heat
    lt = heat / gamma
    if pa_last > 0.0 and pa > 0.0:
        lt += (gamma - 1.0) / gamma * np.log(pa / pa_last)
    if q_in > 0.0 and pa > 0.0:
        lt += STD_PRESSURE_PA * q_in * (1.0 - theta) / (pa * v) * dt
    theta = min(max(theta * np.exp(lt), THETA_BOUNDS[0]), THETA_BOUNDS[1])
    return dp_th, theta
