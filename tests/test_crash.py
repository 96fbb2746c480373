"""Crash and load (issue 10): kill -9 at a random moment, stale files of a killed run, the
sidecar's status, streamed Parquet/evaluation/bench logs, bounded memory, pool workers that
die with their parent."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.cli import main
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import read_log
from pneuhaptic.io.writers import StreamingLog, remove_stale, write_log
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_kill_9_at_a_random_moment_leaves_a_readable_truncated_log(tmp_path, capsys):
    seed = random.randrange(1_000_000)
    rng = random.Random(seed)
    out = tmp_path / "run.csv"
    partial = tmp_path / "run.csv.partial.csv"
    proc = subprocess.Popen([sys.executable, "-m", "pneuhaptic", "simulate", "--profile", "hold",
                             "--duration-s", "3000", "--duty-in", "30", "--out", str(out)],
                            stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while not (partial.exists() and partial.stat().st_size > 5000):
            assert time.time() < deadline and proc.poll() is None, "the run never streamed"
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 1.5))  # a random moment of the recording
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not out.exists(), f"seed {seed}"  # the final name only holds a complete log
    assert not (tmp_path / "run.csv.json").exists()  # and no sidecar says complete
    with pytest.warns(PneuhapticWarning, match="truncated"):
        frame = read_log(partial, required=["time_s", "pressure_psi"])
    assert len(frame) >= 1000 and np.all(np.diff(frame["time_s"]) > 0), f"seed {seed}"
    assert json.loads((tmp_path / "run.csv.partial.csv.json").read_text())["status"] == "recording"
    # the next run to the same log removes what the killed one left
    assert main(["simulate", "--profile", "hold", "--duration-s", "0.5", "--out", str(out)]) == 0
    assert "left by an interrupted run: run.csv.partial.csv" in capsys.readouterr().err
    assert _names(tmp_path) == ["run.csv", "run.csv.json"], f"seed {seed}"
    assert json.loads((tmp_path / "run.csv.json").read_text())["status"] == "complete"


def test_a_kill_during_the_final_write_leaves_nothing_the_next_run_keeps(tmp_path):
    # what a kill between the last chunk and the rename leaves: the partial log and its
    # sidecar ("recording") and a hidden temporary file of a process that is gone
    dead = _dead_pid()
    final = tmp_path / "case.parquet"
    (tmp_path / "case.parquet.partial.csv").write_text("time_s,force_N\n0,1\n")
    (tmp_path / "case.parquet.partial.csv.json").write_text(json.dumps(
        {"status": "recording", "writer_pid": dead}))
    (tmp_path / f".case.parquet.tmp{dead}").write_bytes(b"PAR1" + b"\0" * 1000)
    (tmp_path / f".other.csv.json.tmp{dead}").write_text("{")
    (tmp_path / f".alive.csv.tmp{os.getpid()}").write_text("mine")  # a live writer's: kept
    with pytest.warns(PneuhapticWarning, match="left by an interrupted run"):
        write_log(pd.DataFrame({"time_s": [0.0, 0.001], "force_N": [1.0, 2.0]}), final,
                  metadata={"case": "C1"})
    assert _names(tmp_path) == [f".alive.csv.tmp{os.getpid()}", "case.parquet", "case.parquet.json"]
    side = json.loads((tmp_path / "case.parquet.json").read_text())
    assert side["status"] == "complete" and side["provenance"]["software"] == "pneuhaptic"


def test_a_live_writers_partial_log_is_left_alone(tmp_path):
    log = StreamingLog(tmp_path / "a.csv", ["time_s"], {})
    log.append(np.zeros((3, 1)))
    assert remove_stale(tmp_path / "a.csv") == []  # our own pid: still recording
    assert log.path.exists()
    log.finish()
    assert _names(tmp_path) == ["a.csv", "a.csv.json"]


def test_streamed_parquet_is_finished_from_the_stream(tmp_path):
    path = tmp_path / "run.parquet"
    prof = Profile.ramp(10.0, rate_mm_s=10.0)
    ctrl = OpenLoop(40.0, 0.0).build(1000, 1)
    kept = simulate(prof, ctrl)
    streamed = simulate(prof, ctrl, stream_to=path, chunk_s=0.3)
    assert _names(tmp_path) == ["run.parquet", "run.parquet.json"]
    frame = pd.read_parquet(path)
    np.testing.assert_array_equal(frame.to_numpy(), kept.data)  # full precision, every sample
    assert len(streamed.data) == 100 and streamed.n_samples == len(kept) == 1000  # last chunk
    assert streamed.summary() == kept.summary()
    side = json.loads((tmp_path / "run.parquet.json").read_text())
    assert side["status"] == "complete" and side["n_samples"] == 1000 and "provenance" in side


def test_a_streamed_run_holds_one_chunk_in_memory(tmp_path):
    # bounded memory, independent of the run's length: the kernel loop fills one chunk
    # buffer at a time; a kept 16 s log alone would be 16,000 x 16 x 8 B = 2 MB
    ctrl = OpenLoop(30.0, 30.0).build(1000, 1)
    simulate(Profile.hold(0.3), ctrl, stream_to=tmp_path / "warm.csv", chunk_s=0.25)  # compiled,
    peaks = {}                                                                 # writers loaded
    for dur in (2.0, 16.0):
        tracemalloc.start()
        run = simulate(Profile.hold(dur), ctrl, stream_to=tmp_path / f"r{dur:g}.csv", chunk_s=0.25)
        peaks[dur] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert run.n_samples == int(dur * 1000) and run.data.shape[0] == 250
        assert run.summary()["duration_s"] == pytest.approx(dur)
        assert len(run["time_s"]) == int(dur * 1000)  # channels are read back from the log
    # 8 x the run, not 8 x the memory: the growth stays far below the 1.8 MB more samples
    assert peaks[16.0] < peaks[2.0] + 300e3 and peaks[16.0] < 1e6, peaks


def test_fault_events_of_a_streamed_run_equal_the_kept_runs(tmp_path):
    from pneuhaptic.control.smc import ForceController
    from pneuhaptic.sim.backend import BenchSetup
    from pneuhaptic.sim.faults import Fault
    from pneuhaptic.terrain.curves import get_curve

    ctrl = ForceController(get_curve("C3"), beta0_m3_s=1e-5, mu_n=5.0).build(1000)
    prof = Profile.afs_protocol(rate_mm_s=20.0, cycles=1)
    setup = BenchSetup(faults=(Fault.parse("force_stuck@2:1"), Fault.parse("stale@3.2:0.5")))
    kept = simulate(prof, ctrl, setup=setup)
    streamed = simulate(prof, ctrl, setup=setup, stream_to=tmp_path / "r.csv", chunk_s=0.37)
    assert streamed.metadata["events"] == kept.metadata["events"]
    assert json.loads((tmp_path / "r.csv.json").read_text())["events"] == kept.metadata["events"]


def test_evaluation_logs_are_streamed(tmp_path):
    from pneuhaptic.workflows import evaluate as ev

    run = ev.run(["C1"], [20.0], quick=True, out=tmp_path, log_prefix="x")
    logs = tmp_path / "logs"
    assert _names(logs) == ["x_C1_20mms.parquet", "x_C1_20mms.parquet.json"]
    side = json.loads((logs / "x_C1_20mms.parquet.json").read_text())
    assert side["status"] == "complete" and side["curve"] == "C1" and "provenance" in side
    np.testing.assert_allclose(pd.read_parquet(run.log_paths[0])["force_N"],
                               run.results[0].frame["force_N"])


def test_bench_logs_are_streamed_segment_by_segment(tmp_path):
    from pneuhaptic.procedures.catalog import force_test
    from pneuhaptic.procedures.log import BenchStream

    seen = []
    path = tmp_path / "force.csv"
    with BenchStream(path, {"procedure": "force"}) as stream:
        def sink(frame):
            stream(frame)
            seen.append(len(pd.read_csv(stream.path.with_name("force.csv.partial.csv"))))
        log = force_test(quick=True, sink=sink)
        stream.finish(log.metadata)
    assert seen == list(np.cumsum([len(g) for _, g in log.frame.groupby("segment")]))
    np.testing.assert_allclose(pd.read_csv(path)["force_N"], log.frame["force_N"], rtol=1e-8)
    assert _names(tmp_path) == ["force.csv", "force.csv.json"]
    # an exception inside the block marks the partial log interrupted
    with pytest.raises(RuntimeError), BenchStream(tmp_path / "b.csv", {}) as stream:
        stream(log.frame.iloc[:10])
        raise RuntimeError("boom")
    side = json.loads((tmp_path / "b.csv.partial.csv.json").read_text())
    assert side["status"] == "interrupted" and not (tmp_path / "b.csv").exists()


POOL = textwrap.dedent("""
    import sys, time
    from pneuhaptic.workflows.pool import process_pool
    pool = process_pool(2)
    futures = [pool.submit(time.sleep, 600) for _ in range(2)]
    time.sleep(1.0)
    print(" ".join(str(p) for p in pool._processes), flush=True)
    time.sleep(600)
""")


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_die_with_their_parent():
    proc = subprocess.Popen([sys.executable, "-c", POOL], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        workers = [int(p) for p in line.split()]
        assert len(workers) == 2 and all(_running(p) for p in workers)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.time() + 10
        while any(_running(p) for p in workers) and time.time() < deadline:
            time.sleep(0.05)
        assert not any(_running(p) for p in workers)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_one_hour_simulate_runs_in_bounded_memory(tmp_path):
    # measured: 230 MB peak RSS for one simulated hour streamed to CSV, the same as for
    # one minute (the interpreter, numba and pandas); the log on disk is 311 MB
    code = ("import resource, sys; from pneuhaptic.cli import main; "
            "rc = main(['simulate', '--profile', 'hold', '--duration-s', sys.argv[2], "
            "'--duty-in', '30', '--duty-out', '30', '--out', sys.argv[1]]); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
    peaks = {}
    for dur in ("60", "3600"):
        proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / f"r{dur}.csv"), dur],
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr
        peaks[dur] = int(proc.stdout.split()[-1]) * 1024
    assert peaks["3600"] < 450e6
    assert peaks["3600"] < peaks["60"] + 50e6  # independent of the run's length
