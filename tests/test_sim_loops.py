"""Loops produced by sim: one generated, disk-cached module per importable kernel."""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from numba import njit

from pneuhaptic.control.base import CompiledController
from pneuhaptic.control.openloop import OpenLoop, open_loop_step
from pneuhaptic.sim import loops
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate


def test_importable_kernel_gets_a_generated_module_written_once(tmp_path, monkeypatch):
    monkeypatch.setenv("PNEUHAPTIC_LOOP_DIR", str(tmp_path))
    monkeypatch.setattr(loops, "_MEMO", {})
    run_loop = loops.loop_for(open_loop_step)
    files = list(tmp_path.glob("pneuhaptic_loop_*.py"))
    assert len(files) == 1 and "open_loop_step" in files[0].name
    assert run_loop.__module__ == files[0].stem
    assert "@njit(cache=True)" in files[0].read_text()
    mtime = files[0].stat().st_mtime_ns
    monkeypatch.setattr(loops, "_MEMO", {})
    assert loops.loop_for(open_loop_step) is run_loop  # same text: not rewritten, same module
    assert files[0].stat().st_mtime_ns == mtime
    assert loops.loop_for(open_loop_step) is loops.loop_for(open_loop_step)  # memoised


@pytest.mark.slow  # an uncached loop compiles on every run (about 12 s)
def test_closure_kernel_falls_back_to_the_generic_loop():
    @njit
    def hold_inlet(t, meas, params, state, out):
        out[0] = params[0]
        out[1] = 0.0  # a duty left unwritten is a missing command: the actuator vents

    assert loops._importable(hold_inlet) is None
    ctrl = CompiledController(hold_inlet, np.array([0.4]), np.zeros(1), "closure")
    r = simulate(Profile.hold(0.05), ctrl)
    ref = simulate(Profile.hold(0.05), OpenLoop(40.0, 0.0).build(1000, 50))
    np.testing.assert_array_equal(r["duty_in_pct"], 40.0)
    np.testing.assert_allclose(r["pressure_true_psi"], ref["pressure_true_psi"], rtol=0, atol=0)


SHORT = """
import time
t0 = time.perf_counter()
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
simulate(Profile.ramp(5.0, rate_mm_s=10.0), OpenLoop(30.0, 0.0).build(1000, 500))
print(time.perf_counter() - t0)
"""


@pytest.mark.slow  # two cold compilations of the twin (~45 s)
def test_second_process_reuses_the_disk_cache(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", SHORT], env=env, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    assert any((tmp_path / "pneuhaptic_loops").glob("*.py"))
    assert any(p.suffix == ".nbi" for p in tmp_path.rglob("*"))  # numba's cache index
    # compiling the twin takes seconds; loading it from the cache a fraction of that
    assert times[1] < 0.6 * times[0], times
