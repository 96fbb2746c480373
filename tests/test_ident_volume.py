"""The sealed-chamber fit (V0, heat-transfer time) and the valve dead-time estimator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from pneuhaptic.errors import IdentificationError, NotFittedError
from pneuhaptic.ident.sealed import SealedChamberModel
from pneuhaptic.ident.sealed_ode import theta_from_pressure, theta_from_volume
from pneuhaptic.ident.valve_delay import ValveDelayModel, _ramp_shape
from pneuhaptic.models.force import PAPER_EQ4
from pneuhaptic.models.valve import ValveDelay
from pneuhaptic.models.volume import VolumeFit
from pneuhaptic.units import PA_PER_PSI
from pneuhaptic.units import STANDARD_ATMOSPHERE_PSIA as ATM

FS = 1000.0


def _z_profile(rate: float, depth: float = 15.0, hold: float = 4.0, rest: float = 0.5) -> np.ndarray:
    ramp = np.arange(0.0, depth, rate / FS)
    return np.concatenate([np.zeros(int(rest * FS)), ramp, np.full(int(hold * FS), depth),
                           ramp[::-1], np.zeros(int(rest * FS))])


def _swept_m3(z: np.ndarray) -> np.ndarray:
    zg = np.linspace(0.0, 20.0, 801)
    s = integrate.cumulative_trapezoid(PAPER_EQ4.d_dp(zg, 0.0) / PA_PER_PSI, zg * 1e-3, initial=0.0)
    return np.interp(z, zg, s)


def _sealed_log(v0: float, tau: float, noise_psi: float = 0.0, seed: int = 0) -> pd.DataFrame:
    """Two sealed compressions (20 and 2 mm/s) simulated by the estimator's own gas ODE."""
    rng = np.random.default_rng(seed)
    parts, t0 = [], 0.0
    for seg, rate in enumerate((20.0, 2.0)):
        z = _z_profile(rate)
        t = np.arange(z.size) / FS
        v = v0 - _swept_m3(z)
        theta = theta_from_volume(t, np.log(v), 1.4, 1.0 / tau)
        p_abs = ATM * theta * v0 / v
        p = p_abs - ATM + rng.normal(0.0, noise_psi, z.size)
        parts.append(pd.DataFrame({"time_s": t + t0, "z_mm": z, "pressure_psi": p, "segment": seg}))
        t0 += t[-1] + 1.0 / FS
    return pd.concat(parts, ignore_index=True)


def test_the_gas_ode_has_the_adiabatic_and_isothermal_limits():
    t = np.linspace(0.0, 1.0, 1001)
    v = np.linspace(70e-6, 35e-6, t.size)
    # adiabatic walls: T V^(gamma-1) constant, halving V heats by 2^0.4 = 1.32
    assert theta_from_volume(t, np.log(v), 1.4, 0.0)[-1] == pytest.approx(2 ** 0.4, rel=1e-9)
    # a 1 ms time constant against a 1 s compression keeps the gas within 0.1 % of ambient
    assert theta_from_volume(t, np.log(v), 1.4, 1000.0).max() == pytest.approx(1.0, abs=1e-3)


def test_the_inverse_ode_recovers_the_temperature_from_the_pressure():
    t = np.arange(0.0, 5.0, 1e-3)
    v = 70e-6 - 30e-6 * np.clip(t, 0, 1)
    theta = theta_from_volume(t, np.log(v), 1.4, 1.0 / 0.7)
    p = theta * 70e-6 / v * 101325.0
    back = theta_from_pressure(t, np.log(p), 1.4, 1.0 / 0.7)
    # both Heun integrations of the same energy balance: 1e-5 after 5000 steps
    np.testing.assert_allclose(back, theta, rtol=1e-5)


def test_sealed_fit_recovers_v0_and_tau_with_sensor_noise():
    m = SealedChamberModel().fit(_sealed_log(62e-6, 0.8, noise_psi=0.01))
    # 20k samples at 0.01 psi pin V0 to 0.2 % and tau to 2 % (same model as the data)
    assert m.v0_m3_ == pytest.approx(62e-6, rel=0.002)
    assert m.heat_transfer_time_s_ == pytest.approx(0.8, rel=0.02)
    assert m.rmse_psi_ == pytest.approx(0.01, rel=0.1)  # the residual is the noise
    assert 0 < m.v0_std_m3_ < 0.2e-6 and 0 < m.heat_transfer_time_std_s_ < 0.02
    # the data's own area (cubic through the inverted volume) agrees with the force model's
    inside = m.z_mm_ <= m.z_measured_mm_
    np.testing.assert_allclose(m.area_m2_[inside][5:], m.area_model_m2_[inside][5:], rtol=0.05)
    assert m.model_.method == "sealed-ode" and m.model_.polytropic_exponent == 1.4
    assert m.score(_sealed_log(62e-6, 0.8, noise_psi=0.01, seed=1)) == pytest.approx(0.01, rel=0.1)


@settings(max_examples=12, deadline=None)
@given(v0_ml=st.floats(45.0, 90.0), tau=st.floats(0.2, 5.0))
def test_sealed_fit_recovers_any_plausible_bladder(v0_ml, tau):
    m = SealedChamberModel().fit(_sealed_log(v0_ml * 1e-6, tau))
    # noise-free data from the model itself: only the optimiser's tolerance remains
    assert m.v0_m3_ == pytest.approx(v0_ml * 1e-6, rel=2e-3)
    assert m.heat_transfer_time_s_ == pytest.approx(tau, rel=1e-2)
    assert m.v_min_m3_ < m.v0_m3_ == m.v_max_m3_


