"""Stage 1 of ``identify-all`` and ``reproduce``: the bench procedures on the twin -> logs.

First the procedures that need no identified model (:func:`bench_jobs`); then V0 and the
inlet's dead time are identified from their logs (:func:`~pneuhaptic.workflows.plant.fit_plant`)
and the pressure sweeps (:func:`sweep_jobs`) run with a controller given those values. A
log is reused when its sidecar records the same input hash (twin parameters, protocol
settings, identified inputs and software version) unless ``force=True``.
"""

from __future__ import annotations

import hashlib
import json
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__, paper
from ..errors import PneuhapticWarning
from ..io.logs import read_metadata
from ..procedures import catalog as pr
from ..procedures.adapt import regulated_levels
from ..procedures.log import BenchStream
from ..procedures.settings import bench_settings
from ..progress import note, progress, stage
from ..sim.params import TwinParams
from .plant import PlantFits, fit_plant
from .pool import process_pool

SWEEP_PWM_HZ = paper.SWEEP_PWM_HZ
HOLDOUT_SEED = 1000
"""Noise seed of the held-out logs: the quick force and flow protocols run again, never
fitted, so the report can show each identified model predicting data it has not seen."""
HOLDOUT_JOBS = ("holdout_force", "holdout_flow_out", "holdout_flow_in")
"""Names of the held-out bench logs."""
_Job = tuple[Callable[..., Any], TwinParams, dict]
"""A bench job: (procedure, twin parameters, keywords)."""


def _hash(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, default=str) + __version__
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def bench_jobs(params: TwinParams, quick: bool) -> dict[str, _Job]:
    """The bench procedures that need no identified model: name -> (procedure, parameters,
    keywords).

    Below a 10 psig supply the force and outlet-flow tests' regulated levels are scaled to
    it (:func:`~pneuhaptic.procedures.adapt.regulated_levels`; the logs record them).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters.
    quick : bool
        Shortened protocols.

    Returns
    -------
    dict
        ``{"force", "sealed", "step_in", "step_out", "flow_out", "flow_in", "holdout_*"}``
        -> job.
    """
    jobs: dict[str, _Job] = {
        "force": (pr.force_test, params, {}),
        "sealed": (pr.sealed_test, params, {}),
        "step_in": (pr.step_test, params, {"valve": "in"}),
        "step_out": (pr.step_test, params, {"valve": "out"}),
        "flow_out": (pr.outlet_flow_test, params, {}),
        "flow_in": (pr.inlet_flow_test, params, {}),
    }
    supply = params.environment.supply_psig  # a bench setting: the regulator holds no more
    for name, paper_levels in (("force", range(11)), ("flow_out", range(10, 0, -1))):
        levels = regulated_levels(paper_levels, supply)
        if levels is not None:
            jobs[name][2]["levels_psi"] = levels
    out = {k: (fn, p, {**kw, "quick": quick}) for k, (fn, p, kw) in jobs.items()}
    # held-out logs (another noise seed, quick protocols) that no model is fitted to
    procedures: tuple[Callable[..., Any], ...] = (pr.force_test, pr.outlet_flow_test,
                                                  pr.inlet_flow_test)
    for name, fn in zip(HOLDOUT_JOBS, procedures, strict=True):
        out[name] = (fn, params, {**jobs[name.removeprefix("holdout_")][2], "seed": HOLDOUT_SEED,
                                  "quick": True})
    return out


def sweep_jobs(params: TwinParams, quick: bool, *, volume_m3: float,
               valve_delay_s: float) -> dict[str, _Job]:
    """The pressure sweeps at :data:`SWEEP_PWM_HZ`, their controller given identified values.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (the sweeps run them at 10, 25 and 40 Hz PWM).
    quick : bool
        Shortened protocols.
    volume_m3 : float
        Identified V0 [m^3] (the sealed compressions).
    valve_delay_s : float
        Identified inlet dead time [s] (the step test).

    The reference's offset and amplitude follow the supply
    (:func:`~pneuhaptic.procedures.sweep.sweep_levels`; the logs' metadata record them).

    Returns
    -------
    dict
        ``{"sweep_10hz", "sweep_25hz", "sweep_40hz"}`` -> job.
    """
    levels = pr.sweep_levels(params.environment.supply_psig)  # the supply is a bench setting
    kw = {"quick": quick, "volume_m3": float(volume_m3), "valve_delay_s": float(valve_delay_s),
          "offset_psi": float(levels["offset_psi"]), "amplitude_psi": float(levels["amplitude_psi"])}
    return {f"sweep_{hz:g}hz": (pr.sweep_test, params.replace(pwm_hz=hz), dict(kw))
            for hz in SWEEP_PWM_HZ}


