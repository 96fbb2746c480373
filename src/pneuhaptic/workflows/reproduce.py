"""``reproduce``: the paper's bench, identification and evaluation in one run.

Stages (each writes its outputs before the next starts, so an interrupted run keeps what
it finished and a rerun resumes):

1. bench: the paper's procedures (``logs/bench_*.csv``, :mod:`pneuhaptic.workflows.identify`);
2. identify: eqs. 4, 6, 7, 8, the sealed-chamber fit (V0, heat-transfer time, V(z)) and
   the valves' dead times from those logs (the models' JSON files);
3. evaluate: the workspace of the identified force model and C1-C4 at 2, 4, 8, 20 mm/s with
   the sliding-mode controller built from the identified models, and the PD baseline
   (``logs/evaluate_*.parquet``);
4. ``results.json``: the numbers, as the individual commands' JSON.

The report (``report.html``, ``figures/``) is drawn from the returned
:class:`ReproduceResult` by :func:`pneuhaptic.report.html.write_report`.

The twin's parameters reach identification and the controllers only through the bench
logs: stages 2-3 read the logs and the bench's settings
(:func:`~pneuhaptic.procedures.settings.bench_settings`: atmosphere, PWM frequency, sample
rate, exhaust; the supply from the flow logs); the parameters themselves go to the bench
and to the evaluation's twin, and are recorded in ``results.json`` (``params``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__, paper
from ..io.atomic import write_json_atomic
from ..io.writers import provenance
from ..models.controller import ControllerModels
from ..models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP
from ..models.workspace import Workspace
from ..paper import heldout
from ..procedures.settings import bench_settings
from ..progress import note, progress, stage
from ..sim.params import TwinParams
from ..terrain.curves import get_curve
from . import evaluate as ev
from .bench_stage import bench_and_plant
from .cases import CaseResult, EvaluationCase, Law, duration_s, evaluate_laws
from .comparisons import comparison_kinds
from .controllers import tune_identified, write_config
from .identify import SWEEP_PWM_HZ, IdentifiedModels, holdout_comparisons, identify_logs

PAPER_VALUES = {
    "force_model": {"coefficients": dict(paper.EQ4_COEFFICIENTS), "r2": paper.EQ4_R2},
    "flow_models": {"out": dataclasses.asdict(PAPER_OUTLET_MAP),
                    "in": dataclasses.asdict(PAPER_INLET_MAP)},
    "bandwidth": {"40": dict(paper.FIG8_40HZ)},
}
LAWS: tuple[Law, ...] = ("smc-paper", "smc", "pd", "cascade")


@dataclass
class ReproduceResult:
    """What :func:`run` returns: the results.json document and what it was made from.

    Attributes
    ----------
    out : pathlib.Path
        Output folder (``logs/``, models, ``results.json``).
    doc : dict
        The results.json document.
    ident : IdentifiedModels
        The fitted estimators and the bench logs they were read from.
    models : pneuhaptic.models.controller.ControllerModels
        The controller models built from ``ident``.
    workspace : pneuhaptic.models.workspace.Workspace
        Band of the identified force model at 0 psi .. supply.
    results : dict
        Control law (``"smc"``, ``"pd"``) -> list of CaseResult.
    jobs : int
        Processes the run used (the report draws its figures with as many).
    show : bool
        Whether the run drew progress on stderr (the report does likewise).
    """

    out: Path
    doc: dict
    ident: IdentifiedModels
    models: ControllerModels
    workspace: Workspace
    results: dict[str, list[CaseResult]]
    jobs: int = 1
    show: bool = False

    def write_json(self, path: str | Path | None = None) -> Path:
        """Write :attr:`doc` as JSON.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            File (default ``out/results.json``).

        Returns
        -------
        pathlib.Path
        """
        path = self.out / "results.json" if path is None else Path(path)
        return write_json_atomic(path, self.doc)

    def record_timing(self, stage: str, seconds: float) -> None:
        """Add a later stage's wall time (e.g. the report) to ``timing_s`` and its total,
        and rewrite ``results.json``.

        Parameters
        ----------
        stage : str
            Stage name (a key of ``doc["timing_s"]``).
        seconds : float
            Its wall time [s].
        """
        timing = self.doc["timing_s"]
        timing[stage] = seconds
        timing["total"] += seconds
        self.write_json()


def protocol(quick: bool) -> dict[str, Any]:
    """What a reproduction runs: the evaluation's protocol per rate and the bench's protocols.

    Parameters
    ----------
    quick : bool
        The quick protocols (``reproduce --quick``).

    Returns
    -------
    dict
        ``{"evaluation": {"controllers", "curves", "rates_mm_s", "cycles", "depth_mm",
        "hold_s", "duration_s": {rate key: [s]}, "runs"}, "bench": "full" | "quick"}``.
    """
    cycles = 1 if quick else 3
    cases = {r: EvaluationCase(get_curve("C1"), r, "smc", cycles, 1.0) for r in ev.RATES_MM_S}
    return {"evaluation": {"controllers": list(LAWS), "curves": list(ev.CURVES),
                           "rates_mm_s": list(ev.RATES_MM_S), "cycles": cycles,
                           "depth_mm": 20.0, "hold_s": 1.0,
                           "duration_s": {f"{r:g}": duration_s(c) for r, c in cases.items()},
                           "runs": len(LAWS) * len(ev.CURVES) * len(ev.RATES_MM_S)},
            "bench": "quick" if quick else "full"}


def _protocol_text(cycles: int) -> str:
    lengths = protocol(cycles == 1)["evaluation"]["duration_s"]
    return ", ".join(f"{v:g} s at {k} mm/s" for k, v in lengths.items())


def run(out: str | Path = "results", *, quick: bool = False, params: TwinParams | None = None,
        jobs: int = 1, force: bool = False, show: bool = True,
        faults: Sequence[Any] = (), config: dict | None = None,
        overrides: dict | None = None) -> ReproduceResult:
    """Run the bench, identification and evaluation stages and write ``results.json``.

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder (created).
    quick : bool
        Shortened bench protocols and one evaluation cycle instead of three.
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    jobs : int
        Parallel processes.
    force : bool
        Rerun every bench procedure even if its log is current.
    show : bool
        Draw progress bars on stderr.
    faults : sequence of pneuhaptic.sim.faults.Fault
        Injected into every evaluation run of the sliding-mode controller; their events go
        to the report and results.json.
    config : dict, optional
        Controller config (``pneuhaptic tune``); default: tuned here from the identified
        models (:func:`pneuhaptic.workflows.controllers.tune`), written to
        ``out/ctrl.toml``.
    overrides : dict, optional
        ``--gain NAME=VALUE`` values for the tuned controllers.

    Returns
    -------
    ReproduceResult
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = TwinParams() if params is None else params
    timing = {}
    t0 = time.perf_counter()
    paths, plant = bench_and_plant(out, params, quick=quick, jobs=jobs, force=force, show=show)
    timing["bench"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    with stage(f"identify eqs. 4, 6, 7, 8, V0 and the dead times from {len(paths)} logs",
               enabled=show):
        ident = identify_logs(paths, bench_settings(params), plant=plant)
        ident.save(out)
    timing["identify"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    models = ident.controller_models()
    if config is None:
        with stage("tune the controllers for C1-C4 from the identified models", enabled=show):
            config = tune_identified(ident, models, params)
    write_config(out / "ctrl.toml", config)
    ws = Workspace.from_model(ident.force.model_, supply_psi=ident.supply_psig)
    cycles = 1 if quick else 3
    cells = len(ev.CURVES) * len(ev.RATES_MM_S)
    since = time.perf_counter()

    def bar(it: Iterable[Any], total: int) -> Iterable[Any]:
        return progress(it, label=f"evaluate {len(LAWS)} controllers x {cells} cells", total=total,
                        enabled=show, since=since)

    note(f"evaluate: {', '.join(LAWS)} on {', '.join(ev.CURVES)} at "
         f"{', '.join(f'{r:g}' for r in ev.RATES_MM_S)} mm/s, {cycles} compression "
         f"cycle{'s' if cycles > 1 else ''} of 20 mm per run ({_protocol_text(cycles)})",
         enabled=show)
    results = evaluate_laws(LAWS, ev.CURVES, ev.RATES_MM_S, params=params, models=models,
                            cycles=cycles, jobs=jobs, progress=bar if show else None,
                            faults={"smc": faults}, log_dir=out / "logs", log_prefix="evaluate",
                            config=config, overrides=overrides)
    timing["evaluate"] = time.perf_counter() - t2
    with stage("compare the models with the held-out logs", enabled=show):
        holdout = holdout_comparisons(ident)
    doc = {
        "force_model": ident.force.to_json_dict(),
        "volume_model": {k: v for k, v in ident.volume.to_json_dict().items()
                         if not isinstance(v, list)},
        "flow_models": {v: m.to_json_dict() for v, m in ident.flows.items()},
        "valve_delay": {v: m.to_json_dict() for v, m in ident.delays.items()},
        "bandwidth": {k: m.to_json_dict() for k, m in ident.sweeps.items()},
        "workspace": ws.to_json_dict(),
        "workspace_outside": {c: ws.outside_ranges(get_curve(c)) for c in ev.CURVES},
        "table1": ev.table1(results["smc"]),
        "table1_pd": ev.table1(results["pd"]),
        "controllers": {law: ev.table1(results[law]) for law in LAWS},
        "controller_config": config,
        "paper": {**PAPER_VALUES, "table1": heldout.table1_json()},
        "comparison_kinds": comparison_kinds(),
        "params": params.to_dict(),
        "software": f"pneuhaptic {__version__}",
        "provenance": provenance(),
        "quick": quick,
        "faults": [f.to_dict() for f in faults],
        "holdout": holdout,
        "protocol": protocol(quick),
    }
    timing["total"] = time.perf_counter() - t0
    doc["timing_s"] = timing
    result = ReproduceResult(out, doc, ident, models, ws, results, jobs=jobs, show=show)
    result.write_json()
    return result


__all__ = ["LAWS", "PAPER_VALUES", "SWEEP_PWM_HZ", "ReproduceResult", "run"]
