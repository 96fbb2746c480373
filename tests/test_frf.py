"""Chirp and stepped-sine frequency responses and the complex eq. 8 fit against known truths.

The synthetic bench: a reference chirp is sampled and held at 40 Hz (the PWM period), delayed
and passed through a known second-order system, exactly discretised at the log's rate;
the logged reference carries white input noise and the output AR(1) (serially
correlated) sensor noise.
"""

import warnings

import control
import numpy as np
import pytest
from scipy import signal

from pneuhaptic.errors import IdentificationError, PneuhapticWarning
from pneuhaptic.ident.frf_fit import bandwidth_rad_s
from pneuhaptic.ident.sweep import SecondOrderFit
from pneuhaptic.models.second_order import SecondOrderModel, second_order

ZETA, WN = 0.7, 2 * np.pi * 5.0


def chirp_log(*, zeta=ZETA, wn=WN, delay_s=0.02, duration_s=20.0, method="logarithmic", seed=0,
              fs=1000.0, hold_hz=40.0, f0=0.2, f1=25.0, input_noise=0.02, output_noise=0.02,
              ar=0.9):
    """(t, ref, out) of a 1 psi chirp about 5 psi through hold, delay and eq. 8."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, duration_s, 1 / fs)
    r = signal.chirp(t, f0, duration_s, f1, method=method)
    held = r[np.minimum((np.floor(t * hold_hz) / hold_hz * fs).round().astype(int), r.size - 1)]
    d = int(round(delay_s * fs))
    u = np.r_[np.zeros(d), held[:held.size - d]]
    num, den, _ = signal.cont2discrete(([wn**2], [1, 2 * zeta * wn, wn**2]), 1 / fs, method="zoh")
    y = signal.lfilter(num.ravel(), den, u)
    e = signal.lfilter([1], [1, -ar], rng.normal(0, output_noise * np.sqrt(1 - ar**2), t.size))
    return t, 5 + r + rng.normal(0, input_noise, t.size), 5 + y + e


TRUE_BW_HZ = float(bandwidth_rad_s(ZETA, WN)) / (2 * np.pi)


@pytest.mark.parametrize("method", ["linear", "logarithmic"])
@pytest.mark.parametrize("duration_s, delay_s", [(20.0, 0.01), (20.0, 0.03), (120.0, 0.02)])
def test_chirp_through_a_40hz_hold_gives_zeta_wn_and_bandwidth_within_5_percent(method, duration_s,
                                                                                 delay_s):
    t, ref, out = chirp_log(method=method, duration_s=duration_s, delay_s=delay_s, seed=3)
    fit = SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=0).fit(t, ref, out)
    assert fit.method_ == "chirp"
    # the acceptance: the underlying second order within 5 % (measured: within ~1 %)
    assert fit.zeta_ == pytest.approx(ZETA, rel=0.05)
    assert fit.wn_rad_s_ == pytest.approx(WN, rel=0.05)
    assert fit.bandwidth_hz_ == pytest.approx(TRUE_BW_HZ, rel=0.05)
    assert fit.delay_s_ == pytest.approx(delay_s, abs=0.002)  # 2 ms: two log samples
    assert fit.gain_ == pytest.approx(1.0, rel=0.03)
    # only bands below f_pwm / 2 and above the stated coherence threshold are kept
    assert max(p.freq_hz for p in fit.points_) < 20.0
    assert min(p.coherence for p in fit.points_) >= fit.min_coherence
    assert len(fit.points_) >= 12


def test_without_the_hold_modelled_its_lag_goes_into_the_delay():
    # the hold's half period (12.5 ms) is then part of the fitted delay
    t, ref, out = chirp_log(seed=3, delay_s=0.02)
    fit = SecondOrderFit(pwm_hz=40.0, n_resamples=0).fit(t, ref, out)
    assert fit.model_.hold_hz == 0.0
    assert fit.delay_s_ == pytest.approx(0.02 + 0.0125, abs=0.003)


def test_the_papers_magnitude_fit_stays_an_option_and_is_biased_by_the_hold():
    t, ref, out = chirp_log(seed=1)
    mag = SecondOrderFit(fit="magnitude", pwm_hz=40.0, n_resamples=0).fit(t, ref, out)
    assert mag.model_.fit == "magnitude" and mag.gain_ == 1.0 and mag.delay_s_ == 0.0
    # the hold's sinc droop (-0.9 dB at 10 Hz) is read as a lower, less resonant system:
    # why the complex fit with the hold modelled is the default
    assert abs(mag.wn_rad_s_ / WN - 1) > 0.05 or abs(mag.zeta_ / ZETA - 1) > 0.05


def test_frd_and_transfer_function_work_with_python_control():
    t, ref, out = chirp_log(seed=2)
    fit = SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=0).fit(t, ref, out)
    frd = fit.frd()
    assert isinstance(frd, control.FrequencyResponseData)
    tf = fit.transfer_function()
    assert isinstance(tf, control.TransferFunction)
    assert control.bandwidth(tf) / (2 * np.pi) == pytest.approx(fit.bandwidth_hz_, rel=1e-6)
    # a Pade approximant of the delay keeps the magnitude and adds the phase lag
    tfd = fit.transfer_function(pade_order=3)
    w = 2 * np.pi * 3.0
    assert abs(tfd(1j * w)) == pytest.approx(abs(tf(1j * w)), rel=1e-6)
    assert np.angle(tfd(1j * w) / tf(1j * w)) == pytest.approx(-w * fit.delay_s_, abs=1e-3)
    import matplotlib
    matplotlib.use("Agg")
    control.frequency_response([frd, tf]).plot()
    # the measured points lie on the fitted response within 1 dB
    f = frd.omega / (2 * np.pi)
    model = fit.model_.frequency_response(f)
    hold = (1 - np.exp(-2j * np.pi * f / 40.0)) / (2j * np.pi * f / 40.0)
    err = 20 * np.log10(np.abs(frd.frdata.ravel() / (model * hold)))
    assert np.median(np.abs(err)) < 0.2 and np.max(np.abs(err)) < 1.5  # worst: top band


def test_stepped_sine_complex_fit_recovers_delay():
    fs, rng = 1000.0, np.random.default_rng(0)
    num, den, _ = signal.cont2discrete(([WN**2], [1, 2 * ZETA * WN, WN**2]), 1 / fs, method="zoh")
    segs = []
    for f in 0.5 * 1.4 ** np.arange(11):
        n = int(round(max(6, np.ceil(f)) / f * fs))
        segs.append(np.sin(2 * np.pi * f * np.arange(n) / fs))
    r = np.concatenate([np.zeros(500)] + segs)
    u = np.r_[np.zeros(15), r[:-15]]
    y = signal.lfilter(num.ravel(), den, u) + rng.normal(0, 0.01, r.size)
    t = np.arange(r.size) / fs
    fit = SecondOrderFit(n_resamples=0).fit(t, 5 + r, 5 + y)
    assert fit.method_ == "stepped-sine"
    assert fit.zeta_ == pytest.approx(ZETA, rel=0.05)
    assert fit.wn_rad_s_ == pytest.approx(WN, rel=0.05)
    assert fit.delay_s_ == pytest.approx(0.015, abs=0.002)


def test_a_chirp_that_stops_below_the_resonance_is_refused_or_marked():
    # 0.2-1.5 Hz against wn = 5 Hz: nothing pins wn or zeta
    t, ref, out = chirp_log(f1=1.5, duration_s=30.0, wn=2 * np.pi * 15.0, seed=4, output_noise=0.01)
    with pytest.raises(IdentificationError, match=r"degenerate eq. 8 fit: .*(wn_rad_s|zeta).*record"):
        SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=0).fit(t, ref, out, source="short.csv")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=0,
                             allow_degenerate=True).fit(t, ref, out)
    assert any(issubclass(w.category, PneuhapticWarning) and "degenerate" in str(w.message)
               for w in caught)
    assert fit.degenerate_ and fit.to_json_dict()["degenerate"] == list(fit.degenerate_)
    assert "DEGENERATE" in repr(fit.model_)


def test_sweep_model_json_keeps_gain_delay_intervals_and_flags(tmp_path):
    t, ref, out = chirp_log(seed=5, duration_s=20.0, fs=200.0)
    fit = SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=100).fit(t, ref, out)
    d = fit.to_json_dict()
    assert set(d["ci95"]) == {"zeta", "wn_rad_s", "bandwidth_hz", "gain", "delay_s"}
    for k, (lo, hi) in d["ci95"].items():
        assert lo < hi
        v = fit.bandwidth_hz_ if k == "bandwidth_hz" else d[k]
        assert lo <= v <= hi, k
    fit.save(tmp_path / "s.json")
    m = SecondOrderModel.load(tmp_path / "s.json")
    assert m == fit.model_
    # simulate the fitted model: a step settles at K times the step
    tt = np.arange(0, 3, 1e-3)
    y = m.simulate(tt, np.where(tt > 0.5, 6.0, 5.0))
    assert y[0] == pytest.approx(5 * m.gain, rel=1e-6)
    assert y[-1] == pytest.approx(6 * m.gain, rel=1e-3)
    assert y[np.searchsorted(tt, 0.5 + 0.9 * m.delay_s)] == pytest.approx(5 * m.gain, rel=1e-6)


def test_eq8_interval_covers_the_truth_in_90_percent_of_50_repetitions():
    """Coverage of the bootstrap over frequencies on short synthetic chirps (200 Hz log,
    AR(1) output noise): the truth inside the 95 % interval in >= 45 of 50 seeded runs.
    Measured: zeta 50/50, wn 50/50, bandwidth 50/50, delay 47/50, gain 48/50."""
    truth = {"zeta": ZETA, "wn_rad_s": WN, "bandwidth_hz": TRUE_BW_HZ, "delay_s": 0.02, "gain": 1.0}
    hits = dict.fromkeys(truth, 0)
    for seed in range(50):
        t, ref, out = chirp_log(seed=seed, fs=200.0, f1=19.0, output_noise=0.05)
        fit = SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=200, seed=seed).fit(t, ref, out)
        for k, v in truth.items():
            lo, hi = fit.ci95_[k]
            hits[k] += lo <= v <= hi
    assert all(h >= 45 for h in hits.values()), hits


def test_second_order_closed_form_bandwidth_matches_python_control():
    for zeta in (0.2, 0.7, 1.0, 2.0):
        assert float(bandwidth_rad_s(zeta, 30.0)) == pytest.approx(
            control.bandwidth(second_order(zeta, 30.0)), rel=1e-5)


def test_auto_fit_falls_back_to_the_magnitude_when_the_phase_leads():
    # a closed-loop zero leads the phase (as on the twin's 10 Hz PWM loop): eq. 8 with a
    # delay would need a negative, non-causal delay; the complex fit sits on the delay's
    # physical bound 0 and says why; "auto" then fits the gain in dB, as the paper does
    from pneuhaptic.models.second_order import ResponsePoint

    f = np.geomspace(0.5, 12.0, 14)
    s = 2j * np.pi * f
    h = WN**2 * (1 + s / 100.0) / (s**2 + 2 * ZETA * WN * s + WN**2) / (1 + s / 300.0)
    pts = [ResponsePoint(fi, 20 * np.log10(abs(hi)), np.degrees(np.angle(hi)), 0.99)
           for fi, hi in zip(f, h, strict=True)]
    with pytest.warns(PneuhapticWarning, match="sits on its physical bound delay_s = 0"):
        bounded = SecondOrderFit(fit="complex", n_resamples=0).fit_points(pts)
    assert bounded.delay_s_ == pytest.approx(0.0, abs=1e-9)  # on the bound (1 ns: solver round-off)
    with pytest.warns(PneuhapticWarning, match="the phase leads eq. 8"):
        fit = SecondOrderFit(n_resamples=0).fit_points(pts)  # "auto" is the default
    assert fit.model_.fit == "magnitude" and fit.delay_s_ == 0.0
    assert fit.rmse_db_ < 0.3


@pytest.mark.slow
def test_a_60s_log_chirp_on_the_twin_agrees_with_the_stepped_sine():
    """The issue's case: a 60 s 0.5-20 Hz log chirp through the twin's 40 Hz PWM pressure
    loop returned zeta = 10, wn = 866 rad/s. Measured now: zeta 0.81, wn 58 rad/s,
    bandwidth 7.9 Hz (stepped sine on the twin: 0.80, 54, 7.4; the paper: 0.86, 58.5, 7.3)."""
    from pneuhaptic.control.pressure import PressureController, tune_crossover
    from pneuhaptic.procedures.sweep import identified_allocation
    from pneuhaptic.sim.params import TwinParams
    from pneuhaptic.sim.profiles import Profile
    from pneuhaptic.sim.simulate import BenchSetup, simulate

    params = TwinParams()
    fs = params.sensors.sample_rate_hz
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        alloc = identified_allocation(params)
    t = np.arange(0, 60.0, 1 / fs)
    ref = 5.0 + signal.chirp(t, 0.5, 60.0, 20.0, method="logarithmic", phi=-90)
    ctrl = PressureController(ref, tune_crossover(params.pwm_hz, params.inlet.pull_in_delay_s),
                              volume_m3=params.bladder.volume_uncompressed_m3, allocation=alloc)
    frame = simulate(Profile.hold(ref.size / fs), ctrl.build(fs), params=params,
                     setup=BenchSetup(initial_psig=5.0), seed=0).to_frame()
    n = min(len(frame), ref.size)
    fit = SecondOrderFit(pwm_hz=params.pwm_hz).fit(frame["time_s"][:n], ref[:n], frame["pressure_psi"][:n])
    assert fit.method_ == "chirp" and not fit.degenerate_
    # within 15 % of the paper's 40 Hz values (the twin is calibrated to them within ~10 %)
    assert fit.zeta_ == pytest.approx(0.86, rel=0.15)
    assert fit.wn_rad_s_ == pytest.approx(58.5, rel=0.15)
    assert fit.bandwidth_hz_ == pytest.approx(7.3, rel=0.15)
    lo, hi = fit.ci95_["bandwidth_hz"]
    assert lo < fit.bandwidth_hz_ < hi and hi - lo < 3.0


@pytest.mark.parametrize("zeta", [0.5, 0.86, 3.0])
def test_measured_bandwidth_is_the_models_minus_3db_frequency(zeta):
    # points of a known loop, 5 % apart in frequency: the model-free -3 dB frequency must be
    # python-control's bandwidth of that loop within the log-linear interpolation error
    # between neighbours (well under 1 %), underdamped to overdamped (where eq. 8's fit sits
    # on its damping bound and the design study falls back to this one)
    import control

    from pneuhaptic.ident.response import measured_bandwidth_hz
    from pneuhaptic.models.second_order import ResponsePoint

    wn = 2 * np.pi * 9.0
    sys = control.tf([wn**2], [1, 2 * zeta * wn, wn**2])
    f = 0.5 * 1.05 ** np.arange(120)
    h = control.frequency_response(sys, 2 * np.pi * f).complex.ravel()
    pts = [ResponsePoint(float(fi), float(20 * np.log10(abs(hi))), float(np.degrees(np.angle(hi))), 1.0)
           for fi, hi in zip(f, h, strict=True)]
    expected = float(control.bandwidth(sys)) / (2 * np.pi)
    assert measured_bandwidth_hz(pts) == pytest.approx(expected, rel=0.01)
    # not measurable: every point within 3 dB (the bandwidth is above the last one)
    assert np.isnan(measured_bandwidth_hz([p for p in pts if p.freq_hz < 0.5 * expected]))
