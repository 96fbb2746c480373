"""The twin's heat transfer and bench mechanisms (issue #11) on its true channels."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pneuhaptic.control.actuator import default_actuator
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.physics.lee import lee_flow_slpm
from pneuhaptic.physics.supply import SupplyParams
from pneuhaptic.sim.mechanisms import LineParams, LoadCellParams, RobotParams, ValveSpreadParams
from pneuhaptic.sim.params import BladderParams, SensorParams, TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.relief import without_relief
from pneuhaptic.sim.simulate import BenchSetup, simulate
from pneuhaptic.units import PA_PER_PSI, STD_DENSITY_KG_M3, fahrenheit_to_kelvin

QUIET = SensorParams(force_noise_n=0, force_resolution_n=0, pressure_noise_psi=0,
                     pressure_resolution_psi=0, z_noise_mm=0, z_resolution_mm=0, flow_noise_lpm=0)
T_AMB = fahrenheit_to_kelvin(70.0)
KG_S_PER_SLPM = 1e-3 / 60 * STD_DENSITY_KG_M3


def _sealed(params: TwinParams, profile: Profile):
    """Sealed valves, no relief valve, nobody on the device (a bench test)."""
    return simulate(profile, OpenLoop().build(1000, 1), params=without_relief(params),
                    person_on_device=False, actuator=default_actuator(hard_limit_psig=45.0))


# -- heat transfer ----------------------------------------------------------------------

def test_default_twin_exchanges_heat_with_finite_time() -> None:
    tau = TwinParams().bladder.heat_transfer_time_s
    assert math.isfinite(tau) and 0.1 < tau < 5.0  # seconds, as small chambers (docs)


def test_sealed_compression_then_hold_returns_to_ambient_within_five_times() -> None:
    params = TwinParams(sensors=QUIET)
    tau = params.bladder.heat_transfer_time_s
    ramp = Profile.ramp(12.0, rate_mm_s=60.0)  # 0.2 s, faster than tau: nearly adiabatic
    r = _sealed(params, ramp.then(Profile.hold(5.0 * tau + 0.1, z_mm=12.0)))
    t, temp = r["time_s"], r["temperature_K"]
    t_hold = ramp.duration_s
    # the compression heats the gas by tens of kelvin...
    assert temp.max() - T_AMB > 10.0
    # ...and five heat-transfer times into the hold it is within 1 K of ambient (issue #11)
    k5 = np.searchsorted(t, t_hold + 5.0 * tau)
    assert abs(temp[k5] - T_AMB) < 1.0
    # the relaxation at constant volume and mass is exp(-t/tau): after one tau the
    # excess is 1/e of its value at the start of the hold (2 % for the 1 ms sampling)
    k0 = np.searchsorted(t, t_hold)
    k1 = np.searchsorted(t, t[k0] + tau)
    ratio = (temp[k1] - T_AMB) / (temp[k0] - T_AMB)
    assert ratio == pytest.approx(math.exp(-1.0), rel=0.02)


def test_adiabatic_walls_keep_the_compression_heat() -> None:
    # the control case: with heat transfer off nothing cools the held gas
    params = TwinParams(sensors=QUIET, bladder=BladderParams(heat_transfer_time_s=math.inf))
    ramp = Profile.ramp(12.0, rate_mm_s=60.0)
    r = _sealed(params, ramp.then(Profile.hold(3.0, z_mm=12.0)))
    temp = r["temperature_K"]
    assert temp[-1] - T_AMB > 10.0
    assert temp[-1] == pytest.approx(temp.max(), abs=0.5)


# -- the supply --------------------------------------------------------------------------

def test_supply_droop_lowers_the_fill_flow_to_the_fixed_point() -> None:
    droop = 8.6e6 * 20  # 10 psi at 20 SLPM: large, so the effect is far above the tolerance
    base = TwinParams(sensors=QUIET)
    drooping = base.replace(supply=SupplyParams(regulator_droop_pa_s_per_kg=droop))
    prof = Profile.hold(0.2)
    r0 = simulate(prof, OpenLoop(100.0, 0.0).build(1000, 200), params=base)
    r1 = simulate(prof, OpenLoop(100.0, 0.0).build(1000, 200), params=drooping)
    k = 40  # valve fully open, bladder still far below the supply
    p_psia = r1["pressure_true_psi"][k] + base.environment.atmosphere_psia
    p_set = base.environment.atmosphere_psia + base.environment.supply_psig

    def residual(q_slpm: float) -> float:
        p_sup = p_set - droop * q_slpm * KG_S_PER_SLPM / PA_PER_PSI
        return lee_flow_slpm(p_sup, p_psia, base.inlet.lohm, 271.0, 1.0) - q_slpm

    q_exact = brentq(residual, 0.0, 50.0)
    # the logged flow is the mean over the sample; the pressure moves little in 1 ms
    assert r1["flow_in_lpm"][k] == pytest.approx(q_exact, rel=0.01)
    assert r1["flow_in_lpm"][k] < 0.9 * r0["flow_in_lpm"][k]
    # with no flow at the end the supply is back at its set pressure: the same final
    # pressure, reached later
    long = Profile.hold(3.0)
    f0 = simulate(long, OpenLoop(100.0, 0.0).build(1000, 3000), params=base)
    f1 = simulate(long, OpenLoop(100.0, 0.0).build(1000, 3000), params=drooping)
    assert f1["pressure_true_psi"][-1] == pytest.approx(f0["pressure_true_psi"][-1], abs=0.02)


# -- the robot ---------------------------------------------------------------------------

def test_compliant_robot_deflects_by_force_over_stiffness() -> None:
    k = 2e5  # N/m
    params = TwinParams(sensors=QUIET, robot=RobotParams(stiffness_n_per_m=k))
    prof = Profile.ramp(10.0, rate_mm_s=10.0).then(Profile.hold(0.5, z_mm=10.0))
    r = simulate(prof, OpenLoop(0.0, 100.0).build(1000, 1), params=params)
    # vented bladder at rest: plate = commanded - F / k (0.1 mm at 20 N), to 1 um
    z_cmd = r["z_mm"][-1]
    assert r["z_true_mm"][-1] == pytest.approx(z_cmd - r["force_true_N"][-1] / k * 1e3, abs=1e-3)
    assert z_cmd - r["z_true_mm"][-1] > 0.05  # a deflection the test can see
    rigid = simulate(prof, OpenLoop(0.0, 100.0).build(1000, 1), params=TwinParams(sensors=QUIET))
    assert rigid["z_true_mm"][-1] == pytest.approx(rigid["z_mm"][-1], abs=1e-9)


# -- the load cell -----------------------------------------------------------------------

def test_second_order_load_cell_lags_a_ramp_by_two_zeta_over_omega() -> None:
    fn, zeta = 50.0, 0.7
    params = TwinParams(sensors=QUIET, load_cell=LoadCellParams(natural_frequency_hz=fn,
                                                               damping_ratio=zeta))
    prof = (Profile.hold(0.1, z_mm=5.0).then(Profile.ramp(10.0, rate_mm_s=10.0, start_mm=5.0))
            .then(Profile.hold(0.3, z_mm=15.0)))
    r = simulate(prof, OpenLoop(0.0, 100.0).build(1000, 1), params=params)
    t, f, ft = r["time_s"], r["force_N"], r["force_true_N"]
    k = np.searchsorted(t, 0.1 + 0.5)  # mid-ramp, transients of 1/(zeta w) = 4.5 ms gone
    rate = np.gradient(ft, t)[k]
    # the steady ramp error of a second-order sensor is 2 zeta / w times the rate (the
    # discretisation holds the mean of the two samples' inputs: no extra lag)
    lag = 2 * zeta / (2 * math.pi * fn)
    assert ft[k] - f[k] == pytest.approx(rate * lag, rel=0.02)
    # at rest the cell reads the true force (DC gain 1)
    assert f[-1] == pytest.approx(ft[-1], abs=0.05)


def test_ideal_load_cell_reads_the_true_force() -> None:
    prof = Profile.ramp(10.0, rate_mm_s=10.0)
    r = simulate(prof, OpenLoop(0.0, 100.0).build(1000, 1), params=TwinParams(sensors=QUIET))
    np.testing.assert_allclose(r["force_N"], r["force_true_N"], atol=1e-12)


# -- the line ----------------------------------------------------------------------------

def test_line_delays_the_fill_by_length_over_sound_speed() -> None:
    line = LineParams(length_m=1.0, inner_diameter_m=3e-3)
    base = TwinParams(sensors=QUIET)
    # the same volume without a line: the only difference left is the transport delay
    bigger = base.replace(bladder=dataclasses.replace(
        base.bladder, volume_uncompressed_m3=base.bladder.volume_uncompressed_m3 + line.volume_m3))
    with_line = base.replace(line=line)
    prof = Profile.hold(0.3)
    r0 = simulate(prof, OpenLoop(100.0, 0.0).build(1000, 300), params=bigger)
    r1 = simulate(prof, OpenLoop(100.0, 0.0).build(1000, 300), params=with_line)
    t = r0["time_s"]
    shifted = np.interp(t - line.delay_s, t, r0["pressure_true_psi"])
    assert line.delay_s == pytest.approx(2.915e-3, rel=1e-3)
    # the 2.9 ms shift explains the difference to 1e-4 psi; unshifted it is > 0.05 psi
    np.testing.assert_allclose(r1["pressure_true_psi"], shifted, atol=2e-3)
    assert np.abs(r1["pressure_true_psi"] - r0["pressure_true_psi"]).max() > 0.05


# -- the valves --------------------------------------------------------------------------

def test_valve_spread_is_seeded_log_normal_and_off_by_default() -> None:
    valves = (TwinParams().inlet, *TwinParams().outlets)
    assert ValveSpreadParams().apply(valves) == valves
    spread = ValveSpreadParams(lohm_frac=0.1, timing_frac=0.1, seed=3)
    assert spread.apply(valves) == spread.apply(valves)  # reproducible
    logs = []
    for seed in range(300):
        got = ValveSpreadParams(lohm_frac=0.1, seed=seed).apply(valves)
        logs += [math.log(g.lohm / v.lohm) for g, v in zip(got, valves, strict=True)]
    # 900 draws of N(0, 0.1): the sample std is within 10 % of 0.1 (about 4 sigma)
    assert np.std(logs) == pytest.approx(0.1, rel=0.1)
    assert abs(np.mean(logs)) < 0.015


# -- the viscoelastic wall ---------------------------------------------------------------

def test_maxwell_branch_relaxes_after_a_ramp() -> None:
    kv, tau = 1500.0, 0.1
    params = TwinParams(sensors=QUIET, bladder=BladderParams(viscoelastic_stiffness_n_per_m=kv,
                                                             viscoelastic_time_s=tau))
    rate = 20e-3  # m/s
    ramp = Profile.ramp(10.0, rate_mm_s=rate * 1e3)
    prof = ramp.then(Profile.hold(1.0, z_mm=10.0))
    vented = OpenLoop(0.0, 100.0).build(1000, 1)  # gauge pressure 0: only the wall force
    r = simulate(prof, vented, params=params)
    ref = simulate(prof, vented, params=TwinParams(sensors=QUIET))
    t = r["time_s"]
    extra = r["force_true_N"] - ref["force_true_N"]
    # branch force at the end of a ramp of duration T: k v tau (1 - exp(-T / tau))
    s0 = kv * rate * tau * (1 - math.exp(-ramp.duration_s / tau))
    k0 = np.searchsorted(t, ramp.duration_s)
    k1 = np.searchsorted(t, ramp.duration_s + tau)
    assert extra[k0] == pytest.approx(s0, rel=0.03)
    assert extra[k1] == pytest.approx(s0 * math.exp(-1.0), rel=0.05)
    assert abs(extra[-1]) < 0.01 * s0


# -- a Table-1-length run ----------------------------------------------------------------

def test_gas_temperature_does_not_drift_over_a_table1_length_run() -> None:
    # C4 at 2 mm/s, the longest evaluation run (3 cycles, about 67 s), sliding-mode control
    from pneuhaptic.models.controller import ControllerModels
    from pneuhaptic.workflows.cases import EvaluationCase, as_curve, run_case

    params = TwinParams()
    case = EvaluationCase(as_curve("C4"), 2.0)
    res = run_case(case, params, ControllerModels())
    t = res.frame["time_s"].to_numpy()
    temp = res.frame["temperature_K"].to_numpy()
    assert t[-1] > 60.0
    # the protocol: 1 s hold, then 3 cycles of 22 s (compress 10 s, hold, release, hold).
    # Within a cycle the gas swings by about +-15 K (docs/validation.md); drift is the
    # change of the cycle mean. Tolerance 2 K, against the 50 K the gas had lost by the
    # end with adiabatic walls; the last hold ends within 2 K of ambient.
    means = [temp[(t >= 1.0 + 22.0 * c) & (t < 23.0 + 22.0 * c)].mean() for c in range(3)]
    assert max(means) - min(means) < 2.0
    assert all(abs(m - T_AMB) < 2.0 for m in means)
    assert abs(temp[-1] - T_AMB) < 2.0


def test_setup_keeps_working_with_every_mechanism_on() -> None:
    # all mechanisms at their sensitivity values together: a finite, sane closed run
    params = TwinParams(
        sensors=QUIET, supply=SupplyParams(regulator_droop_pa_s_per_kg=8.6e6,
                                           line_quadratic_pa_s2_per_kg2=8.6e9),
        robot=RobotParams(stiffness_n_per_m=2e5),
        load_cell=LoadCellParams(natural_frequency_hz=200.0, damping_ratio=0.2),
        line=LineParams(length_m=0.3), valve_spread=ValveSpreadParams(0.1, 0.1, 1),
        bladder=BladderParams(viscoelastic_stiffness_n_per_m=1500.0))
    r = simulate(Profile.triangle(15.0, rate_mm_s=20.0), OpenLoop(30.0, 20.0).build(1000, 1),
                 params=params, setup=BenchSetup())
    for ch in ("force_N", "pressure_true_psi", "temperature_K", "z_true_mm"):
        assert np.all(np.isfinite(r[ch])), ch
    assert 250.0 < r["temperature_K"].min() and r["temperature_K"].max() < 350.0
