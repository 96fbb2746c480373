"""Every script in examples/ runs in an empty folder (quick mode), prints what it promises and
writes its figure there: in this process in the default suite (the compiled loops shared,
about 15 s), and as ``python examples/X.py`` in a fresh process with ``-m slow`` (about
2.5 min, each process loading the loops again)."""

from __future__ import annotations

import os
import pathlib
import runpy
import subprocess
import sys

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EXAMPLES = sorted((pathlib.Path(__file__).resolve().parents[1] / "examples").glob("plot_*.py"))


def _check(name: str, out: str, folder: pathlib.Path) -> list[pathlib.Path]:
    assert out.strip(), f"{name} printed nothing"
    assert "nan" not in out.lower(), f"{name} printed a NaN:\n{out}"
    figures = list(folder.glob("*.png"))
    assert figures, f"{name} wrote no figure in {folder}"
    # a PNG of a drawn figure is tens of kB; an empty canvas a few hundred bytes
    assert all(f.stat().st_size > 5000 for f in figures), [(f.name, f.stat().st_size) for f in figures]
    assert "figure -> " in out
    return figures


def test_there_are_examples():
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_in_an_empty_folder_and_writes_its_figure(path, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PNEUHAPTIC_QUICK", "1")
    monkeypatch.chdir(tmp_path)
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        plt.close("all")
    figures = _check(path.name, capsys.readouterr().out, tmp_path)
    assert {f.parent for f in figures} == {tmp_path}  # written where it was run, nowhere else


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_as_a_script(path, tmp_path):
    env = {**os.environ, "PNEUHAPTIC_QUICK": "1", "MPLBACKEND": "Agg"}
    run = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=1800)
    assert run.returncode == 0, f"{path.name} failed:\n{run.stderr[-3000:]}"
    assert _check(path.name, run.stdout, tmp_path)
