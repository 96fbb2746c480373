"""Logs are streamed while recorded and readers flag truncation (the kill -9 test is in
tests/test_crash.py)."""

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import read_log
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate


def test_streamed_run_leaves_only_the_final_log(tmp_path):
    path = tmp_path / "run.csv"
    r = simulate(Profile.ramp(10.0, rate_mm_s=10.0), OpenLoop(40.0, 0.0).build(1000, 1000),
                 stream_to=path, chunk_s=0.3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json"]
    np.testing.assert_allclose(pd.read_csv(path)["force_N"], r["force_N"], rtol=1e-8)


def test_incomplete_last_line_is_dropped_with_a_warning(tmp_path):
    f = tmp_path / "cut.csv"
    f.write_text("time_s,force_N\n0,1\n0.001,2\n0.002,3")  # no final newline
    with pytest.warns(PneuhapticWarning, match="incomplete"):
        frame = read_log(f, required=["force_N"])
    assert frame["force_N"].tolist() == [1.0, 2.0]
