"""BenchLog: a log with its units (SI inside, the log convention at the edge), sample rate,
experiment and source; resample/select keep the units; estimators and compare take it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pneuhaptic
from pneuhaptic.errors import LogFormatError
from pneuhaptic.io.benchlog import BenchLog
from pneuhaptic.units import PA_PER_PSI


def _log(n=200, rate=100.0, seed=0, experiment="force"):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    return BenchLog.from_arrays({"time_s": t, "z_mm": 10 * np.sin(t),
                                 "pressure_psi": 5 + rng.normal(0, 0.1, n), "force_N": 50 * np.sin(t) ** 2,
                                 "duty_in_pct": np.full(n, 40.0)},
                                experiment=experiment, source="synthetic")


def test_si_inside_log_convention_at_the_edge():
    log = BenchLog.from_arrays({"time_s": [0.0, 0.01], "z_mm": [2.0, 4.0], "pressure_psi": [1.0, 2.0],
                                "flow_lpm": [60.0, 6.0], "duty_out_pct": [50.0, 100.0]})
    # 1 mm = 1e-3 m, 1 psi = 6894.757 Pa, 60 L/min = 1e-3 m^3/s, 50 % = 0.5
    assert log.si("z_mm") == pytest.approx([2e-3, 4e-3])
    assert log.si("pressure_psi") == pytest.approx([PA_PER_PSI, 2 * PA_PER_PSI])
    assert log.si("flow_lpm")[0] == pytest.approx(1e-3)
    assert log.si("duty_out_pct")[0] == pytest.approx(0.5)
    assert log["z_mm"].tolist() == pytest.approx([2.0, 4.0])
    assert list(log.to_frame(si=True).columns) == ["time_s", "z_m", "pressure_Pa", "flow_m3_s",
                                                   "duty_out_frac"]
    assert log.units["pressure_psi"].si_unit == "Pa" and log.units["pressure_psi"].unit == "psi"
    assert log.sample_rate_hz == pytest.approx(100.0)


def test_a_frame_in_other_units_is_converted_as_the_readers_do():
    log = BenchLog.from_frame(pd.DataFrame({"time_ms": [0.0, 10.0], "z_m": [0.001, 0.002],
                                            "Pressure (kPa)": [6.894757, 0.0]}))
    assert log.columns == ["time_s", "z_mm", "pressure_psi"]
    assert log["pressure_psi"][0] == pytest.approx(1.0, rel=1e-6)
    assert log["z_mm"].tolist() == pytest.approx([1.0, 2.0])
    with pytest.raises(LogFormatError, match="absolute pressure"):
        BenchLog.from_frame(pd.DataFrame({"pressure_psia": [14.7]}))
    with pytest.raises(LogFormatError, match="no unit suffix"):
        BenchLog.from_arrays({"time_s": [0.0], "pressure": [1.0]})


def test_read_applies_the_reading_rules(tmp_path):
    path = tmp_path / "lab.csv"
    pd.DataFrame({"Time (s)": np.arange(50) * 0.01, "Pressure (bar)": np.full(50, 0.5),
                  "Force [N]": np.ones(50)}).to_csv(path, sep=";", index=False, decimal=",")
    log = BenchLog.read(path, experiment="force")
    assert log.columns == ["time_s", "pressure_psi", "force_N"] and log.source == str(path)
    assert log["pressure_psi"][0] == pytest.approx(0.5e5 / PA_PER_PSI)
    # one atmosphere in a gauge-named column at rest is refused by the readers (issue 25)
    bad = tmp_path / "abs.csv"
    pd.DataFrame({"time_s": np.arange(50) * 0.01, "pressure_kPa": np.full(50, 101.3),
                  "duty_in_pct": np.zeros(50)}).to_csv(bad, index=False)
    with pytest.raises(LogFormatError, match="pressure_kPa"):
        BenchLog.read(bad)
    with pytest.raises(LogFormatError, match="experiment='bogus'"):
        BenchLog.read(path, experiment="bogus")


@settings(max_examples=40, deadline=None)
@given(rate=st.floats(20.0, 2000.0), n=st.integers(5, 300))
def test_resampling_at_the_own_rate_gives_the_log_back(rate, n):
    log = _log(n=n, rate=rate)
    back = log.resample(log.sample_rate_hz)
    assert len(back) == n and back.units == log.units
    for c in log.columns:  # the same clock: interpolation returns the samples (rounding only)
        np.testing.assert_allclose(back.si(c), log.si(c), rtol=1e-9, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(t0=st.floats(0.0, 1.9), width=st.floats(0.0, 2.0), new_rate=st.floats(5.0, 500.0))
def test_select_and_resample_keep_units_and_stay_within_the_window(t0, width, new_rate):
    log = _log()
    part = log.select(t0, t0 + width)
    t = part["time_s"].to_numpy()
    assert ((t >= t0) & (t <= t0 + width)).all()
    assert part.units == log.units and part.experiment == "force" and part.source == "synthetic"
    some = log.select(columns=["force_N"])
    assert some.columns == ["time_s", "force_N"] and some.units["force_N"] == log.units["force_N"]
    if len(part) >= 2:
        r = part.resample(new_rate)
        assert r.units == log.units
        dt = np.diff(r["time_s"].to_numpy())
        assert np.allclose(dt, 1.0 / new_rate)
        # linear interpolation stays within the samples' range
        lo, hi = part["force_N"].min(), part["force_N"].max()
        assert r["force_N"].between(lo - 1e-9, hi + 1e-9).all()


def test_pooled_logs_resample_file_by_file_and_labels_are_held():
    a = _log(n=100).to_frame().assign(source=0.0)
    b = _log(n=50, seed=1).to_frame().assign(source=1.0)
    log = BenchLog.from_frame(pd.concat([a, b], ignore_index=True))
    r = log.resample(50.0)
    assert set(np.unique(r["source"])) == {0.0, 1.0}  # labels held, not interpolated to 0.5
    assert len(r) == 50 + 25


def test_plot_labels_axes_in_words_with_units():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = _log().plot()
    try:
        labels = [ax.get_ylabel() for ax in axes]
        assert labels == ["compression [mm]", "bladder pressure (gauge) [psi]", "force [N]",
                          "inlet valve duty [%]"]
        assert axes[-1].get_xlabel() == "time [s]"
    finally:
        plt.close("all")


def test_estimators_and_compare_take_a_benchlog_a_path_or_a_frame(tmp_path):
    from pneuhaptic.data import sample_rig_dir
    from pneuhaptic.ident.compare import compare
    from pneuhaptic.ident.force import PolynomialForceModel

    path = sample_rig_dir() / "force.csv"
    log = BenchLog.read(path, experiment="force")
    frame = log.to_frame()
    by_log = PolynomialForceModel(n_resamples=0).fit_log(log)
    by_path = PolynomialForceModel(n_resamples=0).fit_log(path)
    by_arrays = PolynomialForceModel(n_resamples=0).fit(frame.z_mm, frame.pressure_psi, frame.force_N)
    for est in (by_log, by_path):  # the same samples: equal up to the SI round trip's rounding
        for k, v in by_arrays.coef_.items():
            assert est.coef_[k] == pytest.approx(v, rel=1e-9)
    raw = by_log.to_json_dict()
    a = compare("force", by_log.model_, raw, log)
    b = compare("force", by_log.model_, raw, frame)
    assert a.fit_pct == pytest.approx(b.fit_pct, rel=1e-9)
    with pytest.raises(LogFormatError, match="expected a log"):
        compare("force", by_log.model_, raw, 42)


def test_flow_estimator_fits_a_benchlog():
    from pneuhaptic.data import sample_rig_dir
    from pneuhaptic.ident.flow import PowerFlowModel

    path = sample_rig_dir() / "flow_out.csv"
    log = BenchLog.read(path, experiment="flow")
    a = PowerFlowModel("out", n_resamples=0).fit(log)
    b = PowerFlowModel("out", n_resamples=0).fit(pd.read_csv(path))
    assert a.a_ == pytest.approx(b.a_, rel=1e-6) and a.b_ == pytest.approx(b.b_, rel=1e-6)


def test_top_level_export_is_lazy():
    assert pneuhaptic.BenchLog is BenchLog
    code = "import sys, pneuhaptic; assert 'pandas' not in sys.modules; pneuhaptic.BenchLog; print('ok')"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "ok"
