"""Design sweeps on the twin: the starting design's bandwidth, the shortened protocol, a
sweep killed and resumed, the Dask path, and the command line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.studies.evaluate import PROTOCOLS, identify_flows, identify_plant, measure_bandwidth
from pneuhaptic.studies.levers import apply_levers
from pneuhaptic.studies.runner import run_sweep
from pneuhaptic.studies.spec import load_spec

SPEC = """
[sweep]
sampling = "grid"
[tracking]
curves = ["C1"]
rates_mm_s = [20]
cycles = 1
hold_s = 0.3
[levers]
pwm_hz = [40, 80]
exhaust_psig = [0, -5]
"""
#: Two of SPEC's designs (the start and 80 Hz PWM): the same design ids, so the same rows.
SPEC2 = SPEC.replace("exhaust_psig = [0, -5]", "exhaust_psig = [0]")
#: Columns that depend on the machine, not the design.
TIMING = ["eval_s", "cpu_s"]


def _spec(tmp_path, text=SPEC):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny sweep run once, uninterrupted, in this process."""
    d = tmp_path_factory.mktemp("ref")
    spec = load_spec(_spec(d))
    return spec, run_sweep(spec, d / "out", jobs=1), d / "out"


def _same(a, b):
    """Same designs with the same results (``b`` may hold more designs than ``a``)."""
    b = b.set_index("design_id").loc[a["design_id"]].reset_index()
    return a.drop(columns=TIMING).reset_index(drop=True).equals(b.drop(columns=TIMING).reset_index(drop=True))


def test_sweep_reproduces_the_starting_bandwidth(reference):
    _, table, _ = reference
    assert len(table) == 4 and (table["status"] == "ok").all(), table[["status", "error"]]
    start = table.iloc[0]
    assert start["n_changes"] == 0
    # the identify chain's own bandwidth of the default twin: the full flow tests and the
    # full sweep (workflows.identify / procedures.sweep defaults). The shortened identification
    # may differ by the 3 % the protocol is held to (test below).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        p = TwinParams()
        fp = PROTOCOLS["full"]
        full = measure_bandwidth(p, identify_flows(p, fp), fp, plant=identify_plant(p, fp))["bandwidth_hz"]
    assert start["bandwidth_hz"] == pytest.approx(full, rel=0.03)
    # and the twin's physics: doubling the PWM frequency (shorter dead time, the sweep's
    # retuned crossover) must raise the bandwidth
    faster = table[(table["pwm_hz"] == 80) & (table["exhaust_psig"] == 0)].iloc[0]
    assert faster["bandwidth_hz"] > start["bandwidth_hz"] * 1.2
    assert faster["crossover_rad_s"] > start["crossover_rad_s"]


