r"""The force-tracking step kernel (Fig. 10 chain, paper eqs. 9-13 or PD) and its layouts.

Signal chain, once per sample, composed in the one compiled step kernel
:func:`force_tracking_step` from small inline kernels:

1. reading validity, frozen readings, mass balance (:mod:`.safeguards`, :mod:`.detection`);
2. measured z -> lookup table -> F_des (:mod:`.curve_table`), rate limited
   (:func:`.filters.rate_limit`), and dF_des/dt = (dF_des/dz) * z-dot with z-dot from a
   first-order filtered difference of z (20 Hz), so the derivative of the desired force
   does not differentiate force noise;
3. measured force -> first-order low-pass filter at 40 Hz -> e = F - F_des (eq. 9)
   (:mod:`.filters`);
4. plausibility of the force against the force model at the measured pressure
   (:mod:`.force_model`, :mod:`.safeguards`);
5. dead zone: for ``|e|`` below ``deadzone_n`` (0.5 N: three standard deviations of the
   load-cell noise, 0.5 N at 1 kHz, through the 40 Hz filter) the valves stay shut;
6. law -> desired flow Q_des [m^3/s at bladder conditions]: the sliding-mode law
   (:mod:`.smc_law`, which derives the sound gain bound and documents the paper's eq. 12
   typo; the sound form clips rho + beta0 at the valve capacity and flags it,
   :data:`.signals.ST_RHO_CLIPPED`), PD (:mod:`.pd`) or the force-to-pressure cascade
   (:mod:`.cascade`, with its own dead zone on the pressure);
7. Q_des -> duty through the identified maps (:mod:`.allocation`) -> PWM.

Safeguards (in the kernel, so they hold wherever it runs; status bits in the ``status``
channel, see :mod:`.signals`; detection times in :mod:`.detection`):

* NaN, inf or out-of-range readings (z outside -10..100 mm, F outside -200..5000 N, P above
  60 psi): safe state at once (2); otherwise, first and on any valid pressure, above
  ``hard_limit_psig`` (12 psi) the outlets open whatever the error (4); stale readings
  older than ``stale_timeout_s`` (10 ms): safe state (16);
* implausible readings (32): in contact (z > 1 mm) the filtered force must agree with the
  force model at the measured pressure within ``20 N + 15 %`` (a disagreement persisting
  for ``plausibility_time_s``, 50 ms, is a fault until agreement has held as long), and
  neither reading may repeat one value for ``frozen_samples`` (30) samples;
* mass balance (:data:`.signals.ST_MASS_BALANCE`): the measured pressure change per
  PWM period against the change the commanded duties, the gas law and the compression
  allow (:mod:`.mass_balance`);
* safe state (64): ``"vent"`` (inlet shut, outlets open; default) or ``"hold"`` (all shut);
  the valves resume, with the filters restarted and F_des ramping from the measured force
  through the rate limit, when the readings agree again; ``latch_entries`` (3) entries
  within ``latch_window_s`` (10 s) latch it (:data:`.signals.ST_LATCHED`) until the host
  calls :func:`.smc.reset_force_latch`;
* no inflow at or above ``max_inflow_psig`` (default the supply) (8);
* the desired force is rate limited to ``force_rate_limit_n_s`` (5,000 N/s, above the
  1,124 N/s that C4 asks at 20 mm/s, so the paper's curves are not distorted).

Parameter array: :func:`.force_layout.force_params_layout` (enum :data:`.force_layout.P`);
state: :data:`.force_layout.FORCE_STATE` (enum :data:`.force_layout.S`).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit
from ..physics.geometry import contact_area_m2, volume_m3
from ..units import PA_PER_PSI
from .allocation import allocate
from .cascade import (
    cascade_flow,
    clamp_pressure,
    force_integral,
    pressure_for_force,
    pressure_rate,
)
from .curve_table import lookup
from .detection import (
    DS,
    frozen_readings,
    latch_update,
)
from .filters import clip_symmetric, filtered_rate, in_dead_zone, lowpass, rate_limit
from .force_layout import (
    FORCE_STATE,
    LAW_CASCADE,
    LAW_PD,
    LAW_SMC,
    RHO_PAPER,
    RHO_SOUND,
    P,
    S,
    force_params_layout,
)
from .force_model import K as FK
from .force_model import force_model
from .mass_balance import S as MS
from .mass_balance import (
    mass_balance_accumulate,
    mass_balance_begin,
    mass_balance_latch,
    restart_mass_balance,
)
from .pd import pd_flow
from .safeguards import (
    inflow_limit,
    overpressure_vent,
    persistence,
    plausible,
    reading_valid,
    safe_state,
)
from .signals import (
    ST_IMPLAUSIBLE,
    ST_INVALID,
    ST_LATCHED,
    ST_MASS_BALANCE,
    ST_OVERPRESSURE,
    ST_RHO_CLIPPED,
    ST_SAFE,
    ST_STALE,
    C,
    M,
)
from .smc_law import (
    balance_boundary_layer,
    partial_bounds,
    rho_allocation,
    rho_paper,
    rho_sound,
    sliding_mode_flow,
    valve_capacity_m3s,
)

__all__ = ["FORCE_STATE", "LAW_CASCADE", "LAW_PD", "LAW_SMC", "RHO_PAPER", "RHO_SOUND", "P", "S",
           "force_params_layout", "force_tracking_step"]


@njit(cache=True, inline="always")
def _sliding_mode(e, z, zdot, fdes_dot, p_abs, dfdz, dfdp, params):
    """Eqs. 10-13 with the configured rho form and boundary layer (see :mod:`.smc_law`).

    Returns the flow [m^3/s] and whether rho + beta0 was clipped at the valve capacity."""
    floor = params[P.DFDP_FLOOR_N_PSI]
    n = params[P.N_POLY]
    if params[P.RHO_FORM] == RHO_PAPER:
        dfdz_u, dfdp_l, dfdp_u = partial_bounds(dfdz, dfdp, params[P.BOUND_FRACTION], floor)
        rho = rho_paper(z, zdot, fdes_dot, p_abs, params[P.V_MIN_M3], params[P.V_MAX_M3],
                        params[P.AREA_MAX_M2], dfdz_u, dfdp_l, dfdp_u)
        return sliding_mode_flow(e, rho + params[P.BETA0_M3_S], params[P.MU_N]), False
    # sound: local bounds about the model's V(z), A(z) and partials (docs/control.md)
    dfdz_u, _, _ = partial_bounds(dfdz, dfdp, params[P.DELTA_DFDZ], floor)
    _, dfdp_l, dfdp_u = partial_bounds(dfdz, dfdp, params[P.DELTA_DFDP], floor)
    z_mm = z * 1e3
    v_nom = max(volume_m3(z_mm, params[P.V_MAX_M3], params[P.COEF + FK.C_ZP],
                          params[P.COEF + FK.C_Z2P], 0.0), params[P.V_MIN_M3])
    dv = params[P.DELTA_VOLUME]
    if dv < 0.0:  # no local volume bound: the workspace bounds throughout
        v_l, v_u, area_u = params[P.V_MIN_M3], params[P.V_MAX_M3], params[P.AREA_MAX_M2]
    else:  # local bounds about the model's V(z); A = dF/dP [m^2 = N/Pa]
        v_l, v_u, area_u = v_nom * (1.0 - dv), v_nom * (1.0 + dv), dfdp_u
    rho = rho_sound(zdot, fdes_dot, p_abs, n, v_l, v_u, area_u, dfdz_u, dfdp_l, dfdp_u)
    gain = rho_allocation(rho, params[P.ALLOC_ERROR]) + params[P.BETA0_M3_S]
    clipped = False
    if params[P.CLIP_CAPACITY] == 1.0:
        cap = valve_capacity_m3s(e < 0.0, p_abs, params, P.ALLOC)
        if gain > cap > 0.0:  # no drop at all (cap 0): the inflow limit and allocation act
            gain = cap
            clipped = True
    b_u = (n * p_abs / v_l * dfdp_u) * (1.0 + params[P.ALLOC_ERROR])
    mu = balance_boundary_layer(params[P.MU_N], gain, params[P.BANDWIDTH_RAD_S], b_u)
    return sliding_mode_flow(e, gain, mu), clipped


@njit(cache=True, inline="always")
def _cascade(z, zdot, f_filt, f_des, pg, params, state):
    """The force-to-pressure cascade (:mod:`.cascade`): flow [m^3/s]."""
    z_mm = z * 1e3
    zdot_mm = zdot * 1e3
    f_lead, slope_lead = lookup(z + zdot * params[P.LEAD_S], params, P.CURVE)
    floor = params[P.DFDP_FLOOR_N_PSI]
    p_max_psi = params[P.P_MAX_INFLOW_PA] / PA_PER_PSI
    p_des, h, dg_dz, dh_dz = pressure_for_force(f_lead + state[S.F_INT_N], z_mm, params, P.COEF,
                                                floor)
    p_des, saturated = clamp_pressure(p_des, p_max_psi)
    contact = z_mm > 1.0  # no feedforward or integral without contact (dF/dP at its floor)
    state[S.F_INT_N] = force_integral(state[S.F_INT_N], f_filt - f_des, params[P.KI_FORCE_RAD_S],
                                      params[P.DEADZONE_N], params[P.F_INT_MAX_N],
                                      saturated or not contact, params[P.DT_S])
    pdot = pressure_rate(slope_lead * 1e-3, dg_dz, dh_dz, p_des, h, zdot_mm) if (
        contact and not saturated) else 0.0
    v = max(volume_m3(z_mm, params[P.V_MAX_M3], params[P.COEF + FK.C_ZP],
                      params[P.COEF + FK.C_Z2P], 0.0), params[P.V_MIN_M3])
    area = contact_area_m2(z_mm, params[P.COEF + FK.C_ZP], params[P.COEF + FK.C_Z2P], 0.0)
    q = cascade_flow(p_des * PA_PER_PSI, pdot * PA_PER_PSI, pg, params[P.P_ATM_PA],
                     params[P.N_POLY], v, area, zdot, params[P.KP_PRESSURE_RAD_S],
                     params[P.P_DEADZONE_N] / h * PA_PER_PSI)
    return 0.0 if abs(q) < params[P.Q_DEADBAND_M3_S] else q  # below what the maps resolve


@njit(cache=True, inline="always")
def _monitor(t, new_period, z, pg, params, state, out):
    """After the command: record the latched duties and the period's predicted change."""
    if new_period:
        mass_balance_latch(out[C.DUTY_IN], out[C.DUTY_OUT], state, S.MB)
    mass_balance_accumulate(pg, params[P.P_ATM_PA], z, params[P.N_POLY], params[P.V_MIN_M3],
                            params[P.V_MAX_M3], params[P.COEF + FK.C_ZP],
                            params[P.COEF + FK.C_Z2P], params[P.DT_S], params, P.MB, params,
                            P.ALLOC, state, S.MB)


