"""End-to-end command-line tests: the commands a researcher types, their JSON and errors."""

import json
import os
import subprocess
import sys

import pandas as pd
import pytest


def run(*args, cwd=None, ok=True):
    proc = subprocess.run([sys.executable, "-m", "pneuhaptic", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    if ok:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_help_gives_units():
    out = run("--help").stdout
    for cmd in ("simulate", "bench", "identify", "workspace", "evaluate", "reproduce"):
        assert cmd in out
    assert "mm/s" in run("simulate", "--help").stdout and "psi" in run("bench", "--help").stdout


def test_simulate_writes_a_log(tmp_path):
    run("simulate", "--profile", "ramp", "--rate-mm-s", "20", "--duty-in", "60", "--out",
        tmp_path / "run.csv")
    frame = pd.read_csv(tmp_path / "run.csv")
    assert {"time_s", "z_mm", "pressure_psi", "force_N", "duty_in_pct", "flow_in_lpm"} <= set(frame)
    assert frame["z_mm"].iloc[-1] == pytest.approx(20.0, abs=0.05)
    assert json.loads((tmp_path / "run.csv.json").read_text())["controller"]["kind"] == "open-loop"


def test_params_show_and_write(tmp_path):
    assert "[bladder]" in run("params", "show").stdout
    run("params", "write", tmp_path / "p.toml")
    run("simulate", "--params", tmp_path / "p.toml", "--duration-s", "0.2", "--profile", "hold")


def test_identify_commands_print_the_documented_json(bench_dir, tmp_path):
    force = json.loads(run("identify", "force", bench_dir / "force.csv", "--json",
                           "--save", tmp_path / "f.json", "--plot", tmp_path / "f.png").stdout)
    assert force["basis"] == ["z", "z2", "zP", "z3", "z2P"]
    assert set(force["coefficients"]) == {"z", "z2", "zP", "z3", "z2P"}
    assert 0.97 < force["r2"] < 0.999 and force["rmse_N"] > 0 and force["n_samples"] > 1000
    assert (tmp_path / "f.png").stat().st_size > 10_000
    flow = json.loads(run("identify", "flow", bench_dir / "flow_out.csv", "--valve", "out",
                          "--json").stdout)
    assert flow["valve"] == "out" and flow["K"] == 271 and flow["f_T"] == pytest.approx(1.0)
    assert {"a", "b", "c", "p_atm_psia", "rmse_pct", "n_samples"} <= set(flow)
    assert flow["excluded"]["saturated"] > 0
    vol = json.loads(run("identify", "volume", bench_dir / "volume.csv", "--json",
                         "--force-model", tmp_path / "f.json").stdout)
    assert 60 < vol["V0_mL"] < 80 and vol["V_min_mL"] < vol["V_max_mL"]


def test_bandwidth_from_a_bench_sweep(tmp_path):
    run("bench", "sweep", "--quick", "--out", tmp_path / "sweep.csv")
    bw = json.loads(run("identify", "bandwidth", tmp_path / "sweep.csv", "--json").stdout)
    assert {"zeta", "wn_rad_s", "bandwidth_hz", "points"} <= set(bw)
    assert set(bw["points"][0]) == {"freq_hz", "gain_db", "phase_deg", "coherence"}
    assert 4.0 < bw["bandwidth_hz"] < 11.0


def test_workspace_and_evaluate_json(tmp_path):
    ws = json.loads(run("workspace", "--json", "--curve", "C3").stdout)
    assert len(ws["z_mm"]) >= 41 and len(ws["force_min_N"]) == len(ws["z_mm"])
    assert ws["outside"]["C3"][0]["side"] == "below"
    ev = json.loads(run("evaluate", "--curves", "C1,C3", "--rates", "20", "--cycles", "1",
                        "--json", "--out", tmp_path / "ev").stdout)
    cell = ev["table1"]["C3"]["20"]
    assert cell["n_samples"] > 100 and 0 < cell["mean_N"] < 50 and cell["std_N"] > 0
    assert (tmp_path / "ev" / "figures" / "fig14_c3_20mms.png").exists()


@pytest.mark.parametrize("args, message", [
    (("identify", "force", "nope.csv"), "nope.csv: no such file"),
    (("evaluate", "--rates", "fast"), "--rates"),
    (("evaluate", "--curves", "C9"), "unknown curve 'C9'"),
    (("simulate", "--params", "missing.toml"), "cannot read parameter file"),
])
def test_user_mistakes_get_one_line_errors(tmp_path, args, message):
    proc = run(*args, cwd=tmp_path, ok=False)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_missing_column_names_the_column_and_unit(tmp_path):
    pd.DataFrame({"time_s": [0, 1, 2], "z_mm": [0, 1, 2]}).to_csv(tmp_path / "a.csv", index=False)
    proc = run("identify", "force", tmp_path / "a.csv", ok=False)
    assert proc.returncode == 2 and "force_N" in proc.stderr and "pressure_psi" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_reproduce_quick_end_to_end(tmp_path):
    out = tmp_path / "results"
    proc = run("reproduce", "--quick", "--out", out, "--json", "--jobs", "2")
    doc = json.loads(proc.stdout)
    assert set(doc) >= {"force_model", "flow_models", "bandwidth", "workspace", "table1",
                        "paper", "timing_s"}
    assert set(doc["flow_models"]) == {"in", "out"} and set(doc["bandwidth"]) == {"10", "25", "40"}
    for c in ("C1", "C2", "C3", "C4"):
        for r in ("2", "4", "8", "20"):
            cell = doc["table1"][c][r]
            assert cell["n_samples"] > 0 and 0 < cell["mean_N"] < 100
            assert doc["paper"]["table1"][c][r]["mean_N"] > 0
    fm = doc["force_model"]["coefficients"]
    assert fm["zP"] == pytest.approx(3.028, rel=0.1)
    assert doc["bandwidth"]["10"]["bandwidth_hz"] < doc["bandwidth"]["40"]["bandwidth_hz"]
    assert doc["timing_s"]["total"] < 60
    html = (out / "report.html").read_text()
    for fig in ("5", "6", "7", "8", "11", "12", "13", "14"):
        assert f"alt='Fig. {fig}'" in html and f"Fig. {fig}:" in html
    assert "data:image/png;base64," in html and "http" not in html.split("<body>")[1][:2000]
    assert (out / "results.json").exists() and any((out / "logs").glob("bench_*.csv"))
    # a rerun reuses the bench logs (same inputs): their files are not rewritten
    stamp = (out / "logs" / "bench_force.csv").stat().st_mtime_ns
    run("reproduce", "--quick", "--out", out, "--no-progress")
    assert (out / "logs" / "bench_force.csv").stat().st_mtime_ns == stamp
