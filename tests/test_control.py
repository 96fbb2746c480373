"""Controllers: allocation inverts the maps; the SMC does what its derivation promises."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneuhaptic.control.allocation import allocate, flow_for_duty_lpm, pack_allocation
from pneuhaptic.control.force_step import S
from pneuhaptic.control.signals import (
    CMD,
    MEAS,
    ST_INFLOW_LIMIT,
    ST_INVALID,
    ST_OVERPRESSURE,
    ST_SAFE,
    ST_STALE,
    C,
    M,
)
from pneuhaptic.control.smc import ForceController, force_tracking_step
from pneuhaptic.errors import ParameterError
from pneuhaptic.models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP, AllocationParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
from pneuhaptic.terrain.curves import TerrainCurve, get_curve
from pneuhaptic.units import M3S_PER_LPM, PA_PER_PSI, STD_PRESSURE_PA

ALLOC = AllocationParams()
AP = pack_allocation(ALLOC)
P_ATM = 14.696 * PA_PER_PSI


@settings(deadline=None)  # the first example compiles the kernel
@given(st.floats(0.5, 9.0), st.floats(0.2, 15.0), st.booleans())
def test_allocation_inverts_the_flow_maps(p_psig, q_lpm, inflow):
    # duty from the allocation, then flow from the map at that duty: the flow asked for
    p_abs = P_ATM + p_psig * PA_PER_PSI
    q = (q_lpm if inflow else -q_lpm) * M3S_PER_LPM  # m^3/s at bladder conditions
    out = np.zeros(2)
    allocate(q, p_abs, AP, 0, out)
    duty = 100 * (out[0] if inflow else out[1])
    assert (out[1] if inflow else out[0]) == 0.0
    q_std = q_lpm * p_abs / STD_PRESSURE_PA
    fmap = PAPER_INLET_MAP if inflow else PAPER_OUTLET_MAP
    up, down = ((24.696, p_abs / PA_PER_PSI) if inflow else (p_abs / PA_PER_PSI, 14.696))
    if duty < 100.0:
        assert float(flow_for_duty_lpm(fmap, duty, up, down)) == pytest.approx(q_std, rel=1e-9)
    else:  # saturated: the valve cannot deliver more than it does fully open
        assert float(flow_for_duty_lpm(fmap, 100.0, up, down)) <= q_std * (1 + 1e-9)


def test_allocation_guards_the_inlet_at_the_supply_pressure():
    out = np.zeros(2)
    allocate(1e-4, P_ATM + 10.0 * PA_PER_PSI, AP, 0, out)
    assert out[0] == 0.0
    allocate(1e-4, P_ATM + 10.5 * PA_PER_PSI, AP, 0, out)
    assert out[0] == 0.0
    allocate(float("nan"), P_ATM, AP, 0, out)
    assert out[0] == 0.0 and out[1] == 0.0


def _step(ctrl, z_m, f_n, pg_pa, state=None):
    state = ctrl.state0.copy() if state is None else state
    meas = MEAS.pack(z_m=z_m, force_n=f_n, pressure_pa=pg_pa)
    out = np.zeros(CMD.size)
    force_tracking_step.py_func(0.0, meas, ctrl.params, state, out)
    return out, state


def test_dead_zone_leaves_the_valves_shut_and_saturation_holds():
    curve = get_curve("C1")
    ctrl = ForceController(curve, deadzone_n=1.0).build(1000)
    f_des = float(curve.force_at(5.0))
    out, _ = _step(ctrl, 5e-3, f_des + 0.8, 5 * PA_PER_PSI)
    assert out[C.DUTY_IN] == 0.0 and out[C.DUTY_OUT] == 0.0 and out[C.Q_DES_M3S] == 0.0
    out, _ = _step(ctrl, 5e-3, f_des - 80.0, 5 * PA_PER_PSI)  # far below: inflate
    assert out[C.DUTY_IN] > 0.0 and out[C.DUTY_OUT] == 0.0 and out[C.Q_DES_M3S] > 0
    out, _ = _step(ctrl, 5e-3, f_des + 80.0, 5 * PA_PER_PSI)  # far above: vent
    assert out[C.DUTY_OUT] > 0.0 and out[C.DUTY_IN] == 0.0 and out[C.Q_DES_M3S] < 0
    big = np.zeros(2)
    allocate(out[C.Q_DES_M3S] * 1e3, 5 * PA_PER_PSI + P_ATM, AP, 0, big)  # any demand saturates at 100 %
    assert big[C.DUTY_OUT] == 1.0


def test_pressure_limits_and_invalid_samples_go_safe():
    ctrl = ForceController(get_curve("C1")).build(1000)
    out, _ = _step(ctrl, 5e-3, 10.0, 12.5 * PA_PER_PSI)  # above the 12 psi hard limit
    assert out[C.DUTY_IN] == 0.0 and out[C.DUTY_OUT] == 1.0 and int(out[C.STATUS]) & ST_OVERPRESSURE
    out, _ = _step(ctrl, 5e-3, 10.0, 10.0 * PA_PER_PSI)  # at the supply: no more inflow
    assert out[C.DUTY_IN] == 0.0 and int(out[C.STATUS]) & ST_INFLOW_LIMIT
    out, state = _step(ctrl, 5e-3, float("nan"), 5 * PA_PER_PSI)
    assert out[C.DUTY_IN] == 0.0 and out[C.DUTY_OUT] == 1.0 and int(out[C.STATUS]) & ST_INVALID
    assert state[S.INITIALISED] == 0.0


def test_the_step_composes_validity_filters_law_and_allocation():
    # first sample in contact: the filters start at the reading, z-dot = 0 and F_des' = 0,
    # so rho = 0 and the law is Q = -beta0 tanh(e / mu); the allocation turns Q into duties
    curve = get_curve("C1")
    ctrl = ForceController(curve, beta0_m3_s=1e-5, mu_n=5.0).build(1000)
    f_des = float(curve.force_at(5.0))
    out, state = _step(ctrl, 5e-3, f_des + 30.0, 5 * PA_PER_PSI)
    assert state[S.INITIALISED] == 1.0 and state[S.F_DES_N] == pytest.approx(f_des)
    assert out[C.FORCE_DES_N] == pytest.approx(f_des)
    assert out[C.Q_DES_M3S] == pytest.approx(-1e-5 * math.tanh(30.0 / 5.0), rel=1e-9)
    duties = np.zeros(CMD.size)
    allocate(out[C.Q_DES_M3S], P_ATM + 5 * PA_PER_PSI, AP, 0, duties)
    assert out[C.DUTY_IN] == 0.0 and out[C.DUTY_OUT] == duties[C.DUTY_OUT] > 0.0
    assert out[C.STATUS] == 0.0
    # a stale reading: safe state, and the filters restart with the next fresh sample
    meas = MEAS.pack(z_m=5e-3, force_n=f_des, pressure_pa=5 * PA_PER_PSI, age_s=0.02)
    force_tracking_step.py_func(0.0, meas, ctrl.params, state, out)
    assert state[S.INITIALISED] == 0.0 and out[C.DUTY_OUT] == 1.0
    assert int(out[C.STATUS]) == ST_STALE | ST_SAFE and meas[M.AGE_S] == 0.02


def test_error_reaches_and_stays_in_the_boundary_layer():
    # Nominal model: a hold at 10 mm with C1 asking 281 N; after the reaching phase the
    # filtered error stays within a few mu (PWM quantisation keeps a small limit cycle).
    curve = TerrainCurve("flat", np.array([0.0, 30.0]), np.array([150.0, 150.0]))
    ctrl = ForceController(curve).build(1000)
    prof = Profile.ramp(10.0, rate_mm_s=10.0).then(Profile.hold(3.0))
    r = simulate(prof, ctrl, seed=1)
    e = r["force_N"] - r["force_des_N"]
    settled = r["time_s"] > 2.5
    assert np.mean(np.abs(e[settled])) < 5.0  # mu = 5 N
    assert np.max(np.abs(e[settled])) < 4 * 5.0
    assert np.max(np.abs(e[r["time_s"] < 1.0])) > 5.0  # it had to reach the layer first


def test_sound_and_paper_rho_differ_on_a_steep_knee():
    # Just past C4's knee (9 mm) compressing at 20 mm/s the curve asks 1,124 N/s, more
    # than the paper's a_max (about 700 N/s here), so rho = (a_max - dF_des/dt) / b_min
    # turns negative and rho + beta0 changes sign: with e > 0 (too much force) the law
    # would inflate. The sound bound, with absolute values, always vents.
    curve = get_curve("C4")
    # synthetic readings (constant, not consistent with the force model): plausibility,
    # frozen-reading and mass-balance checks off
    kw = {"beta0_m3_s": 5e-5, "plausibility_tolerance_n": 1e4, "frozen_samples": 0, "pwm_hz": 0.0}
    sound = ForceController(curve, **kw).build(1000)
    paper = ForceController(curve, rho_form="paper", **kw).build(1000)
    z = 9.6e-3
    f_des = float(curve.force_at(z * 1e3))
    results = {}
    for name, ctrl in (("sound", sound), ("paper", paper)):
        state = ctrl.state0.copy()
        for k in range(200):  # 20 mm/s for 0.2 s of samples to settle the velocity filter
            out, state = _step(ctrl, z - (200 - k) * 2e-5, f_des + 3.0, 3 * PA_PER_PSI, state)
        results[name] = out[C.Q_DES_M3S]
    assert results["sound"] < 0  # vents
    assert results["paper"] > 0  # inflates: wrong sign
    assert math.isfinite(results["paper"])


@pytest.mark.parametrize("kwargs, match", [
    ({"beta0_m3_s": -1e-5}, "positive gain"),
    ({"mu_n": 0.0}, "positive gain"),
    ({"beta0_m3_s": 0.6}, "L/min"),
    ({"law": "pid"}, "'smc' or 'pd'"),
])
def test_bad_gains_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ForceController(get_curve("C1"), **kwargs)
