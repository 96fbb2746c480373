"""The package's one-way layering holds (import-linter contracts in ``pyproject.toml``)."""

from __future__ import annotations

import ast
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "pneuhaptic"


def test_import_contracts_hold():
    """Every contract kept: layers import only downwards; Table 1 reaches only experiments and report."""
    exe = shutil.which("lint-imports", path=str(pathlib.Path(sys.executable).parent))
    if exe is None:
        pytest.fail("lint-imports (import-linter) is not installed; `pip install -e .[test]`")
    proc = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


def test_no_module_over_350_lines_without_a_reason():
    """Small modules with one job; a longer one states why at its top ('Long module:')."""
    long = []
    for f in PACKAGE.rglob("*.py"):
        text = f.read_text()
        n = text.count("\n")
        if n > 350:
            doc = ast.get_docstring(ast.parse(text)) or ""
            if "Long module:" not in doc:
                long.append(f"{f.relative_to(ROOT)} ({n} lines)")
    assert not long, "modules over 350 lines without a reason: " + ", ".join(long)
