"""Every script in examples/ runs as ``python examples/X.py`` in an empty folder (quick mode),
prints what it promises and writes its figure there."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLES = sorted((pathlib.Path(__file__).resolve().parents[1] / "examples").glob("plot_*.py"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_in_an_empty_folder_and_writes_its_figure(path, tmp_path):
    env = {**os.environ, "PNEUHAPTIC_QUICK": "1", "MPLBACKEND": "Agg"}
    run = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=1800)
    assert run.returncode == 0, f"{path.name} failed:\n{run.stderr[-3000:]}"
    out = run.stdout
    assert out.strip(), f"{path.name} printed nothing"
    assert "nan" not in out.lower(), f"{path.name} printed a NaN:\n{out}"
    figures = list(tmp_path.glob("*.png"))
    assert figures, f"{path.name} wrote no figure in {tmp_path}"
    # a PNG of a drawn figure is tens of kB; an empty canvas a few hundred bytes
    assert all(f.stat().st_size > 5000 for f in figures), [(f.name, f.stat().st_size) for f in figures]
    assert f"figure -> {figures[0].resolve()}" in out or "figure -> " in out
