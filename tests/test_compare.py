"""``pneuhaptic compare MODEL LOG``: held-out prediction scores (MATLAB compare's fit %)."""

import argparse
import contextlib
import io
import json

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.cli import compare as compare_cli
from pneuhaptic.errors import PneuhapticError
from pneuhaptic.ident.compare import compare, fit_percent, load_model
from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.ident.sweep import SecondOrderFit
from pneuhaptic.models.force import PAPER_EQ4
from pneuhaptic.models.second_order import SecondOrderModel


def _sibling(name):
    """A sibling test module (the suite runs with --import-mode=importlib, no sys.path)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(f"_{name}", Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


chirp_log = _sibling("test_frf").chirp_log
_unc = _sibling("test_uncertainty")
flow_experiment, force_experiment = _unc.flow_experiment, _unc.force_experiment


def test_fit_percent_is_matlabs_normalised_fit():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.full(4, y.mean())) == pytest.approx(0.0)
    assert fit_percent(y, y + 2.0) < 0  # an offset larger than the spread: worse than the mean
    assert np.isnan(fit_percent(np.ones(3), np.zeros(3)))


def _force_log(seed):
    z, p, f, _ = force_experiment(seed)
    return pd.DataFrame({"time_s": np.arange(z.size) * 1e-3, "z_mm": z, "pressure_psi": p, "force_N": f})


def test_force_model_predicts_a_held_out_force_log(tmp_path):
    fit = _force_log(0)
    PolynomialForceModel(n_resamples=0).fit(fit.z_mm, fit.pressure_psi, fit.force_N).save(tmp_path / "f.json")
    kind, model, raw = load_model(tmp_path / "f.json")
    assert kind == "force"
    r = compare(kind, model, raw, _force_log(1))
    # 3 N of AR(1) noise (fit 96 % against the forces' spread), the RMSE the noise
    assert r.fit_pct > 94.0
    assert 2.0 < r.rmse < 4.5 and r.unit == "N"


def test_flow_map_predicts_the_duty_of_a_held_out_flow_log(tmp_path):
    m = PowerFlowModel("in", flow_full_scale_lpm=1e3, flow_floor_lpm=0.0, settle_s=0, n_resamples=0)
    m.fit(flow_experiment(0))
    m.save(tmp_path / "flow.json")
    kind, model, raw = load_model(tmp_path / "flow.json")
    held = flow_experiment(1)
    r = compare(kind, model, raw, held, atmosphere_psia=m.atmosphere_psia)
    assert kind == "flow" and r.channel == "duty_in_pct" and r.unit == "%"
    assert r.fit_pct > 90.0 and r.rmse < 3.0  # points of duty; 2 % flow noise


def test_sweep_model_simulates_a_held_out_sweep(tmp_path):
    t, ref, out = chirp_log(seed=0, fs=200.0)
    SecondOrderFit(pwm_hz=40.0, model_hold=True, n_resamples=0).fit(t, ref, out).save(tmp_path / "s.json")
    kind, model, raw = load_model(tmp_path / "s.json")
    t, ref, out = chirp_log(seed=1, fs=200.0, duration_s=20.0, method="linear")
    r = compare(kind, model, raw, pd.DataFrame({"time_s": t, "pressure_des_psi": ref, "pressure_psi": out}))
    # the fitted hold, delay and gain are simulated; 0.02 psi of AR(1) noise remains
    assert r.fit_pct > 90.0 and r.rmse < 0.05 and r.unit == "psi"
    paper = SecondOrderModel(0.86, 58.5, 7.3)
    r2 = compare("sweep", paper, {}, pd.DataFrame({"time_s": t, "pressure_des_psi": ref,
                                                  "pressure_psi": out}))
    assert r2.fit_pct < r.fit_pct  # the wrong model predicts worse


def test_unknown_model_file_is_refused(tmp_path):
    (tmp_path / "x.json").write_text(json.dumps({"foo": 1}))
    with pytest.raises(PneuhapticError, match="not a force, flow or second-order model"):
        load_model(tmp_path / "x.json")


def _run(argv):
    parser = argparse.ArgumentParser()
    compare_cli.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = args.func(args)
    return code, out.getvalue()


def test_compare_command_prints_json_and_writes_the_plot(tmp_path):
    fit = _force_log(0)
    PolynomialForceModel(n_resamples=0).fit(fit.z_mm, fit.pressure_psi, fit.force_N).save(tmp_path / "f.json")
    _force_log(2).rename(columns={"force_N": "Force_kN"}).assign(
        Force_kN=lambda d: d.Force_kN / 1e3).to_csv(tmp_path / "held.csv", index=False)
    code, text = _run(["compare", str(tmp_path / "f.json"), str(tmp_path / "held.csv"), "--json",
                       "--plot", str(tmp_path / "cmp.png")])
    assert code == 0
    d = json.loads(text)
    assert d["model"] == "force" and d["fit_pct"] > 94.0 and d["unit"] == "N"
    assert (tmp_path / "cmp.png").stat().st_size > 1000
    code, text = _run(["compare", str(tmp_path / "f.json"), str(tmp_path / "held.csv")])
    assert "force_N fit = " in text and "RMSE" in text


def test_plot_compare_returns_its_axes():
    from matplotlib.figure import Figure

    from pneuhaptic.ident.compare import Comparison
    from pneuhaptic.report.compare import plot_compare

    ax = Figure().add_subplot()
    c = Comparison.of("force", "force_N", "N", np.arange(5.0), np.arange(5.0), np.arange(5.0) + 0.1)
    assert plot_compare(ax, c) is ax
    assert "fit" in ax.get_title()
    # the measurement is drawn on top of the prediction
    predicted, measured = ax.lines  # drawn in this order
    assert measured.get_label() == "measured" and measured.get_zorder() > predicted.get_zorder()
    assert PAPER_EQ4.predict(1.0, 1.0) > 0
