"""A minimal progress bar on standard error (standard output stays clean for JSON)."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def progress(items: Iterable[T], *, label: str, total: int | None = None,
             enabled: bool = True) -> Iterator[T]:
    """Yield ``items`` while drawing ``label [####....] k/n  t s`` on stderr.

    On a terminal the bar is redrawn after each item; otherwise one line is written at the
    end.

    Parameters
    ----------
    items : iterable
        The items, passed through unchanged.
    label : str
        Text before the bar.
    total : int, optional
        Number of items (default: ``len(list(items))``, which consumes an iterator first).
    enabled : bool
        Draw the bar; ``False`` only passes the items through.

    Yields
    ------
    object
        Each item of ``items``.
    """
    seq = list(items) if total is None else items
    n = len(seq) if total is None else total  # type: ignore[arg-type]
    start = time.perf_counter()
    tty = sys.stderr.isatty()
    for k, item in enumerate(seq, 1):
        yield item
        if enabled:
            width = 24
            filled = int(width * k / max(n, 1))
            bar = "#" * filled + "." * (width - filled)
            msg = f"{label:<18} [{bar}] {k}/{n}  {time.perf_counter() - start:5.1f} s"
            if tty:
                sys.stderr.write("\r" + msg + ("\n" if k == n else ""))
            elif k == n:
                sys.stderr.write(msg + "\n")
            sys.stderr.flush()