def test_sealed_fit_refuses_open_valves_and_missing_rest():
    log = _sealed_log(62e-6, 0.8)
    with pytest.raises(IdentificationError, match="duty_out_pct is not 0"):
        SealedChamberModel().fit(log.assign(duty_out_pct=5.0))
    with pytest.raises(IdentificationError, match="missing column.*time_s"):
        SealedChamberModel().fit(log.drop(columns="time_s"))
    late = log[log["time_s"] > 0.49].reset_index(drop=True)
    with pytest.raises(IdentificationError, match="rest of at least 20 samples"):
        SealedChamberModel().fit(late)
    with pytest.raises(NotFittedError):
        SealedChamberModel().model_  # noqa: B018


def test_volume_fit_json_keeps_the_heat_transfer_time(tmp_path):
    m = SealedChamberModel().fit(_sealed_log(62e-6, 0.8, noise_psi=0.01))
    m.save(tmp_path / "v.json")
    back = SealedChamberModel.load(tmp_path / "v.json")
    assert isinstance(back, VolumeFit) and back.method == "sealed-ode"
    assert back.heat_transfer_time_s == pytest.approx(m.heat_transfer_time_s_, rel=1e-12)
    assert back.v0_std_m3 == pytest.approx(m.v0_std_m3_, rel=1e-12)
    np.testing.assert_allclose(back.predict([3.0, 12.0]), m.model_.predict([3.0, 12.0]))


def _step_log(td: float, t_open: float, valve: str = "in", noise: float = 0.012,
              repeats: int = 5) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    parts = []
    for seg in range(repeats):
        t = np.arange(0.0, 0.25, 1.0 / FS)
        duty = np.where(t >= 0.2 - 1e-9, 100.0, 0.0)
        sign = 1.0 if valve == "in" else -1.0
        rise = sign * 120.0 * _ramp_shape(t - 0.2, np.array(td), np.array(t_open))  # 120 psi/s
        p = (0.0 if valve == "in" else 8.0) + np.where(t >= 0.2, rise, 0.0)
        p = np.round((p + rng.normal(0, noise, t.size)) / (25 / 4096)) * (25 / 4096)
        parts.append(pd.DataFrame({"time_s": t + 0.3 * seg, "pressure_psi": p,
                                   f"duty_{valve}_pct": duty, "segment": seg}))
    return pd.concat(parts, ignore_index=True)


@pytest.mark.parametrize("valve", ["in", "out"])
def test_valve_delay_recovers_the_onset_through_the_noise(valve):
    m = ValveDelayModel(valve).fit(_step_log(4.0e-3, 5.0e-3, valve))
    # 5 steps, 1 kHz samples, 0.012 psi noise: the onset within 0.4 ms (the band crossing
    # comes 2-4 ms later: the change needs that long to exceed 5 sigma)
    assert m.dead_time_s_ == pytest.approx(4.0e-3, abs=0.4e-3)
    assert m.crossing_s_ > m.dead_time_s_ + 1e-3
    assert m.opening_time_s_ == pytest.approx(5.0e-3, abs=1.5e-3)
    assert m.band_psi_ == pytest.approx(5 * 0.012, rel=0.3)
    assert m.n_steps_ == 5 and m.dead_time_std_s_ < 1e-3


def test_valve_delay_errors_and_json(tmp_path):
    log = _step_log(4.0e-3, 5.0e-3)
    with pytest.raises(IdentificationError, match="never rises above 0"):
        ValveDelayModel("in").fit(log.assign(duty_in_pct=0.0))
    with pytest.raises(IdentificationError, match="never leaves the noise band"):
        ValveDelayModel("in").fit(log.assign(pressure_psi=0.0 * log["pressure_psi"]))
    with pytest.raises(IdentificationError, match="missing column.*duty_out_pct"):
        ValveDelayModel("out").fit(log)
    with pytest.raises(NotFittedError):
        ValveDelayModel().dead_time_s_  # noqa: B018
    m = ValveDelayModel("in").fit(log)
    m.save(tmp_path / "d.json")
    back = ValveDelayModel.load(tmp_path / "d.json")
    assert isinstance(back, ValveDelay) and back.dead_time_s == pytest.approx(m.dead_time_s_)
    assert math.isfinite(back.opening_time_s)


def _assert_same_value(back, model) -> None:
    """Field by field: the file holds mL, mm^2 and ms, so a float comes back equal to the
    rounding of the unit conversion (relative 1e-12); an unknown (NaN) comes back unknown."""
    for field in dataclasses.fields(model):
        a, b = getattr(back, field.name), getattr(model, field.name)
        if isinstance(b, float) and math.isnan(b):
            assert math.isnan(a), field.name
        elif isinstance(b, (float, np.ndarray)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0, err_msg=field.name)
        else:
            assert a == b, field.name


@pytest.mark.parametrize("name", ["sealed", "valve delay"])
def test_a_saved_fit_loads_back_as_the_same_value(name, tmp_path):
    est = (SealedChamberModel().fit(_sealed_log(62e-6, 0.8, noise_psi=0.01)) if name == "sealed"
           else ValveDelayModel("out").fit(_step_log(4.0e-3, 5.0e-3, "out")))
    est.save(tmp_path / "m.json")
    back = type(est).load(tmp_path / "m.json")
    assert type(back) is type(est).model_type is type(est.model_)
    _assert_same_value(back, est.model_)
