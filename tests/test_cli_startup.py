"""The command line starts light: ``--help`` of every command parses and prints without
numba, a kernel or the scientific stack, and the choices the parsers spell out stay equal
to the library's (parsing takes them from literals so as not to import it).

The imports are checked in fresh interpreters (``sys.modules`` after the help screens,
and ``-X importtime`` of ``python -m pneuhaptic --help``); no time is measured.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import get_args

import pytest

#: Libraries no ``--help`` may import (numba above all: importing it costs most of a second).
HEAVY = ("numba", "llvmlite", "numpy", "pandas", "scipy", "matplotlib", "pyarrow")
#: Modules of the package outside ``cli`` that parsing may import (the rest hold kernels or
#: import the scientific stack).
LIGHT = {"pneuhaptic", "pneuhaptic.__main__", "pneuhaptic.errors", "pneuhaptic.units"}

_HELP_ALL = """\
import argparse, contextlib, io, json, sys
from pneuhaptic.cli import build_parser, main

def walk(parser, path):
    yield path
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from walk(sub, [*path, name])

commands = list(walk(build_parser(), []))
for cmd in commands:
    with contextlib.redirect_stdout(io.StringIO()) as out:
        try:
            main([*cmd, "--help"])
        except SystemExit as exc:
            assert exc.code == 0, (cmd, exc.code)
    assert "usage: pneuhaptic" in out.getvalue(), cmd
print(json.dumps({"commands": commands, "modules": sorted(sys.modules)}))
"""


def _python(*args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "_ARGCOMPLETE"}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120,
                          env=env)


def _offending(modules: list[str]) -> list[str]:
    heavy = [m for m in modules if m.split(".")[0] in HEAVY]
    package = [m for m in modules if m.split(".")[0] == "pneuhaptic"
               and not (m in LIGHT or m == "pneuhaptic.cli" or m.startswith("pneuhaptic.cli."))]
    return sorted({m.split(".")[0] for m in heavy}) + package


def test_every_help_screen_imports_no_kernel_and_no_numba():
    proc = _python("-c", _HELP_ALL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    assert ["identify", "force"] in doc["commands"] and ["export", "c"] in doc["commands"]
    assert ["design", "sweep"] in doc["commands"] and len(doc["commands"]) > 20
    assert _offending(doc["modules"]) == [], (
        "a --help imported these; move the import into the command's run()/check(), or take "
        "the value from a literal kept equal by a test (see cli/bench.py's PROCEDURES)")


@pytest.mark.parametrize("command", [[], ["evaluate"], ["identify", "force"], ["design", "sweep"]])
def test_python_m_pneuhaptic_help_imports_no_numba(command):
    # the entry point itself, as a user runs it: every import it makes, from -X importtime
    proc = _python("-X", "importtime", "-m", "pneuhaptic", *command, "--help")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "usage: pneuhaptic" in proc.stdout
    imported = [line.split("|")[-1].strip() for line in proc.stderr.splitlines()
                if line.startswith("import time:") and "|" in line]
    assert "pneuhaptic.cli.app" in imported  # the report was read
    assert _offending(imported) == []


def test_gain_names_of_the_command_line_are_the_designs():
    # cli.gains spells the names out (--help lists them without importing the controllers)
    from pneuhaptic.cli.gains import GAIN_NAMES as CLI_GAIN_NAMES
    from pneuhaptic.control.design import GAIN_NAMES

    assert CLI_GAIN_NAMES == GAIN_NAMES
    assert list(CLI_GAIN_NAMES) == list(GAIN_NAMES)  # same order in --help and the messages


def _choices(*path: str) -> dict[str, list[str]]:
    import argparse

    from pneuhaptic.cli import build_parser

    parser = build_parser()
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return {a.dest: list(a.choices) for a in parser._actions
            if a.choices is not None and not isinstance(a, argparse._SubParsersAction)}


def test_choices_of_the_command_line_are_the_librarys():
    from pneuhaptic.ident.frf_fit import FitKind
    from pneuhaptic.ident.response import SweepMethod
    from pneuhaptic.workflows.controllers import CONTROLLERS
    from pneuhaptic.workflows.simulate import PROFILES

    assert _choices("evaluate")["controller"] == list(CONTROLLERS)
    assert sorted(_choices("export", "c")["controller"]) == sorted(CONTROLLERS)
    assert _choices("simulate")["profile"] == list(PROFILES)
    bandwidth = _choices("identify", "bandwidth")
    assert bandwidth["method"] == list(get_args(SweepMethod))
    assert sorted(bandwidth["fit"]) == sorted(get_args(FitKind))


def test_flow_columns_of_the_command_line_are_the_estimators():
    # identify flow reads (or refuses) its logs before importing the estimator
    from pneuhaptic.cli.identify import FLOW_COLUMNS
    from pneuhaptic.ident.flow import PowerFlowModel

    assert FLOW_COLUMNS == {v: PowerFlowModel(v).required_columns() for v in ("in", "out")}
