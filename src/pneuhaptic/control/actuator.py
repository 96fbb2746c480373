"""The actuator layer: the one place between every controller and the valves.

Whatever produced the command vector (a compiled controller, a Python prototype, an
open-loop schedule, the exported C code, a hardware loop), :func:`actuate` turns it into
the valve drive, once per control sample, in this order:

1. **Overpressure first**, on any finite pressure reading, whatever the command: vent
   (inlet shut, outlets fully open) when :func:`predicted_pressure` reaches the hard
   limit, until it is ``release_margin`` below it; an over-range reading (``+inf`` or at
   the sensor's full scale) is overpressure (``ST_PRESSURE_LIMIT``). Its terms are this
   layer's parameters (identified values, ``docs/safety.md``), never the twin's truths.
2. Without a usable pressure reading (NaN, older than ``max_age_s``) the inlet stays shut.
3. **NaN or missing commands vent** (``ST_NAN_COMMAND``); the loops pre-fill the duties
   with NaN, so a controller that writes nothing is missing.
4. **Watchdog**: a controller that sets ``ST_NO_COMMAND`` (no new command this sample; its
   duties are ignored) has its last valid command repeated for at most
   ``watchdog_timeout_s``, then the layer vents (``ST_WATCHDOG``).
5. **Hold falls back to vent**: a safe-state hold (``ST_SAFE``, all valves shut) vents once
   the pressure rose ``hold_rise_pa`` above its start, the reading is lost, or after
   ``hold_timeout_s`` (``ST_HOLD_FALLBACK``).
6. Safe-state vents follow ``safe_mode``: :data:`VENT_FULL` or :data:`VENT_RATE` (outlets
   open while the reading is above a ramp falling at ``vent_rate_pa_s``: 20 mm of bladder
   under a standing person is not dumped at once). Overpressure always vents fully.
7. The controller's duties are clipped to ``[duty_min, duty_max]``.

Vents/shuts of the layer and safe-state, overpressure or ``ST_IMMEDIATE`` commands set the
drive's ``override``: the coils switch at once (:func:`pneuhaptic.sim.valves.process_events`).

Parameters :data:`ACTUATOR` (``A``); state :data:`ACT_STATE` (``AS``, kept by the caller:
in the twin inside the PWM driver state); output the drive vector :data:`DRIVE` (``D``).

Examples
--------
>>> from pneuhaptic.control.signals import CMD, MEAS
>>> out = CMD.pack(duty_in=float("nan"), duty_out=0.2)
>>> drive, st = DRIVE.zeros(), ACT_STATE.zeros()
>>> actuate(0.0, MEAS.zeros(), out, default_actuator(), st, 0, drive)
>>> drive.tolist(), int(out[CMD.offset("status")])
([0.0, 1.0, 1.0], 1)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..jit import njit
from ..layout import Layout
from ..physics.lee import K_AIR, lee_coefficient, lee_flow_coef
from ..units import PA_PER_PSI, R_AIR_J_KG_K, STD_DENSITY_KG_M3
from .signals import (
    CMD,
    MEAS,
    ST_HOLD_FALLBACK,
    ST_IMMEDIATE,
    ST_NAN_COMMAND,
    ST_NO_COMMAND,
    ST_OVERPRESSURE,
    ST_PRESSURE_LIMIT,
    ST_SAFE,
    ST_WATCHDOG,
)

C: Any = CMD.enum
M: Any = MEAS.enum

VENT_FULL = 0.0
"""``safe_mode``: safe-state vents open the outlets fully."""
VENT_RATE = 1.0
"""``safe_mode``: safe-state vents ramp the pressure down at ``vent_rate_pa_s``."""

ACTUATOR = Layout("ACTUATOR", [
    ("duty_min", 1), ("duty_max", 1),  # duty range [0-1]
    ("p_hard_pa", 1),  # hard limit on the (true) gauge pressure [Pa]
    ("release_margin_pa", 1),  # the limit's vent ends this far below the limit [Pa]
    ("t_latency_s", 1),  # reading -> outflow [s]
    ("n_poly", 1),  # polytropic exponent [-]
    ("v_min_m3", 1),  # smallest gas volume [m^3]
    ("area_max_m2", 1),  # largest contact area dV/dz [m^2]
    ("t_inlet_latency_s", 1),  # reading -> inlet shut [s]
    ("supply_psia", 1),  # supply behind the inlet [psia]
    ("lee_in", 1),  # inlet 2 K f_T / L fully open [SLPM/psi]
    ("t_gas_k", 1),  # temperature of the inflow [K]
    ("p_atm_pa", 1),  # atmosphere [Pa]
    ("p_range_pa", 1),  # pressure sensor full scale (gauge) [Pa]; at or above: over range
    ("zdot_alpha", 1),  # compression-rate filter factor per sample [-]
    ("max_age_s", 1),  # a pressure reading older than this is not used [s]
    ("watchdog_timeout_s", 1),  # ST_NO_COMMAND tolerated this long [s]
    ("hold_timeout_s", 1),  # a safe-state hold vents after [s]
    ("hold_rise_pa", 1),  # ... or once the pressure rose this much [Pa]
    ("safe_mode", 1),  # VENT_FULL or VENT_RATE
    ("vent_rate_pa_s", 1),  # pressure ramp of VENT_RATE [Pa/s]
])
"""Actuator parameters (units in the comments; :func:`default_actuator` documents them)."""
A: Any = ACTUATOR.enum

ACT_STATE = Layout("ACT_STATE", [
    ("started", 1),  # 0 before the first sample
    ("t_prev_s", 1), ("z_prev_m", 1),  # previous sample [s], compression [m]
    ("zdot_m_s", 1),  # filtered compression rate [m/s]
    ("t_inlet_s", 1),  # last time the inlet was driven [s]
    ("limit", 1),  # 1 while the pressure limit vents
    ("t_valid_s", 1),  # time of the last valid command [s]
    ("last_in", 1), ("last_out", 1),  # last valid duties [0-1]
    ("holding", 1), ("t_hold_s", 1), ("p_hold_pa", 1), ("hold_vent", 1),  # hold episode
    ("venting", 1), ("vent_target_pa", 1),  # rate-limited vent episode
])
"""Actuator state (zeros at the start of a run)."""
AS: Any = ACT_STATE.enum

DRIVE = Layout("DRIVE", [("duty_in", 1), ("duty_out", 1), ("override", 1)])
"""The valve drive: inlet and outlet duty [0-1], and 1 when the PWM driver must follow now."""
D: Any = DRIVE.enum

_KG_S_PER_SLPM = 1e-3 / 60.0 * STD_DENSITY_KG_M3  # kg/s per SLPM


def default_actuator(duty_min: float = 0.0, duty_max: float = 1.0, *,
                     hard_limit_psig: float = 12.0, release_margin_psi: float = 0.5,
                     t_latency_s: float = 0.0095, n_poly: float = 1.4,
                     v_min_m3: float = 25e-6, area_max_m2: float = 2.9e-3,
                     t_inlet_latency_s: float = 0.003, supply_psig: float = 10.0,
                     inlet_lohm: float = 445.0, t_gas_k: float = 294.3,
                     p_atm_psia: float = 14.696, sensor_range_psig: float = 50.0,
                     zdot_cutoff_hz: float = 30.0, sample_rate_hz: float = 1000.0,
                     max_age_s: float = 0.01, watchdog_timeout_s: float = 0.01,
                     hold_timeout_s: float = 2.0, hold_rise_psi: float = 0.5,
                     safe_mode: str = "vent", vent_rate_psi_s: float = 10.0) -> np.ndarray:
    """The actuator parameter array.

    Parameters
    ----------
    duty_min, duty_max : float
        Range of the duties [0-1], ``0 <= duty_min < duty_max <= 1``.
    hard_limit_psig : float
        Hard limit on the bladder's gauge pressure [psi].
    release_margin_psi : float
        The limit's vent ends this far below the limit [psi].
    t_latency_s : float
        Reading to outflow [s]: one control period (1 ms), the outlets' pull-in delay
        (the identified dead band of eq. 6, 12.6 % of 25 ms = 3.2 ms) and armature travel
        (5.3 ms).
    n_poly, v_min_m3 : float
        Polytropic exponent [-] (1.4: adiabatic, the fastest rise); smallest gas volume
        [m^3] (identified volume at 20 mm, 27 mL, less 2 mL).
    area_max_m2 : float
        Largest contact area dV/dz [m^2] (eq. 4's dF/dP over 0-20 mm: 2,850 mm^2, plus 2 %).
    t_inlet_latency_s : float
        Reading to inlet shut [s]: a control period, the coil's decay to drop-out and the
        armature's closing (1 + 1 + 1 ms).
    supply_psig, inlet_lohm : float
        Supply behind the inlet [psi gauge] (the regulator's setting) and the inlet's
        resistance fully open [Lohm] (eq. 7 at 100 % duty: 445 Lohm).
    t_gas_k, p_atm_psia : float
        Inflow temperature [K] and atmosphere [psia].
    sensor_range_psig : float
        Pressure sensor full scale [psi gauge]: a reading at or above it is over range.
    zdot_cutoff_hz, sample_rate_hz : float
        Cut-off of the compression-rate filter [Hz] and the control rate [Hz].
    max_age_s, watchdog_timeout_s : float
        Pressure readings older than this are not used [s]; how long ``ST_NO_COMMAND``
        repeats the last command before venting [s].
    hold_timeout_s, hold_rise_psi : float
        A safe-state hold vents after this long [s] or once the pressure rose this much
        above its value at the start [psi].
    safe_mode, vent_rate_psi_s : {"vent", "rate"}, float
        Full vent, or a vent that ramps the pressure down at ``vent_rate_psi_s`` [psi/s].

    Returns
    -------
    ndarray, shape (ACTUATOR.size,)
    """
    if not 0.0 <= duty_min < duty_max <= 1.0:
        raise ValueError(f"actuator duty range [{duty_min!r}, {duty_max!r}]: expected "
                         "0 <= duty_min < duty_max <= 1")
    if safe_mode not in ("vent", "rate"):
        raise ValueError(f"actuator safe_mode={safe_mode!r}: expected 'vent' or 'rate'")
    for name, v in (("hard_limit_psig", hard_limit_psig), ("t_latency_s", t_latency_s),
                    ("v_min_m3", v_min_m3), ("sensor_range_psig", sensor_range_psig),
                    ("watchdog_timeout_s", watchdog_timeout_s),
                    ("hold_timeout_s", hold_timeout_s), ("vent_rate_psi_s", vent_rate_psi_s)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"actuator {name}={v!r}: expected a finite number > 0")
    return ACTUATOR.pack(
        duty_min=duty_min, duty_max=duty_max, p_hard_pa=hard_limit_psig * PA_PER_PSI,
        release_margin_pa=release_margin_psi * PA_PER_PSI, t_latency_s=t_latency_s,
        n_poly=n_poly, v_min_m3=v_min_m3, area_max_m2=area_max_m2,
        t_inlet_latency_s=t_inlet_latency_s, supply_psia=p_atm_psia + supply_psig,
        lee_in=lee_coefficient(inlet_lohm, K_AIR, 1.0), t_gas_k=t_gas_k,
        p_atm_pa=p_atm_psia * PA_PER_PSI, p_range_pa=sensor_range_psig * PA_PER_PSI,
        zdot_alpha=1.0 - math.exp(-2.0 * math.pi * zdot_cutoff_hz / sample_rate_hz),
        max_age_s=max_age_s, watchdog_timeout_s=watchdog_timeout_s,
        hold_timeout_s=hold_timeout_s, hold_rise_pa=hold_rise_psi * PA_PER_PSI,
        safe_mode=VENT_RATE if safe_mode == "rate" else VENT_FULL,
        vent_rate_pa_s=vent_rate_psi_s * PA_PER_PSI)


@njit(cache=True, inline="always")
def predicted_pressure(pg, zdot, inlet_open, aprm) -> float:
    """The gauge pressure [Pa] the bladder may reach before a vent takes effect.

    ``pg + n P A_max zdot+ / V_min * t_latency + n R T mdot_in / V_min * t_inlet_latency``
    with the inlet's Lee flow from the supply at ``pg`` while it may be open.

    Parameters
    ----------
    pg : float
        Gauge pressure reading [Pa].
    zdot : float
        Compression rate [m/s] (only compression counts).
    inlet_open : bool
        Whether the inlet may still be open.
    aprm : ndarray, shape (ACTUATOR.size,)
    """
    p = max(pg + aprm[A.P_ATM_PA], 0.0)
    gain = aprm[A.N_POLY] / aprm[A.V_MIN_M3]
    rise = gain * p * aprm[A.AREA_MAX_M2] * max(zdot, 0.0) * aprm[A.T_LATENCY_S]
    if inlet_open:
        q = lee_flow_coef(aprm[A.SUPPLY_PSIA], p / PA_PER_PSI, aprm[A.LEE_IN])
        if q > 0.0:
            rise += (gain * R_AIR_J_KG_K * aprm[A.T_GAS_K] * q * _KG_S_PER_SLPM
                     * aprm[A.T_INLET_LATENCY_S])
    return pg + rise


@njit(cache=True, inline="always")
def _vent(t, pg, have_p, aprm, st, sb, dt):
    """Outlet duty of a safe-state vent (full, or following the pressure ramp)."""
    if aprm[A.SAFE_MODE] != VENT_RATE or not have_p:
        return 1.0
    if st[sb + AS.VENTING] == 0.0:
        st[sb + AS.VENTING] = 1.0
        st[sb + AS.VENT_TARGET_PA] = pg
    st[sb + AS.VENT_TARGET_PA] -= aprm[A.VENT_RATE_PA_S] * dt
    return 1.0 if pg > st[sb + AS.VENT_TARGET_PA] else 0.0


@njit(cache=True, inline="always")
def actuate(t, meas, out, aprm, st, sb, drive):
    """Limit and sanitise the command ``out`` in place and write the valve drive.

    Parameters
    ----------
    t : float
        Sample time [s].
    meas : ndarray, shape (MEAS.size,)
        The readings the controller got (gauge pressure [Pa], compression [m], age [s]).
    out : ndarray, shape (CMD.size,)
        The controller's command (duties NaN = missing); duties and status are rewritten.
    aprm : ndarray, shape (ACTUATOR.size,)
        Actuator parameters (:func:`default_actuator`).
    st : ndarray
        Holds the actuator state (layout :data:`ACT_STATE`) at offset ``sb`` (updated).
    sb : int
        Offset of the state in ``st``.
    drive : ndarray, shape (DRIVE.size,)
        Receives the inlet and outlet duty [0-1] and the override flag.
    """
    status = int(out[C.STATUS]) if out[C.STATUS] == out[C.STATUS] else 0
    d_in = out[C.DUTY_IN]
    d_out = out[C.DUTY_OUT]
    z = meas[M.Z_M]
    dt = t - st[sb + AS.T_PREV_S]
    if st[sb + AS.STARTED] == 0.0:
        st[sb + AS.STARTED] = 1.0
        st[sb + AS.Z_PREV_M] = z
        st[sb + AS.T_VALID_S] = t
        st[sb + AS.T_INLET_S] = -1.0
        dt = 0.0
    if dt > 0.0 and z == z and st[sb + AS.Z_PREV_M] == st[sb + AS.Z_PREV_M]:
        raw = (z - st[sb + AS.Z_PREV_M]) / dt
        st[sb + AS.ZDOT_M_S] += aprm[A.ZDOT_ALPHA] * (raw - st[sb + AS.ZDOT_M_S])
    st[sb + AS.Z_PREV_M] = z if z == z else st[sb + AS.Z_PREV_M]
    st[sb + AS.T_PREV_S] = t
    pg = meas[M.PRESSURE_PA]
    fresh = meas[M.AGE_S] <= aprm[A.MAX_AGE_S]
    have_p = fresh and math.isfinite(pg)
    override = (status & (ST_SAFE | ST_OVERPRESSURE | ST_IMMEDIATE)) != 0
    vent = -1.0  # outlet duty of a vent by this layer (-1: none)
    # 1. overpressure first, on any finite reading; over range is overpressure
    # the inlet may be open for the rest of a latched PWM period (25 ms) plus its latency
    inlet_open = t - st[sb + AS.T_INLET_S] <= aprm[A.T_INLET_LATENCY_S] + 0.03
    over_range = pg == math.inf or (pg == pg and pg >= aprm[A.P_RANGE_PA])
    limit = aprm[A.P_HARD_PA]
    limit -= aprm[A.RELEASE_MARGIN_PA] * st[sb + AS.LIMIT]
    if math.isfinite(pg) or over_range:
        pred = predicted_pressure(pg, st[sb + AS.ZDOT_M_S], inlet_open, aprm)
        st[sb + AS.LIMIT] = 1.0 if (over_range or pred >= limit) else 0.0
    if st[sb + AS.LIMIT] == 1.0:
        status |= ST_PRESSURE_LIMIT
        vent = 1.0
    # 4. the watchdog (a controller's "no command" may leave the duties unwritten);
    # 3. NaN or missing commands vent
    if (status & ST_NO_COMMAND) != 0:
        if t - st[sb + AS.T_VALID_S] > aprm[A.WATCHDOG_TIMEOUT_S] + 1e-9:
            status |= ST_WATCHDOG
            if vent < 0.0:
                vent = _vent(t, pg, have_p, aprm, st, sb, dt)
        else:
            d_in = st[sb + AS.LAST_IN]
            d_out = st[sb + AS.LAST_OUT]
    elif not (d_in == d_in and d_out == d_out):
        status |= ST_NAN_COMMAND
        if vent < 0.0:
            vent = _vent(t, pg, have_p, aprm, st, sb, dt)
    else:
        st[sb + AS.T_VALID_S] = t
        st[sb + AS.LAST_IN] = d_in
        st[sb + AS.LAST_OUT] = d_out
    # 5. a safe-state hold falls back to vent
    hold = (status & ST_SAFE) != 0 and not d_out > 0.0 and vent < 0.0
    if hold:
        if st[sb + AS.HOLDING] == 0.0:
            st[sb + AS.HOLDING] = 1.0
            st[sb + AS.T_HOLD_S] = t
            st[sb + AS.P_HOLD_PA] = pg if have_p else math.nan
            st[sb + AS.HOLD_VENT] = 0.0
        p0 = st[sb + AS.P_HOLD_PA]
        if (t - st[sb + AS.T_HOLD_S] >= aprm[A.HOLD_TIMEOUT_S] or not have_p or not p0 == p0
                or pg > p0 + aprm[A.HOLD_RISE_PA]):
            st[sb + AS.HOLD_VENT] = 1.0
        if st[sb + AS.HOLD_VENT] == 1.0:
            status |= ST_HOLD_FALLBACK
            vent = _vent(t, pg, have_p, aprm, st, sb, dt)
    else:
        st[sb + AS.HOLDING] = 0.0
    # 6. a controller's own safe-state vent follows the safe mode
    if vent < 0.0 and (status & ST_SAFE) != 0 and d_out > 0.0 and aprm[A.SAFE_MODE] == VENT_RATE:
        vent = _vent(t, pg, have_p, aprm, st, sb, dt)
    if vent >= 0.0:
        d_in = 0.0
        d_out = vent
        override = True
    else:
        if (status & ST_SAFE) == 0:
            st[sb + AS.VENTING] = 0.0  # 7. clip the controller's duties
        d_in = min(max(d_in, aprm[A.DUTY_MIN]), aprm[A.DUTY_MAX])
        d_out = min(max(d_out, aprm[A.DUTY_MIN]), aprm[A.DUTY_MAX])
    if not have_p:  # 2. no inflow without a usable pressure reading
        d_in = 0.0
    if d_in > 0.0:
        st[sb + AS.T_INLET_S] = t
    out[C.DUTY_IN] = d_in
    out[C.DUTY_OUT] = d_out
    out[C.STATUS] = float(status)
    drive[D.DUTY_IN] = d_in
    drive[D.DUTY_OUT] = d_out
    drive[D.OVERRIDE] = 1.0 if override else 0.0
