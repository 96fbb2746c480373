"""The report layer: plot_*(ax) functions draw on the Axes they are given; tables; saver."""

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.io.logs import read_log
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.report import figures, plots
from pneuhaptic.report.tables import (
    describe_protocol,
    format_controllers,
    format_summary,
    format_table1,
    summary_rows,
)
from pneuhaptic.terrain.curves import get_curve
from pneuhaptic.workflows.cases import CaseResult


@pytest.fixture(scope="module")
def force_fit(bench_dir):
    frame = read_log(bench_dir / "force.csv", required=["z_mm", "pressure_psi", "force_N"])
    return frame, PolynomialForceModel().fit(frame["z_mm"], frame["pressure_psi"], frame["force_N"])


def test_plot_force_draws_on_the_given_axes(force_fit):
    frame, model = force_fit
    ax = Figure().subplots()
    assert plots.plot_force(ax, frame, model) is ax
    levels = len(np.unique(np.round(frame["pressure_psi"])))
    assert len(ax.lines) == 2 * levels  # data and fit per pressure level
    data, fit = ax.lines[0], ax.lines[1]
    assert data.get_linestyle() == "None" and data.get_marker() == "o"
    assert fit.get_linestyle() == "--" and fit.get_color() != data.get_color()  # distinguishable
    assert [t.get_text() for t in ax.get_legend().get_texts()][-1] == "eq. 4 fit"
    assert ax.get_xlabel() == "compression z [mm]" and "R$^2$" in ax.get_title()


def test_plot_workspace_and_tracking():
    ws = Workspace.from_model(None, supply_psi=10.0)
    ax = Figure().subplots()
    assert plots.plot_workspace(ax, ws, {"C3": get_curve("C3")}) is ax
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["workspace (0-10 psi)", "C3"]
    ax = Figure().subplots()
    assert plots.plot_tracking(ax, ws, None, curve="C3", rate_mm_s=2.0, xlabel=False) is ax
    assert ax.get_xlabel() == "" and ax.get_ylabel() == "force F [N]" and not ax.lines


