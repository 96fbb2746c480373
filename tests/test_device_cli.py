"""``pneuhaptic run`` and ``pneuhaptic emulate``, and the serial path tracking as the
in-simulation evaluation does.

Tracking tolerance (stated in docs/device.md): through the device protocol the mean of
|F - F_des| stays within 10 % + 0.3 N of the in-process twin's (and of the compiled
evaluation's), the standard deviation likewise. What differs: the duty answers a sensor
frame one 1 ms sample later (the device applies it at its next tick), and the readings are
rounded to the wire's fixed point (1 um, 1 mN, 1 Pa). Wall-clock figures are not asserted
here (make bench measures them)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from pneuhaptic.cli import main
from pneuhaptic.device.realtime import CHANNELS, SimClock
from pneuhaptic.device.session import build_controller, run_emulated, run_on, twin_backend
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.sim.params import TwinParams


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 0.1 * abs(b) + 0.3


def test_serial_backend_tracks_as_the_twin_in_process():
    params, models = TwinParams(), ControllerModels()
    emu = run_emulated("C3", 8.0, 4.0)
    twin = run_on(twin_backend(8.0, 4.0, params), build_controller("C3", 8.0, params, models), 4.0,
                  SimClock(), models)
    assert emu.n_samples == twin.n_samples > 1000  # the same workspace samples counted
    assert _close(emu.mean_n, twin.mean_n) and _close(emu.std_n, twin.std_n)


@pytest.mark.slow
def test_serial_backend_tracks_as_the_evaluation_over_the_whole_protocol():
    from pneuhaptic.workflows.cases import EvaluationCase, as_curve, run_case

    case = run_case(EvaluationCase(as_curve("C3"), 8.0), TwinParams(), ControllerModels())
    emu = run_emulated("C3", 8.0, 22.0)  # the protocol at 8 mm/s lasts 22 s
    assert emu.n_samples == case.n_samples
    assert _close(emu.mean_n, case.mean_n) and _close(emu.std_n, case.std_n)


def test_run_on_the_twin_reports_and_streams_the_log(capsys, tmp_path):
    out = tmp_path / "run.csv"
    code = main(["run", "--backend", "twin", "--duration", "0.3", "--json", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    report = json.loads(captured.out)
    assert {"period_mean_us", "jitter_std_us", "p99_abs_err_us", "max_abs_err_us",
            "deadline_misses", "mean_N", "std_N"} <= set(report)
    frame = pd.read_csv(out)
    assert list(frame.columns) == list(CHANNELS) and len(frame) == 300
    assert frame["time_s"].iloc[-1] == pytest.approx(0.299)
    meta = json.loads(out.with_name("run.csv.json").read_text())
    assert meta["status"] == "complete" and meta["backend"] == "twin"


@pytest.mark.parametrize("args, message", [
    (["run", "--backend", "usb"], "--backend 'usb': expected twin or serial:PATH"),
    (["run", "--backend", "serial:/nonexistent/tty"], "cannot open the port"),
    (["run", "--out", "run.txt"], "--out run.txt: expected a .csv or .parquet"),
    (["run", "--curve", "C9"], "--curve"),
    (["emulate", "--pty", "--link-fault", "drop@soon"], "--link-fault 'drop@soon'"),
])
def test_mistakes_get_one_line(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.slow
def test_emulator_on_a_pty_serves_the_run_command_end_to_end(tmp_path):
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    emu = subprocess.Popen([sys.executable, "-m", "pneuhaptic", "emulate", "--pty", "--duration", "3",
                            "--json", "--out", str(tmp_path / "twin.csv")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        path = emu.stdout.readline().strip()  # printed once the twin's kernels are loaded
        assert path.startswith("/dev/")
        run = subprocess.run([sys.executable, "-m", "pneuhaptic", "run", "--backend", f"serial:{path}",
                              "--duration", "2", "--json", "--out", str(tmp_path / "host.csv")],
                             capture_output=True, text=True, timeout=300, env=env)
        assert run.returncode == 0, run.stderr
        report = json.loads(run.stdout)
        assert "connected to" in run.stderr and isinstance(report["link_events"], dict)
        summary = json.loads(emu.communicate(timeout=300)[0])
    finally:
        if emu.poll() is None:
            emu.kill()
    assert summary["ticks"] == 3000 and summary["max_true_pressure_psig"] <= 12.0
    host = pd.read_csv(tmp_path / "host.csv")
    assert len(host) == 2000 and host["z_mm"].notna().any()  # readings came over the pty
