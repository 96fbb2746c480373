"""Run a sweep: on this machine's cores or on a Dask distributed cluster, resumably.

The designs still missing from the store (:class:`~pneuhaptic.studies.store.DesignStore`)
are cut into tasks; each task evaluates its designs one after the other
(:func:`evaluate_task`) and returns their rows, which are appended to the store as each
task finishes (``as_completed``), so a killed sweep keeps every finished task and a rerun
does only the rest.

* **local** (default): ``jobs`` forked worker processes (:func:`~pneuhaptic.workflows.pool.process_pool`,
  which die with their parent), small tasks (a few designs) so the store grows steadily;
  the compiled loops are loaded before the fork and inherited.
* **Dask** (``scheduler="tcp://host:port"`` or a ``distributed.Client``): tasks of
  ``task_designs`` designs each (a few hundred) submitted to the cluster and gathered
  with ``distributed.as_completed``; workers need pneuhaptic importable.

A task's designs are evaluated as one group (:func:`~pneuhaptic.studies.evaluate.evaluate_designs`):
each design's identification runs on its own, its sweeps and tracking runs go through the
batch loop with the other designs of the task, serially in the worker (the workers are
already one per core).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ParameterError
from ..sim.params import TwinParams
from .evaluate import PROTOCOLS, Tracking, evaluate_designs
from .levers import apply_levers, lever_values
from .spec import SweepSpec, design_id
from .store import DesignStore, select

#: ``progress(iterable, total=n)`` wrapping the finished designs (a progress bar).
Progress = Callable[..., Any]


def base_hash(params: TwinParams) -> str:
    """Hash of the starting twin parameters (part of every design id).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Starting design.
    """
    return hashlib.sha256(params.to_toml().encode()).hexdigest()[:16]


def n_changes(values: dict[str, float], start: dict[str, float]) -> int:
    """Levers of a design that differ from the starting design (relative 1e-9).

    Parameters
    ----------
    values, start : dict
        Lever values of the design and of the starting design.
    """
    return sum(not np.isclose(values[k], start[k], rtol=1e-9, atol=1e-12) for k in start)


def evaluate_task(items: Sequence[tuple[str, dict[str, float]]], base: TwinParams,
                  protocol: str, tracking: Tracking, seed: int) -> list[dict[str, Any]]:
    """Evaluate a task's designs as one group (a worker's job).

    Parameters
    ----------
    items : sequence of (str, dict)
        ``(design_id, lever values)``.
    base : pneuhaptic.sim.params.TwinParams
        Starting design.
    protocol : str
        Protocol name (:data:`~pneuhaptic.studies.evaluate.PROTOCOLS`).
    tracking : Tracking
        The Table 1 subset.
    seed : int
        Sensor noise seed.

    Returns
    -------
    list of dict
        One result row per design; a design the twin refuses has ``status = "invalid"``.
    """
    start = lever_values(base)
    rows: list[dict[str, Any]] = []
    valid: list[tuple[int, TwinParams]] = []
    for did, values in items:
        row: dict[str, Any] = {"design_id": did, **values, "n_changes": n_changes(values, start)}
        try:
            changed = {k: v for k, v in values.items()
                       if not np.isclose(v, start[k], rtol=1e-9, atol=1e-12)}
            valid.append((len(rows), apply_levers(base, changed)))
        except ParameterError as exc:
            row.update(status="invalid", error=str(exc).splitlines()[0][:300])
        rows.append(row)
    results = evaluate_designs([p for _, p in valid], PROTOCOLS[protocol], tracking, seed)
    for (i, _), result in zip(valid, results, strict=True):
        rows[i].update(result)
    return rows


def _warm_up() -> None:
    """Load the compiled loops of the procedures and the force controller (before a fork)."""
    from ..control.openloop import OpenLoop
    from ..control.pressure import PressureController
    from ..control.smc import ForceController
    from ..sim.simulate import warm_up
    from ..terrain.curves import get_curve

    fs = TwinParams().sensors.sample_rate_hz
    warm_up(OpenLoop().build(fs, 1), PressureController(np.zeros(1), 1.0).build(fs),
            ForceController(get_curve("C1")).build(fs))


def _chunks(items: list[Any], size: int) -> list[list[Any]]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def _local(tasks: list[list[Any]], args: tuple, jobs: int) -> Iterator[list[dict[str, Any]]]:
    if jobs <= 1 or len(tasks) <= 1:
        for t in tasks:
            yield evaluate_task(t, *args)
        return
    from ..workflows.pool import process_pool

    with process_pool(min(jobs, len(tasks))) as pool:
        futures = [pool.submit(evaluate_task, t, *args) for t in tasks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _dask(tasks: list[list[Any]], args: tuple, scheduler: Any) -> Iterator[list[dict[str, Any]]]:
    from ..workflows.pool import dask_results

    return dask_results(scheduler, evaluate_task, [(t, *args) for t in tasks])


def run_sweep(spec: SweepSpec, out: str | Path, *, base: TwinParams | None = None, jobs: int = 1,
              scheduler: Any = None, progress: Progress | None = None,
              task_designs: int | None = None) -> pd.DataFrame:
    """Evaluate every design of ``spec`` not yet in ``out/designs`` and return the table.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : str or pathlib.Path
        Output folder; results go to ``out/designs/`` (:class:`~pneuhaptic.studies.store.DesignStore`).
    base : pneuhaptic.sim.params.TwinParams, optional
        Starting design (default: the calibrated bench).
    jobs : int
        Local worker processes (ignored with ``scheduler``).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or client: run the tasks on that cluster.
    progress : callable, optional
        ``progress(iterable, total=n)`` around the finished designs (one item per design).
    task_designs : int, optional
        Designs per task (default: ``spec.task_designs`` on Dask, 4 locally).

    Returns
    -------
    pandas.DataFrame
        The spec's designs (starting design first) with their results
        (:data:`~pneuhaptic.studies.store.COLUMNS`).
    """
    base = TwinParams() if base is None else base
    store = DesignStore(Path(out) / "designs")
    start = lever_values(base)
    settings, bh = spec.settings(), base_hash(base)
    designs = [(design_id(v, settings, bh), v) for v in spec.designs(start)]
    done = store.done_ids()
    todo = [d for d in designs if d[0] not in done]
    size = task_designs or (spec.task_designs if scheduler is not None else 4)
    tasks = _chunks(todo, max(1, size))
    args = (base, spec.protocol, spec.tracking, spec.seed)
    if tasks:
        if scheduler is None:
            _warm_up()
            it = _local(tasks, args, jobs)
        else:
            it = _dask(tasks, args, scheduler)
        def stored(finished: Iterator[list[dict[str, Any]]]) -> Iterator[int]:
            # one item per design (a task returns one row per design), so the bar that
            # says "designs" counts designs, not tasks of several
            for rows in finished:
                store.append(rows)
                yield from range(len(rows))

        for _ in (progress(stored(it), total=len(todo)) if progress else stored(it)):
            pass
        store.compact()
    return select(store.table(), [d[0] for d in designs])


def default_jobs() -> int:
    """One local worker per core."""
    return max(1, os.cpu_count() or 1)


__all__ = ["base_hash", "default_jobs", "evaluate_task", "n_changes", "run_sweep"]