SAMPLE = [  # a Latin-hypercube-like spread over the levers (docs/design.md has a larger one)
    pytest.param({"pwm_hz": 80.0, "supply_psig": 15.0}, id="pwm80-supply15"),
    pytest.param({"outlet_lohm": 400.0, "exhaust_psig": -5.0, "volume_ml": 60.0}, id="outlet-vacuum-small",
                 marks=pytest.mark.slow),
    pytest.param({"supply_psig": 21.2, "exhaust_psig": -4.8, "inlet_lohm": 369.0, "n_outlets": 3,
                  "outlet_lohm": 564.0, "pwm_hz": 81.2, "switching_scale": 1.11, "volume_ml": 87.3,
                  "stiffness_scale": 0.71}, id="all-levers", marks=pytest.mark.slow),
    pytest.param({"pwm_hz": 115.6, "n_outlets": 4, "outlet_lohm": 312.0, "inlet_lohm": 208.0,
                  "switching_scale": 0.7, "volume_ml": 62.7}, id="fast-valves-120hz",
                 marks=pytest.mark.slow),
    # the dead time (12.3 ms) longer than the PWM period (7.2 ms): 8 s outlet ramps gave
    # +3.4 % here, the 12 s ramps of the short protocol +1.7 %
    pytest.param({"supply_psig": 19.63, "exhaust_psig": -4.21, "inlet_lohm": 152.9, "outlet_lohm": 292.0,
                  "n_outlets": 4, "pwm_hz": 138.1, "switching_scale": 1.11, "volume_ml": 57.95,
                  "stiffness_scale": 1.41}, id="dead-time-over-pwm-period", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("levers", SAMPLE)
def test_short_protocol_agrees_with_the_full_one(levers):
    # the sweep's default protocol shortens the flow tests that the pressure controller's
    # allocation is identified from and the sealed and step tests that give it V0 and the
    # inlet dead time (their quick protocols); its bandwidth must stay within 3 % of the
    # full one
    p = apply_levers(TwinParams(), levers)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        bw = {name: measure_bandwidth(p, identify_flows(p, PROTOCOLS[name]), PROTOCOLS[name],
                                      plant=identify_plant(p, PROTOCOLS[name]))["bandwidth_hz"]
              for name in ("full", "short")}
    assert bw["short"] == pytest.approx(bw["full"], rel=0.03)


def test_a_loop_eq8_cannot_describe_keeps_its_measured_bandwidth(reference):
    # fast valves on a small bladder at 53 Hz PWM (a design of the benchmark's hypercube):
    # the retuned loop is overdamped, eq. 8's damping ratio ends on its bound and the fit is
    # refused; the row keeps the -3 dB frequency of the measured gains instead of failing
    p = apply_levers(TwinParams(), {"supply_psig": 10.38, "exhaust_psig": -0.18, "inlet_lohm": 316.8,
                                    "outlet_lohm": 200.4, "n_outlets": 1, "pwm_hz": 52.65,
                                    "switching_scale": 0.41, "volume_ml": 53.5, "stiffness_scale": 1.22})
    sp = PROTOCOLS["short"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        r = measure_bandwidth(p, identify_flows(p, sp), sp, plant=identify_plant(p, sp))
    assert r["bandwidth_source"] == "measured" and "zeta" in r["fit_note"]
    assert np.isnan(r["bandwidth_eq8_hz"]) and np.isnan(r["zeta"])
    # a crossing of the swept gains: above the first frequency (0.5 Hz), below the last
    assert 0.5 < r["bandwidth_hz"] < r["sweep_max_hz"]
    # where eq. 8 is accepted (the start) both estimates of the same -3 dB frequency are
    # recorded and agree within eq. 8's misfit of the measured gains (measured: -4.8 %)
    start = reference[1].iloc[0]
    assert start["bandwidth_source"] == "eq8"
    assert start["bandwidth_measured_hz"] == pytest.approx(start["bandwidth_eq8_hz"], rel=0.10)


def test_a_design_refused_inside_a_batch_fails_alone(monkeypatch):
    # the sweeps and tracking runs of a group run together; a batch that refuses one of its
    # designs is rerun one design at a time, so only that design fails (here a stand-in
    # refusal of the 80 Hz design, since no lever of the space makes the batch loop refuse)
    from pneuhaptic.errors import ParameterError
    from pneuhaptic.studies import evaluate as ev

    real = ev.run_together

    def refusing(runs, channels, seed, metadata=None):
        if any(r[2].pwm_hz == 80.0 for r in runs):
            raise ParameterError("stand-in refusal of the 80 Hz design")
        return real(runs, channels, seed, metadata)

    tr = ev.Tracking(hold_s=0.3)
    fast = apply_levers(TwinParams(), {"pwm_hz": 80.0})
    alone = ev.evaluate_designs([TwinParams()], PROTOCOLS["short"], tr)[0]
    monkeypatch.setattr(ev, "run_together", refusing)
    rows = ev.evaluate_designs([TwinParams(), fast], PROTOCOLS["short"], tr)
    assert rows[1]["status"] == "failed" and "stand-in refusal" in rows[1]["error"]
    keep = [k for k in alone if k not in TIMING]
    assert {k: rows[0][k] for k in keep} == {k: alone[k] for k in keep}


def test_interrupted_sweep_keeps_finished_designs_and_resumes(tmp_path, reference):
    _, ref, _ = reference
    spec = load_spec(_spec(tmp_path, SPEC2))
    out = tmp_path / "out"

    def stop_after_first(it, total):
        for i, rows in enumerate(it):
            yield rows
            if i == 0:
                raise KeyboardInterrupt  # as Ctrl-C right after the first task arrived

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, jobs=1, progress=stop_after_first, task_designs=1)
    from pneuhaptic.studies.store import DesignStore

    assert len(DesignStore(out / "designs").table()) == 1  # the finished design was kept
    table = run_sweep(spec, out, jobs=1)
    assert len(table) == 2 and _same(table, ref)


def test_the_progress_bar_counts_designs_not_tasks(tmp_path, monkeypatch):
    # issue #29: the bar says "designs", so it advances once per design, whatever the
    # task size (the evaluation is stubbed: this is about counting, not the twin)
    import pneuhaptic.studies.runner as runner

    monkeypatch.setattr(runner, "_warm_up", lambda: None)
    monkeypatch.setattr(runner, "evaluate_task", lambda items, *a: [
        {"design_id": did, **values, "status": "ok"} for did, values in items])
    seen: list[int] = []

    def bar(it, total):
        seen.append(total)
        for item in it:
            seen.append(item)
            yield item

    run_sweep(load_spec(_spec(tmp_path)), tmp_path / "out", jobs=1, progress=bar, task_designs=3)
    assert seen[0] == 4 and len(seen) == 1 + 4  # 4 designs in tasks of 3 and 1


@pytest.mark.slow
def test_killed_sweep_resumes_to_the_same_table(tmp_path, reference):
    spec, ref, _ = reference
    path = _spec(tmp_path)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    cmd = [sys.executable, "-m", "pneuhaptic", "design", "sweep", str(path), "--out", str(out),
           "--jobs", "1", "--task-designs", "1", "--no-report", "--no-progress"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    parts = out / "designs"
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.exists() and list(parts.glob("part-*.parquet")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    from pneuhaptic.studies.store import DesignStore

    partial = DesignStore(parts).table()
    assert 0 < len(partial) < len(ref)  # killed midway: some designs stored, not all
    resumed = subprocess.run(cmd + ["--json"], env=env, capture_output=True, text=True, timeout=180)
    assert resumed.returncode == 0, resumed.stderr
    doc = json.loads(resumed.stdout)
    assert doc["n_designs"] == len(ref)
    final = run_sweep(spec, out, jobs=1)  # nothing left to do: reads the store
    assert _same(final, ref)
    # the designs stored before the kill were not run again
    kept = final.set_index("design_id").loc[partial["design_id"], "eval_s"]
    assert kept.tolist() == partial["eval_s"].tolist()


def test_dask_cluster_gives_the_same_table(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    _, ref, _ = reference
    spec = load_spec(_spec(tmp_path, SPEC2))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        table = run_sweep(spec, tmp_path / "out", scheduler=client, task_designs=1)
    assert len(table) == 2 and _same(table, ref)  # two tasks, gathered as they finished


def test_bad_scheduler_is_a_one_line_error(tmp_path, capsys):
    from pneuhaptic.cli.app import main

    path = _spec(tmp_path)
    assert main(["design", "sweep", str(path), "--out", str(tmp_path / "o"), "--scheduler",
                 "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: --scheduler='tcp://127.0.0.1:9': cannot connect")
    bad = tmp_path / "bad.toml"
    bad.write_text("[levers]\nvoltage = [1, 2]\n")
    assert main(["design", "sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "unknown lever 'voltage'" in capsys.readouterr().err


def test_cli_json_and_report_of_a_finished_sweep(reference, capsys, tmp_path):
    from pneuhaptic.cli.app import main

    _, ref, out = reference
    # every design is stored: the command only reads, reports and prints
    assert main(["design", "sweep", str(_spec(tmp_path)), "--out", str(out), "--json",
                 "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"n_designs", "baseline", "pareto", "reach_10hz"} <= set(doc)
    assert doc["n_designs"] == len(ref)
    assert doc["baseline"]["bandwidth_hz"] == pytest.approx(ref.iloc[0]["bandwidth_hz"])
    assert (out / "design_report.html").exists() and (out / "fig_design_pd_pwm_hz.png").exists()