def test_save_figure_writes_png_and_svg(tmp_path):
    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [0, 1])
    path = figures.save_figure(fig, tmp_path / "sub" / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.with_suffix(".svg").read_text().lstrip().startswith("<?xml")


def _runs(curves, rates, n=50):
    import pandas as pd

    t = np.linspace(0, 1, n)
    frame = pd.DataFrame({"time_s": t, "q_des_lpm": t, "force_des_N": t, "force_N": t, "z_mm": t})
    return [CaseResult(c, r, 1.0, 0.5, n, frame, {"controller": {"kind": "smc"}})
            for c in curves for r in rates]


def test_time_responses_for_every_evaluated_curve(tmp_path):
    results = _runs(("C1", "C3", "my curve"), (2.0, 8.0, 20.0))
    made = figures.time_response_figures(results, tmp_path)
    assert {k: p.name for k, (p, _) in made.items()} == {
        "C1 at 2 mm/s": "time_c1_2mms.png", "C1 at 20 mm/s": "time_c1_20mms.png",
        "13": "fig13_c3_2mms.png", "14": "fig14_c3_20mms.png",  # the paper's, as experiments pick
        "my curve at 2 mm/s": "time_my_curve_2mms.png", "my curve at 20 mm/s": "time_my_curve_20mms.png"}
    assert made["13"][1].startswith("Fig. 13: ") and "C3 at 2 mm/s" in made["13"][1]
    chosen = figures.time_response_figures(results, tmp_path / "one", curves=["my curve"])
    assert list(chosen) == ["13", "14", "my curve at 2 mm/s", "my curve at 20 mm/s"]
    single = figures.time_response_figures(_runs(["C2"], [4.0]), tmp_path / "single")
    assert list(single) == ["C2 at 4 mm/s"]
    a1, a2 = Figure().subplots(2, 1)
    assert plots.plot_time_response(a1, a2, results[0], title="x") == (a1, a2)
    assert isinstance(a1, Axes) and a1.get_title() == "x" and len(a2.lines) == 2


def test_fig12_says_what_was_evaluated(tmp_path):
    assert figures.describe_runs(_runs(["C1", "C2", "C3", "C4"], [2.0, 4.0, 8.0, 20.0])) == \
        "sliding-mode control of C1-C4 at 2, 4, 8 and 20 mm/s"
    assert figures.describe_runs(_runs(["C3", "dry_sand"], [20.0])) == \
        "sliding-mode control of C3 and dry_sand at 20 mm/s"
    ws = Workspace.from_model(None, supply_psi=10.0)
    two = figures.evaluation_figures(ws, _runs(["C3", "dry_sand"], [2.0, 20.0]), tmp_path / "two",
                                    time_curves=[])
    assert "C3 and dry_sand at 2 and 20 mm/s" in two["12"][1] and "12-narrow" not in two
    made = figures.evaluation_figures(ws, _runs(["C1", "C2"], [2.0, 4.0, 8.0, 20.0]), tmp_path)
    assert made["12-narrow"][0].name == "fig12_tracking_narrow.png"
    assert not made["12-narrow"][0].with_suffix(".svg").exists()  # the phone layout is PNG only
    from PIL import Image

    wide, narrow = (Image.open(made[k][0]).size for k in ("12", "12-narrow"))
    assert narrow[0] < 0.8 * wide[0] and narrow[1] > wide[1]  # two columns, more rows


def test_table1_colours_are_explained():
    from pneuhaptic.report.sections import table1_html

    cell = {"mean_N": 2.0, "std_N": 1.0}
    doc = {"table1": {"C1": {"2": cell, "4": cell}, "mine": {"2": cell}},
           "paper": {"table1": {"C1": {"2": {"mean_N": 1.0, "std_N": 0.5},
                                       "4": {"mean_N": 8.0, "std_N": 1.0}}}}}
    doc["table1"]["C1"]["8"] = {"mean_N": 9.0, "std_N": 1.0}
    doc["paper"]["table1"]["C1"]["8"] = {"mean_N": 3.0, "std_N": 1.0}
    page = table1_html(doc)
    assert "<span class='swatch better'>green</span> at or below 1" in page
    assert "within a factor of two" in page and "<span class='swatch bad'>red</span>" in page
    # coloured by which side tracks more closely: the twin 4x better is green, not red
    assert "<td class='better' title='the twin tracks at least as closely as the paper'>0.25" in page
    assert "<td class='worse' " in page and ">2.00<" in page  # twice the paper's error
    assert "<td class='bad' " in page and ">3.00<" in page  # three times
    assert "nan" not in page and page.count("<td>-</td>") >= 4  # no paper value, no PD run


def test_provenance_is_rendered_from_the_results_or_collected(monkeypatch):
    from pneuhaptic.report import sections

    rec = {"software": "pneuhaptic", "version": "9.9", "commit": "abcdef1234567+dirty",
           "date_utc": "2026-01-02T03:04:05+00:00", "command": "pneuhaptic reproduce --quick <x>"}
    prov, recorded = sections.provenance_of({"provenance": rec})
    assert recorded and prov == rec
    line = sections.provenance_line(prov)
    assert "pneuhaptic 9.9" in line and "commit abcdef1234 (modified)" in line
    assert "2026-01-02 03:04 UTC" in line and "--quick &lt;x&gt;" in line
    block = sections.provenance_html(prov, recorded=True, timing_s={"bench": 1.25, "total": 2.0})
    assert "bench 1.2, total 2.0" in block and "Not recorded" not in block
    monkeypatch.setattr(sections._provenance, "collect", lambda: {"version": "now", "commit": None})
    prov, recorded = sections.provenance_of({})
    assert not recorded and prov["version"] == "now"
    assert "not a git checkout" in sections.provenance_line(prov)
    assert "Not recorded with these results" in sections.provenance_html(prov, recorded=False)


def test_tables_of_the_reproduction(reproduced):
    _, doc, _ = reproduced
    rows = summary_rows(doc)
    names = [r[0] for r in rows]
    assert "eq. 4 R^2" in names and "40 Hz PWM: bandwidth [Hz]" in names
    assert all(isinstance(v, float) for _, v, _, _ in rows)
    cis = {name: ci for name, _, _, ci in rows}
    assert cis["eq. 4 coefficient z"] is not None  # the bootstrap intervals reach the table
    lo, hi = cis["eq. 4 coefficient z"]
    assert lo < dict((n, v) for n, v, _, _ in rows)["eq. 4 coefficient z"] < hi
    text = format_summary(doc)
    assert text.splitlines()[0].split()[:4] == ["quantity", "twin", "paper", "diff"]
    assert "95 % interval" in text.splitlines()[0]
    assert format_table1(doc["table1"]) in text
    # the summary rows, what ran, Table 1 and, for a reproduction, Table 1 by controller
    # (issue #13)
    by_controller = format_controllers(doc["controllers"]).count("\n") + 3
    assert "Table 1 by controller" in text
    ran = describe_protocol(doc)
    assert ran in text.splitlines()
    assert ran.startswith("Ran: the quick bench protocols; 64 evaluation runs (4 controllers x 4 "
                          "curves x 4 rates), each 1 compression cycle of 20 mm with 1 s holds "
                          "(23 s at 2, 13 s at 4, 8 s at 8, 5 s at 20 mm/s)")
    assert text.count("\n") == (len(rows) + 2 + 2 + format_table1(doc["table1"]).count("\n") + 1
                                 + by_controller)


def test_long_time_responses_are_drawn_through_their_envelope():
    t = np.linspace(0, 10, 100_001)
    y = np.sin(40 * t)
    y[55_555] = 9.0  # a spike must survive
    tt, yy = plots._envelope(t, y)
    assert tt.size <= 2 * 1500 + 1500 and np.all(np.diff(tt) >= 0)
    assert yy.max() == 9.0 and yy.min() == pytest.approx(y.min(), abs=1e-6)
    short = np.arange(100.0)
    assert plots._envelope(short, short)[0] is not None and plots._envelope(short, short)[0].size == 100


def test_identified_models_predict_held_out_logs(reproduced):
    """Every identified model is scored on a log it was not fitted to (issue 12's compare):
    eq. 4 within the twin's hysteresis and noise, the duty maps within a few points."""
    from pneuhaptic.report.html import holdout_html

    _, doc, _ = reproduced
    rows = doc["holdout"]
    assert set(rows) >= {"eq. 4 force model", "eq. 6 outlet map", "eq. 7 inlet map"}
    assert rows["eq. 4 force model"]["held_out"] and rows["eq. 4 force model"]["fit_pct"] > 80.0
    assert rows["eq. 4 force model"]["rmse"] < 15.0  # N
    for name in ("eq. 6 outlet map", "eq. 7 inlet map"):
        assert rows[name]["fit_pct"] > 60.0 and rows[name]["rmse"] < 8.0  # duty points
    assert not rows["eq. 8 at 40 Hz PWM"]["held_out"]  # labelled a consistency check
    text = holdout_html(doc)
    assert "another noise seed (noise check)" in text and "consistency check" in text
    assert "held out" not in text  # a repeat with another seed is not a hold-out (issue #26)


def test_numbers_read_as_numbers():
    from pneuhaptic.report.numbers import equation, fixed, interval, sig, too_precise

    assert sig(5.8500000000000005) == "5.85" and sig(-1e-9, 2) == "-1e-09" and sig(-0.0) == "0"
    assert fixed(-0.04, 1) == "0.0" and fixed(-0.4, 0) == "0" and fixed(0.0, 1, sign=True) == "0.0"
    assert fixed(2.5, 1, sign=True) == "+2.5" and sig(None) == "-" and sig(float("nan")) == "-"
    # signs folded into the equation, never "+ -"
    assert equation([(21.52, "z"), (-2.3834, "z2"), (0.0, "zP")], times="*") == \
        "21.52*z - 2.383*z2 + 0*zP"
    assert equation([(-1.0, "z")]) == "-1 z" and interval((0.1, 2.0), words=True) == "0.1 to 2"
    assert too_precise(sig(1 / 3, 12)) == []  # capped at six digits


def test_fig8_shows_gain_and_phase_with_the_fit_and_its_band():
    from pneuhaptic.models.second_order import ResponsePoint, SecondOrderModel
    from pneuhaptic.report.bode import fit_curves, plot_bode

    # a complex fit with a 5 ms delay: the phase falls 360 * f * tau degrees below eq. 8's
    f = np.array([0.5, 1.0, 2.0, 5.0, 10.0])
    m = SecondOrderModel(0.8, 50.0, 7.0, fit="complex", delay_s=0.005, gain=1.0,
                         ci95={"zeta": (0.7, 0.9), "wn_rad_s": (45.0, 55.0)},
                         points=tuple(ResponsePoint(x, 0.0, -60.0 * x, 1.0) for x in f))
    c = fit_curves(m, f)
    s = 2j * np.pi * f
    eq8 = np.degrees(np.unwrap(np.angle(50.0**2 / (s**2 + 2 * 0.8 * 50.0 * s + 50.0**2))))
    assert c["phase_deg"] == pytest.approx(eq8 - 360.0 * f * 0.005, abs=1e-9)
    assert np.all(c["phase_lo_deg"] <= c["phase_deg"]) and np.all(c["phase_deg"] <= c["phase_hi_deg"])
    assert np.all(c["gain_hi_db"] - c["gain_lo_db"] > 0)  # the intervals give a band
    mag, ph = Figure().subplots(2, 1)
    plot_bode(mag, ph, {"40 Hz PWM": m})
    assert mag.get_ylabel() == "gain [dB]" and ph.get_ylabel() == "phase [degrees]"
    assert len(ph.collections) == 1 and ph.get_xscale() == "log"  # the band; log frequency


def test_calibrate_lists_each_parameter_once_and_flags_bounds(tmp_path):
    from pneuhaptic.report.calibrate import write_report
    from pneuhaptic.sim.params import TwinParams
    from pneuhaptic.workflows.calibrate import Calibration
    from pneuhaptic.workflows.calibrate_fit import StageResult

    v0 = "bladder.volume_uncompressed_m3"
    # V0 fitted by the volume stage, then again by the sweep stage with the line length,
    # which ends on its lower bound (0 m)
    stages = [StageResult("volume", values={v0: 70.2e-6}, start={v0: 70e-6}, std={v0: 1e-8},
                          identified={v0: True}),
              StageResult("sweep", values={v0: 70.4e-6, "line.length_m": 1e-11},
                          start={v0: 70.2e-6, "line.length_m": 0.3},
                          std={v0: 2e-8, "line.length_m": 0.2},
                          identified={v0: True, "line.length_m": False})]
    cal = Calibration(TwinParams(), stages=stages, residuals={"volume": 0.0102})
    page = write_report(cal, tmp_path).read_text()
    assert page.count(f"<td class='l'>{v0}</td>") == 1  # once, with the sweep's value
    assert "7.04e-05" in page and "volume stage gave 7.02e-05" in page
    assert "ON ITS LOWER BOUND (0)" in page and "1e-11" in page
    assert "not</i> the 95 % interval" in page and "<th>unit</th>" in page
    assert (tmp_path / "calibration.json").exists() and "<pre" not in page
