"""Flow-to-duty allocation: the paper's eqs. 6-7 and their inverses.

The controllers compute a desired flow ``Q_des`` [m^3/s at bladder conditions, + into the
bladder]. A positive ``Q_des`` goes through the inlet valve, a negative one through the
outlets. Each valve's identified map (paper eqs. 6-7, :class:`FlowMap`) gives the duty
cycle for the Lohm value that would deliver ``|Q_des|`` at the present pressures:

    L   = drive(P_up, P_down) / Q_std,   drive = 2 K f_T sqrt((P_up - P_down) P_down)
    DC  = a L^(-b) + c                   [%]

with absolute pressures [psia] and ``Q_std`` in standard L/min. The controller does not
measure the gas temperature; it converts ``Q_des`` with the ideal-gas law at the standard
temperature, ``Q_std = Q_des * P / P_std``. The inlet has no solution once the bladder
pressure reaches the supply (``drive = 0``): the inlet stays shut, as opening it would
vent the bladder into the supply line. The duty is saturated to 0-100 %.

Parameter array layout (:meth:`AllocationParams.pack`): a_in, b_in, c_in, a_out, b_out,
c_out, K, f_T, p_atm [Pa], p_supply [Pa abs], p_exhaust [Pa abs].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import ParameterError
from ..plant.valves import K_AIR, lohm_drive
from ..units import M3S_PER_LPM, PA_PER_PSI, STD_PRESSURE_PA

A_NPARAMS = 11


@dataclass(frozen=True)
class FlowMap:
    """Power-law duty map ``DC = a * L^(-b) + c`` [%] of one valve (paper eqs. 6-7).

    Attributes
    ----------
    a : float
        Scale [% Lohm^b].
    b : float
        Exponent [-].
    c : float
        Dead-band offset [%].
    """

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        for name in ("a", "b"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"FlowMap.{name}={v!r}: expected a finite number > 0")
        if not (np.isfinite(self.c) and 0 <= self.c < 100):
            raise ParameterError(f"FlowMap.c={self.c!r}: expected a dead band within 0-100 %")

    def duty_pct(self, lohm):
        """Duty [%] for an effective resistance ``lohm`` [Lohm] (not saturated)."""
        return self.a * np.asarray(lohm, dtype=float) ** (-self.b) + self.c

    def lohm(self, duty_pct):
        """Effective resistance [Lohm] at ``duty_pct`` [%]; inf inside the dead band."""
        d = np.asarray(duty_pct, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(d > self.c, ((d - self.c) / self.a) ** (-1.0 / self.b), np.inf)


PAPER_OUTLET_MAP = FlowMap(a=7245.0, b=0.7814, c=12.6)
"""The paper's eq. 6 (both outlet valves)."""

PAPER_INLET_MAP = FlowMap(a=6000.0, b=0.7, c=16.0)
"""The paper's eq. 7 (the inlet valve)."""


@dataclass(frozen=True)
class AllocationParams:
    """What the allocation knows about the valves and pressures.

    Attributes
    ----------
    inlet, outlet : FlowMap
        Identified maps (default: the paper's eqs. 7 and 6).
    atmosphere_psia, supply_psig, exhaust_psig : float
        Pressures the controller assumes [psia, psi gauge].
    lee_k, f_t : float
        Lee law constants (271 for air, 1 at 70 degF).
    """

    inlet: FlowMap = PAPER_INLET_MAP
    outlet: FlowMap = PAPER_OUTLET_MAP
    atmosphere_psia: float = 14.696
    supply_psig: float = 10.0
    exhaust_psig: float = 0.0
    lee_k: float = K_AIR
    f_t: float = 1.0

    def pack(self) -> np.ndarray:
        """Parameter array of :func:`allocate`."""
        p_atm = self.atmosphere_psia * PA_PER_PSI
        return np.array([
            self.inlet.a, self.inlet.b, self.inlet.c, self.outlet.a, self.outlet.b,
            self.outlet.c, self.lee_k, self.f_t, p_atm,
            p_atm + self.supply_psig * PA_PER_PSI, p_atm + self.exhaust_psig * PA_PER_PSI])


@njit(cache=True, inline="always")
def _duty(q_std, drive, a, b, c):
    if drive <= 0.0 or q_std <= 0.0:
        return 0.0
    lohm = drive / q_std
    d = (a * lohm ** (-b) + c) / 100.0
    return min(d, 1.0)


@njit(cache=True, inline="always")
def allocate(q_des_m3s, p_abs_pa, ap, offset, out):
    """Write inlet/outlet duties [0-1] for ``q_des_m3s`` into ``out[0], out[1]``.

    ``ap[offset:offset + 11]`` holds the packed :class:`AllocationParams`.
    """
    out[0] = 0.0
    out[1] = 0.0
    if not (q_des_m3s == q_des_m3s) or q_des_m3s == 0.0:
        return
    p = p_abs_pa if p_abs_pa > 1.0 else 1.0
    q_std = abs(q_des_m3s) * p / STD_PRESSURE_PA / M3S_PER_LPM
    k = ap[offset + 6]
    ft = ap[offset + 7]
    p_psia = p / PA_PER_PSI
    if q_des_m3s > 0.0:
        drive = lohm_drive(ap[offset + 9] / PA_PER_PSI, p_psia, k, ft)
        out[0] = _duty(q_std, drive, ap[offset], ap[offset + 1], ap[offset + 2])
    else:
        drive = lohm_drive(p_psia, ap[offset + 10] / PA_PER_PSI, k, ft)
        out[1] = _duty(q_std, drive, ap[offset + 3], ap[offset + 4], ap[offset + 5])


def flow_for_duty_lpm(fmap: FlowMap, duty_pct, p_up_psia, p_down_psia, *,
                      lee_k: float = K_AIR, f_t: float = 1.0):
    """Standard flow [SLPM] the map predicts at ``duty_pct`` [%] between two pressures."""
    drive = np.vectorize(lohm_drive)(p_up_psia, p_down_psia, lee_k, f_t)
    return drive / fmap.lohm(duty_pct)
