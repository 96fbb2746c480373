"""``pneuhaptic calibrate``: the twin's parameters recovered from bench logs of a twin.

The logs are made by the bench procedures on a twin whose parameters we know, so the fit
can be scored against the truth. Tolerances are set by the sensor noise of the quick
protocols (a few seconds of flow at 0.05 L/min noise, pressure at 0.01 psi) and the
smoothing of the replayed compression; the standard deviations that calibrate reports
are lower bounds (correlated residuals), so the tolerances are stated here, not taken
from them.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pneuhaptic.cli import main
from pneuhaptic.control.smc import ForceController
from pneuhaptic.procedures import catalog as pr
from pneuhaptic.procedures.log import log_frame
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
from pneuhaptic.terrain.curves import get_curve
from pneuhaptic.workflows.calibrate import calibrate
from pneuhaptic.workflows.calibrate_space import apply, get

BASE = TwinParams()
#: The perturbed twin ("your rig"): each parameter 15-40 % off the default.
PERTURBED = {
    "bladder.volume_uncompressed_m3": 1.25,
    "bladder.heat_transfer_time_s": 1.4,
    "inlet.lohm": 1.2,
    "outlets.lohm": 0.85,
    "inlet.coil_rise_time_s": 1.3,
    "outlets.opening_time_s": 1.2,
}
#: Relative tolerance of each recovered parameter and why.
TOLERANCE = {
    # the sealed compression pins V0 to the pressure noise over ~20 psi (0.1 %); the
    # smoothed replay profile and the area curve add a few tenths of a percent
    "bladder.volume_uncompressed_m3": 0.02,
    # the heat-transfer time shows only in the 0.5 s holds of the quick protocol
    "bladder.heat_transfer_time_s": 0.2,
    "inlet.lohm": 0.03,
    "outlets.lohm": 0.03,
    # switching times trade off against each other a little (dead band vs lift)
    "inlet.coil_rise_time_s": 0.1,
    "outlets.opening_time_s": 0.1,
}


def _truth() -> TwinParams:
    return apply(BASE, {k: get(BASE, k) * f for k, f in PERTURBED.items()})


def _logs(params: TwinParams) -> dict:
    return {"volume": pr.volume_test(params, quick=True).frame,
            "flow_in": pr.inlet_flow_test(params, quick=True).frame,
            "flow_out": pr.outlet_flow_test(params, quick=True, levels_psi=(10.0, 4.0)).frame}


@pytest.fixture(scope="module")
def perturbed():
    truth = _truth()
    return truth, calibrate(_logs(truth))


def test_recovers_perturbed_parameters(perturbed):
    truth, cal = perturbed
    fitted = {k: v for s in cal.stages for k, v in s.values.items()}
    for name, tol in TOLERANCE.items():
        true = get(truth, name)
        assert abs(fitted[name] / true - 1.0) < tol, (name, true, fitted[name])
        # and the fit moved away from the default towards the truth
        assert abs(fitted[name] - true) < abs(get(BASE, name) - true)
    assert not set(TOLERANCE) & set(cal.unidentified)
    # the flags mean something: every knob called identified (the unperturbed switching
    # times included) is within 10 % of the truth; the ones flagged may be anywhere
    for s in cal.stages:
        for name, ok in s.identified.items():
            if ok:
                assert abs(s.values[name] / get(truth, name) - 1.0) < 0.1, (name, s.values[name])
    # residuals at the sensor noise (0.01 psi pressure, 0.05 L/min flow): the twin
    # reproduces the logs (a consistency check: it was fitted to them)
    assert cal.residuals["volume"] < 0.03
    assert cal.residuals["flow_in"] < 0.1
    assert cal.residuals["flow_out"] < 0.1
    # no force log: the force model is not calibrated and says which log would do it
    assert cal.not_calibrated["bladder.force_poly_mm_psi[2]"] == "--force"


def test_holdout_open_loop_log_is_predicted(perturbed):
    """A held-out run (never fitted): duty pulses while the robot compresses the bladder."""
    from pneuhaptic.control.openloop import OpenLoop
    from pneuhaptic.workflows.calibrate import holdout_fit, replays_of

    truth, cal = perturbed
    fs = truth.sensors.sample_rate_hz
    profile = Profile.triangle(15.0, rate_mm_s=10.0)
    n = int(round(profile.duration_s * fs))
    t = np.arange(n) / fs
    d_in = np.where(np.sin(2 * np.pi * 0.7 * t) > 0.3, 60.0, 0.0)
    d_out = np.where(np.sin(2 * np.pi * 0.7 * t) < -0.5, 50.0, 0.0)
    track = log_frame(simulate(profile, OpenLoop(d_in, d_out).build(fs, n), params=truth,
                               seed=7))
    reps = replays_of({"holdout": track}, BASE)["holdout"]
    fit = holdout_fit(cal.params, reps)
    default = holdout_fit(BASE, reps)
    # the force comes from the default eq. 4 (no force log here, the same as the truth's)
    # and the calibrated valves and volume: 95 % of MATLAB's compare fit, far better
    # than the default twin
    assert fit["fit_pct"] > 95.0, fit
    assert fit["fit_pct"] > default["fit_pct"] + 5.0, (fit, default)


@pytest.mark.slow
def test_holdout_tracking_log_is_predicted(perturbed):
    """A closed-loop tracking run (never fitted) replayed on the calibrated twin."""
    from pneuhaptic.workflows.calibrate import holdout_fit, replays_of

    truth, cal = perturbed
    ctrl = ForceController(get_curve("C1")).build(truth.sensors.sample_rate_hz)
    track = log_frame(simulate(Profile.triangle(20.0, rate_mm_s=5.0), ctrl, params=truth, seed=7))
    reps = replays_of({"holdout": track}, BASE)["holdout"]
    fit = holdout_fit(cal.params, reps)
    default = holdout_fit(BASE, reps)
    # the force comes from the default eq. 4 (no force log here) and the calibrated
    # valves and volume: 90 % of MATLAB's compare fit, and better than the default twin
    assert fit["fit_pct"] > 90.0, fit
    assert fit["fit_pct"] > default["fit_pct"], (fit, default)


def test_dead_band_fill_leaves_the_inlet_unidentified():
    """Fills at 10 % duty (inside the 16 % dead band) pass no air: no Lohm rating."""
    log = pr.inlet_flow_test(BASE, quick=True, duties_pct=(10.0,)).frame
    cal = calibrate({"flow_in": log})
    assert "inlet.lohm" in cal.unidentified
    full = calibrate({"flow_in": pr.inlet_flow_test(BASE, quick=True,
                                                    duties_pct=(60.0, 100.0)).frame})
    assert "inlet.lohm" not in full.unidentified
    # the default twin's own log: its Lohm rating comes back within 3 %
    got = full.stages[0].values["inlet.lohm"]
    assert abs(got / BASE.inlet.lohm - 1.0) < 0.03


def test_step_log_pins_the_pull_in_times():
    """Inlet and outlet duty steps (procedures.step) of a twin with slower inlet and faster
    outlet coils: the pull-in delays come back within 5 % (1 ms sampling of a ~4 ms delay,
    averaged over the repeats)."""
    import pandas as pd

    from pneuhaptic.procedures.step import step_test

    truth = apply(BASE, {"inlet.coil_rise_time_s": BASE.inlet.coil_rise_time_s * 1.3,
                         "outlets.coil_rise_time_s": BASE.outlets[0].coil_rise_time_s * 0.8})
    a = step_test(truth, valve="in", quick=True).frame
    b = step_test(truth, valve="out", quick=True).frame
    b["segment"] += a["segment"].max() + 1
    b["time_s"] += a["time_s"].max() + 1e-3
    cal = calibrate({"step": pd.concat([a, b], ignore_index=True)})
    for name in ("inlet.coil_rise_time_s", "outlets.coil_rise_time_s"):
        got = cal.stages[0].values[name]
        assert abs(got / get(truth, name) - 1.0) < 0.05, (name, got)
    assert cal.residuals["step"] < 0.02  # psi; the transducer noise is 0.01 psi


def _write(tmp_path, name, frame):
    path = tmp_path / f"{name}.csv"
    frame.to_csv(path, index=False)
    return path


def test_cli_end_to_end(tmp_path, capsys):
    vol = _write(tmp_path, "volume", pr.volume_test(BASE, quick=True).frame)
    out = tmp_path / "twin.toml"
    code = main(["calibrate", "--volume", str(vol), "--out", str(out), "--report",
                 str(tmp_path / "rep"), "--json"])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(stdout)
    assert set(doc) >= {"params", "residuals", "uncertainty", "holdout", "unidentified",
                        "not_calibrated"}
    twin = TwinParams.load(out)  # what --params reads
    v0 = twin.bladder.volume_uncompressed_m3
    # the default twin's own sealed compression: V0 back within 2 % (pressure noise)
    assert abs(v0 / BASE.bladder.volume_uncompressed_m3 - 1.0) < 0.02
    assert doc["uncertainty"]["bladder.volume_uncompressed_m3"] < 0.01 * v0
    assert doc["not_calibrated"]["inlet.lohm"] == "--flow-in"
    assert (tmp_path / "rep" / "index.html").exists()
    assert (tmp_path / "rep" / "volume.png").stat().st_size > 1000


def test_cli_bad_input_one_line(tmp_path, capsys):
    frame = pr.volume_test(BASE, quick=True).frame.drop(columns=["pressure_psi"])
    bad = _write(tmp_path, "bad", frame)
    code = main(["calibrate", "--volume", str(bad), "--out", str(tmp_path / "t.toml")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "bad.csv" in err and "pressure_psi" in err
    code = main(["calibrate", "--out", str(tmp_path / "t.toml")])
    err = capsys.readouterr().err
    assert code == 2 and "--force" in err and "no log" in err
    # a log at 500 Hz against the twin's 1 kHz: named, with what to do
    slow = pr.volume_test(BASE, quick=True).frame.iloc[::2]
    code = main(["calibrate", "--volume", str(_write(tmp_path, "slow", slow)), "--out",
                 str(tmp_path / "t.toml")])
    err = capsys.readouterr().err
    assert code == 2 and "slow.csv" in err and "time_s" in err and "1000 Hz" in err


@pytest.mark.slow
def test_default_twin_own_logs():
    """Every quick protocol of the default twin, calibrated from the default: each knob it
    calls identified is back within 10 %, the others are listed, and every log's residual
    is at its sensor noise. The force polynomial is checked as a surface: its z^2 P and
    z^3 P terms trade against each other (docs/calibrate.md, Limits)."""
    logs = {"force": pr.force_test(BASE, quick=True).frame, **_logs(BASE),
            "sweep": pr.sweep_test(BASE, quick=True).frame}
    cal = calibrate(logs)
    for s in cal.stages:
        for name, ok in s.identified.items():
            true, got = get(BASE, name), s.values[name]
            if ok and "force_" not in name:
                assert abs(got - true) < 0.1 * max(abs(true), 1e-6), name
    assert _surface_error(cal.params, BASE) < 1.0  # N, twice the load cell noise
    assert set(cal.unidentified) <= {k for s in cal.stages for k in s.values}
    assert cal.residuals["force"] < 0.7  # N; load cell noise 0.5 N, 0.1 N steps
    assert cal.residuals["volume"] < 0.02 and cal.residuals["flow_in"] < 0.1


def _rms(params: TwinParams, reps) -> float:
    """RMS of a twin's noise-free replays minus the log over the masked samples [channel unit]."""
    from pneuhaptic.workflows.calibrate_sim import quiet, run_replay

    e = [(run_replay(r, [quiet(params)])[0] - r.target)[r.mask] for r in reps]
    return float(np.sqrt(np.mean(np.concatenate(e) ** 2)))


