"""``evaluate``: the paper's closed-loop evaluation (Table 1, Figs. 12-14) on the twin.

:func:`run` evaluates curves at rates (the cases of :mod:`pneuhaptic.workflows.cases`)
and writes their logs; :func:`time_response_runs` decides which runs Figs. 13 and 14 show;
:func:`controller_models` loads the controller's models from identification files.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..models.controller import ControllerModels
from ..models.workspace import Workspace
from ..paper import heldout
from ..sim.params import TwinParams
from ..terrain.curves import TerrainCurve
from .cases import (
    CURVES,
    CaseResult,
    EvaluationCase,
    Law,
    Progress,
    as_curve,
    evaluate,
    run_case,
    table1,
    tracking_stats,
)

PAPER_TABLE1 = heldout.TABLE1
RATES_MM_S = (2.0, 4.0, 8.0, 20.0)
#: The runs shown against time: (figure number, curve, rate [mm/s]) -- Figs. 13 and 14.
TIME_RESPONSE_RUNS = ((13, "C3", 2.0), (14, "C3", 20.0))


def time_response_runs(results: Iterable[CaseResult]) -> list[tuple[int, CaseResult]]:
    """The runs shown against time, Figs. 13 and 14 (:data:`TIME_RESPONSE_RUNS`).

    The one place that decides it, for ``pneuhaptic evaluate --out`` and the report alike.

    Parameters
    ----------
    results : iterable of CaseResult
        Sliding-mode evaluation runs.

    Returns
    -------
    list of (int, CaseResult)
        ``(figure number, run)`` for each of C3 at 2 and 20 mm/s present in ``results``.
    """
    results = list(results)
    out = []
    for no, curve, rate in TIME_RESPONSE_RUNS:
        r = next((r for r in results if r.curve == curve and r.rate_mm_s == rate), None)
        if r is not None:
            out.append((no, r))
    return out


def controller_models(force_model: str | Path | None = None, flow_in: str | Path | None = None,
                      flow_out: str | Path | None = None, volume_model: str | Path | None = None,
                      *, supply_psi: float = 10.0) -> ControllerModels:
    """Controller models from saved identification files (defaults: the paper's).

    Parameters
    ----------
    force_model : str or pathlib.Path, optional
        Saved force model (``identify force --save``); default the paper's eq. 4.
    flow_in, flow_out : str or pathlib.Path, optional
        Saved inlet and outlet maps (``identify flow --save``); default eqs. 7 and 6.
    volume_model : str or pathlib.Path, optional
        Saved volume fit (``identify volume --save``); default the paper's bounds.
    supply_psi : float
        Supply gauge pressure the controller assumes [psi].

    Returns
    -------
    pneuhaptic.models.controller.ControllerModels
    """
    from ..models.flow import AllocationParams, FlowMap
    from ..models.force import PAPER_EQ4, ForceModel
    from ..models.volume import VolumeFit

    force = ForceModel.load(force_model) if force_model else PAPER_EQ4
    alloc = AllocationParams(supply_psig=supply_psi)
    if flow_in:
        alloc = dataclasses.replace(alloc, inlet=FlowMap.load(flow_in, valve="in"))
    if flow_out:
        alloc = dataclasses.replace(alloc, outlet=FlowMap.load(flow_out, valve="out"))
    if volume_model:
        return ControllerModels.from_identified(force, VolumeFit.load(volume_model), alloc)
    return ControllerModels(force=force, allocation=alloc)


def workspace_outside(models: ControllerModels, curves: Sequence[str | TerrainCurve]
                      ) -> dict[str, list[dict]]:
    """Where each curve leaves the workspace of the controller's force model.

    Parameters
    ----------
    models : pneuhaptic.models.controller.ControllerModels
        The controller's models (force model and supply pressure).
    curves : sequence of str or TerrainCurve
        Curve names, files or curves.

    Returns
    -------
    dict
        Curve name -> ranges ``{"from_mm", "to_mm", "side"}`` (empty where inside throughout).
    """
    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    out = {}
    for c in curves:
        curve = as_curve(c)
        out[curve.name if isinstance(c, TerrainCurve) else c] = ws.outside_ranges(curve)
    return out


@dataclass
class EvaluationRun:
    """What :func:`run` returns.

    Attributes
    ----------
    results : list of CaseResult
        One per curve and rate.
    table1 : dict
        :func:`table1` of ``results``.
    workspace : pneuhaptic.models.workspace.Workspace
        Band of the controller's force model.
    log_paths : list of pathlib.Path
        Logs written (empty without ``out``).
    """

    results: list[CaseResult]
    table1: dict
    workspace: Workspace
    log_paths: list[Path] = field(default_factory=list)


def run(curves: Sequence[str | TerrainCurve] = CURVES, rates_mm_s: Sequence[float] = RATES_MM_S, *,
        quick: bool = False, law: Law = "smc", params: TwinParams | None = None,
        models: ControllerModels | None = None, cycles: int | None = None, hold_s: float = 1.0,
        jobs: int = 1, faults: Sequence[Any] = (), gains: dict | None = None,
        out: str | Path | None = None, log_prefix: str = "evaluate",
        progress: Progress | None = None, config: dict | None = None,
        overrides: dict | None = None) -> EvaluationRun:
    """The closed-loop evaluation (Table 1): :func:`evaluate`, with its logs written.

    Parameters
    ----------
    curves : sequence of str or TerrainCurve
        Curve names, files or curves.
    rates_mm_s : sequence of float
        Compression rates [mm/s].
    quick : bool
        One compression cycle instead of three (unless ``cycles`` is given).
    law : str
        Controller: ``"smc-paper"``, ``"smc"``, ``"pd"`` or ``"cascade"``.
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    models : pneuhaptic.models.controller.ControllerModels, optional
        Controller models (default: the paper's).
    cycles : int, optional
        Compression cycles (default 1 if ``quick`` else 3).
    hold_s : float
        Holds [s].
    jobs : int
        Parallel processes.
    faults : sequence of pneuhaptic.sim.faults.Fault
        Faults injected into every run.
    gains : dict, optional
        Further controller keyword arguments (``safe_state``, ...).
    out : str or pathlib.Path, optional
        Folder; each run's log is streamed to
        ``out/logs/<log_prefix>_<curve>_<rate>mms.parquet`` while it runs (a killed case
        keeps ``<log>.partial.csv``; the next run removes it).
    log_prefix : str
        Start of the log names.
    progress : callable, optional
        ``progress(iterable, total)``, a progress bar.
    config : dict, optional
        Controller config (``pneuhaptic tune``; default: designed from ``models``).
    overrides : dict, optional
        ``--gain NAME=VALUE`` values.

    Returns
    -------
    EvaluationRun
    """
    models = ControllerModels() if models is None else models
    cycles = (1 if quick else 3) if cycles is None else cycles
    log_dir = None if out is None else Path(out) / "logs"
    results = evaluate(curves, rates_mm_s, law=law, params=params, models=models, cycles=cycles,
                       hold_s=hold_s, jobs=jobs, progress=progress, faults=faults, gains=gains,
                       log_dir=log_dir, log_prefix=log_prefix, config=config,
                       overrides=overrides)
    written = [] if log_dir is None else [
        log_dir / f"{log_prefix}_{r.curve}_{r.rate_mm_s:g}mms.parquet" for r in results]
    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    return EvaluationRun(results, table1(results), ws, written)


__all__ = ["CURVES", "CaseResult", "EvaluationCase", "EvaluationRun", "PAPER_TABLE1", "RATES_MM_S",
           "TIME_RESPONSE_RUNS", "controller_models", "evaluate", "run", "run_case", "table1",
           "time_response_runs", "tracking_stats", "workspace_outside"]
