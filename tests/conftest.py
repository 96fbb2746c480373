"""Shared fixtures: bench logs recorded once per test session on the twin, and one quick
``pneuhaptic reproduce`` whose outputs several tests read."""

from __future__ import annotations

import contextlib
import io
import json
import warnings
from pathlib import Path

import pytest

from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import write_log
from pneuhaptic.procedures import catalog as pr
from pneuhaptic.procedures.sealed import sealed_test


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


@pytest.fixture(scope="session")
def reproduced(tmp_path_factory) -> tuple[Path, dict, str]:
    """One ``pneuhaptic reproduce --quick --json --jobs 2`` run in-process, shared by the
    tests that read its outputs: (output folder, the JSON it printed, its stderr)."""
    from pneuhaptic.cli import main

    out = tmp_path_factory.mktemp("reproduce") / "results"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["reproduce", "--quick", "--out", str(out), "--json", "--jobs", "2"])
    assert code == 0, stderr.getvalue()
    return out, json.loads(stdout.getvalue()), stderr.getvalue()


@pytest.fixture(scope="session")
def quick_report(reproduced) -> Path:
    """``report.html`` of the shared quick reproduction."""
    return reproduced[0] / "report.html"
