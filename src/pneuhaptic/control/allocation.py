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

The forward direction, the flow a latched duty delivers (:func:`map_flow_std`,
:func:`signed_map_flow`), is what the mass-balance check (:mod:`.mass_balance`) predicts
the pressure from.

Parameter array: layout :data:`ALLOC` (packed by :func:`pack_allocation`), embedded in a
controller's parameter array at an offset.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..jit import njit
from ..layout import Layout
from ..models.flow import AllocationParams, FlowMap
from ..physics.lee import K_AIR, lohm_drive
from ..units import M3S_PER_LPM, PA_PER_PSI, STD_PRESSURE_PA
from .signals import C

ALLOC = Layout("ALLOC", [
    ("in_a", 1), ("in_b", 1), ("in_c", 1), ("out_a", 1), ("out_b", 1), ("out_c", 1),
    ("lee_k", 1), ("f_t", 1), ("p_atm_pa", 1), ("p_supply_pa", 1), ("p_exhaust_pa", 1)])
"""Allocation parameters: the two maps' (a, b, c), the Lee constants K and f_T, and the
atmosphere, supply and exhaust pressures [Pa absolute]."""
A = ALLOC.enum


def pack_allocation(ap: AllocationParams) -> np.ndarray:
    """Parameter array of :func:`allocate` (layout :data:`ALLOC`).

    Parameters
    ----------
    ap : AllocationParams
        Flow maps and pressures.

    Returns
    -------
    ndarray, shape (ALLOC.size,)
    """
    p_atm = ap.atmosphere_psia * PA_PER_PSI
    return ALLOC.pack(
        in_a=ap.inlet.a, in_b=ap.inlet.b, in_c=ap.inlet.c, out_a=ap.outlet.a, out_b=ap.outlet.b,
        out_c=ap.outlet.c, lee_k=ap.lee_k, f_t=ap.f_t, p_atm_pa=p_atm,
        p_supply_pa=p_atm + ap.supply_psig * PA_PER_PSI,
        p_exhaust_pa=p_atm + ap.exhaust_psig * PA_PER_PSI)


@njit(cache=True, inline="always")
def _duty(q_std, drive, a, b, c):
    """Duty [0-1] of the map ``a L^(-b) + c`` [%] for the Lohm value ``drive / q_std``."""
    if drive <= 0.0 or q_std <= 0.0:
        return 0.0
    lohm = drive / q_std
    d = (a * lohm ** (-b) + c) / 100.0
    return min(d, 1.0)


@njit(cache=True, inline="always")
def allocate(q_des_m3s: float, p_abs_pa: float, ap: np.ndarray, offset: int,
             out: np.ndarray) -> None:
    """Write the inlet and outlet duties for a desired flow into the command vector.

    Parameters
    ----------
    q_des_m3s : float
        Desired flow [m^3/s at bladder conditions], + through the inlet, - through the
        outlets; NaN or 0 shuts both.
    p_abs_pa : float
        Absolute bladder pressure [Pa].
    ap : ndarray
        Array holding the packed :class:`AllocationParams` (:data:`ALLOC`) at ``offset``.
    offset : int
        Offset of the allocation parameters in ``ap``.
    out : ndarray, shape (CMD.size,)
        Command vector; ``duty_in`` and ``duty_out`` [0-1] are written.
    """
    out[C.DUTY_IN] = 0.0
    out[C.DUTY_OUT] = 0.0
    if not (q_des_m3s == q_des_m3s) or q_des_m3s == 0.0:
        return
    p = p_abs_pa if p_abs_pa > 1.0 else 1.0
    q_std = abs(q_des_m3s) * p / STD_PRESSURE_PA / M3S_PER_LPM
    k = ap[offset + A.LEE_K]
    ft = ap[offset + A.F_T]
    p_psia = p / PA_PER_PSI
    if q_des_m3s > 0.0:
        drive = lohm_drive(ap[offset + A.P_SUPPLY_PA] / PA_PER_PSI, p_psia, k, ft)
        out[C.DUTY_IN] = _duty(q_std, drive, ap[offset + A.IN_A], ap[offset + A.IN_B],
                               ap[offset + A.IN_C])
    else:
        drive = lohm_drive(p_psia, ap[offset + A.P_EXHAUST_PA] / PA_PER_PSI, k, ft)
        out[C.DUTY_OUT] = _duty(q_std, drive, ap[offset + A.OUT_A], ap[offset + A.OUT_B],
                                ap[offset + A.OUT_C])


@njit(cache=True, inline="always")
def map_flow_std(duty: float, a: float, b: float, c: float, drive: float) -> float:
    """Standard flow [m^3/s] of a valve map ``DC = a L^(-b) + c`` [%] at ``duty``.

    Parameters
    ----------
    duty : float
        Latched duty [0-1].
    a, b, c : float
        The map's coefficients (:class:`~pneuhaptic.models.flow.FlowMap`).
    drive : float
        Lee drive of the valve's pressures [SLPM Lohm] (:func:`~pneuhaptic.physics.lee.lohm_drive`).

    Returns
    -------
    float
        Flow [standard m^3/s], 0 inside the dead band.
    """
    d = 100.0 * duty
    if d <= c or drive <= 0.0:
        return 0.0
    lohm = ((d - c) / a) ** (-1.0 / b)
    return drive / lohm * M3S_PER_LPM


@njit(cache=True, inline="always")
def signed_map_flow(duty: float, a: float, b: float, c: float, p_from: float, p_to: float,
                    k: float, ft: float) -> float:
    """Map flow from ``p_from`` to ``p_to``, negative when the drop is reversed.

    Parameters
    ----------
    duty : float
        Latched duty [0-1].
    a, b, c : float
        The map's coefficients.
    p_from, p_to : float
        Absolute pressures on the two sides [psia].
    k, ft : float
        Lee gas constant [-] and temperature factor [-].

    Returns
    -------
    float
        Flow [standard m^3/s].
    """
    return (map_flow_std(duty, a, b, c, lohm_drive(p_from, p_to, k, ft))
            - map_flow_std(duty, a, b, c, lohm_drive(p_to, p_from, k, ft)))


def flow_for_duty_lpm(fmap: FlowMap, duty_pct: Any, p_up_psia: Any, p_down_psia: Any, *,
                      lee_k: float = K_AIR, f_t: float = 1.0) -> np.ndarray:
    """Standard flow [SLPM] the map predicts at ``duty_pct`` [%] between two pressures.

    Parameters
    ----------
    fmap : FlowMap
        The valve's map.
    duty_pct : array_like
        Duty [%].
    p_up_psia, p_down_psia : array_like
        Absolute pressures up- and downstream [psia].
    lee_k, f_t : float
        Lee gas constant [-] and temperature factor [-].

    Returns
    -------
    ndarray
        Standard flow [SLPM], the broadcast shape of the inputs.
    """
    drive = np.vectorize(lohm_drive)(p_up_psia, p_down_psia, lee_k, f_t)
    return drive / fmap.lohm(duty_pct)
