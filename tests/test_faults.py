"""Fault matrix: every fault against the sliding-mode controller on C1 and C3."""

import numpy as np
import pytest

from pneuhaptic.control.detection import DETECTION_TIMES
from pneuhaptic.control.signals import (
    ST_HOLD_FALLBACK,
    ST_LATCHED,
    ST_OVERPRESSURE,
    ST_PRESSURE_LIMIT,
    ST_SAFE,
)
from pneuhaptic.control.smc import ForceController
from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.faults import KINDS, Fault
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import BenchSetup, simulate
from pneuhaptic.terrain.curves import get_curve

START, DURATION = 2.0, 1.0  # during the compression (z = 8 mm at 8 mm/s)
VALUES = {"force_drift": 200.0, "pressure_drift": 10.0}  # fast enough to show within 1 s
# detection latency each kind promises [s] on both curves (pneuhaptic.control.detection)
LATENCY = {k: v for k, (v, _) in DETECTION_TIMES.items() if v is not None}


def _run(curve, faults):
    ctrl = ForceController(get_curve(curve)).build(1000)
    prof = Profile.afs_protocol(rate_mm_s=8.0, cycles=1, hold_s=1.0)
    return simulate(prof, ctrl, setup=BenchSetup(faults=faults), seed=2)


@pytest.fixture(scope="module")
def nominal():
    return {c: _run(c, ()) for c in ("C1", "C3")}


@pytest.mark.parametrize("curve", ["C1", "C3"])
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_fault(kind, curve, nominal):
    fault = Fault(kind, START, DURATION, VALUES.get(kind))
    r = _run(curve, (fault,))
    duty_in, duty_out = r["duty_in_pct"], r["duty_out_pct"]
    status = r["status"].astype(int)
    # no NaN or out-of-range command ever reaches a valve
    assert np.all(np.isfinite(duty_in)) and np.all(np.isfinite(duty_out))
    assert duty_in.min() >= 0 and duty_out.min() >= 0 and max(duty_in.max(), duty_out.max()) <= 100
    # The controller's own commands never push the pressure up to the hard limit: no
    # inflow at or above the supply pressure (10 psi). Past the supply only the robot's
    # compression raises it; above 12 psi measured the outlets open (reported) within one
    # PWM period, so the excess stays small, unless the outlets are stuck shut, where the
    # overpressure is reported and the inlet stays shut.
    p_meas = r["pressure_psi"]
    assert np.all(duty_in[p_meas >= 10.0] == 0.0)
    over = p_meas > 12.0
    assert np.all((status[over] & ST_OVERPRESSURE) != 0)
    assert np.all(duty_in[over] == 0.0) and np.all(duty_out[over] == 100.0)
    if kind != "outlets_stuck_closed":
        assert r["pressure_true_psi"].max() < 12.0 + 1.0
    events = r.metadata["events"]
    assert events[0]["kind"] == kind and events[0]["start_s"] == START
    if kind in LATENCY:
        assert events[0]["detected_s"] is not None, events
        assert events[0]["latency_s"] <= LATENCY[kind] + 1e-9, events
        assert events[0]["safe_state_s"] is not None
    # tracking resumes after the fault clears: no safe state and nominal-sized errors
    t = r["time_s"]
    after = (t > START + DURATION + 1.5) & (t < START + DURATION + 2.5)
    if np.any(status & ST_LATCHED):  # latched after repeated entries: safe until a reset
        assert np.all(status[t > START + DURATION + 1.5] & ST_SAFE)
        return
    assert not np.any(status[after] & ST_SAFE)
    nom = nominal[curve]
    err = np.abs(r["force_N"] - r["force_des_N"])[after].mean()
    err_nom = np.abs(nom["force_N"] - nom["force_des_N"])[after].mean()
    assert err < 2.0 * err_nom + 5.0, (err, err_nom)


def test_hold_safe_state_shuts_every_valve():
    ctrl = ForceController(get_curve("C1"), safe_state="hold").build(1000)
    r = simulate(Profile.afs_protocol(rate_mm_s=8.0, cycles=1), ctrl,
                 setup=BenchSetup(faults=(Fault("force_dropout", START, 0.2),)))
    st = r["status"].astype(int)
    safe = (st & ST_SAFE) != 0
    held = safe & ((st & (ST_HOLD_FALLBACK | ST_PRESSURE_LIMIT)) == 0)
    assert held.any() and np.all(r["duty_in_pct"][held] == 0) and np.all(r["duty_out_pct"][held] == 0)
    # where the pressure rose during the hold, the actuator layer vented instead
    fell_back = safe & ((st & ST_HOLD_FALLBACK) != 0)
    assert np.all(r["duty_in_pct"][fell_back] == 0) and np.all(r["duty_out_pct"][fell_back] == 100)


def test_nominal_runs_never_enter_the_safe_state(nominal):
    for r in nominal.values():
        assert not np.any(r["status"].astype(int) & ST_SAFE)


def test_fault_syntax():
    f = Fault.parse("leak@3:2=1500")
    assert (f.kind, f.start_s, f.end_s, f.value) == ("leak", 3.0, 5.0, 1500.0)
    assert Fault.parse("stale@1").end_s == float("inf")
    with pytest.raises(ParameterError, match=r"--fault 'leak at 3': expected KIND@START"):
        Fault.parse("leak at 3")
    with pytest.raises(ParameterError, match=r"fault kind 'gremlin': expected one of"):
        Fault.parse("gremlin@1")


def test_desired_force_steps_are_rate_limited():
    # A discontinuous terrain (a 150 N step at 5 mm) becomes a ramp at the rate limit;
    # the paper's steepest request, C4 at 20 mm/s (1,124 N/s), is left untouched.
    from pneuhaptic.terrain.curves import TerrainCurve

    step = TerrainCurve("step", np.array([0.0, 5.0, 5.001, 20.0]), np.array([0.0, 0.0, 150.0, 150.0]))
    r = simulate(Profile.ramp(10.0, rate_mm_s=20.0), ForceController(step).build(1000))
    rate = np.diff(r["force_des_N"]) / np.diff(r["time_s"])
    assert rate.max() == pytest.approx(5000.0, rel=1e-6)
    c4 = simulate(Profile.ramp(20.0, rate_mm_s=20.0), ForceController(get_curve("C4")).build(1000))
    expected = get_curve("C4").force_at(c4["z_mm"])
    np.testing.assert_allclose(c4["force_des_N"], expected, atol=1e-9)