def test_line_length_is_confounded_and_the_total_volume_identified(tmp_path):
    """A twin with a 0.4 m line (else the default), calibrated from the default (no line)
    on its sweep and sealed compression: the sealed compression sees V0 + the line's volume
    as one gas volume and the line's 1.2 ms transport delay hides in the sweep's residual
    floor, so the line length must be reported confounded (not identified) and the total
    volume must come back."""
    from pneuhaptic.workflows.calibrate import replays_of

    truth = apply(BASE, {"line.length_m": 0.4})
    logs = {"sweep": pr.sweep_test(truth, quick=True).frame,
            "volume": pr.volume_test(truth, quick=True).frame}
    cal = calibrate(logs)
    assert "line.length_m" in cal.unidentified
    assert cal.confounded["line.length_m"] == ["bladder.volume_uncompressed_m3"]
    doc = json.loads(json.dumps(cal.to_json()))  # the --json object, as printed
    total = doc["combinations"]["gas_volume_mL"]
    true_ml = (70e-6 + np.pi / 4 * 3e-3**2 * 0.4) * 1e6  # 70 mL bladder + 2.83 mL of tube
    # the sealed compression pins the gas volume to ~0.1 % (0.01 psi over ~20 psi); 2 %
    # leaves room for the smoothed replay profile and the area curve (as V0 above), and is
    # below the 3.9 % the tube adds, so a fit that lost the tube's volume would fail
    assert abs(total["value"] / true_ml - 1.0) < 0.02, total
    assert total["identified"]
    # no step log: the dead times (pull-in + transport delay) are not claimed
    assert not doc["combinations"]["inlet_dead_time_ms"]["identified"]
    # the calibrated twin reproduces the sweep log as well as the true twin does (the
    # open-loop window replay leaves ~0.08 psi even on the truth; a consistency check)
    reps = replays_of({"sweep": logs["sweep"]}, BASE)["sweep"]
    assert cal.residuals["sweep"] < 1.5 * _rms(truth, reps), (cal.residuals, _rms(truth, reps))
    # the report says it too
    from pneuhaptic.report.calibrate import write_report

    page = write_report(cal, tmp_path).read_text()
    assert "confounded with bladder.volume_uncompressed_m3" in page and "gas_volume_mL" in page


