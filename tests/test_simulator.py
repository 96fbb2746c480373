"""Simulator: event-landing accuracy, Python controller path, batch mode, logs."""

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.control.smc import ForceController
from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.backend import bench_actuator
from pneuhaptic.sim.components import ReliefValveParams
from pneuhaptic.sim.layouts import CHANNELS
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate, simulate_batch, simulate_python
from pneuhaptic.terrain.curves import get_curve


def _benchmark_case(duration_s):
    profile = Profile.triangle(20.0, rate_mm_s=2.0)
    ctrl = ForceController(get_curve("C1")).build(1000)
    return profile, ctrl, duration_s


@pytest.mark.parametrize("duration_s", [5.0, pytest.param(20.0, marks=pytest.mark.slow)])
def test_event_landing_matches_a_5_us_fixed_step(duration_s):
    # The benchmark case (SMC on C1, 40 Hz PWM, 2 mm/s) with 1 ms steps that land on every
    # valve edge agrees with a 5 us step run to 0.1 N. The valve commands of the closed-loop
    # run are replayed in both: in closed loop a sensor reading that rounds the other way
    # near the dead zone would flip one valve decision and the runs would part for reasons
    # that have nothing to do with the integrator.
    profile, ctrl, dur = _benchmark_case(duration_s)
    loop = simulate(profile, ctrl, params=TwinParams(max_step_s=1e-3), duration_s=dur)
    n = len(loop)
    replay = OpenLoop(loop["duty_in_pct"], loop["duty_out_pct"]).build(1000, n)
    fast = simulate(profile, replay, params=TwinParams(max_step_s=1e-3), duration_s=dur)
    fine = simulate(profile, replay, params=TwinParams(max_step_s=5e-6), duration_s=dur)
    np.testing.assert_allclose(fast["force_true_N"], loop["force_true_N"], atol=1e-9)
    assert np.max(np.abs(fast["force_true_N"] - fine["force_true_N"])) < 0.1
    assert loop["duty_in_pct"].max() > 0 and loop["duty_out_pct"].max() > 0


def test_python_controller_path_agrees_with_compiled():
    profile = Profile.afs_protocol(rate_mm_s=8.0, cycles=1, hold_s=0.3)
    ctrl = ForceController(get_curve("C3")).build(1000)
    compiled = simulate(profile, ctrl, seed=3)
    step = ctrl.python_step()
    state = ctrl.state0.copy()

    def python_controller(t, meas, out):
        step(t, meas, ctrl.params, state, out)

    interpreted = simulate_python(profile, python_controller, seed=3)
    np.testing.assert_allclose(interpreted["force_N"], compiled["force_N"], atol=1e-6)
    np.testing.assert_allclose(interpreted["duty_in_pct"], compiled["duty_in_pct"], atol=1e-6)


def _batch_minus_single(ctrl, parallel: bool = True, decimate: int = 1) -> float:
    """Largest difference [in each channel's unit] between a batch row and the single run of
    its bladder, over every log channel (each bladder with its own actuator limit)."""
    profile = Profile.triangle(20.0, rate_mm_s=20.0)
    # the 3 psig bladder has a relief valve for its limit (the protection gate's condition)
    low_relief = ReliefValveParams(cracking_psig=2.5)
    params = [TwinParams(), TwinParams().replace(pwm_hz=25.0, relief_valve=low_relief)]
    acts = [bench_actuator(p, hard_limit_psig=h) for p, h in zip(params, (12.0, 3.0), strict=True)]
    channels = [c for c in CHANNELS if c != "time_s"]
    batch = simulate_batch(profile, [ctrl, ctrl], params, seed=7, channels=channels,
                           actuators=acts, parallel=parallel, decimate=decimate)
    worst = 0.0
    for i, p in enumerate(params):
        single = simulate(profile, ctrl, params=p, seed=7 + i, actuator=acts[i])
        for c in channels:
            worst = max(worst, float(np.max(np.abs(batch[c][i] - single[c][::decimate]))))
        np.testing.assert_array_equal(batch.result(i)["time_s"], single["time_s"][::decimate])
    return worst


