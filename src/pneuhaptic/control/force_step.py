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
   typo) or PD (:mod:`.pd`);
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

Parameter array: :func:`force_params_layout` (enum :data:`P`); state: :data:`FORCE_STATE`
(enum :data:`S`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..layout import Layout
from ..units import PA_PER_PSI
from .allocation import ALLOC, allocate
from .curve_table import curve_layout, lookup
from .detection import (
    DETECT_PARAMS,
    DETECT_STATE,
    DS,
    frozen_readings,
    latch_update,
)
from .filters import clip_symmetric, filtered_rate, in_dead_zone, lowpass, rate_limit
from .force_model import COEF, force_model
from .force_model import K as FK
from .mass_balance import (
    MB_PARAMS,
    MB_STATE,
    mass_balance_accumulate,
    mass_balance_begin,
    mass_balance_latch,
    restart_mass_balance,
)
from .mass_balance import S as MS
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
    ST_SAFE,
    ST_STALE,
    C,
    M,
)
from .smc_law import (
    balance_boundary_layer,
    partial_bounds,
    rho_paper,
    rho_sound,
    sliding_mode_flow,
)

LAW_SMC = 0.0
LAW_PD = 1.0
RHO_SOUND = 0.0
RHO_PAPER = 1.0

_HEAD_FIELDS = [
    ("dt_s", 1),               # sample period [s]
    ("beta0_m3_s", 1),         # SMC gain beta0 [m^3/s]
    ("mu_n", 1),               # SMC boundary layer mu [N]
    ("deadzone_n", 1),         # dead-zone half-width [N]
    ("alpha_force", 1),        # force (and error-rate) filter factor [-]
    ("alpha_velocity", 1),     # compression-rate filter factor [-]
    ("n_poly", 1),             # polytropic exponent [-]
    ("v_min_m3", 1),           # volume bounds [m^3]
    ("v_max_m3", 1),
    ("area_max_m2", 1),        # contact-area bound A_b,u [m^2]
    ("bound_fraction", 1),     # force-model uncertainty delta [-]
    ("dfdp_floor_n_psi", 1),   # floor of dF/dP [N/psi]
    ("p_atm_pa", 1),           # atmosphere [Pa]
    ("rho_form", 1),           # RHO_SOUND or RHO_PAPER
    ("p_max_inflow_pa", 1),    # no inflow at or above [Pa gauge]
    ("p_hard_pa", 1),          # outlets open above [Pa gauge]
    ("kp_m3_s_n", 1),          # PD gains [m^3/s per N], [m^3 per N]
    ("kd_m3_n", 1),
    ("law", 1),                # LAW_SMC or LAW_PD
    ("bandwidth_rad_s", 1),    # balance-condition bandwidth lambda [rad/s], 0: off
    ("stale_s", 1),            # staleness timeout [s]
    ("safe_state", 1),         # SAFE_VENT or SAFE_HOLD
    ("plaus_tol_n", 1),        # plausibility tolerance [N] and fraction [-]
    ("plaus_fraction", 1),
    ("plaus_samples", 1),      # plausibility persistence [samples]
    ("force_rate_n_s", 1),     # desired-force rate limit [N/s]
    ("coef", COEF.size),       # eq. 4 coefficients (force_model.COEF)
    ("alloc", ALLOC.size),     # allocation (allocation.ALLOC)
    ("mb", MB_PARAMS.size),    # mass-balance check (mass_balance.MB_PARAMS)
    ("detect", DETECT_PARAMS.size)]  # frozen readings and latch (detection.DETECT_PARAMS)

def force_params_layout(n_curve: int) -> Layout:
    """Layout of the :class:`ForceController` parameter array for a table of ``n_curve`` points.

    Fields: settings (``dt_s`` [s], gains, filter factors, model bounds, pressures [Pa],
    option codes, safeguard settings), ``coef`` (:data:`.force_model.COEF`), ``alloc``
    (:data:`.allocation.ALLOC`), ``mb`` (:data:`.mass_balance.MB_PARAMS`), ``detect``
    (:data:`.detection.DETECT_PARAMS`) and ``curve`` (:func:`.curve_table.curve_layout`),
    last.

    Parameters
    ----------
    n_curve : int
        Number of points of the desired-force table.

    Returns
    -------
    Layout
    """
    return Layout("FORCE_PARAMS", [*_HEAD_FIELDS, ("curve", curve_layout(n_curve).size)])


P = force_params_layout(1).enum
"""Parameter offsets (the curve table is last, so none depends on its length)."""

FORCE_STATE = Layout("FORCE_STATE", [
    ("f_filt_n", 1), ("z_prev_m", 1), ("z_dot_m_s", 1), ("initialised", 1), ("e_prev_n", 1),
    ("e_dot_n_s", 1), ("plaus_bad", 1), ("plaus_good", 1), ("implausible", 1), ("f_des_n", 1),
    ("mb", MB_STATE.size), ("detect", DETECT_STATE.size)])
"""State of :func:`force_tracking_step`: filtered force [N], previous z [m], filtered z-dot
[m/s], 1 once the filters are initialised, previous error [N], filtered error rate [N/s],
plausibility counters [samples] and flag, rate-limited desired force [N], the states of
:mod:`.mass_balance` and :mod:`.detection` (reset: :func:`.smc.reset_force_latch`)."""
S = FORCE_STATE.enum


@njit(cache=True, inline="always")
def _sliding_mode(e, z, zdot, fdes_dot, p_abs, dfdz, dfdp, params):
    """Eqs. 10-13 with the configured rho form and boundary layer (see :mod:`.smc_law`)."""
    floor = params[P.DFDP_FLOOR_N_PSI]
    dfdz_u, dfdp_l, dfdp_u = partial_bounds(dfdz, dfdp, params[P.BOUND_FRACTION], floor)
    n = params[P.N_POLY]
    v_min = params[P.V_MIN_M3]
    v_max = params[P.V_MAX_M3]
    if params[P.RHO_FORM] == RHO_SOUND:
        rho = rho_sound(zdot, fdes_dot, p_abs, n, v_min, v_max, params[P.AREA_MAX_M2],
                        dfdz_u, dfdp_l, dfdp_u)
    else:
        rho = rho_paper(z, zdot, fdes_dot, p_abs, v_min, v_max, params[P.AREA_MAX_M2],
                        dfdz_u, dfdp_l, dfdp_u)
    gain = rho + params[P.BETA0_M3_S]
    mu = balance_boundary_layer(params[P.MU_N], gain, params[P.BANDWIDTH_RAD_S], n, p_abs,
                                v_min, v_max, dfdp, floor)
    return sliding_mode_flow(e, gain, mu)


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


@njit(cache=True, inline="always")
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
    if in_dead_zone(e, params[P.DEADZONE_N]):
        q = 0.0
    elif params[P.LAW] == LAW_PD:
        state[S.E_DOT_N_S] = filtered_rate(e, state[S.E_PREV_N], state[S.E_DOT_N_S],
                                           params[P.ALPHA_FORCE], dt)
        q = pd_flow(e, state[S.E_DOT_N_S], params[P.KP_M3_S_N], params[P.KD_M3_N])
    else:
        q = _sliding_mode(e, z, zdot, fdes_dot, p_abs, dfdz, dfdp, params)
    state[S.E_PREV_N] = e
    q, status = inflow_limit(q, pg, params[P.P_MAX_INFLOW_PA])
    allocate(q, p_abs, params, P.ALLOC, out)
    out[C.Q_DES_M3S] = q
    out[C.STATUS] = status
    _monitor(t, new_period, z, pg, params, state, out)
