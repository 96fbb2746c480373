"""Every script in examples/ runs (quick mode) and prints what it promises."""

from __future__ import annotations

import pathlib
import runpy

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EXAMPLES = sorted((pathlib.Path(__file__).resolve().parents[1] / "examples").glob("plot_*.py"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs(path, monkeypatch, capsys):
    monkeypatch.setenv("PNEUHAPTIC_QUICK", "1")
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        plt.close("all")
    out = capsys.readouterr().out
    assert out.strip(), f"{path.name} printed nothing"
    assert "nan" not in out.lower(), f"{path.name} printed a NaN:\n{out}"
