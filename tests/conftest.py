"""Shared fixtures: bench logs recorded once per test session on the twin."""

from __future__ import annotations

import warnings

import pytest

from pneuhaptic.bench import procedures as pr
from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import write_log


@pytest.fixture(scope="session")
def bench_dir(tmp_path_factory):
    """Quick force, flow, volume logs of the default twin (CSV, as a user would have)."""
    d = tmp_path_factory.mktemp("bench")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        for name, log in {
            "force": pr.force_test(quick=True),
            "flow_out": pr.outlet_flow_test(quick=True),
            "flow_in": pr.inlet_flow_test(quick=True),
            "volume": pr.volume_test(quick=True),
        }.items():
            write_log(log.frame, d / f"{name}.csv", metadata=log.metadata)
    return d


@pytest.fixture(scope="session")
def force_log():
    """Full force protocol (0-10 psi) of the default twin."""
    return pr.force_test()
