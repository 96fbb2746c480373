"""``zoo``: the whole chain on every plant of the zoo (issue #26), one table.

Each plant (:mod:`pneuhaptic.workflows.zoo_plants`) runs :func:`pneuhaptic.workflows.reproduce.run`
in its own folder ``out/<plant>/`` (bench procedures -> identification -> tuning -> Table 1
for every law), then an injected check of the run (``pneuhaptic zoo`` passes the C export's
replay, ``export verify``, which this layer cannot import). A plant whose chain stops
records the stage's message (the estimator's refusal) and the others go on. Plants run in
a local process pool (:func:`~pneuhaptic.workflows.pool.process_pool`, one plant per worker,
each plant's own stages serial) or on a Dask cluster (``scheduler``), as ``design sweep``
does (:mod:`pneuhaptic.studies.runner`).

Per plant the row holds the plant's effective truth, the identified values beside it, the
bandwidth, per law the Table 1 cells with ``reversals_per_s`` (command) and
``valve_reversals_per_s`` (true valve flow) and two criteria of issue #26: every tuned law
(all but ``smc-paper``) at or below :data:`REVERSAL_LIMIT_PER_S` valve reversals per
second in every cell, and the tuned default law (``smc``) at or below the paper's law in
at least :data:`BEAT_PAPER_CELLS` of the 16 cells.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError
from ..io.atomic import write_json_atomic
from .bench_stage import SWEEP_PWM_HZ
from .pool import dask_results
from .zoo_plants import Plant, effective_truth, plants

REVERSAL_LIMIT_PER_S = 4.0
"""Valve reversals per second a tuned law may make in a Table 1 cell (issue #26) [1/s]."""
BEAT_PAPER_CELLS = 14
"""Cells of 16 in which the tuned default law must be at or below the paper's law."""
TUNED_LAWS = ("smc", "pd", "cascade")
"""The laws tuned from the identified models (``smc-paper`` is the paper's as printed)."""

#: A check of a finished plant: ``check(result) -> dict`` with ``"ok"`` (``export verify``).
Check = Callable[[Any], dict]
#: ``progress(iterable, total=n)`` around the finished plants (a progress bar).
Progress = Callable[..., Iterable[Any]]


def _lohm_full_duty(flow: dict) -> float:
    """Rating at 100 % duty of an eq. 6/7 map ``DC = a L^-b + c`` [Lohm]."""
    a, b, c = flow["a"], flow["b"], flow["c"]
    return float(((100.0 - c) / a) ** (-1.0 / b)) if a > 0 and b > 0 and c < 100 else math.nan


def identified(doc: dict) -> dict[str, Any]:
    """The identified values to set beside a plant's effective truth.

    Parameters
    ----------
    doc : dict
        A ``results.json`` document (:func:`pneuhaptic.workflows.reproduce.run`).

    Returns
    -------
    dict
        ``gas_volume_ml`` (V0 of the sealed compressions) and its ``_std``,
        ``heat_transfer_time_s``, ``inlet``/``outlet`` ``dead_time_ms`` and ``lohm`` (the flow
        map at 100 % duty), ``bandwidth_40hz_hz``.
    """
    vol, delay, flows = doc["volume_model"], doc["valve_delay"], doc["flow_models"]
    bw = doc["bandwidth"].get("40", {})
    return {"gas_volume_ml": vol["V0_mL"], "gas_volume_std_ml": vol.get("V0_std_mL"),
            "heat_transfer_time_s": vol.get("heat_transfer_time_s"),
            "inlet": {"dead_time_ms": delay["in"]["dead_time_ms"],
                      "lohm": _lohm_full_duty(flows["in"])},
            "outlet": {"dead_time_ms": delay["out"]["dead_time_ms"],
                       "lohm": _lohm_full_duty(flows["out"])},
            "bandwidth_40hz_hz": bw.get("bandwidth_hz")}


def criteria(controllers: dict) -> dict[str, Any]:
    """Issue #26's per-plant criteria on the Table 1 cells of every law.

    Parameters
    ----------
    controllers : dict
        ``results.json``'s ``controllers``: law -> curve -> rate -> cell.

    Returns
    -------
    dict
        ``max_valve_reversals_per_s`` and ``max_reversals_per_s`` per law,
        ``quiet_laws_ok`` (every tuned law <= :data:`REVERSAL_LIMIT_PER_S` in every cell),
        ``smc_at_or_below_paper`` (cells) and ``smc_beats_paper_ok``.
    """
    def cells(law: str) -> list[tuple[str, str, dict]]:
        return [(c, r, v) for c, row in controllers.get(law, {}).items() for r, v in row.items()]

    def peak(law: str, key: str) -> float:
        return max((float(v.get(key, math.nan)) for _, _, v in cells(law)), default=math.nan)

    valve = {law: peak(law, "valve_reversals_per_s") for law in controllers}
    command = {law: peak(law, "reversals_per_s") for law in controllers}
    paper = controllers.get("smc-paper", {})
    beat = sum(1 for c, r, v in cells("smc")
               if math.isfinite(v["mean_N"]) and v["mean_N"] <= paper.get(c, {}).get(r, {}).get(
                   "mean_N", math.nan))
    quiet = all(valve.get(law, math.inf) <= REVERSAL_LIMIT_PER_S for law in TUNED_LAWS)
    return {"max_valve_reversals_per_s": valve, "max_reversals_per_s": command,
            "quiet_laws_ok": quiet, "smc_at_or_below_paper": beat,
            "smc_beats_paper_ok": beat >= BEAT_PAPER_CELLS}


def stage_reached(folder: str | Path) -> str:
    """The stage a plant's chain stopped in, from what it wrote before stopping.

    Parameters
    ----------
    folder : str or pathlib.Path
        The plant's run folder.

    Returns
    -------
    str
        ``"bench"`` (a pressure sweep's log missing: the bench procedures, or the plant
        fits the sweeps' controller needs), ``"identify"`` (no model saved), ``"tune"``
        (models, no ``ctrl.toml``), ``"evaluate"`` (no ``results.json``) or ``"done"``.
    """
    f = Path(folder)
    if not all((f / "logs" / f"bench_sweep_{hz:g}hz.csv").exists() for hz in SWEEP_PWM_HZ):
        return "bench"
    if not (f / "force_model.json").exists():
        return "identify"
    if not (f / "ctrl.toml").exists():
        return "tune"
    return "evaluate" if not (f / "results.json").exists() else "done"


def run_plant(name: str, out: str | Path, *, quick: bool = True,
              check: Check | None = None) -> dict[str, Any]:
    """The whole chain on one plant; never raises for the chain's own refusals.

    Parameters
    ----------
    name : str
        Plant name (:func:`~pneuhaptic.workflows.zoo_plants.plants`).
    out : str or pathlib.Path
        The zoo's folder; the plant's run goes to ``out/<name>/``.
    quick : bool
        ``reproduce --quick``'s protocols.
    check : callable, optional
        Run on the finished :class:`~pneuhaptic.workflows.reproduce.ReproduceResult`
        (``export verify``); its dict goes to the row's ``export``.

    Returns
    -------
    dict
        ``plant``, ``description``, ``provenance``, ``effective`` (the truth), ``status``
        (``"ok"`` or ``"failed"``), ``error`` (the refusal's first line), ``error_type``,
        ``stage`` (:func:`stage_reached`, failed plants),
        ``identified``, ``criteria``, ``controllers`` (the cells), ``export``,
        ``wall_s``.
    """
    from . import reproduce

    plant: Plant = plants([name])[0]
    params = plant.params()
    row: dict[str, Any] = {"plant": name, "description": plant.description,
                           "provenance": plant.provenance, "effective": effective_truth(params),
                           "status": "ok", "error": None, "error_type": None}
    t0 = time.perf_counter()
    try:
        result = reproduce.run(Path(out) / name, quick=quick, params=params, jobs=1, show=False)
    except PneuhapticError as exc:
        row.update(status="failed", error=str(exc).splitlines()[0], error_type=type(exc).__name__,
                   stage=stage_reached(Path(out) / name), wall_s=time.perf_counter() - t0)
        return row
    except Exception as exc:  # a bug, not a refusal: recorded, the other plants go on
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}".splitlines()[0],
                   error_type="bug", stage=stage_reached(Path(out) / name),
                   traceback=traceback.format_exc(limit=8), wall_s=time.perf_counter() - t0)
        return row
    doc = result.doc
    row["identified"] = identified(doc)
    row["controllers"] = doc["controllers"]
    row["criteria"] = criteria(doc["controllers"])
    row["comparisons"] = doc.get("comparisons")
    if check is not None:
        try:
            row["export"] = check(result)
        except PneuhapticError as exc:
            row["export"] = {"ok": False, "error": str(exc).splitlines()[0]}
    row["wall_s"] = time.perf_counter() - t0
    return row


