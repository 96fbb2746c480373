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


def _imported_modules(tree: ast.AST) -> list[str]:
    """Modules a file imports (absolute names; relative ``from`` imports as ``.name``)."""
    found = []
    for node in ast.walk(tree):  # the code only: a generated module's template is a string
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            found.append("." * node.level + (node.module or ""))
    return found


def test_kernels_take_njit_from_the_jit_module():
    """Only ``pneuhaptic.jit`` (and ``codecache``) import numba: a kernel module takes ``njit``
    from it, so the code cache is installed before any ``@njit(cache=True)`` is decorated,
    whichever module is imported first."""
    direct, users = [], 0
    for f in sorted(PACKAGE.rglob("*.py")):
        mods = _imported_modules(ast.parse(f.read_text()))
        if f.name in ("jit.py", "codecache.py") and f.parent == PACKAGE:
            continue
        if any(m == "numba" or m.startswith("numba.") for m in mods):
            direct.append(str(f.relative_to(ROOT)))
        users += any(m.lstrip(".") == "jit" for m in mods)
    assert not direct, "import njit from pneuhaptic.jit, not numba: " + ", ".join(direct)
    assert users >= 25  # the kernel modules (30 in 2026-12) were found
