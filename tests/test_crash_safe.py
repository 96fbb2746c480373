"""Logs are streamed while recorded: a killed run keeps its samples, and readers say so."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import read_log
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate

SCRIPT = """
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
prof = Profile.triangle(20.0, rate_mm_s=0.1, cycles=5)  # 2,000 s simulated
simulate(prof, OpenLoop(30.0, 10.0).build(1000, 1), stream_to=r"{path}", chunk_s=0.5)
"""


def test_streamed_run_leaves_only_the_final_log(tmp_path):
    path = tmp_path / "run.csv"
    r = simulate(Profile.ramp(10.0, rate_mm_s=10.0), OpenLoop(40.0, 0.0).build(1000, 1000),
                 stream_to=path, chunk_s=0.3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json"]
    np.testing.assert_allclose(pd.read_csv(path)["force_N"], r["force_N"], rtol=1e-8)


def test_a_killed_run_keeps_its_samples_and_reads_as_truncated(tmp_path):
    path = tmp_path / "long.csv"
    partial = tmp_path / "long.csv.partial.csv"
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT.format(path=path)])
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            if partial.exists() and partial.stat().st_size > 200_000:
                break
            time.sleep(0.05)
        else:
            pytest.fail("the run never streamed its first chunks")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not path.exists()  # the final log is only written when the run completes
    with pytest.warns(PneuhapticWarning, match="truncated"):
        frame = read_log(partial, required=["time_s", "force_N"])
    assert len(frame) >= 500 and np.all(np.diff(frame["time_s"]) > 0)
    assert os.path.exists(str(partial) + ".json")


def test_incomplete_last_line_is_dropped_with_a_warning(tmp_path):
    f = tmp_path / "cut.csv"
    f.write_text("time_s,force_N\n0,1\n0.001,2\n0.002,3")  # no final newline
    with pytest.warns(PneuhapticWarning, match="incomplete"):
        frame = read_log(f, required=["force_N"])
    assert frame["force_N"].tolist() == [1.0, 2.0]
