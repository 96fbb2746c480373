"""Streaming a long run to Parquet keeps the memory flat (issue 24): one simulated hour
peaks within 100 MB of one simulated minute (peak RSS of a fresh subprocess each, so the
two share nothing but the compiled-code cache). The writer buffers
``PARQUET_ROW_GROUP_ROWS`` rows per row group (20 MB); before, every 1 s chunk was a row
group and the writer's per-group metadata grew RSS linearly (300 -> 774 MB over 3.6 h)."""

import json
import subprocess
import sys

import pytest

CHILD = r"""
import json, resource, sys
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
from pneuhaptic.io.logs import read_metadata
dur, path = float(sys.argv[1]), sys.argv[2]
r = simulate(Profile.hold(dur), OpenLoop(0.0, 0.0).build(1000), stream_to=path, duration_s=dur)
print(json.dumps({"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "n": read_metadata(path)["n_samples"]}))
"""


def _peak(duration_s: float, path) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(duration_s), str(path)],
                         capture_output=True, text=True, check=True, timeout=3000)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_one_hour_to_parquet_peaks_within_100_mb_of_one_minute(tmp_path):
    _peak(1.0, tmp_path / "warm.parquet")  # compile (or load) the loop once
    minute = _peak(60.0, tmp_path / "minute.parquet")
    hour = _peak(3600.0, tmp_path / "hour.parquet")
    print(f"peak RSS: one minute {minute['peak_mb']:.0f} MB, one hour {hour['peak_mb']:.0f} MB")
    assert minute["n"] == 60_000 and hour["n"] == 3_600_000
    assert hour["peak_mb"] <= minute["peak_mb"] + 100.0
