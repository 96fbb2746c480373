"""Progress on standard error (standard output stays clean for JSON), drawn by tqdm.

Three helpers:

* :func:`progress` wraps the items of a stage in a bar (``label  43%|####  | 3/7 [00:12<00:16]``);
  its clock can start before the first item (``since=``), so a stage's time includes the
  kernel compilation that precedes its first item;
* :func:`compiling` shows the first-run numba compilation as a step of its own
  (``compiling kernels (first run only)``, its elapsed time counting while it runs);
* :func:`stage` shows a step that has no items to count (``identify: done in 1.9 s``).

On a terminal all three redraw in place; elsewhere (CI logs, files) each writes one line when
it starts and one when it ends, with no carriage returns, and a bar writes a line in between
whenever an item finished and :data:`LOG_EVERY_S` passed since its last line.
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO, TypeVar

from tqdm import tqdm

T = TypeVar("T")

#: Below this many seconds the compile step is reported as loaded from numba's disk cache.
CACHED_BELOW_S = 1.5
_REFRESH_S = 0.5
#: Without a terminal, a bar writes a line when an item finished this long after its last
#: line [s] (besides its first and last line).
LOG_EVERY_S = 5.0
_BAR = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}]"


def _stream() -> IO[str]:
    return sys.stderr  # looked up per call: tests and the CLI redirect it


def _ncols() -> int:
    return min(100, shutil.get_terminal_size((100, 20)).columns or 100)


def _line(done: int, total: int, elapsed_s: float, label: str) -> str:
    """One plain-text bar for logs (ASCII, no carriage return)."""
    return tqdm.format_meter(done, total, elapsed_s, prefix=label, ascii=True, ncols=80,
                             bar_format=_BAR)


def _is_tty(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def progress(items: Iterable[T], *, label: str, total: int | None = None, enabled: bool = True,
             since: float | None = None) -> Iterator[T]:
    """Yield ``items`` while drawing a tqdm bar ``label  k/n [elapsed<remaining]`` on stderr.

    Parameters
    ----------
    items : iterable
        The items, passed through unchanged.
    label : str
        Text before the bar (the stage's name).
    total : int, optional
        Number of items (default: ``len(list(items))``, which consumes an iterator first).
    enabled : bool
        Draw the bar; ``False`` only passes the items through.
    since : float, optional
        :func:`time.perf_counter` value at which the stage started [s] (default: when the
        first item is requested). Pass the time taken before any compilation or pool start
        so the bar's elapsed time is the stage's.

    Yields
    ------
    object
        Each item of ``items``.

    Examples
    --------
    >>> list(progress(range(3), label="demo", enabled=False))
    [0, 1, 2]
    """
    seq: Iterable[T] = list(items) if total is None else items
    n = len(seq) if total is None else total  # type: ignore[arg-type]
    if not enabled:
        yield from seq
        return
    stream = _stream()
    tty = _is_tty(stream)
    bar = tqdm(total=n, desc=label, file=stream, disable=not tty, leave=True, ncols=_ncols(),
               mininterval=0.2, bar_format=_BAR)
    start = time.perf_counter() if since is None else since
    if tty and since is not None:
        bar.start_t -= time.perf_counter() - since
        bar.refresh()
    elif not tty:
        stream.write(_line(0, n, time.perf_counter() - start, label) + "\n")
        stream.flush()
    done = 0
    last_line = time.perf_counter()
    try:
        for item in seq:
            yield item
            done += 1
            bar.update(1)
            if not tty and done < n and time.perf_counter() - last_line >= LOG_EVERY_S:
                last_line = time.perf_counter()
                stream.write(_line(done, n, last_line - start, label) + "\n")
                stream.flush()
    finally:
        bar.close()
        if not tty:
            stream.write(_line(done, n, time.perf_counter() - start, label) + "\n")
            stream.flush()


def note(text: str, *, enabled: bool = True) -> None:
    """Write one line of progress (a stage that was skipped, what a stage will run).

    Parameters
    ----------
    text : str
        The line (no newline).
    enabled : bool
        Write it; ``False`` does nothing.

    Examples
    --------
    >>> note("bench: 12 of 12 logs reused", enabled=False)
    """
    if enabled:
        stream = _stream()
        stream.write(text + "\n")
        stream.flush()


@dataclass
class CompileStep:
    """What :func:`compiling` yields: filled in when the block ends.

    Attributes
    ----------
    label : str
        The step's text.
    seconds : float
        Wall time of the block [s] (0 while it runs).
    cached : bool
        Whether it took less than :data:`CACHED_BELOW_S`, i.e. the kernels came from numba's
        disk cache rather than being compiled.
    """

    label: str
    seconds: float = 0.0
    cached: bool = False


@contextmanager
def compiling(what: str = "kernels", *, enabled: bool = True) -> Iterator[CompileStep]:
    """Show the block as the step ``compiling <what> (first run only)`` on stderr.

    Wrap the code that compiles (or loads from numba's disk cache) the loops before a stage
    starts, e.g. :func:`pneuhaptic.sim.simulate.warm_up`. On a terminal the line shows its
    elapsed time while the block runs (redrawn twice a second by a helper thread, stopped
    before the block's end returns, so forking a process pool afterwards is safe); at the
    end it reads ``done in 19.4 s`` or, when it was quick, ``loaded from cache in 0.3 s``.

    Parameters
    ----------
    what : str
        What is compiled (the step reads ``compiling <what> (first run only)``).
    enabled : bool
        Show the step; ``False`` only times the block.

    Yields
    ------
    CompileStep
        Its ``seconds`` [s] and ``cached`` are set when the block ends (also on error).

    Examples
    --------
    >>> with compiling("demo kernels", enabled=False) as step:
    ...     pass
    >>> step.seconds >= 0 and step.cached
    True
    """
    step = CompileStep(f"compiling {what} (first run only)")

    def outcome(seconds: float) -> str:
        step.cached = seconds < CACHED_BELOW_S
        return "loaded from cache in" if step.cached else "done in"

    with _timed_step(step, enabled, outcome):
        yield step


@contextmanager
def stage(label: str, *, enabled: bool = True) -> Iterator[CompileStep]:
    """Show the block as a named step on stderr: ``label ...``, then ``label: done in 1.9 s``.

    For a stage with no items to count (identification, writing a report); on a terminal
    its elapsed time counts while it runs, as for :func:`compiling`.

    Parameters
    ----------
    label : str
        The stage's name (and what it does, e.g. ``"identify eqs. 4, 6, 7, 8 from 12 logs"``).
    enabled : bool
        Show the step; ``False`` only times the block.

    Yields
    ------
    CompileStep
        Its ``seconds`` [s] are set when the block ends (``cached`` stays False).

    Examples
    --------
    >>> with stage("demo", enabled=False) as step:
    ...     pass
    >>> step.seconds >= 0
    True
    """
    step = CompileStep(label)
    with _timed_step(step, enabled, lambda seconds: "done in"):
        yield step


@contextmanager
def _timed_step(step: CompileStep, enabled: bool, outcome: Callable[[float], str]
                ) -> Iterator[None]:
    """The block as the line ``step.label``: a ticking line on a terminal, else a start and
    an end line; ``outcome(seconds)`` gives the end line's verb."""
    stream = _stream()
    tty = enabled and _is_tty(stream)
    bar = tqdm(total=None, desc=step.label, file=stream, disable=not tty, leave=True,
               ncols=_ncols(), bar_format="{desc}: {elapsed}")
    stop = threading.Event()
    ticker = None
    if tty:
        def tick() -> None:
            while not stop.wait(_REFRESH_S):
                bar.refresh()

        ticker = threading.Thread(target=tick, name="pneuhaptic-compiling", daemon=True)
        ticker.start()
    elif enabled:
        stream.write(f"{step.label} ...\n")
        stream.flush()
    t0 = time.perf_counter()
    ok = False
    try:
        yield
        ok = True
    finally:
        step.seconds = time.perf_counter() - t0
        verb = outcome(step.seconds)
        stop.set()
        if ticker is not None:
            ticker.join()
        note = f"{verb if ok else 'failed after'} {step.seconds:.1f} s"
        if tty:
            bar.bar_format = "{desc}"
            bar.set_description_str(f"{step.label}: {note}", refresh=False)
        bar.close()
        if enabled and not tty:
            stream.write(f"{step.label}: {note}\n")
            stream.flush()


__all__ = ["CACHED_BELOW_S", "LOG_EVERY_S", "CompileStep", "compiling", "note", "progress", "stage"]