def _warm_up() -> None:
    """Load the compiled loops before the fork (the workers inherit them)."""
    import numpy as np

    from ..control.openloop import OpenLoop
    from ..control.pressure import PressureController
    from ..control.smc import ForceController
    from ..sim.params import TwinParams
    from ..sim.simulate import warm_up
    from ..terrain.curves import get_curve

    fs = TwinParams().sensors.sample_rate_hz
    warm_up(OpenLoop().build(fs, 1), PressureController(np.zeros(1), 1.0).build(fs),
            ForceController(get_curve("C1")).build(fs))


def _local(names: Sequence[str], out: Path, quick: bool, jobs: int,
           check: Check | None) -> Iterator[dict[str, Any]]:
    if jobs <= 1 or len(names) <= 1:
        for n in names:
            yield run_plant(n, out, quick=quick, check=check)
        return
    from .pool import process_pool

    with process_pool(min(jobs, len(names))) as pool:
        futures = [pool.submit(run_plant, n, out, quick=quick, check=check) for n in names]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _dask(names: Sequence[str], out: Path, quick: bool, check: Check | None,
          scheduler: Any) -> Iterator[dict[str, Any]]:
    return dask_results(scheduler, run_plant, [(n, out) for n in names], quick=quick, check=check)


def run_zoo(out: str | Path = "zoo", *, names: Sequence[str] | None = None, quick: bool = True,
            jobs: int = 1, scheduler: Any = None, check: Check | None = None,
            progress: Progress | None = None) -> dict[str, Any]:
    """Run the chain on the zoo's plants and write ``out/zoo.json``.

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder (one subfolder per plant, ``zoo.json``).
    names : sequence of str, optional
        Plants (default: all of them).
    quick : bool
        Quick protocols.
    jobs : int
        Local worker processes (one plant each; ignored with ``scheduler``).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or client: run the plants on that cluster (its workers
        need pneuhaptic importable and ``out`` on a shared file system).
    check : callable, optional
        Per finished plant (:func:`run_plant`).
    progress : callable, optional
        ``progress(iterable, total=n)`` around the finished plants.

    Returns
    -------
    dict
        The zoo.json document: ``plants`` (rows in catalogue order), ``quick``, ``jobs``,
        ``scheduler``, ``wall_s``, ``criteria`` (the limits).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    chosen = [p.name for p in plants(list(names) if names is not None else None)]
    t0 = time.perf_counter()
    if scheduler is None:
        _warm_up()
        it = _local(chosen, out, quick, jobs, check)
    else:
        it = _dask(chosen, out, quick, check, scheduler)
    rows = {r["plant"]: r for r in (progress(it, total=len(chosen)) if progress else it)}
    doc = {"plants": [rows[n] for n in chosen], "quick": quick,
           "jobs": jobs if scheduler is None else None,
           "scheduler": None if scheduler is None else str(scheduler),
           "wall_s": time.perf_counter() - t0,
           "criteria": {"valve_reversals_per_s_max": REVERSAL_LIMIT_PER_S,
                        "tuned_laws": list(TUNED_LAWS),
                        "smc_at_or_below_paper_cells_min": BEAT_PAPER_CELLS}}
    write_json_atomic(out / "zoo.json", doc)
    return doc


__all__ = ["BEAT_PAPER_CELLS", "REVERSAL_LIMIT_PER_S", "TUNED_LAWS", "Check", "criteria",
           "identified", "run_plant", "run_zoo", "stage_reached"]
