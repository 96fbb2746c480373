r"""Cross-check of the measured pressure against the mass balance of the commanded valves.

Once per PWM period the controller compares the pressure change it measured with the
change the gas law predicts from what it commanded (paper eq. 3 with its own identified
models, never the twin's):

    dP/dt = n / V(z) (P_std Q_std + P A(z) z')

* ``Q_std`` [standard m^3/s]: the flow of the duty latched at the period's start through
  the identified maps (eqs. 6-7 inverted: ``L = ((DC - c) / a)^(-1/b)``, ``Q = drive / L``
  with the Lee drive at the measured pressure, :mod:`.allocation`); the inlet from the
  supply the allocation assumes, the outlets to the exhaust (reverse flow below it);
* ``V(z)`` = ``v_max`` (the identified uncompressed volume) minus the volume the force
  model's contact area ``A(z) = dF/dP`` sweeps, clipped to the identified bounds; ``n``
  the identified exponent; ``z' dt`` the measured change of z.

The period's prediction is an interval rather than a number, from the model's
uncertainty measured on the twin (``tests/test_detection.py`` keeps it honest):

* valve flows between ``flow_lo`` (0.5) times the map's at ``duty - DUTY_MARGIN`` and
  ``flow_hi`` (2.0) times the map's at ``duty + DUTY_MARGIN`` (6 %): the paper's maps
  against the twin's valves are off by -36 % to +150 % per period (low near the dead
  band, high when the previous period ended with the valve open), a duty just above a
  map's dead band may not lift the valve at all, and the gas law's neglect of the
  temperature adds up to 20 %; each bound is taken at the measured pressure -/+
  ``P_MARGIN_PSI`` (0.05 psi, the side that widens it);
* plus ``spill`` (0.25) of the previous period's flow when that period ended with the
  valve still open (duty above ``SPILL_DUTY``): the valve closes after the period
  boundary;
* the compression term within ``comp_frac`` (30 %) of its value (area and volume of the
  identified eq. 4 against the twin's);
* near the hard limit (within ``OVERRIDE_MARGIN_PSI``, or predicted to reach it within
  ``OVERRIDE_LATENCY_S``) the actuator layer may vent mid-period: the lower bound then
  includes full venting;
* ``eps_pa``: 0.1 psi per window for the sensor (0.01 psi noise and 0.006 psi
  quantisation: the difference of two readings has 0.014 psi std; 0.1 psi is 7 sigma).

Measured change and bounds are summed over a leaky window of ``window_periods`` periods
(factor ``lambda = 1 - 1 / W``, W = 8: 200 ms at 40 Hz). A measured sum outside the
window's interval by more than ``eps_pa`` for ``persist_periods`` (2) periods in a row is
a mass-balance fault (:data:`.signals.ST_MASS_BALANCE`): the pressure sensor (stuck, drifting) or
the pneumatics (a valve stuck open or shut, supply loss, a leak) disagree with the
commands. The fault clears after as many agreeing periods.

PWM periods are taken to start at ``t = 0, T, 2T, ...`` of the controller's clock, with
the duty the controller wrote at the first sample of a period latched for the whole
period (the twin's driver): the controller's ``pwm_hz`` must be the valves' (a 40 Hz
controller on 25 Hz valves trips), and a hardware backend must align its PWM with the
controller's clock.

Wall heat transfer: with the identified heat-transfer time ``tau``
(:attr:`.ControllerModels.heat_transfer_time_s`) the walls add ``P (T_amb / T - 1) dt /
tau`` per sample, ``T`` the gas temperature estimated from the measured pressure, the heat
exchange and the inflow's mixing (state ``theta = T / T_amb``; derivation in
:mod:`.gas_temperature`); the period's interval gets the sum times ``[heat_lo, heat_hi]``
(0.5, 1.5). ``tau = inf`` leaves the check as without heat transfer (the term is skipped).

Parameter layout :data:`MB_PARAMS` (packed by :func:`pack_mass_balance`), state
:data:`MB_STATE`; both are embedded in the force controller's arrays.

Long module: the check's layouts, packing and its three kernels (begin, latch, accumulate)
share the state's meaning and are one unit; the wall heat term's derivation and kernel are
in :mod:`.gas_temperature`.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit
from ..layout import Layout
from ..units import PA_PER_PSI, STD_PRESSURE_PA
from .allocation import A as AL
from .allocation import signed_map_flow
from .gas_temperature import thermal_step

DUTY_MARGIN = 0.06
"""Uncertainty of the duty at which a map's flow starts [0-1]: 6 % = 1.5 ms of a 25 ms
period of pull-in delay (the twin's inlet does not lift at 19 % where eq. 7 says 16 %)."""
SPILL_DUTY = 0.85
"""Latched duty [0-1] above which a valve is taken to be still open at the period's end."""
P_MARGIN_PSI = 0.05
"""Pressure uncertainty [psi] (5 sigma of the sensor noise) at which the flow bounds are
taken: near a zero drop the Lee law's square root makes a small pressure error a large flow
error (a vent at a quantised 0 psig reading)."""
OVERRIDE_MARGIN_PSI = 2.0
"""Below the hard limit by this much [psi] the actuator layer may vent mid-period."""
OVERRIDE_LATENCY_S = 0.04
"""Horizon [s] of the actuator layer's predictive vent (``P + dP/dt_max t_latency`` at the
limit, with the inlet taken fully open for the rest of a latched period): a period whose
``P + dP/dt_max OVERRIDE_LATENCY_S`` passes the limit minus its 0.5 psi margin may vent."""

MB_PARAMS = Layout("MB_PARAMS", [
    ("pwm_period_s", 1),     # PWM period T [s]; 0 disables the check
    ("lam", 1),              # window factor 1 - 1/W [-]
    ("flow_lo", 1),          # valve flow bounds [-] of the map's flow
    ("flow_hi", 1),
    ("spill", 1),            # fraction of the previous period's flow after it [-]
    ("comp_frac", 1),        # compression-term uncertainty [-]
    ("eps_pa", 1),           # sensor allowance per window [Pa]
    ("persist_periods", 1),  # persistence [periods]
    ("p_override_pa", 1),    # gauge pressure above which full venting is allowed [Pa]
    ("p_hard_pa", 1),        # the hard limit [Pa gauge]
    ("inv_heat_time_1_s", 1),  # 1 / heat-transfer time [1/s]; 0 = no thermal term
    ("heat_lo", 1),          # thermal-term bounds [-] of its estimate
    ("heat_hi", 1)])
B = MB_PARAMS.enum  # the check's parameters (units in the declaration's comments)

MB_STATE = Layout("MB_STATE", [
    ("period", 1),        # index of the current PWM period (-1: restart)
    ("z_last_m", 1),      # compression at the last sample [m]
    ("p_start_pa", 1),    # measured gauge pressure at the period's start [Pa]
    ("duty_in", 1), ("duty_out", 1),  # duties latched at the period's start [0-1]
    ("sum_in_lo", 1), ("sum_in_hi", 1), ("sum_out_lo", 1), ("sum_out_hi", 1),  # [Pa]
    ("sum_vent", 1), ("sum_comp", 1),  # this period's full-vent and compression terms [Pa]
    ("sum_th", 1),        # this period's thermal term (wall heat exchange) [Pa]
    ("prev_in", 1), ("prev_out", 1),  # previous period's valve terms (upper) [Pa]
    ("prev_duty_in", 1), ("prev_duty_out", 1),
    ("near_limit", 1),    # 1 if the period came near the hard limit
    ("r_pa", 1), ("lo_pa", 1), ("hi_pa", 1),  # window sums [Pa]
    ("n_bad", 1), ("n_good", 1), ("flag", 1), ("excess_pa", 1),
    ("theta", 1),         # estimated gas temperature / ambient [-]
    ("pa_last", 1)])      # measured absolute pressure at the last sample [Pa] (0: none)
"""State of the mass-balance check: the period being accumulated, the window sums,
the persistence counters, the flag and the last excess over the interval [Pa]."""
S = MB_STATE.enum


def pack_mass_balance(pwm_hz: float, hard_limit_psig: float, *, window_periods: float = 8.0,
                      flow_lo: float = 0.5, flow_hi: float = 2.0, spill: float = 0.25,
                      comp_frac: float = 0.3, eps_psi: float = 0.1,
                      persist_periods: float = 2.0,
                      heat_transfer_time_s: float = float("inf"), heat_lo: float = 0.5,
                      heat_hi: float = 1.5) -> np.ndarray:
    """Parameter array of the check (layout :data:`MB_PARAMS`).

    Parameters
    ----------
    pwm_hz, hard_limit_psig : float
        PWM frequency of the valves [Hz] (0 disables the check); the hard limit [psig].
    window_periods : float
        Window W [periods], >= 1.
    flow_lo, flow_hi, spill, comp_frac : float
        Valve-flow bounds as fractions of the map's flow, the fraction of the previous
        period's flow allowed after its end, and the compression term's uncertainty [-].
    eps_psi, persist_periods : float
        Sensor allowance per window [psi]; periods a disagreement (or agreement, to clear)
        must persist [periods].
    heat_transfer_time_s : float
        Identified heat-transfer time of the gas to the walls [s] (> 0; inf: no thermal
        term, the check as without heat transfer).
    heat_lo, heat_hi : float
        Bounds of the thermal term as fractions of its estimate [-].

    Returns
    -------
    ndarray, shape (MB_PARAMS.size,)
    """
    return MB_PARAMS.pack(
        pwm_period_s=1.0 / pwm_hz if pwm_hz > 0 else 0.0, lam=1.0 - 1.0 / window_periods,
        flow_lo=flow_lo, flow_hi=flow_hi, spill=spill, comp_frac=comp_frac,
        eps_pa=eps_psi * PA_PER_PSI, persist_periods=persist_periods,
        p_override_pa=(hard_limit_psig - OVERRIDE_MARGIN_PSI) * PA_PER_PSI,
        p_hard_pa=hard_limit_psig * PA_PER_PSI,
        inv_heat_time_1_s=1.0 / heat_transfer_time_s, heat_lo=heat_lo, heat_hi=heat_hi)


@njit(cache=True, inline="always")
def restart_mass_balance(state: np.ndarray, base: int) -> None:
    """Mark the check for a restart at the next valid sample (e.g. by the host).

    Parameters
    ----------
    state, base : ndarray, int
        Array holding :data:`MB_STATE` at offset ``base`` (updated).
    """
    state[base + S.PERIOD] = -1.0


@njit(cache=True, inline="always")
def _valve_rates(pa, duty_in, duty_out, alloc, abase):
    """Inlet and outlet flows [standard m^3/s], low and high (duty -/+ DUTY_MARGIN, pressure
    -/+ P_MARGIN_PSI), and the full vent's."""
    k = alloc[abase + AL.LEE_K]
    ft = alloc[abase + AL.F_T]
    p = pa / PA_PER_PSI
    p_sup = alloc[abase + AL.P_SUPPLY_PA] / PA_PER_PSI
    p_exh = alloc[abase + AL.P_EXHAUST_PA] / PA_PER_PSI
    ia, ib, ic = alloc[abase + AL.IN_A], alloc[abase + AL.IN_B], alloc[abase + AL.IN_C]
    oa, ob, oc = alloc[abase + AL.OUT_A], alloc[abase + AL.OUT_B], alloc[abase + AL.OUT_C]
    p_up = p + P_MARGIN_PSI  # the bladder's pressure, high and low
    p_dn = p - P_MARGIN_PSI
    in_lo = in_hi = out_lo = out_hi = 0.0
    if duty_in > 0.0:
        in_lo = signed_map_flow(duty_in - DUTY_MARGIN, ia, ib, ic, p_sup, p_up, k, ft)
        in_hi = signed_map_flow(min(duty_in + DUTY_MARGIN, 1.0), ia, ib, ic, p_sup, p_dn, k, ft)
    if duty_out > 0.0:
        out_lo = signed_map_flow(duty_out - DUTY_MARGIN, oa, ob, oc, p_dn, p_exh, k, ft)
        out_hi = signed_map_flow(min(duty_out + DUTY_MARGIN, 1.0), oa, ob, oc, p_up, p_exh, k,
                                 ft)
    vent = signed_map_flow(1.0, oa, ob, oc, p_up, p_exh, k, ft)
    full_in = signed_map_flow(1.0, ia, ib, ic, p_sup, p_dn, k, ft) if duty_in > 0.0 else 0.0
    return in_lo, in_hi, out_lo, out_hi, vent, full_in


@njit(cache=True, inline="always")
def _close_period(prm, base, st, sb, pg):
    """Add the finished period to the window and return the excess over the interval [Pa]."""
    comp = st[sb + S.SUM_COMP]
    lo_f = prm[base + B.FLOW_LO]
    hi_f = prm[base + B.FLOW_HI]
    unc = prm[base + B.COMP_FRAC] * abs(comp)
    # valve terms are signed (reverse flow below the exhaust or above the supply)
    a_in = lo_f * st[sb + S.SUM_IN_LO]
    b_in = hi_f * st[sb + S.SUM_IN_HI]
    a_out = lo_f * st[sb + S.SUM_OUT_LO]
    b_out = hi_f * st[sb + S.SUM_OUT_HI]
    lo = comp - unc + min(a_in, b_in) - max(a_out, b_out)
    hi = comp + unc + max(a_in, b_in) - min(a_out, b_out)
    s_in = st[sb + S.SUM_IN_HI]
    s_out = st[sb + S.SUM_OUT_HI]
    spill = prm[base + B.SPILL]
    if st[sb + S.PREV_DUTY_IN] > SPILL_DUTY:
        hi += spill * abs(st[sb + S.PREV_IN])
    if st[sb + S.PREV_DUTY_OUT] > SPILL_DUTY:
        lo -= spill * abs(st[sb + S.PREV_OUT])
    if st[sb + S.NEAR_LIMIT] == 1.0:
        lo -= hi_f * abs(st[sb + S.SUM_VENT])
    if prm[base + B.INV_HEAT_TIME_1_S] > 0.0:  # the walls' heat exchange
        th_a = prm[base + B.HEAT_LO] * st[sb + S.SUM_TH]
        th_b = prm[base + B.HEAT_HI] * st[sb + S.SUM_TH]
        lo += min(th_a, th_b)
        hi += max(th_a, th_b)
    lam = prm[base + B.LAM]
    st[sb + S.R_PA] = lam * st[sb + S.R_PA] + (pg - st[sb + S.P_START_PA])
    st[sb + S.LO_PA] = lam * st[sb + S.LO_PA] + lo
    st[sb + S.HI_PA] = lam * st[sb + S.HI_PA] + hi
    r = st[sb + S.R_PA]
    excess = max(r - st[sb + S.HI_PA], st[sb + S.LO_PA] - r) - prm[base + B.EPS_PA]
    st[sb + S.PREV_IN] = s_in
    st[sb + S.PREV_OUT] = s_out
    st[sb + S.PREV_DUTY_IN] = st[sb + S.DUTY_IN]
    st[sb + S.PREV_DUTY_OUT] = st[sb + S.DUTY_OUT]
    return excess


@njit(cache=True, inline="always")
def _open_period(st, sb, period, pg):
    st[sb + S.PERIOD] = period
    st[sb + S.P_START_PA] = pg
    for i in range(S.SUM_IN_LO, S.SUM_TH + 1):  # the period's sums
        st[sb + i] = 0.0
    st[sb + S.NEAR_LIMIT] = 0.0


@njit(cache=True, inline="always")
def mass_balance_begin(t: float, pg: float, z: float, prm: np.ndarray, base: int, st: np.ndarray,
                       sb: int) -> bool:
    """At the first sample of a PWM period: close the last one and update the flag.

    Call once per valid sample before the command is computed; then call
    :func:`mass_balance_latch` with the command and :func:`mass_balance_accumulate`.

    Parameters
    ----------
    t : float
        Sample time [s].
    pg : float
        Measured gauge pressure [Pa].
    z : float
        Measured compression [m].
    prm, base : ndarray, int
        Array holding :data:`MB_PARAMS` at offset ``base``.
    st, sb : ndarray, int
        Array holding :data:`MB_STATE` at offset ``sb`` (updated).

    Returns
    -------
    bool
        Whether this sample starts a new PWM period.
    """
    period_s = prm[base + B.PWM_PERIOD_S]
    if period_s <= 0.0:
        return False
    period = float(np.floor(t / period_s + 1e-6))
    if period == st[sb + S.PERIOD]:
        return False
    if st[sb + S.PERIOD] >= 0.0 and period == st[sb + S.PERIOD] + 1.0:
        excess = _close_period(prm, base, st, sb, pg)
        st[sb + S.EXCESS_PA] = excess
        n_persist = prm[base + B.PERSIST_PERIODS]
        if excess > 0.0:
            st[sb + S.N_BAD] += 1.0
            st[sb + S.N_GOOD] = 0.0
        else:
            st[sb + S.N_GOOD] += 1.0
            st[sb + S.N_BAD] = 0.0
        if st[sb + S.N_BAD] >= n_persist:
            st[sb + S.FLAG] = 1.0
        elif st[sb + S.N_GOOD] >= n_persist:
            st[sb + S.FLAG] = 0.0
    else:  # first period, or periods were skipped (invalid readings): restart the window
        for i in (S.R_PA, S.LO_PA, S.HI_PA, S.PREV_IN, S.PREV_OUT):
            st[sb + i] = 0.0
        st[sb + S.PREV_DUTY_IN] = 1.0   # unknown: allow a spill
        st[sb + S.PREV_DUTY_OUT] = 1.0
        st[sb + S.Z_LAST_M] = z
        st[sb + S.THETA] = 1.0  # unknown: the gas at ambient
        st[sb + S.PA_LAST] = 0.0
    _open_period(st, sb, period, pg)
    return True


@njit(cache=True, inline="always")
def mass_balance_latch(duty_in: float, duty_out: float, st: np.ndarray, sb: int) -> None:
    """Record the duties the PWM driver latches for the period that just began.

    Parameters
    ----------
    duty_in, duty_out : float
        The command written at the period's first sample [0-1].
    st, sb : ndarray, int
        Array holding :data:`MB_STATE` at offset ``sb`` (updated).
    """
    st[sb + S.DUTY_IN] = min(max(duty_in, 0.0), 1.0) if duty_in == duty_in else 0.0
    st[sb + S.DUTY_OUT] = min(max(duty_out, 0.0), 1.0) if duty_out == duty_out else 0.0


@njit(cache=True, inline="always")
def mass_balance_accumulate(pg: float, p_atm: float, z: float, n: float,
                            v_min: float, v_max: float, c_zp: float, c_z2p: float, dt: float,
                            prm: np.ndarray, base: int, alloc: np.ndarray, abase: int,
                            st: np.ndarray, sb: int) -> None:
    """Add one sample's predicted pressure change [Pa] to the period being accumulated.

    Parameters
    ----------
    pg, p_atm : float
        Measured gauge pressure and the atmosphere [Pa].
    z : float
        Measured compression [m] (its change since the last sample is the compression).
    n, v_min, v_max : float
        Polytropic exponent [-]; identified volume bounds [m^3] (``v_max`` uncompressed).
    c_zp, c_z2p : float
        The force model's zP [N/(mm psi)] and z^2 P [N/(mm^2 psi)] coefficients: the
        contact area ``dF/dP``.
    dt : float
        Sample period [s].
    prm, base : ndarray, int
        Array holding :data:`MB_PARAMS` at offset ``base``.
    alloc, abase : ndarray, int
        Array holding the allocation parameters (:data:`.allocation.ALLOC`) at ``abase``.
    st, sb : ndarray, int
        Array holding :data:`MB_STATE` at offset ``sb`` (updated).
    """
    if prm[base + B.PWM_PERIOD_S] <= 0.0 or st[sb + S.PERIOD] < 0.0:
        return
    zdot = (z - st[sb + S.Z_LAST_M]) / dt
    st[sb + S.Z_LAST_M] = z
    pa = pg + p_atm
    z_mm = z * 1e3
    zc = z_mm if z_mm > 0.0 else 0.0
    area = (c_zp * zc + c_z2p * zc * zc) / PA_PER_PSI
    swept = (c_zp * zc * zc / 2.0 + c_z2p * zc * zc * zc / 3.0) * 1e-3 / PA_PER_PSI
    v = min(max(v_max - swept, v_min), v_max)
    in_lo, in_hi, out_lo, out_hi, vent, full_in = _valve_rates(
        pa, st[sb + S.DUTY_IN], st[sb + S.DUTY_OUT], alloc, abase)
    gain = n / v * dt  # dP = n / V (P_std Q_std + P A z') dt
    k = gain * STD_PRESSURE_PA
    st[sb + S.SUM_IN_LO] += k * in_lo
    st[sb + S.SUM_IN_HI] += k * in_hi
    st[sb + S.SUM_OUT_LO] += k * out_lo
    st[sb + S.SUM_OUT_HI] += k * out_hi
    st[sb + S.SUM_VENT] += k * vent
    st[sb + S.SUM_COMP] += gain * pa * area * zdot
    rate_max = (gain * pa * area * max(zdot, 0.0) + k * max(full_in, 0.0)) / dt  # [Pa/s]
    inv_tau = prm[base + B.INV_HEAT_TIME_1_S]
    if inv_tau > 0.0:
        pa_last = st[sb + S.PA_LAST]
        dp_th, st[sb + S.THETA] = thermal_step(pa, pa_last if pa_last > 0.0 else pa,
                                               st[sb + S.THETA], v, n, 0.5 * (in_lo + in_hi),
                                               dt, inv_tau)
        st[sb + S.SUM_TH] += dp_th
        st[sb + S.PA_LAST] = pa
    if (pg > prm[base + B.P_OVERRIDE_PA] or pg + rate_max * OVERRIDE_LATENCY_S
            > prm[base + B.P_HARD_PA] - 0.5 * PA_PER_PSI):
        st[sb + S.NEAR_LIMIT] = 1.0