def _run_bench_job(item: tuple) -> str:
    name, (fn, params, kw), path, h = item
    start = {"input_hash": h, "software": f"pneuhaptic {__version__}", "bench_job": name}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        with BenchStream(path, start) as stream:  # written as each segment finishes
            log = fn(params, **kw, sink=stream)
            stream.finish({**log.metadata, **start})
    return name


def _run_jobs(jobs: dict[str, _Job], logs: Path, *, quick: bool, n_jobs: int, force: bool,
              show: bool, label: str) -> dict[str, Path]:
    """Run the jobs whose log is missing or stale (another input hash); return all paths."""
    todo: list[tuple] = []
    paths = {}
    for name, job in jobs.items():
        path = logs / f"bench_{name}.csv"
        paths[name] = path
        h = _hash({"name": name, "params": job[1].to_dict(), "quick": quick, "kw": job[2]})
        if not force and path.exists() and read_metadata(path).get("input_hash") == h:
            continue
        todo.append((name, job, path, h))
    if len(todo) < len(jobs):
        note(f"{label}: {len(jobs) - len(todo)} of {len(jobs)} logs reused (inputs unchanged; "
             "--force reruns them)", enabled=show)
    if todo:
        from ..control.openloop import OpenLoop
        from ..control.pressure import PressureController
        from ..progress import compiling
        from ..sim.simulate import warm_up

        since = time.perf_counter()  # the stage's time includes the compilation
        with compiling("bench kernels", enabled=show):
            warm_up(OpenLoop().build(1000.0, 1), PressureController(np.zeros(1), 1.0).build(1000.0))
        if n_jobs > 1:
            with process_pool(min(n_jobs, len(todo))) as pool:
                list(progress(pool.map(_run_bench_job, todo), label=label, total=len(todo),
                              enabled=show, since=since))
        else:
            list(progress(map(_run_bench_job, todo), label=label, total=len(todo), enabled=show,
                          since=since))
    return paths


def run_bench(out: str | Path, params: TwinParams, *, quick: bool, jobs: int = 1,
              force: bool = False, show: bool = True) -> dict[str, Path]:
    """Stage 1: write every bench log into ``out/logs`` (reusing up-to-date ones).

    First the procedures of :func:`bench_jobs`; then V0 and the inlet's dead time are
    identified from their logs (:func:`fit_plant`) and the sweeps of :func:`sweep_jobs` run
    with a pressure controller given those values.

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder.
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (they reach the logs only through the procedures).
    quick : bool
        Shortened protocols.
    jobs : int
        Parallel processes.
    force : bool
        Rerun every procedure even if its log is current.
    show : bool
        Draw a progress bar on stderr.

    Returns
    -------
    dict
        Procedure name -> log path.
    """
    return bench_and_plant(out, params, quick=quick, jobs=jobs, force=force, show=show)[0]


def bench_and_plant(out: str | Path, params: TwinParams, *, quick: bool, jobs: int = 1,
                    force: bool = False, show: bool = True) -> tuple[dict[str, Path], PlantFits]:
    """:func:`run_bench`, also returning the plant fits the sweeps were given (so that
    identification need not fit them again from the same logs).

    Parameters
    ----------
    out, params, quick, jobs, force, show
        As for :func:`run_bench`.

    Returns
    -------
    (dict, pneuhaptic.workflows.plant.PlantFits)
        Procedure name -> log path, and the force, sealed-chamber and dead-time fits of
        the force, sealed and step logs.
    """
    logs = Path(out) / "logs"
    paths = _run_jobs(bench_jobs(params, quick), logs, quick=quick, n_jobs=jobs, force=force,
                      show=show, label="bench")
    with stage("identify eq. 4, V0 and the dead times (the sweeps' controller)", enabled=show):
        plant = fit_plant(paths, bench_settings(params))
    sweeps = sweep_jobs(params, quick, volume_m3=plant.volume.v0_m3_,
                        valve_delay_s=plant.delays["in"].dead_time_s_)
    paths.update(_run_jobs(sweeps, logs, quick=quick, n_jobs=jobs, force=force, show=show,
                           label="sweeps"))
    return paths, plant


__all__ = ["HOLDOUT_JOBS", "HOLDOUT_SEED", "SWEEP_PWM_HZ", "bench_and_plant", "bench_jobs", "run_bench",
           "sweep_jobs"]
