"""Progress on stderr: the tqdm bar keeps the old ``progress()`` API, a stage's clock can
start before its first item, and the compile step is visible and timed."""

from __future__ import annotations

import io
import sys
import threading
import time

import pytest

from pneuhaptic import progress as pg


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_items_pass_through_with_and_without_total(capsys):
    assert list(pg.progress(range(3), label="x")) == [0, 1, 2]
    assert list(pg.progress(iter("ab"), label="x", total=2)) == ["a", "b"]
    assert list(pg.progress(range(2), label="x", enabled=False)) == [0, 1]
    out, err = capsys.readouterr()
    assert out == ""  # stdout stays clean for --json
    assert err.count("\n") == 4  # two enabled bars: a start and an end line each


def test_log_lines_without_a_terminal(capsys):
    list(pg.progress(range(7), label="bench", total=7))
    err = capsys.readouterr().err
    assert "\r" not in err and err.isascii()
    start, end = err.splitlines()
    assert start.startswith("bench:   0%") and "0/7" in start
    assert end.startswith("bench: 100%") and "7/7" in end


def test_stage_clock_includes_time_before_the_first_item(capsys):
    since = time.perf_counter() - 65.0  # e.g. compilation before the pool started
    list(pg.progress(range(2), label="evaluate smc", total=2, since=since))
    assert "[01:05<" in capsys.readouterr().err.splitlines()[-1]


def test_a_bar_on_a_terminal_redraws_in_place(monkeypatch):
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    list(pg.progress(range(3), label="evaluate", total=3, since=time.perf_counter() - 5))
    text = tty.getvalue()
    assert "\r" in text and text.endswith("\n") and "3/3" in text and "[00:05<" in text


def test_an_interrupted_stage_reports_what_it_finished(capsys):
    with pytest.raises(RuntimeError):
        for k in pg.progress(range(5), label="bench", total=5):
            if k == 2:
                raise RuntimeError("stop")
    assert "2/5" in capsys.readouterr().err.splitlines()[-1]


def test_compile_step_is_announced_and_timed(capsys):
    with pg.compiling() as step:
        time.sleep(0.01)
    first, last = capsys.readouterr().err.splitlines()
    assert first == "compiling kernels (first run only) ..."
    assert last.startswith("compiling kernels (first run only): loaded from cache in ")
    assert 0.01 <= step.seconds < pg.CACHED_BELOW_S and step.cached
    with pg.compiling("loops", enabled=False) as quiet:
        pass
    assert capsys.readouterr().err == "" and quiet.seconds >= 0


def test_compile_step_on_a_terminal_stops_its_ticker(monkeypatch):
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    monkeypatch.setattr(pg, "CACHED_BELOW_S", 0.0)  # report it as compiled
    monkeypatch.setattr(pg, "_REFRESH_S", 0.01)
    with pg.compiling() as step:
        assert any(t.name == "pneuhaptic-compiling" for t in threading.enumerate())
        time.sleep(0.05)
    assert not any(t.name == "pneuhaptic-compiling" for t in threading.enumerate())
    text = tty.getvalue()
    assert text.count("compiling kernels (first run only): 00:00") >= 2  # redrawn while it ran
    assert f"done in {step.seconds:.1f} s" in text and not step.cached


def test_compile_step_that_fails_says_so(capsys):
    with pytest.raises(ValueError), pg.compiling():
        raise ValueError("bad kernel")
    assert "failed after" in capsys.readouterr().err


def test_without_a_terminal_a_long_bar_writes_lines_in_between(capsys, monkeypatch):
    monkeypatch.setattr(pg, "LOG_EVERY_S", 0.0)  # a line after every finished item
    list(pg.progress(range(4), label="evaluate", total=4))
    lines = capsys.readouterr().err.splitlines()
    assert [ln.split("| ")[-1].split()[0] for ln in lines] == ["0/4", "1/4", "2/4", "3/4", "4/4"]
    assert all(ln.startswith("evaluate:") for ln in lines)
    monkeypatch.setattr(pg, "LOG_EVERY_S", 1e9)  # none in between when items come quickly
    list(pg.progress(range(4), label="evaluate", total=4))
    assert len(capsys.readouterr().err.splitlines()) == 2


def test_a_stage_is_named_and_timed(capsys):
    with pg.stage("identify eqs. 4, 6, 7, 8 from 12 logs") as step:
        time.sleep(0.01)
    first, last = capsys.readouterr().err.splitlines()
    assert first == "identify eqs. 4, 6, 7, 8 from 12 logs ..."
    assert last == f"identify eqs. 4, 6, 7, 8 from 12 logs: done in {step.seconds:.1f} s"
    assert step.seconds >= 0.01 and not step.cached
    with pytest.raises(KeyError), pg.stage("report"):
        raise KeyError("x")
    assert "report: failed after" in capsys.readouterr().err
    with pg.stage("quiet", enabled=False):
        pass
    assert capsys.readouterr().err == ""


def test_a_stage_on_a_terminal_ends_on_one_line(monkeypatch):
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    with pg.stage("report: the page") as step:
        pass
    text = tty.getvalue()
    assert text.endswith("\n") and f"report: the page: done in {step.seconds:.1f} s" in text
    assert not any(t.name == "pneuhaptic-compiling" for t in threading.enumerate())