def test_batch_rows_equal_single_runs():
    """Each row of the parallel batch is the single run with the same parameters and seed."""
    n = 2000  # 2 s of open-loop duties: the batch loop is the same tick for every kernel
    ctrl = OpenLoop(np.linspace(0, 80, n), np.linspace(60, 0, n)).build(1000, n)
    assert _batch_minus_single(ctrl) <= 1e-9
    # the serial batch (worker processes) runs the same ticks through the single loop, in
    # chunks that must continue each other exactly (decimated: every third sample)
    assert _batch_minus_single(ctrl, parallel=False) == 0.0
    assert _batch_minus_single(ctrl, parallel=False, decimate=3) == 0.0


def test_batch_refuses_what_the_single_run_refuses():
    # a twin without a relief valve whose 10 psig supply exceeds one bladder's 3 psig hard
    # limit: simulate refuses it with a person on the device, and so must its batch row
    from pneuhaptic.sim.relief import without_relief

    twin = without_relief(TwinParams())
    ctrl = OpenLoop(0.0, 0.0).build(1000, 10)
    low = bench_actuator(twin, hard_limit_psig=3.0)
    with pytest.raises(ParameterError, match="hard limit 3 psig"):
        simulate(Profile.hold(0.01), ctrl, params=twin, actuator=low)
    with pytest.raises(ParameterError, match="hard limit 3 psig"):
        simulate_batch(Profile.hold(0.01), [ctrl, ctrl], [TwinParams(), twin],
                       actuators=[bench_actuator(TwinParams()), low], parallel=False)
    with pytest.raises(ParameterError, match="decimate"):
        simulate_batch(Profile.hold(0.01), [ctrl], [TwinParams()], decimate=0)


def test_batch_refuses_channels_it_does_not_log():
    ctrl = OpenLoop(0.0, 0.0).build(1000, 10)
    with pytest.raises(ParameterError, match="pressure_kpa"):
        simulate_batch(Profile.hold(0.01), [ctrl], [TwinParams()], channels=["pressure_kpa"])
    res = simulate_batch(Profile.hold(0.01), [ctrl], [TwinParams()], parallel=False)
    with pytest.raises(KeyError, match="did not record 'status'"):
        res["status"]


@pytest.mark.slow  # compiles the parallel batch loop of the force controller (minutes cold)
def test_batch_rows_equal_single_runs_with_the_force_controller():
    assert _batch_minus_single(ForceController(get_curve("C1"), beta0_m3_s=5e-5).build(1000)) <= 1e-9


def test_nan_duty_from_a_controller_vents():
    def bad(t, meas, out):
        out[0] = np.nan
        out[1] = 2.0

    r = simulate_python(Profile.hold(0.1), bad)
    assert np.all(r["duty_in_pct"] == 0.0) and np.all(r["duty_out_pct"] == 100.0)
    assert np.all(r["status"].astype(int) & 1)


def test_result_logs_roundtrip(tmp_path):
    r = simulate(Profile.ramp(5.0, rate_mm_s=10.0), OpenLoop(30.0, 0.0).build(1000, 500))
    r.to_csv(tmp_path / "run.csv")
    r.to_parquet(tmp_path / "run.parquet")
    for name in ("run.csv", "run.parquet"):
        frame = pd.read_csv(tmp_path / name) if name.endswith("csv") else pd.read_parquet(tmp_path / name)
        assert list(frame.columns) == list(r.channels)
        np.testing.assert_allclose(frame["force_N"], r["force_N"], rtol=1e-8)
        assert (tmp_path / (name + ".json")).exists()


def test_profiles_compose_and_validate():
    p = Profile.afs_protocol(rate_mm_s=20.0, cycles=3, hold_s=1.0)
    assert p.duration_s == pytest.approx(3 * (1 + 1 + 1 + 1) + 1)
    assert p.z_mm_at(2.0) == pytest.approx(20.0)
    with pytest.raises(ParameterError, match="increase strictly"):
        Profile.from_array([0.0, 1.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ParameterError, match="in mm instead of m"):
        Profile(np.array([0.0, 1.0]), np.array([0.0, 20.0]))
    with pytest.raises(ParameterError, match="rate_mm_s"):
        Profile.ramp(10.0, rate_mm_s=-1.0)
