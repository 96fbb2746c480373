"""``compare`` tells a consistency check from a validation, stays within (or warns beyond)
the model's fitted ranges, and scores the samples ``identify`` fits (issue 25 item 6)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.cli.app import main
from pneuhaptic.models.force import PAPER_EQ4


def _force_log(path, seed, *, tare_n=6.0, top_psi=10.0):
    """Compressions at six regulated pressures, each cycle starting from 40 rest samples
    (z <= 0) where the load cell reads its tare; 1.5 N of white noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for level in np.linspace(0.0, top_psi, 6):
        z = np.r_[np.full(40, -0.01), np.linspace(0.1, 20.0, 80), np.linspace(20.0, 0.1, 80)]
        p = level + rng.normal(0, 0.02, z.size)
        f = (np.where(z > 0, PAPER_EQ4.predict(np.maximum(z, 0.0), p), 0.0) + tare_n
             + rng.normal(0, 1.5, z.size))
        rows.append(pd.DataFrame({"z_mm": z, "pressure_psi": p, "force_N": f}))
    frame = pd.concat(rows, ignore_index=True)
    frame.insert(0, "time_s", np.arange(len(frame)) * 0.005)
    frame.to_csv(path, index=False)
    return path


def _json(capsys, argv):
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("tare", [False, True])
def test_the_same_file_gives_identifys_r2_as_compares_fit(tmp_path, capsys, tare):
    log = _force_log(tmp_path / "f.csv", 0)
    flag = ["--tare"] if tare else []
    code, fit = _json(capsys, ["identify", "force", str(log), "--save", str(tmp_path / "m.json"),
                               "--json", *flag])
    assert code == 0
    code, cmp = _json(capsys, ["compare", str(tmp_path / "m.json"), str(log), "--json", *flag])
    assert code == 0
    # the same samples (z > 0) and the same prediction: MATLAB's fit is 1 - sqrt(1 - R^2)
    assert cmp["n_samples"] == fit["n_samples"]
    assert cmp["fit_pct"] == pytest.approx(100 * (1 - np.sqrt(1 - fit["r2"])), abs=1e-6)
    assert cmp["log_role"] == "fitted"


def test_titles_say_fitted_held_out_or_unknown(tmp_path, capsys):
    fitted, other = _force_log(tmp_path / "a.csv", 0), _force_log(tmp_path / "b.csv", 1)
    assert main(["identify", "force", str(fitted), "--save", str(tmp_path / "m.json")]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "m.json"), str(fitted)]) == 0
    assert "fitted log (consistency check)" in capsys.readouterr().out
    png = tmp_path / "b.png"
    assert main(["compare", str(tmp_path / "m.json"), str(other), "--plot", str(png)]) == 0
    assert "held-out log (validation)" in capsys.readouterr().out
    assert png.stat().st_size > 1000
    raw = json.loads((tmp_path / "m.json").read_text())
    del raw["fitted_logs"]  # a model saved by an older version, or written by hand
    (tmp_path / "old.json").write_text(json.dumps(raw))
    code, d = _json(capsys, ["compare", str(tmp_path / "old.json"), str(fitted), "--json"])
    assert d["log_role"] == "unknown"


def test_figure_title_names_the_role(tmp_path):
    from matplotlib.figure import Figure

    from pneuhaptic.ident.compare import Comparison
    from pneuhaptic.report.compare import plot_compare

    c = Comparison.of("force", "force_N", "N", np.arange(5.0), np.arange(5.0), np.arange(5.0) + 0.1)
    ax = plot_compare(Figure().add_subplot(), c, role="held-out")
    assert "held-out log (validation)" in ax.get_title() and "fit" in ax.get_title()
    assert ax.get_ylabel() == "force [N]"


def test_beyond_the_fitted_ranges_warns_and_strict_refuses(tmp_path, capsys):
    fitted = _force_log(tmp_path / "a.csv", 0, top_psi=6.0)
    wide = _force_log(tmp_path / "b.csv", 1, top_psi=10.0)
    assert main(["identify", "force", str(fitted), "--save", str(tmp_path / "m.json")]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "m.json"), str(wide)]) == 0
    err = capsys.readouterr().err
    assert "pressure_psi outside the fitted" in err and "b.csv" in err
    assert main(["compare", str(tmp_path / "m.json"), str(wide), "--strict"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--strict" in err and "Traceback" not in err
    # within the ranges: no warning
    assert main(["compare", str(tmp_path / "m.json"), str(fitted), "--strict"]) == 0
    assert "outside" not in capsys.readouterr().err


def test_the_shared_reading_options(tmp_path, capsys):
    import argparse

    from pneuhaptic.cli import calibrate, compare, identify

    sub = argparse.ArgumentParser().add_subparsers()
    compare.add_parser(sub)
    calibrate.add_parser(sub)
    identify.add_models(identify.add_parser(sub))
    shared = {"--columns", "--resample-hz", "--tare", "--sensor-range", "--p-atm-psia"}
    for name, parser in sub.choices.items():
        if name == "identify":
            continue
        assert shared <= set(parser._option_string_actions), name
    ident = sub.choices["identify"]._subparsers._group_actions[0].choices
    for name, parser in ident.items():
        assert shared <= set(parser._option_string_actions), name
    flow = tmp_path / "flow.csv"
    pd.DataFrame({"pressure_psi": [1.0] * 30, "flow_lpm": [1.0] * 30,
                  "duty_in_pct": [50.0] * 30}).to_csv(flow)
    assert main(["identify", "flow", str(flow), "--valve", "in", "--tare"]) == 2
    assert "--tare: identify flow reads no force" in capsys.readouterr().err
