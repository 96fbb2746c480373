"""Worker pools whose processes die with their parent.

A killed ``reproduce`` or ``evaluate`` (kill -9, an out-of-memory kill) must not leave its
workers running or blocked forever. :func:`process_pool` starts forked workers that ask the
Linux kernel for SIGKILL when their parent dies (``prctl(PR_SET_PDEATHSIG)`` through
ctypes); elsewhere, or when that call is unavailable, a daemon thread in each worker polls
the parent's process id and exits the worker when the parent is gone.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

from ..errors import ParameterError

PR_SET_PDEATHSIG = 1
#: Period of the fallback parent check [s].
POLL_S = 0.5


def _prctl_pdeathsig() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)
        time.sleep(POLL_S)


def die_with_parent(parent_pid: int) -> None:
    """Worker initializer: end this process when ``parent_pid`` dies.

    Parameters
    ----------
    parent_pid : int
        Process id of the parent (the pool's owner).
    """
    armed = _prctl_pdeathsig()
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True,
                         name="pneuhaptic-parent-watch").start()


def process_pool(jobs: int) -> ProcessPoolExecutor:
    """A pool of ``jobs`` forked workers that die with this process.

    Parameters
    ----------
    jobs : int
        Worker processes.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
    """
    return ProcessPoolExecutor(jobs, mp_context=get_context("fork"), initializer=die_with_parent,
                               initargs=(os.getpid(),))


def dask_results(scheduler: Any, fn: Callable[..., Any], calls: Iterable[tuple],
                 **kwargs: Any) -> Iterator[Any]:
    """``fn(*call, **kwargs)`` for each call on a Dask cluster, yielded as they finish.

    The futures are cancelled when the caller stops early (an error, Ctrl-C), and a client
    made here from an address is closed at the end.

    Parameters
    ----------
    scheduler : str or distributed.Client
        The scheduler's address (``--scheduler``) or a client.
    fn : callable
        The task (importable, so that the workers can unpickle it).
    calls : iterable of tuple
        Each task's positional arguments.
    **kwargs
        Keyword arguments of every task.

    Yields
    ------
    object
        Each task's result, in the order they finish.

    Raises
    ------
    ParameterError
        When dask[distributed] is missing or the scheduler cannot be reached.
    """
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:  # pragma: no cover - dask is a dependency
        raise ParameterError(
            "--scheduler: needs dask[distributed] (pip install 'dask[distributed]')") from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout="3s") if own else scheduler
    except OSError as exc:
        raise ParameterError(
            f"--scheduler={scheduler!r}: cannot connect to a Dask scheduler ({exc})") from None
    try:
        futures = [client.submit(fn, *call, **kwargs, pure=False) for call in calls]
        try:
            for fut in dask_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()


__all__ = ["dask_results", "die_with_parent", "process_pool"]
