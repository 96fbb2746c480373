"""The report layer: plot_*(ax) functions draw on the Axes they are given; tables; saver."""

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from pneuhaptic.experiments.cases import CaseResult
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.io.logs import read_log
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.report import figures, plots
from pneuhaptic.report.tables import format_summary, format_table1, summary_rows
from pneuhaptic.terrain.curves import get_curve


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
    assert ax.get_xlabel() == "compression z [mm]" and "R$^2$" in ax.get_title()


def test_plot_workspace_and_tracking():
    ws = Workspace.from_model(None, supply_psi=10.0)
    ax = Figure().subplots()
    assert plots.plot_workspace(ax, ws, {"C3": get_curve("C3")}) is ax
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["workspace (0-10 psi)", "C3"]
    ax = Figure().subplots()
    assert plots.plot_tracking(ax, ws, None, curve="C3", rate_mm_s=2.0, xlabel=False) is ax
    assert ax.get_xlabel() == "" and ax.get_ylabel() == "F [N]" and not ax.lines


def test_save_figure_writes_png_and_svg(tmp_path):
    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [0, 1])
    path = figures.save_figure(fig, tmp_path / "sub" / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.with_suffix(".svg").read_text().lstrip().startswith("<?xml")


def test_time_response_figures_follow_the_experiments_choice(tmp_path):
    import pandas as pd

    t = np.linspace(0, 1, 50)
    frame = pd.DataFrame({"time_s": t, "q_des_lpm": t, "force_des_N": t, "force_N": t, "z_mm": t})
    results = [CaseResult(c, r, 1.0, 0.5, 50, frame, {}) for c in ("C1", "C3") for r in (2.0, 20.0)]
    made = figures.time_response_figures(results, tmp_path)
    assert {k: p.name for k, (p, _) in made.items()} == {"13": "fig13_c3_2mms.png",
                                                          "14": "fig14_c3_20mms.png"}
    a1, a2 = Figure().subplots(2, 1)
    assert plots.plot_time_response(a1, a2, results[0], title="x") == (a1, a2)
    assert isinstance(a1, Axes) and a1.get_title() == "x" and len(a2.lines) == 2


def test_tables_of_the_reproduction(reproduced):
    _, doc, _ = reproduced
    rows = summary_rows(doc)
    names = [r[0] for r in rows]
    assert "eq. 4 R^2" in names and "40 Hz PWM: bandwidth [Hz]" in names
    assert all(isinstance(v, float) for _, v, _ in rows)
    text = format_summary(doc)
    assert text.splitlines()[0].split() == ["quantity", "twin", "paper", "diff"]
    assert format_table1(doc["table1"]) in text
    assert text.count("\n") == len(rows) + 2 + format_table1(doc["table1"]).count("\n") + 1
