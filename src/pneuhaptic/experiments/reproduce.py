"""``pneuhaptic reproduce``: the paper's bench, identification and evaluation in one run.

Stages (each writes its outputs before the next starts, so an interrupted run keeps what
it finished and a rerun resumes):

1. bench: the paper's procedures on the twin -> ``logs/bench_*.csv`` (force; volume;
   outlet and inlet flow at 40 Hz PWM; pressure sweeps at 10, 25 and 40 Hz PWM);
2. identify: the identification commands' estimators on those CSV files (read back from
   disk, the same path a user's logs take);
3. evaluate: the workspace of the identified force model and C1-C4 at 2, 4, 8, 20 mm/s with
   the sliding-mode controller built from the identified models, and the PD baseline;
4. report: ``report.html`` (self-contained), ``results.json``, ``figures/``.

A log is reused when its sidecar records the same input hash (twin parameters, protocol
settings and software version) unless ``force=True``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from .. import __version__, paper
from ..bench import procedures as pr
from ..errors import PneuhapticWarning
from ..ident.flow import PowerFlowModel
from ..ident.force import PolynomialForceModel
from ..ident.sweep import SecondOrderFit
from ..ident.volume import VolumeModel
from ..io.logs import json_default, read_log, read_metadata, write_log
from ..models.controller import ControllerModels
from ..models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP, AllocationParams
from ..models.workspace import Workspace
from ..paper import heldout
from ..progress import progress
from ..sim.params import TwinParams
from ..terrain.curves import get_curve
from .evaluate import evaluate, table1

PAPER_VALUES = {
    "force_model": {"coefficients": dict(paper.EQ4_COEFFICIENTS), "r2": paper.EQ4_R2},
    "flow_models": {"out": dataclasses.asdict(PAPER_OUTLET_MAP),
                    "in": dataclasses.asdict(PAPER_INLET_MAP)},
    "bandwidth": {"40": dict(paper.FIG8_40HZ)},
}
SWEEP_PWM_HZ = paper.SWEEP_PWM_HZ


def _hash(obj) -> str:
    text = json.dumps(obj, sort_keys=True, default=str) + __version__
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _bench_jobs(params: TwinParams, quick: bool) -> dict[str, tuple]:
    jobs = {
        "force": (pr.force_test, params, {}),
        "volume": (pr.volume_test, params, {}),
        "flow_out": (pr.outlet_flow_test, params, {}),
        "flow_in": (pr.inlet_flow_test, params, {}),
    }
    for hz in SWEEP_PWM_HZ:
        jobs[f"sweep_{hz:g}hz"] = (pr.sweep_test, params.replace(pwm_hz=hz), {})
    return {k: (fn, p, {**kw, "quick": quick}) for k, (fn, p, kw) in jobs.items()}


def _run_bench_job(item):
    name, (fn, params, kw), path, h = item
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        log = fn(params, **kw)
    log.metadata.update({"input_hash": h, "software": f"pneuhaptic {__version__}"})
    write_log(log.frame, path, metadata=log.metadata)
    return name


def run_bench(out: Path, params: TwinParams, *, quick: bool, jobs: int, force: bool,
              show: bool = True) -> dict[str, Path]:
    """Stage 1: write every bench log (reusing up-to-date ones)."""
    logs = out / "logs"
    todo, paths = [], {}
    for name, job in _bench_jobs(params, quick).items():
        path = logs / f"bench_{name}.csv"
        paths[name] = path
        h = _hash({"name": name, "params": job[1].to_dict(), "quick": quick})
        if not force and path.exists() and read_metadata(path).get("input_hash") == h:
            continue
        todo.append((name, job, path, h))
    if todo:
        if jobs > 1:
            from ..control.openloop import OpenLoop
            from ..control.pressure import PressureController
            from ..sim.simulate import warm_up

            warm_up(OpenLoop().build(1000.0, 1), PressureController(np.zeros(1), 1.0).build(1000.0))
            with ProcessPoolExecutor(min(jobs, len(todo)), mp_context=get_context("fork")) as pool:
                list(progress(pool.map(_run_bench_job, todo), label="bench", total=len(todo),
                              enabled=show))
        else:
            list(progress(map(_run_bench_job, todo), label="bench", total=len(todo), enabled=show))
    return paths


def identify_all(paths: dict[str, Path], params: TwinParams) -> dict:
    """Stage 2: identification on the written logs."""
    env = params.environment
    atm = env.atmosphere_psia
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        f = read_log(paths["force"], required=["z_mm", "pressure_psi", "force_N"], atmosphere_psia=atm)
        force = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"])
        v = read_log(paths["volume"], required=["z_mm", "pressure_psi"], atmosphere_psia=atm)
        volume = VolumeModel(polytropic_exponent=params.bladder.polytropic_exponent,
                             atmosphere_psia=atm, force_model=force.model_).fit(v["z_mm"], v["pressure_psi"])
        flows = {}
        for valve in ("out", "in"):
            m = PowerFlowModel(valve, atmosphere_psia=atm, supply_psig=env.supply_psig,
                               pwm_hz=params.pwm_hz)
            frame = read_log(paths[f"flow_{valve}"], required=m.required_columns(), atmosphere_psia=atm)
            flows[valve] = m.fit(frame)
        sweeps = {}
        for hz in SWEEP_PWM_HZ:
            s = read_log(paths[f"sweep_{hz:g}hz"], required=["time_s", "pressure_des_psi", "pressure_psi"])
            sweeps[f"{hz:g}"] = SecondOrderFit().fit(s["time_s"], s["pressure_des_psi"], s["pressure_psi"])
    return {"force": force, "volume": volume, "flows": flows, "sweeps": sweeps}


def run(out: str | Path = "results", *, quick: bool = False, params: TwinParams | None = None,
        jobs: int = 1, force: bool = False, show: bool = True, faults=()) -> dict:
    """Run all stages; returns the results.json object.

    ``faults`` (:class:`~pneuhaptic.sim.faults.Fault`) are injected into every evaluation
    run of the sliding-mode controller; their events go to the report and results.json.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = TwinParams() if params is None else params
    timing = {}
    t0 = time.perf_counter()
    paths = run_bench(out, params, quick=quick, jobs=jobs, force=force, show=show)
    timing["bench"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    ident = identify_all(paths, params)
    for name, model in (("force_model", ident["force"]), ("volume_model", ident["volume"]),
                        ("flow_out", ident["flows"]["out"]), ("flow_in", ident["flows"]["in"])):
        model.save(out / f"{name}.json")
    timing["identify"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    env = params.environment
    alloc = AllocationParams(inlet=ident["flows"]["in"].map_, outlet=ident["flows"]["out"].map_,
                             atmosphere_psia=env.atmosphere_psia, supply_psig=env.supply_psig,
                             exhaust_psig=env.exhaust_psig)
    models = ControllerModels.from_identified(ident["force"].model_, ident["volume"].model_, alloc,
                                              polytropic_exponent=params.bladder.polytropic_exponent)
    ws = Workspace.from_model(ident["force"].model_, supply_psi=env.supply_psig)
    cycles = 1 if quick else 3
    results = {}
    for law in ("smc", "pd"):
        def save(r, law=law):
            write_log(r.frame, out / "logs" / f"evaluate_{law}_{r.curve}_{r.rate_mm_s:g}mms.parquet",
                      metadata=r.metadata)

        results[law] = evaluate(params=params, models=models, law=law, cycles=cycles, jobs=jobs,
                                progress=lambda it, total, law=law: progress(
                                    it, label=f"evaluate {law}", total=total, enabled=show),
                                on_result=save, faults=faults if law == "smc" else ())
    timing["evaluate"] = time.perf_counter() - t2
    t3 = time.perf_counter()
    doc = {
        "force_model": ident["force"].to_json_dict(),
        "volume_model": {k: v for k, v in ident["volume"].to_json_dict().items()
                         if not isinstance(v, list)},
        "flow_models": {v: m.to_json_dict() for v, m in ident["flows"].items()},
        "bandwidth": {k: m.to_json_dict() for k, m in ident["sweeps"].items()},
        "workspace": ws.to_json_dict(),
        "workspace_outside": {c: ws.outside_ranges(get_curve(c)) for c in ("C1", "C2", "C3", "C4")},
        "table1": table1(results["smc"]),
        "table1_pd": table1(results["pd"]),
        "paper": {**PAPER_VALUES, "table1": heldout.table1_json()},
        "params": params.to_dict(),
        "software": f"pneuhaptic {__version__}",
        "quick": quick,
        "faults": [f.to_dict() for f in faults],
    }
    from ..report.html import write_report

    write_report(out, doc, ident, ws, results)
    timing["report"] = time.perf_counter() - t3
    timing["total"] = time.perf_counter() - t0
    doc["timing_s"] = timing
    (out / "results.json").write_text(json.dumps(doc, indent=2, default=json_default))
    return doc
