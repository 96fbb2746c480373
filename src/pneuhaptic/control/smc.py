r"""Sliding-mode force tracking (paper eqs. 9-13) and the PD baseline, with the Fig. 10 chain.

Signal chain, once per sample (all inside one compiled step kernel):

1. measured z -> lookup table -> F_des, and dF_des/dt = (dF_des/dz) * z-dot with z-dot
   from a first-order filtered difference of z (20 Hz), so the derivative of the desired
   force does not differentiate force noise;
2. measured force -> first-order low-pass filter at 40 Hz -> e = F - F_des (eq. 9);
3. dead zone: for |e| below ``deadzone_n`` the valves stay shut. Default 0.5 N: three
   standard deviations of the filtered load-cell noise (0.5 N white noise at 1 kHz through
   the 40 Hz filter is 0.17 N);
4. law -> desired flow Q_des [m^3/s at bladder conditions];
5. Q_des -> duty through the identified maps (:mod:`.allocation`) -> PWM.

Derivation of the gain rho (the sound bound used by default). With eq. 3,
``F = f(z, P)`` and the gas law ``dP/dt = (n P / V)(Q - dV/dt)``, ``dV/dt = -A dz/dt``:

    de/dt = f_z z' + f_P (n P / V)(Q + A z') - F_des'
          = a + b Q - F_des',      a = f_z z' + (n P / V) A f_P z',   b = (n P / V) f_P

(P absolute in the gas law, f_P = dF/dP > 0). With V = e^2 / 2 and |e| >> mu, so that
tanh(e/mu) ~ sign(e), ``dV/dt = e (a - F_des') - b (rho + beta0)|e| < 0`` whenever
``rho >= |a - F_des'| / b``. Over the model uncertainty (f between the bounds f_l and f_u,
V between V_min and V_max, A below A_b,u) a sufficient choice is

    rho = (|f_z|_u |z'| + n A_b,u |z'| P / V_min * f_P,u + |F_des'|) / b_min,
    b_min = n P / V_max * f_P,l.

The paper's eqs. 11-12 read ``rho = (a_max - F_des') / b_min`` with
``a_max = z f_z,u + A_b,u |z'| P / V_min f_P,u``: eq. 12 multiplies f_z by z where the
chain rule gives z', and without absolute values ``a_max - F_des'`` turns negative on a
steep curve, so rho + beta0 can change sign and the law would inflate when it should vent.
With this bladder's bounds a_max is about 700 N/s at 20 mm/s: C2's knee (562 N/s) stays
just short of it, C4's knee (1,124 N/s) crosses it (``tests/test_control.py``).
``rho_form="paper"`` keeps that form (with the paper's b_min, without n) for comparison.

Without contact f_P = 0 and b = 0: the force cannot be changed by pressure. f_P,l is
therefore floored at its value at ``contact_floor_mm`` (1 mm), which bounds rho; with no
contact the error is F_des - 0 and the law keeps the bladder's pressure where the curve
will need it once contact is made.

Units: Q in m^3/s, e in N, beta0 in m^3/s, mu in N (the paper's (1e-5, 5)).

Safeguards (in the kernel, so they hold wherever it runs; status bits in the ``status``
channel, see :mod:`pneuhaptic.sim.faults`):

* NaN, inf or out-of-range readings (z outside -10..100 mm, F outside -200..5000 N, P above
  60 psi): safe state at once (2); stale readings older than ``stale_timeout_s`` (10 ms):
  safe state (16); resume, with the filters restarted, when valid samples return;
* implausible readings: in contact (z > 1 mm) the filtered force must agree with the force
  model at the measured pressure within ``20 N + 15 %``; a disagreement persisting for
  ``plausibility_time_s`` (50 ms) means a stuck or drifting sensor: safe state (32) until
  agreement has held for the same time;
* safe state (64): ``"vent"`` (inlet shut, outlets open; default) or ``"hold"`` (all shut);
* pressure: no inflow at or above ``max_inflow_psig`` (default the supply) (8); above
  ``hard_limit_psig`` (12 psi) the outlets open whatever the error (4);
* the desired force is rate limited to ``force_rate_limit_n_s`` (5,000 N/s, above the
  1,124 N/s that C4 asks at 20 mm/s, so the paper's curves are not distorted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numba import njit

from .. import paper
from ..errors import ParameterError
from ..models.controller import ControllerModels
from ..terrain.curves import TerrainCurve
from ..units import PA_PER_PSI
from .allocation import ALLOC, allocate, pack_allocation
from .base import CompiledController
from .signals import (
    ST_IMPLAUSIBLE,
    ST_INFLOW_LIMIT,
    ST_INVALID,
    ST_OVERPRESSURE,
    ST_SAFE,
    ST_STALE,
)

# parameter layout
I_DT, I_BETA0, I_MU, I_DEADZONE, I_ALPHA_F, I_ALPHA_V, I_N, I_VMIN, I_VMAX, I_ABU = range(10)
I_DELTA, I_BFLOOR, I_PATM, I_FORM, I_PMAX_IN, I_PHARD, I_KP, I_KD, I_LAW, I_LAMBDA = range(10, 20)
I_STALE, I_SAFE, I_PL_TOL, I_PL_FRAC, I_PL_N, I_FRATE = range(20, 26)
I_COEF = 26  # 5 coefficients, paper basis (z, z2, zP, z3, z2P), z mm, P psi gauge
I_ALLOC = I_COEF + 5
I_CURVE = I_ALLOC + ALLOC.size  # n, then z [m] x n, then F [N] x n
# state layout
S_FFILT, S_ZPREV, S_ZDOT, S_INIT, S_EPREV, S_EDOT, S_PL_BAD, S_PL_GOOD, S_PL_FLAG, S_FDES = range(10)
N_STATE = 10
LAW_SMC = 0.0
LAW_PD = 1.0


@njit(cache=True, inline="always")
def _lookup(z, params, base):
    """F_des [N] and dF_des/dz [N/m] at z [m] from the table at ``params[base:]``."""
    n = int(params[base])
    zs = params[base + 1: base + 1 + n]
    fs = params[base + 1 + n: base + 1 + 2 * n]
    if z <= zs[0]:
        return fs[0], 0.0
    i = np.searchsorted(zs, z) - 1
    if i >= n - 1:
        i = n - 2
    slope = (fs[i + 1] - fs[i]) / (zs[i + 1] - zs[i])
    return fs[i] + slope * (z - zs[i]), slope


@njit(cache=True, inline="always")
def _force_model(z_mm, p_psi, params):
    """F(z, P) [N] of the paper-basis polynomial (z mm, P psi gauge)."""
    c = params[I_COEF: I_COEF + 5]
    return (c[0] * z_mm + c[1] * z_mm * z_mm + c[2] * z_mm * p_psi + c[3] * z_mm * z_mm * z_mm
            + c[4] * z_mm * z_mm * p_psi)


@njit(cache=True, inline="always")
def _force_partials(z_mm, p_psi, params):
    """(dF/dz [N/mm], dF/dP [N/psi]) of the paper-basis polynomial."""
    c1 = params[I_COEF]
    c2 = params[I_COEF + 1]
    c3 = params[I_COEF + 2]
    c4 = params[I_COEF + 3]
    c5 = params[I_COEF + 4]
    dfdz = c1 + 2.0 * c2 * z_mm + c3 * p_psi + 3.0 * c4 * z_mm * z_mm + 2.0 * c5 * z_mm * p_psi
    dfdp = c3 * z_mm + c5 * z_mm * z_mm
    return dfdz, dfdp


@njit(cache=True, inline="always")
def _safe_state(params, out, status):
    """Vent (inlet shut, outlets open) or hold (all shut), as configured."""
    out[0] = 0.0
    out[1] = 1.0 if params[I_SAFE] == 0.0 else 0.0
    out[2] = 0.0
    out[4] = status | ST_SAFE


@njit(cache=True, inline="always")
def force_tracking_step(t, meas, params, state, out):
    """One sample of the Fig. 10 chain with the SMC (eqs. 10-13) or PD law, and the
    safeguards: invalid, stale and implausible readings put the valves in the safe state
    until valid samples return; above the hard pressure limit the outlets open."""
    z = meas[0]
    f = meas[1]
    pg = meas[2]
    p_atm = params[I_PATM]
    valid = (math.isfinite(z) and math.isfinite(f) and math.isfinite(pg)
             and -0.01 <= z <= 0.1 and -200.0 <= f <= 5000.0 and -p_atm <= pg <= 60.0 * PA_PER_PSI)
    if not valid:  # safe state, and restart the filters when valid samples return
        _safe_state(params, out, ST_INVALID)
        state[S_INIT] = 0.0
        return
    f_table, slope = _lookup(z, params, I_CURVE)
    out[3] = f_table  # logged even when a safeguard acts
    state[S_FDES] = min(max(out[3], state[S_FDES] - params[I_FRATE] * params[I_DT]),
                        state[S_FDES] + params[I_FRATE] * params[I_DT])
    if pg > params[I_PHARD]:
        out[0] = 0.0
        out[1] = 1.0
        out[4] = ST_OVERPRESSURE
        return
    if meas[4] > params[I_STALE]:
        _safe_state(params, out, ST_STALE)
        state[S_INIT] = 0.0
        return
    dt = params[I_DT]
    if state[S_INIT] == 0.0:
        state[S_FFILT] = f
        state[S_ZPREV] = z
        state[S_ZDOT] = 0.0
        state[S_INIT] = 1.0
        state[S_FDES] = f_table
    # filters
    state[S_FFILT] += params[I_ALPHA_F] * (f - state[S_FFILT])
    zdot_raw = (z - state[S_ZPREV]) / dt
    state[S_ZPREV] = z
    state[S_ZDOT] += params[I_ALPHA_V] * (zdot_raw - state[S_ZDOT])
    zdot = state[S_ZDOT]
    # rate limit (applied above): a step in the curve becomes a ramp the valves can follow
    f_des = state[S_FDES]
    fdes_dot = min(max(slope * zdot, -params[I_FRATE]), params[I_FRATE])
    e = state[S_FFILT] - f_des
    out[3] = f_des
    p_abs = pg + p_atm
    # plausibility: in contact the measured force must match the model at the measured
    # pressure within a tolerance; a disagreement that persists means a stuck or drifting
    # sensor
    z_mm = z * 1e3
    p_psi = pg / PA_PER_PSI
    if z_mm > 1.0:
        f_hat = _force_model(z_mm, p_psi, params)
        tol = params[I_PL_TOL] + params[I_PL_FRAC] * abs(f_hat)
        if abs(state[S_FFILT] - f_hat) > tol:
            state[S_PL_BAD] += 1.0
            state[S_PL_GOOD] = 0.0
        else:
            state[S_PL_GOOD] += 1.0
            state[S_PL_BAD] = 0.0
        if state[S_PL_BAD] >= params[I_PL_N]:
            state[S_PL_FLAG] = 1.0
        elif state[S_PL_GOOD] >= params[I_PL_N]:
            state[S_PL_FLAG] = 0.0
    if state[S_PL_FLAG] == 1.0:
        _safe_state(params, out, ST_IMPLAUSIBLE)
        out[3] = f_des
        return
    if abs(e) < params[I_DEADZONE]:
        q = 0.0
        state[S_EPREV] = e
    elif params[I_LAW] == LAW_PD:
        edot_raw = (e - state[S_EPREV]) / dt
        state[S_EPREV] = e
        state[S_EDOT] += params[I_ALPHA_F] * (edot_raw - state[S_EDOT])
        q = -(params[I_KP] * e + params[I_KD] * state[S_EDOT])
    else:
        state[S_EPREV] = e
        dfdz, dfdp = _force_partials(z_mm, p_psi, params)
        delta = params[I_DELTA]
        dfdp_floor = params[I_BFLOOR]
        dfdp_l = max((1.0 - delta) * dfdp, dfdp_floor) / PA_PER_PSI  # N/Pa
        dfdp_u = max((1.0 + delta) * dfdp, dfdp_floor) / PA_PER_PSI
        dfdz_u = (1.0 + delta) * abs(dfdz) * 1e3  # N/m
        n = params[I_N]
        if params[I_FORM] == 0.0:
            b_min = n * p_abs / params[I_VMAX] * dfdp_l
            a_bound = (dfdz_u * abs(zdot)
                       + n * params[I_ABU] * abs(zdot) * p_abs / params[I_VMIN] * dfdp_u)
            rho = (a_bound + abs(fdes_dot)) / b_min
        else:  # the paper's eqs. 11-13 as printed
            b_min = p_abs / params[I_VMAX] * dfdp_l
            a_max = z * dfdz_u + params[I_ABU] * abs(zdot) * p_abs / params[I_VMIN] * dfdp_u
            rho = (a_max - fdes_dot) / b_min
        gain = rho + params[I_BETA0]
        mu = params[I_MU]
        lam = params[I_LAMBDA]
        if lam > 0.0:
            # balance condition: the linear slope (gain / phi) times the nominal b stays at lam
            b_nom = n * p_abs / (0.5 * (params[I_VMIN] + params[I_VMAX])) * max(dfdp, dfdp_floor) / PA_PER_PSI
            phi = b_nom * gain / lam
            if phi > mu:
                mu = phi
        q = -gain * math.tanh(e / mu)
    status = 0.0
    if q > 0.0 and pg >= params[I_PMAX_IN]:
        q = 0.0
        status = ST_INFLOW_LIMIT
    allocate(q, p_abs, params, I_ALLOC, out)
    out[2] = q
    out[4] = status



def _alpha(cutoff_hz: float, dt: float) -> float:
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (tau + dt)


@dataclass(frozen=True)
class ForceController:
    """Impedance-style force tracking of a terrain curve (Fig. 10) with the SMC or PD law.

    Attributes
    ----------
    curve : TerrainCurve
        Desired force against compression.
    law : {"smc", "pd"}
    beta0_m3_s, mu_n : float
        SMC gains (paper: 1e-5 m^3/s and 5 N for C1-C3 at 2-8 mm/s).
    rho_form : {"sound", "paper"}
        The gain bound (see module doc).
    kp_m3_s_per_n, kd_m3_per_n : float
        PD gains: Q = -(kp e + kd de/dt).
    deadzone_n, force_filter_hz, velocity_filter_hz : float
    contact_floor_mm : float
        Compression at which dF/dP is taken as the floor of f_P,l [mm].
    max_inflow_psig, hard_limit_psig : float
        No inflow above the first; vent regardless of the error above the second [psi].
    models : ControllerModels
    """

    curve: TerrainCurve
    law: Literal["smc", "pd"] = "smc"
    beta0_m3_s: float = 1e-5
    mu_n: float = 5.0
    rho_form: Literal["sound", "paper"] = "sound"
    kp_m3_s_per_n: float = 2.0e-6
    kd_m3_per_n: float = 2.0e-8
    deadzone_n: float = 0.5
    force_filter_hz: float = 40.0
    velocity_filter_hz: float = 20.0
    contact_floor_mm: float = 1.0
    max_inflow_psig: float | None = None
    hard_limit_psig: float = 12.0
    boundary_bandwidth_rad_s: float = 0.0
    stale_timeout_s: float = 0.01
    safe_state: Literal["vent", "hold"] = "vent"
    plausibility_tolerance_n: float = 20.0
    plausibility_fraction: float = 0.15
    plausibility_time_s: float = 0.05
    force_rate_limit_n_s: float = 5000.0
    models: ControllerModels = field(default_factory=ControllerModels)

    def __post_init__(self) -> None:
        if self.law not in ("smc", "pd"):
            raise ParameterError(f"ForceController.law={self.law!r}: expected 'smc' or 'pd'")
        if self.rho_form not in ("sound", "paper"):
            raise ParameterError(f"ForceController.rho_form={self.rho_form!r}: expected 'sound' or 'paper'")
        for name in ("beta0_m3_s", "mu_n", "kp_m3_s_per_n"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(
                    f"ForceController.{name}={v!r}: expected a positive gain (a negative gain "
                    "would push the force away from the curve)")
        if self.beta0_m3_s > 1e-2:
            raise ParameterError(
                f"ForceController.beta0_m3_s={self.beta0_m3_s!r}: implausibly large; beta0 is in "
                "m^3/s (the paper's 1e-5 m^3/s is 0.6 L/min). Was it given in L/min?")
        if self.mu_n > 200:
            raise ParameterError(f"ForceController.mu_n={self.mu_n!r} N: a boundary layer wider than "
                                 "the workspace; mu is in N (the paper used 5)")
        if self.kd_m3_per_n < 0 or self.deadzone_n < 0:
            raise ParameterError("ForceController: kd_m3_per_n and deadzone_n must be >= 0")
        if self.safe_state not in ("vent", "hold"):
            raise ParameterError(f"ForceController.safe_state={self.safe_state!r}: expected 'vent' or 'hold'")
        for name in ("stale_timeout_s", "plausibility_tolerance_n", "plausibility_time_s",
                     "force_rate_limit_n_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"ForceController.{name}={v!r}: expected > 0")

    def build(self, sample_rate_hz: float) -> CompiledController:
        """Kernel, parameters and state at ``sample_rate_hz`` [Hz]."""
        dt = 1.0 / sample_rate_hz
        m = self.models
        alloc = m.allocation
        coefs = np.array(m.force.paper_form())
        curve = self.curve.extended(30.0)
        floor = float(m.force.d_dp(self.contact_floor_mm, 0.0))
        if not floor > 0:
            raise ParameterError("ForceController: the force model has no pressure authority at "
                                 f"{self.contact_floor_mm} mm (dF/dP <= 0)")
        p_max_in = alloc.supply_psig if self.max_inflow_psig is None else self.max_inflow_psig
        head = np.zeros(I_COEF)
        head[I_DT] = dt
        head[I_BETA0] = self.beta0_m3_s
        head[I_MU] = self.mu_n
        head[I_DEADZONE] = self.deadzone_n
        head[I_ALPHA_F] = _alpha(self.force_filter_hz, dt)
        head[I_ALPHA_V] = _alpha(self.velocity_filter_hz, dt)
        head[I_N] = m.polytropic_exponent
        head[I_VMIN] = m.v_min_m3
        head[I_VMAX] = m.v_max_m3
        head[I_ABU] = m.area_max_m2
        head[I_DELTA] = m.force.bound_fraction
        head[I_BFLOOR] = floor
        head[I_PATM] = alloc.atmosphere_psia * PA_PER_PSI
        head[I_FORM] = 0.0 if self.rho_form == "sound" else 1.0
        head[I_PMAX_IN] = p_max_in * PA_PER_PSI
        head[I_PHARD] = self.hard_limit_psig * PA_PER_PSI
        head[I_KP] = self.kp_m3_s_per_n
        head[I_KD] = self.kd_m3_per_n
        head[I_LAW] = LAW_SMC if self.law == "smc" else LAW_PD
        head[I_LAMBDA] = self.boundary_bandwidth_rad_s
        head[I_STALE] = self.stale_timeout_s
        head[I_SAFE] = 0.0 if self.safe_state == "vent" else 1.0
        head[I_PL_TOL] = self.plausibility_tolerance_n
        head[I_PL_FRAC] = self.plausibility_fraction
        head[I_PL_N] = max(1.0, round(self.plausibility_time_s * sample_rate_hz))
        head[I_FRATE] = self.force_rate_limit_n_s
        params = np.concatenate([head, coefs, pack_allocation(alloc), [curve.z_mm.size],
                                 curve.z_mm * 1e-3, curve.force_n])
        meta = {"kind": self.law, "curve": self.curve.name, "beta0_m3_s": self.beta0_m3_s,
                "safe_state": self.safe_state, "stale_timeout_s": self.stale_timeout_s,
                "force_rate_limit_N_s": self.force_rate_limit_n_s,
                "mu_N": self.mu_n, "rho_form": self.rho_form, "deadzone_N": self.deadzone_n,
                "kp_m3_s_per_N": self.kp_m3_s_per_n, "kd_m3_per_N": self.kd_m3_per_n,
                "force_filter_hz": self.force_filter_hz, "hard_limit_psig": self.hard_limit_psig,
                "max_inflow_psig": p_max_in}
        return CompiledController(force_tracking_step, params, np.zeros(N_STATE), self.law, meta)


def paper_gains(curve_name: str, rate_mm_s: float) -> tuple[float, float]:
    """The paper's (beta0 [m^3/s], mu [N]) for a curve and compression rate (Sec. VI).

    Parameters
    ----------
    curve_name : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s].

    Returns
    -------
    tuple of float
    """
    return paper.beta0_m3_s(curve_name, rate_mm_s), paper.SMC_MU_N