@njit(cache=True, inline="always")
def _enter_safe(params, state, cause, latched, out):
    """Safe state for ``cause`` (status bits), logging F_des (the measured force)."""
    safe_state(params[P.SAFE_STATE], cause | (ST_LATCHED if latched else 0), out)
    out[C.FORCE_DES_N] = state[S.F_DES_N]


@njit(cache=True)  # compiled once and linked into every loop (not inlined into each)
def force_tracking_step(t: float, meas: np.ndarray, params: np.ndarray, state: np.ndarray,
                        out: np.ndarray) -> None:
    """One sample of the Fig. 10 chain with the SMC (eqs. 10-13) or PD law and the safeguards.

    Invalid, stale, implausible or frozen readings and a mass-balance fault put the valves
    in the safe state until valid samples return (or, after repeated entries, until the
    host resets the latch); above the hard pressure limit the outlets open.

    Parameters
    ----------
    t : float
        Sample time [s] (the law is time invariant; the PWM phase and the latch use it).
    meas : ndarray, shape (MEAS.size,)
        Measurement vector (:data:`.signals.MEAS`).
    params : ndarray
        Parameter array (:func:`force_params_layout`).
    state : ndarray, shape (FORCE_STATE.size,)
        State (:data:`FORCE_STATE`, initially :func:`.smc.initial_force_state`), updated.
    out : ndarray, shape (CMD.size,)
        Command vector (:data:`.signals.CMD`), filled.
    """
    z = meas[M.Z_M]
    f = meas[M.FORCE_N]
    pg = meas[M.PRESSURE_PA]
    p_atm = params[P.P_ATM_PA]
    if not reading_valid(z, f, pg, p_atm):  # safe state; restart the filters when valid again
        latched = latch_update(t, True, params, P.DETECT, state, S.DETECT)
        if math.isfinite(f):
            state[S.F_DES_N] = f  # F_des follows the measured force in the safe state
        _enter_safe(params, state, ST_INVALID, latched, out)
        state[S.INITIALISED] = 0.0
        restart_mass_balance(state, S.MB)
        return
    f_table, slope = lookup(z, params, P.CURVE)
    out[C.FORCE_DES_N] = f_table  # logged even when a safeguard acts
    dt = params[P.DT_S]
    state[S.F_DES_N] = rate_limit(f_table, state[S.F_DES_N], params[P.FORCE_RATE_N_S], dt)
    stale = meas[M.AGE_S] > params[P.STALE_S]
    new_period = False
    frozen = False
    if stale:  # the readings repeat: neither check can judge them
        restart_mass_balance(state, S.MB)
        state[S.DETECT + DS.F_SAME] = 0.0
        state[S.DETECT + DS.P_SAME] = 0.0
    else:
        new_period = mass_balance_begin(t, pg, z, params, P.MB, state, S.MB)
        frozen = frozen_readings(f, pg, params, P.DETECT, state, S.DETECT)
    cause = ST_MASS_BALANCE if state[S.MB + MS.FLAG] == 1.0 else 0
    if stale:
        cause |= ST_STALE
    if frozen or state[S.IMPLAUSIBLE] == 1.0:
        cause |= ST_IMPLAUSIBLE
    if pg > params[P.P_HARD_PA]:  # first, on any valid pressure reading
        latched = latch_update(t, cause != 0, params, P.DETECT, state, S.DETECT)
        overpressure_vent(out)
        if cause != 0 or latched:
            out[C.STATUS] = (ST_OVERPRESSURE | ST_SAFE | cause
                             | (ST_LATCHED if latched else 0))
        if stale:
            state[S.INITIALISED] = 0.0
        else:
            _monitor(t, new_period, z, pg, params, state, out)
        return
    if stale:
        latched = latch_update(t, True, params, P.DETECT, state, S.DETECT)
        state[S.F_DES_N] = f
        _enter_safe(params, state, cause, latched, out)
        state[S.INITIALISED] = 0.0
        return
    if state[S.INITIALISED] == 0.0:
        state[S.F_FILT_N] = f
        state[S.Z_PREV_M] = z
        state[S.Z_DOT_M_S] = 0.0
        state[S.INITIALISED] = 1.0
        # first sample: the table; after a safe-state episode: the measured force, from
        # which the rate limit takes F_des back to the table
        state[S.F_DES_N] = f if state[S.DETECT + DS.N_ENTRIES] > 0.0 else f_table
    state[S.F_FILT_N] = lowpass(state[S.F_FILT_N], f, params[P.ALPHA_FORCE])
    state[S.Z_DOT_M_S] = filtered_rate(z, state[S.Z_PREV_M], state[S.Z_DOT_M_S],
                                       params[P.ALPHA_VELOCITY], dt)
    state[S.Z_PREV_M] = z
    zdot = state[S.Z_DOT_M_S]
    z_mm = z * 1e3
    p_psi = pg / PA_PER_PSI
    f_hat, dfdz, dfdp = force_model(z_mm, p_psi, params, P.COEF)
    if z_mm > 1.0:  # plausibility, in contact only
        agree = plausible(state[S.F_FILT_N], f_hat, params[P.PLAUS_TOL_N], params[P.PLAUS_FRACTION])
        n_bad, n_good, flag = persistence(agree, state[S.PLAUS_BAD], state[S.PLAUS_GOOD],
                                          state[S.IMPLAUSIBLE], params[P.PLAUS_SAMPLES])
        state[S.PLAUS_BAD] = n_bad
        state[S.PLAUS_GOOD] = n_good
        state[S.IMPLAUSIBLE] = flag
    cause &= ~ST_IMPLAUSIBLE
    if frozen or state[S.IMPLAUSIBLE] == 1.0:
        cause |= ST_IMPLAUSIBLE
    latched = latch_update(t, cause != 0, params, P.DETECT, state, S.DETECT)
    if cause != 0 or latched:
        state[S.F_DES_N] = state[S.F_FILT_N]  # restart from the measured force
        _enter_safe(params, state, cause, latched, out)
        _monitor(t, new_period, z, pg, params, state, out)
        return
    f_des = state[S.F_DES_N]
    fdes_dot = clip_symmetric(slope * zdot, params[P.FORCE_RATE_N_S])
    e = state[S.F_FILT_N] - f_des
    out[C.FORCE_DES_N] = f_des
    p_abs = pg + p_atm
    clipped = False
    if params[P.LAW] == LAW_CASCADE:  # its own dead zone, on the pressure
        q = _cascade(z, zdot, state[S.F_FILT_N], f_des, pg, params, state)
    elif in_dead_zone(e, params[P.DEADZONE_N]):
        q = 0.0
    elif params[P.LAW] == LAW_PD:
        state[S.E_DOT_N_S] = filtered_rate(e, state[S.E_PREV_N], state[S.E_DOT_N_S],
                                           params[P.ALPHA_FORCE], dt)
        q = pd_flow(e, state[S.E_DOT_N_S], params[P.KP_M3_S_N], params[P.KD_M3_N])
    else:
        q, clipped = _sliding_mode(e, z, zdot, fdes_dot, p_abs, dfdz, dfdp, params)
    state[S.E_PREV_N] = e
    q, status = inflow_limit(q, pg, params[P.P_MAX_INFLOW_PA])
    if clipped:
        status += float(ST_RHO_CLIPPED)  # the inflow-limit bit is the only other one here
    allocate(q, p_abs, params, P.ALLOC, out)
    out[C.Q_DES_M3S] = q
    out[C.STATUS] = status
    _monitor(t, new_period, z, pg, params, state, out)
