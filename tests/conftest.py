"""Shared fixtures: bench logs recorded once per test session on the twin, and one quick
``pneuhaptic reproduce`` whose outputs several tests read; and, for a parallel run of the
whole suite, the compiled loops warmed up once before the workers start.

Compiling the twin's loops is most of a fresh clone's test time, and numba has no lock
between processes: two pytest-xdist workers that reach the same loop at once both compile
it. So the controller of a parallel run of the whole suite (``pytest`` with the default
paths and ``-n`` of 2 or more) first compiles every loop family the suite uses into the
shared disk cache, in :data:`WARM_UP_GROUPS` (one process per group, as many at once as
there are workers; a group that needs the twin's integrator waits for the group that
compiles it), and the workers then load them from the cache. A stamp in the loop cache
skips it while the sources it compiles are unchanged; a run of chosen files or ``-n 0``
skips it too.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import pytest

from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import write_log
from pneuhaptic.procedures import catalog as pr
from pneuhaptic.procedures.sealed import sealed_test

_WARM_UP = r"""
import sys, time, warnings
from pathlib import Path

warnings.simplefilter("ignore")
group, marker = sys.argv[1], Path(sys.argv[2])
import numpy as np

from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.control.smc import ForceController
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate, simulate_batch, simulate_python
from pneuhaptic.terrain.curves import get_curve

hold = Profile.hold(0.002)
if group == "twin":  # the integrator first (every loop links it), then the small loops
    from pneuhaptic.control.pressure import PressureController
    simulate(hold, OpenLoop(30.0, 0.0).build(1000, 2))
    marker.touch()
    simulate(hold, PressureController(np.full(2, 2.0), 30.0).build(1000))
    simulate_python(hold, lambda t, meas, out: None)
else:  # the force controller's kernel, then the loops that link it and the twin, then the
    # parallel batch (it calls the open-loop loop the other group compiled with the twin)
    from pneuhaptic.export.verify import python_replay
    from pneuhaptic.shoe.config_file import load_config
    from pneuhaptic.shoe.run import simulate_shoe
    from pneuhaptic.shoe.terrain import parse_terrain
    ctrl = ForceController(get_curve("C1")).build(1000)
    python_replay(ctrl.params, *(np.zeros(2) for _ in range(5)))
    t0 = time.monotonic()
    while not marker.exists() and time.monotonic() - t0 < 600:
        time.sleep(0.5)
    simulate(hold, ctrl)
    cfg = load_config()
    simulate_shoe(cfg, parse_terrain("concrete", cfg), n_steps=1, variant="reference")
    simulate_batch(hold, [OpenLoop(30.0, 0.0).build(1000, 2)], [TwinParams()])
