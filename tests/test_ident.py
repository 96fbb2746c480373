"""Identification recovers known truths, and on the twin's bench logs gives the paper's models."""

import warnings

import control
import numpy as np
import pandas as pd
import pytest
from scipy import signal

from pneuhaptic.errors import IdentificationError, PneuhapticWarning
from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.ident.sealed import SealedChamberModel
from pneuhaptic.ident.sweep import SecondOrderFit, second_order
from pneuhaptic.ident.volume import VolumeModel
from pneuhaptic.io.logs import read_log
from pneuhaptic.models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP, FlowMap
from pneuhaptic.models.force import PAPER_EQ4
from pneuhaptic.physics.lee import lohm_drive
from pneuhaptic.procedures import catalog as pr
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.units import PA_PER_PSI
from pneuhaptic.units import STANDARD_ATMOSPHERE_PSIA as ATM

PAPER = {"z": 21.52, "z2": -2.245, "zP": 3.028, "z3": 0.07648, "z2P": -0.1165}


# ------------------------------------------------------------------ synthetic truths
def test_force_fit_recovers_a_known_polynomial_with_noise_and_hysteresis():
    rng = np.random.default_rng(0)
    z = np.tile(np.concatenate([np.linspace(0, 20, 500), np.linspace(20, 0, 500)]), 11)
    p = np.repeat(np.arange(11.0), 1000)
    loading = np.tile(np.r_[np.ones(500), -np.ones(500)], 11)
    f = PAPER_EQ4.predict(z, p) + 3.0 * loading * (z > 0) + rng.normal(0, 1.0, z.size)
    m = PolynomialForceModel().fit(z, p, f)
    # symmetric hysteresis averages out; 11k samples at 1 N noise pin each term tightly
    for k, v in PAPER.items():
        assert m.coef_[k] == pytest.approx(v, rel=0.02, abs=0.005)
        lo, hi = m.ci95_[k]
        assert lo < m.coef_[k] < hi
    assert 0.99 < m.r2_ < 1.0
    assert m.predict(0.0, 5.0) == 0.0


def test_force_fit_refuses_unidentifiable_pressure_terms():
    z = np.linspace(0, 20, 200)
    with pytest.raises(IdentificationError, match="span only 0.497 psi"):
        PolynomialForceModel().fit(z, np.full(200, 3.0) + np.linspace(0, 0.5, 200), 20 * z)


def test_force_model_json_roundtrip(tmp_path):
    z = np.linspace(0.1, 20, 300)
    p = np.tile([0.0, 5.0, 10.0], 100)
    m = PolynomialForceModel().fit(z, p, PAPER_EQ4.predict(z, p))
    m.save(tmp_path / "f.json")
    m2 = PolynomialForceModel.load(tmp_path / "f.json")
    np.testing.assert_allclose(m2.predict(z, p), m.predict(z, p), rtol=1e-12)


def _synthetic_flow_log(fmap: FlowMap, valve: str, rng):
    duty = rng.uniform(fmap.c + 3, 100, 4000)
    p = rng.uniform(1.0, 10.0, duty.size)  # psig
    lohm = fmap.lohm(duty)
    if valve == "out":
        drive = np.array([lohm_drive(pi + ATM, ATM, 271.0, 1.0) for pi in p])
    else:
        drive = np.array([lohm_drive(10.0 + ATM, pi + ATM, 271.0, 1.0) for pi in p])
    flow = drive / lohm * (1 + rng.normal(0, 0.005, duty.size))
    col = "duty_out_pct" if valve == "out" else "duty_in_pct"
    return pd.DataFrame({"time_s": np.arange(duty.size) * 1e-3, "pressure_psi": p,
                         "flow_lpm": flow, col: duty, "supply_psi": 10.0})


@pytest.mark.parametrize("fmap, valve", [(PAPER_OUTLET_MAP, "out"), (PAPER_INLET_MAP, "in")])
def test_flow_fit_recovers_a_known_power_law(fmap, valve):
    frame = _synthetic_flow_log(fmap, valve, np.random.default_rng(1))
    m = PowerFlowModel(valve, flow_full_scale_lpm=1e3, flow_floor_lpm=0.0, settle_s=0).fit(frame)
    # 0.5 % flow noise: the exponent to 2 %, the dead band to half a duty point
    assert m.b_ == pytest.approx(fmap.b, rel=0.02)
    assert m.c_ == pytest.approx(fmap.c, abs=0.5)
    assert m.rmse_pct_ < 0.5


