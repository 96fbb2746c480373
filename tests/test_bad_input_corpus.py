"""The bad-input corpus (``tests/bad_inputs/cases.toml``): every subcommand, each case with
its expected outcome; zero tracebacks; an error is one line naming the flag or file; a full
disk leaves no file behind; ``--json`` parses strictly.

The cases run in-process (``pneuhaptic.cli.main``); the ones that run a simulation first
are ``slow``. Also here: fault events credit each fault only with its own detection.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import io
import json
import os
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pneuhaptic.cli import main
from pneuhaptic.control.signals import ST_IMPLAUSIBLE, ST_INVALID, ST_MASS_BALANCE
from pneuhaptic.sim.components import EnvironmentParams
from pneuhaptic.sim.faults import Fault, events
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.relief import without_relief

HERE = Path(__file__).parent
CORPUS = tomllib.loads((HERE / "bad_inputs" / "cases.toml").read_text())
DATA = HERE.parent / "src" / "pneuhaptic" / "data" / "sample_rig"
SUBCOMMANDS = {"params", "simulate", "bench", "identify", "reproduce", "faults", "workspace",
               "evaluate", "tune", "compare", "calibrate", "emulate", "run", "export", "shoe",
               "design"}


def _twin(**env) -> TwinParams:
    return TwinParams(environment=EnvironmentParams(**env)) if env else TwinParams()


PARAM_FILES = {
    "vol70.toml": lambda: TwinParams().replace(bladder=dataclasses.replace(
        TwinParams().bladder, volume_uncompressed_m3=70.0)),
    "supply1e6.toml": lambda: _twin(supply_psig=1e6),
    "supply30.toml": lambda: _twin(supply_psig=30.0),
    "unprotected40.toml": lambda: without_relief(_twin(supply_psig=40.0)),
}


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-strict JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _cases() -> list:
    return [pytest.param(c, id=c["name"], marks=[pytest.mark.slow] if c.get("slow") else [])
            for c in CORPUS["case"]]


@pytest.fixture
def folder(tmp_path):
    for name, text in CORPUS["files"].items():
        (tmp_path / name).write_text(text)
    for name, make in PARAM_FILES.items():
        make().save(tmp_path / name)
    return tmp_path


def test_the_corpus_covers_every_subcommand():
    assert {c["argv"][0] for c in CORPUS["case"]} == SUBCOMMANDS
    help_out = io.StringIO()
    with contextlib.redirect_stdout(help_out), pytest.raises(SystemExit):
        main(["--help"])
    listed = {w for w in help_out.getvalue().split() if w in SUBCOMMANDS}
    assert listed == SUBCOMMANDS


@pytest.mark.parametrize("case", _cases())
def test_case(case, folder, monkeypatch):
    argv = [a.replace("{tmp}", str(folder)).replace("{data}", str(DATA)) for a in case["argv"]]
    before = {p for p in folder.rglob("*") if p.is_file()}
    out, err = io.StringIO(), io.StringIO()
    if case.get("enospc"):
        monkeypatch.setattr(os, "write", _enospc)
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    wall = time.perf_counter() - t0
    monkeypatch.undo()
    stderr = err.getvalue()
    assert "Traceback" not in stderr, stderr
    assert code == case["exit"], (code, stderr[-500:])
    if "stderr" in case:
        assert case["stderr"] in stderr, stderr
    if case["exit"] == 2:
        lines = [x for x in stderr.splitlines() if x.startswith("error:")]
        assert len(lines) == 1, stderr
    if "stdout" in case:
        assert case["stdout"] in out.getvalue()
    if case.get("json"):
        _strict(out.getvalue())
    if case.get("enospc"):  # nothing new, no 0-byte or partial file
        left = {p for p in folder.rglob("*") if p.is_file()} - before
        assert not left, sorted(map(str, left))
    if not case.get("slow"):
        assert wall < 15.0, wall  # refused before any run (generous: loaded 2-core machine)


def test_a_sweep_beyond_the_budget_is_refused_within_seconds(folder):
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(err):
        code = main(["design", "sweep", str(folder / "huge_spec.toml"), "--out",
                     str(folder / "ds"), "--max-memory-gb", "4"])
    assert code == 2 and "GB" in err.getvalue()
    assert time.perf_counter() - t0 < 5.0
    assert not (folder / "ds" / "designs").exists() or not any((folder / "ds" / "designs").iterdir())


def test_each_fault_is_credited_with_its_own_detection():
    """Two faults: the first detected at 1.2 s (implausible, latched on), the second starting
    at 3 s while that bit is still set, detected by the mass balance at 3.4 s. The second
    gets 3.4 s, not the first fault's bit at 3.0 s."""
    t = np.arange(0.0, 5.0, 0.001)
    st = np.zeros_like(t)
    st[t >= 1.2] += ST_IMPLAUSIBLE
    st[t >= 3.4] += ST_MASS_BALANCE
    a, b = events(t, st, [Fault("force_stuck", 1.0), Fault("leak", 3.0)])
    assert a["detected_s"] == pytest.approx(1.2) and a["detected_by"] == ["implausible"]
    assert b["detected_s"] == pytest.approx(3.4, abs=1e-9)
    assert b["detected_by"] == ["mass_balance"] and b["expected"]
    # a later fault whose only sign is an earlier fault's bit gets no detection, and says why
    (c,) = events(t, np.where(t >= 1.2, float(ST_INVALID), 0.0), [Fault("leak", 3.0)])
    assert c["detected_s"] is None and "already flagged invalid" in c["note"]