"""
WARM_UP_GROUPS = ("twin", "force")
"""Warm-up processes: the twin's integrator and small loops; the force controller's loops
and the parallel batch (about the same CPU time each)."""


def _warm_up(n_workers: int) -> None:
    """Compile the loop families into the disk cache, ``n_workers`` processes at a time.

    Skipped when the stamp in the loop cache holds the digest of this file and of every
    package source it imports (the warm-up's imports included): the cache is warm."""
    from pneuhaptic.codecache import sources_digest
    from pneuhaptic.sim.loops import cache_dir

    stamp = cache_dir() / "tests-warm-up.txt"
    key = sources_digest(__file__)
    if stamp.exists() and stamp.read_text() == key:
        return
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        marker = Path(tmp) / "integrator-ready"
        todo = list(WARM_UP_GROUPS)
        running: list[subprocess.Popen] = []
        t0 = time.monotonic()
        while todo or running:
            while todo and len(running) < max(n_workers, 1):
                running.append(subprocess.Popen([sys.executable, "-c", _WARM_UP, todo.pop(0),
                                                 str(marker)], stdout=subprocess.DEVNULL,
                                                stderr=subprocess.PIPE, text=True))
            for p in list(running):
                if p.poll() is not None:
                    running.remove(p)
                    if p.returncode != 0:  # the tests then compile what is missing and fail
                        failed = True
                        print(f"conftest: warm-up failed: {p.stderr.read()[-2000:]}",
                              file=sys.stderr)
                    if not marker.exists():  # the group waiting for it must not wait long
                        marker.touch()
            time.sleep(0.2)
        print(f"conftest: compiled loops ready in {time.monotonic() - t0:.0f} s",
              file=sys.stderr)
    if not failed:
        stamp.write_text(key)


def pytest_sessionstart(session: pytest.Session) -> None:
    """In the controller of a parallel run of the default paths, warm the loops up first."""
    config = session.config
    n = getattr(config.option, "numprocesses", None) or 0
    whole = config.args_source == pytest.Config.ArgsSource.TESTPATHS
    if (not hasattr(config, "workerinput") and isinstance(n, int) and n >= 2 and whole
            and not os.environ.get("PNEUHAPTIC_NO_WARM_UP")):
        _warm_up(n)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Keep the tests of the shared quick reproduction on one worker (``--dist loadgroup``):
    a session fixture is made once per worker, and this one runs the whole workflow."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if {"reproduced", "quick_report"} & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group("reproduce"))


@pytest.fixture(scope="session")
def bench_dir(tmp_path_factory):
    """Quick force, flow, volume, sealed logs of the default twin (CSV, as a user would have)."""
    d = tmp_path_factory.mktemp("bench")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        for name, log in {
            "force": pr.force_test(quick=True),
            "flow_out": pr.outlet_flow_test(quick=True),
            "flow_in": pr.inlet_flow_test(quick=True),
            "volume": pr.volume_test(quick=True),
            "sealed": sealed_test(quick=True),
        }.items():
            write_log(log.frame, d / f"{name}.csv", metadata=log.metadata)
    return d


@pytest.fixture(scope="session")
def force_log():
    """Full force protocol (0-10 psi) of the default twin."""
    return pr.force_test()


def _tree_digest() -> str:
    """Digest of everything a deterministic run's outputs can depend on: every file of the
    package (sources, shipped data), the lock, this file and the interpreter's version."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(sys.version.encode())
    files = [f for f in sorted((root / "src" / "pneuhaptic").rglob("*"))
             if f.is_file() and "__pycache__" not in f.parts]
    for f in [*files, root / "requirements" / "requirements-lock.txt", Path(__file__)]:
        if f.exists():
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:20]


@pytest.fixture(scope="session")
def reproduced(tmp_path_factory, request) -> tuple[Path, dict, str]:
    """One ``pneuhaptic reproduce --quick --json --jobs 2`` run in-process, shared by the
    tests that read its outputs: (output folder, the JSON it printed, its stderr).

    The run is deterministic (fixed seeds), so its outputs are kept in pytest's cache under
    :func:`_tree_digest` (as numba keeps compiled loops under their sources' digest): a
    later session with the same package, lock and interpreter copies them instead of
    running it again; any edit under ``src/`` runs it afresh, as does
    ``PNEUHAPTIC_FRESH_FIXTURES=1`` or ``pytest --cache-clear``. Only a run that exited 0 is
    kept, and each session reads a copy, so a test cannot change the kept outputs."""
    from pneuhaptic.cli import main

    out = tmp_path_factory.mktemp("reproduce") / "results"
    kept = request.config.cache.mkdir("pneuhaptic-reproduce") / _tree_digest()
    if (kept / "complete").exists() and not os.environ.get("PNEUHAPTIC_FRESH_FIXTURES"):
        shutil.copytree(kept / "results", out)
        return out, json.loads((kept / "stdout.json").read_text()), (kept / "stderr.txt").read_text()
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["reproduce", "--quick", "--out", str(out), "--json", "--jobs", "2"])
    assert code == 0, stderr.getvalue()
    shutil.rmtree(kept.parent, ignore_errors=True)  # outputs of older sources go
    tmp = kept.with_name(f".{kept.name}.tmp{os.getpid()}")
    shutil.copytree(out, tmp / "results")
    (tmp / "stdout.json").write_text(stdout.getvalue())
    (tmp / "stderr.txt").write_text(stderr.getvalue())
    (tmp / "complete").touch()
    kept.parent.mkdir(parents=True, exist_ok=True)
    os.replace(tmp, kept)
    return out, json.loads(stdout.getvalue()), stderr.getvalue()


@pytest.fixture(scope="session")
def quick_report(reproduced) -> Path:
    """``report.html`` of the shared quick reproduction."""
    return reproduced[0] / "report.html"