def test_flow_fit_counts_saturated_meter_and_refuses_no_flow():
    frame = _synthetic_flow_log(PAPER_OUTLET_MAP, "out", np.random.default_rng(2))
    with pytest.warns(PneuhapticWarning, match="saturated"):
        m = PowerFlowModel("out", settle_s=0).fit(frame)
    assert m.selection_.n_saturated > 0
    frame["flow_lpm"] = 0.1
    with pytest.raises(IdentificationError, match="measurable flow"):
        PowerFlowModel("out").fit(frame)


def _second_order_log(zeta, wn, freqs, *, noise=0.01, offset=5.0, fs=1000.0):
    ref, _ = pr.stepped_sine(freqs, offset_psi=offset, amplitude_psi=1.0, sample_hz=fs)
    t = np.arange(ref.size) / fs
    sys = signal.lti([wn**2], [1, 2 * zeta * wn, wn**2])
    _, y, _ = signal.lsim(sys, ref - offset, t)
    rng = np.random.default_rng(3)
    return t, ref, y + offset + 0.3 + rng.normal(0, noise, t.size)  # sensor offset 0.3 psi


def test_sweep_fit_recovers_a_known_second_order_system():
    freqs = 0.5 * 1.25 ** np.arange(22)
    t, ref, out = _second_order_log(0.86, 58.5, freqs)
    fit = SecondOrderFit().fit(t, ref, out)
    assert fit.method_ == "stepped-sine"
    assert fit.zeta_ == pytest.approx(0.86, rel=0.02)
    assert fit.wn_rad_s_ == pytest.approx(58.5, rel=0.01)
    # the paper's 7.3 Hz for (0.86, 58.5), and python-control agrees on the fitted system
    assert fit.bandwidth_hz_ == pytest.approx(7.3, abs=0.1)
    bw = control.bandwidth(second_order(fit.zeta_, fit.wn_rad_s_)) / (2 * np.pi)
    assert fit.bandwidth_hz_ == pytest.approx(bw, rel=1e-9)
    phases = [p.phase_deg for p in fit.points_]
    assert phases[0] > -10 and min(phases) < -90


def test_sweep_fit_from_a_chirp():
    fs = 1000.0
    t = np.arange(0, 30, 1 / fs)
    ref = 5 + signal.chirp(t, 0.2, t[-1], 25.0, method="logarithmic")
    sys = signal.lti([60.0**2], [1, 2 * 0.7 * 60.0, 60.0**2])
    _, y, _ = signal.lsim(sys, ref - 5, t)
    fit = SecondOrderFit().fit(t, ref, y + 5 + np.random.default_rng(4).normal(0, 0.005, t.size))
    assert fit.method_ == "chirp"
    assert fit.zeta_ == pytest.approx(0.7, rel=0.08)
    assert fit.wn_rad_s_ == pytest.approx(60.0, rel=0.05)


def test_sweep_with_too_few_frequencies_is_refused():
    t, ref, out = _second_order_log(0.8, 50.0, [1.0, 2.0])
    with pytest.raises(IdentificationError, match="at least 3"):
        SecondOrderFit().fit(t, ref, out, method="stepped")


def test_volume_fit_recovers_v0_from_a_sealed_isothermal_compression():
    z = np.linspace(0, 18, 400)
    v0 = 80e-6
    area_int = (3.028 * z**2 / 2 - 0.1165 * z**3 / 3) / PA_PER_PSI * 1e-3
    p_abs = ATM * v0 / (v0 - area_int)
    m = VolumeModel(polytropic_exponent=1.0).fit(z, p_abs - ATM)
    assert m.v0_m3_ == pytest.approx(v0, rel=1e-3)
    assert m.v_min_m3_ == pytest.approx(v0 - area_int[-1], rel=2e-3)
    # area from the data alone agrees with the force model's dF/dP
    np.testing.assert_allclose(m.area_m2_[5:-5], m.area_model_m2_[5:-5], rtol=0.03)