@pytest.mark.slow
def test_sweep_stage_keeps_the_sealed_volume():
    """Line length and V0 fitted to the sweep and the sealed compression together: the
    compression's residual stays at the transducer noise (the line's volume is traded
    against V0, not added to it)."""
    truth = apply(BASE, {"line.length_m": 0.4})
    logs = {"sweep": pr.sweep_test(truth, quick=True).frame,
            "volume": pr.volume_test(truth, quick=True).frame}
    cal = calibrate(logs, start=apply(BASE, {"line.length_m": 0.3}))
    assert cal.residuals["volume"] < 0.02  # psi; noise 0.01 psi
    line_m3 = np.pi * 1.5e-3**2
    total = get(cal.params, "bladder.volume_uncompressed_m3") + line_m3 * get(cal.params, "line.length_m")
    assert abs(total / (70e-6 + line_m3 * 0.4) - 1.0) < 0.01
    # started at 0.3 m, the split is not determined: the line is reported confounded
    assert "line.length_m" in cal.confounded


def _surface_error(a: TwinParams, b: TwinParams) -> float:
    """Largest difference of the quasi-static force over 1-19 mm and 0-10 psi [N]."""
    z, p = np.meshgrid(np.linspace(1.0, 19.0, 10), np.linspace(0.0, 10.0, 5))

    def f(t):
        c = t.bladder.force_poly_mm_psi
        return (c[0] * z + c[1] * z**2 + c[2] * z * p + c[3] * z**3 + c[4] * z**2 * p
                + t.bladder.force_z3p_n_per_mm3_psi * z**3 * p)
    return float(np.max(np.abs(f(a) - f(b))))


@pytest.mark.slow
def test_force_stage_recovers_the_force_polynomial():
    truth = _truth()
    cal = calibrate({"force": pr.force_test(truth, quick=True).frame})
    twin = cal.params
    # quasi-static force within 1 N (twice the load cell noise) over the workspace
    assert _surface_error(twin, truth) < 1.0
    # the load cell noise comes back from the residual (0.5 N)
    assert abs(twin.sensors.force_noise_n - 0.5) < 0.15
