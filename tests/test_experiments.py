"""The experiments layer as a library: identify-all, evaluate and reproduce return results."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.procedures.settings import bench_settings
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.workflows import evaluate as ev
from pneuhaptic.workflows.cases import CaseResult
from pneuhaptic.workflows.identify import MODEL_FILES, SWEEP_PWM_HZ, bench_jobs, identify_logs


def _case(curve, rate):
    return CaseResult(curve, rate, 1.0, 0.5, 10, pd.DataFrame(), {})


def test_time_response_runs_are_c3_at_2_and_20_mm_s():
    results = [_case(c, r) for c in ("C1", "C3") for r in (2.0, 4.0, 20.0)]
    picked = ev.time_response_runs(results)
    assert [(no, r.curve, r.rate_mm_s) for no, r in picked] == [(13, "C3", 2.0), (14, "C3", 20.0)]
    assert ev.time_response_runs([_case("C3", 20.0)])[0][0] == 14
    assert ev.time_response_runs([_case("C1", 2.0)]) == []


def test_table1_keys_rates_as_the_paper_does():
    tab = ev.table1([_case("C1", 2.0), _case("C1", 2.5)])
    assert set(tab["C1"]) == {"2", "2.5"}
    assert tab["C1"]["2"] == {"mean_N": 1.0, "std_N": 0.5, "n_samples": 10}


def test_evaluate_run_writes_its_logs(tmp_path):
    run = ev.run(["C3"], [20.0], quick=True, out=tmp_path, log_prefix="x")
    assert [p.name for p in run.log_paths] == ["x_C3_20mms.parquet"]
    assert run.log_paths[0].exists()
    (r,) = run.results
    assert run.table1["C3"]["20"] == r.stats() and r.n_samples > 100
    # quick is one compression cycle: the log ends after 1 + 1 + 2 * 20 / 20 + 1 s of holds
    assert r.frame["time_s"].iloc[-1] == pytest.approx(5.0, abs=0.1)
    assert run.workspace.supply_psi == pytest.approx(10.0)


def test_controller_models_from_files_default_to_the_paper(tmp_path):
    models = ev.controller_models()
    assert models.allocation.supply_psig == 10.0
    assert ev.workspace_outside(models, ["C3"])["C3"][0]["side"] == "below"


def test_identify_logs_reproduces_the_saved_models(reproduced):
    out, doc, _ = reproduced
    names = [*bench_jobs(TwinParams(), quick=True), *(f"sweep_{hz:g}hz" for hz in SWEEP_PWM_HZ)]
    paths = {name: out / "logs" / f"bench_{name}.csv" for name in names}
    ident = identify_logs(paths, bench_settings(TwinParams()))
    assert ident.force.to_json_dict()["coefficients"] == doc["force_model"]["coefficients"]
    assert ident.sweeps["40"].to_json_dict()["zeta"] == doc["bandwidth"]["40"]["zeta"]
    saved = ident.save(out / "again")
    assert set(saved) == {stem for stem, _ in MODEL_FILES}
    for stem, path in saved.items():
        assert json.loads(path.read_text()) == json.loads((out / f"{stem}.json").read_text())
    models = ident.controller_models()
    np.testing.assert_allclose(models.force.predict(np.array([10.0]), np.array([5.0])),
                               ident.force.predict(np.array([10.0]), np.array([5.0])))


def test_reproduce_needs_no_report_and_the_report_keeps_the_backend(tmp_path):
    # workflows.reproduce runs without the report; importing the report and drawing a
    # figure leaves the user's matplotlib backend alone (no matplotlib.use at import)
    code = ("import sys, os; import pneuhaptic.workflows.reproduce; "
            "assert not any(m.startswith('pneuhaptic.report') for m in sys.modules); "
            "import matplotlib, pneuhaptic.report.html, pneuhaptic.report.figures as F; "
            "from matplotlib.figure import Figure; "
            "F.save_figure(Figure(), os.path.join(sys.argv[1], 'f.png')); "
            "assert matplotlib.rcParams['backend'] == 'svg', matplotlib.rcParams['backend']")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                          text=True, timeout=60, env={**os.environ, "MPLBACKEND": "svg"})
    assert proc.returncode == 0, proc.stderr


def test_reproduce_names_every_stage_and_what_it_ran(reproduced):
    # stderr is not a terminal here: every stage writes a start and an end line, and the
    # counts it gives are what ran (issue #29)
    out, doc, err = reproduced
    lines = err.splitlines()
    for start in ("bench:", "identify eq. 4, V0 and the dead times", "sweeps:",
                  "identify eqs. 4, 6, 7, 8, V0 and the dead times from 12 logs",
                  "tune the controllers for C1-C4", "evaluate: smc-paper, smc, pd, cascade",
                  "evaluate 4 controllers x 16 cells:", "compare the models with the held-out logs",
                  "report: 18 figures:", "report: the page"):
        assert any(ln.startswith(start) for ln in lines), (start, err)
    assert any("64/64" in ln for ln in lines if ln.startswith("evaluate 4 controllers"))
    assert any("18/18" in ln for ln in lines if ln.startswith("report: 18 figures"))
    assert "1 compression cycle of 20 mm per run (23 s at 2 mm/s" in err
    ev_proto = doc["protocol"]["evaluation"]
    assert ev_proto["cycles"] == 1 and ev_proto["runs"] == 64
    assert ev_proto["duration_s"] == {"2": 23.0, "4": 13.0, "8": 8.0, "20": 5.0}
    for law in ("smc-paper", "smc", "pd", "cascade"):  # every law on every cell, logs written
        assert len(list((out / "logs").glob(f"evaluate_{law}_*.parquet"))) == 16
        assert all(doc["controllers"][law][c][r]["n_samples"] > 0
                   for c in ("C1", "C2", "C3", "C4") for r in ("2", "4", "8", "20"))