# ------------------------------------------------------------------ on the twin
def test_twin_force_bench_gives_eq4_and_its_r2(force_log):
    f = force_log.frame
    m = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"])
    # R^2 of the twin's data near the paper's 0.988 (hysteresis, noise, unmodelled z^3 P)
    assert m.r2_ == pytest.approx(0.988, abs=0.004)
    # coefficients within 6 % of eq. 4 (the z^3 P term is absorbed by z2P and z3)
    for k, v in PAPER.items():
        assert m.coef_[k] == pytest.approx(v, rel=0.06)


@pytest.fixture(scope="module")
def twin_flow_models():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        out = PowerFlowModel("out").fit(pr.outlet_flow_test().frame)
        inl = PowerFlowModel("in").fit(pr.inlet_flow_test().frame)
    return out, inl


def test_twin_flow_maps_predict_the_papers_duties(twin_flow_models):
    # The maps the paper's procedure identifies on the twin predict nearly the duty that
    # eqs. 6-7 predict over the twin's own samples: RMS difference below 5 duty points
    # (coefficients a, b, c themselves trade off against each other).
    for m, paper in zip(twin_flow_models, (PAPER_OUTLET_MAP, PAPER_INLET_MAP), strict=True):
        ours = m.predict(m.lohm_)
        theirs = paper.duty_pct(m.lohm_)
        assert np.sqrt(np.mean((ours - theirs) ** 2)) < 5.0
        assert np.sqrt(np.mean((theirs - m.duty_) ** 2)) < 5.0
        assert m.rmse_pct_ < 4.0


def test_twin_bandwidth_at_40hz_is_the_papers():
    log = pr.sweep_test(TwinParams(pwm_hz=40.0))
    f = log.frame
    fit = SecondOrderFit().fit(f["time_s"], f["pressure_des_psi"], f["pressure_psi"])
    # paper: 7.3 Hz, zeta 0.86, wn 58.5 rad/s. The twin: 7.4 Hz with a better damped,
    # faster-pole fit (zeta ~1.0, wn ~73 rad/s): the PWM dead time shapes the response
    # differently from a pure second-order system.
    assert fit.bandwidth_hz_ == pytest.approx(7.3, abs=1.0)
    assert fit.zeta_ == pytest.approx(0.86, abs=0.25)
    assert fit.wn_rad_s_ == pytest.approx(58.5, rel=0.3)


@pytest.mark.slow
def test_twin_bandwidth_falls_with_pwm_frequency():
    bws = {}
    for hz in (10.0, 25.0, 40.0):
        f = pr.sweep_test(TwinParams(pwm_hz=hz)).frame
        bws[hz] = SecondOrderFit().fit(f["time_s"], f["pressure_des_psi"], f["pressure_psi"]).bandwidth_hz_
    assert bws[10.0] < bws[25.0] < bws[40.0]


def test_twin_volume_test_gives_the_twins_volume(bench_dir):
    # one sealed compression (5 mm/s, short holds): the sealed-chamber fit simulates the gas
    # with its heat exchange, so V0 comes out right whatever the heat-transfer time
    f = read_log(bench_dir / "volume.csv", required=["time_s", "z_mm", "pressure_psi"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)  # tau is loose from one rate
        m = SealedChamberModel().fit(f)
    twin = TwinParams().bladder.volume_uncompressed_m3
    assert m.v0_m3_ == pytest.approx(twin, rel=0.02)
    assert 20e-6 < m.v_min_m3_ < 35e-6


def test_the_polytropic_shortcut_is_biased_when_the_walls_exchange_heat():
    # a 4 s compression of a bladder whose gas relaxes in 0.6 s is far from adiabatic:
    # assuming n = 1.4 overstates V0 by more than 10 %; the sealed-chamber fit does not
    import dataclasses

    p = TwinParams()
    p = p.replace(bladder=dataclasses.replace(p.bladder, heat_transfer_time_s=0.6))
    f = pr.volume_test(p, quick=True).frame
    poly = VolumeModel(polytropic_exponent=1.4).fit(f["z_mm"], f["pressure_psi"])
    assert poly.v0_m3_ > 1.10 * p.bladder.volume_uncompressed_m3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        ode = SealedChamberModel().fit(f)
    assert ode.v0_m3_ == pytest.approx(p.bladder.volume_uncompressed_m3, rel=0.02)
