"""``identify-all``: the paper's bench procedures on the twin, then every identification.

1. bench: :data:`BENCH_PROCEDURES` -> ``logs/bench_*.csv`` (force; volume; outlet and inlet
   flow at the parameters' PWM; pressure sweeps at 10, 25 and 40 Hz PWM). A log is reused
   when its sidecar records the same input hash (twin parameters, protocol settings and
   software version) unless ``force=True``.
2. identify: the identification commands' estimators on those CSV files, read back from
   disk (the same path a user's logs take): eqs. 4, 6, 7, 8 and the volume.
"""

from __future__ import annotations

import hashlib
import json
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .. import __version__, paper
from ..bench import procedures as pr
from ..bench.log import BenchStream
from ..errors import PneuhapticWarning
from ..ident.flow import PowerFlowModel
from ..ident.force import PolynomialForceModel
from ..ident.sweep import SecondOrderFit
from ..ident.volume import VolumeModel
from ..io.logs import read_log, read_metadata
from ..models.controller import ControllerModels
from ..models.flow import AllocationParams
from ..progress import progress
from ..sim.params import TwinParams
from .pool import process_pool

SWEEP_PWM_HZ = paper.SWEEP_PWM_HZ
HOLDOUT_SEED = 1000
"""Noise seed of the held-out logs: the quick force and flow protocols run again, never
fitted, so the report can show each identified model predicting data it has not seen."""
HOLDOUT_JOBS = ("holdout_force", "holdout_flow_out", "holdout_flow_in")
"""Names of the held-out bench logs."""
#: Saved model files: (file stem in the output folder, attribute path in IdentifiedModels).
MODEL_FILES = (("force_model", "force"), ("volume_model", "volume"), ("flow_out", "flows.out"),
               ("flow_in", "flows.in"))


def _hash(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, default=str) + __version__
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def bench_jobs(params: TwinParams, quick: bool) -> dict[str, tuple[Callable[..., Any], TwinParams, dict]]:
    """The bench procedures of a reproduction: name -> (procedure, parameters, keywords).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (the sweeps run them at 10, 25 and 40 Hz PWM).
    quick : bool
        Shortened protocols.

    Returns
    -------
    dict
        ``{"force", "volume", "flow_out", "flow_in", "sweep_10hz", ...}`` -> job.
    """
    jobs: dict[str, tuple[Callable[..., Any], TwinParams, dict]] = {
        "force": (pr.force_test, params, {}),
        "volume": (pr.volume_test, params, {}),
        "flow_out": (pr.outlet_flow_test, params, {}),
        "flow_in": (pr.inlet_flow_test, params, {}),
    }
    for hz in SWEEP_PWM_HZ:
        jobs[f"sweep_{hz:g}hz"] = (pr.sweep_test, params.replace(pwm_hz=hz), {})
    out = {k: (fn, p, {**kw, "quick": quick}) for k, (fn, p, kw) in jobs.items()}
    # held-out logs (another noise seed, quick protocols) that no model is fitted to
    procedures: tuple[Callable[..., Any], ...] = (pr.force_test, pr.outlet_flow_test,
                                                  pr.inlet_flow_test)
    for name, fn in zip(HOLDOUT_JOBS, procedures, strict=True):
        out[name] = (fn, params, {"seed": HOLDOUT_SEED, "quick": True})
    return out


def _run_bench_job(item: tuple) -> str:
    name, (fn, params, kw), path, h = item
    start = {"input_hash": h, "software": f"pneuhaptic {__version__}", "bench_job": name}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        with BenchStream(path, start) as stream:  # written as each segment finishes
            log = fn(params, **kw, sink=stream)
            stream.finish({**log.metadata, **start})
    return name


def run_bench(out: str | Path, params: TwinParams, *, quick: bool, jobs: int = 1,
              force: bool = False, show: bool = True) -> dict[str, Path]:
    """Stage 1: write every bench log into ``out/logs`` (reusing up-to-date ones).

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder.
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters.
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
    logs = Path(out) / "logs"
    todo, paths = [], {}
    for name, job in bench_jobs(params, quick).items():
        path = logs / f"bench_{name}.csv"
        paths[name] = path
        h = _hash({"name": name, "params": job[1].to_dict(), "quick": quick})
        if not force and path.exists() and read_metadata(path).get("input_hash") == h:
            continue
        todo.append((name, job, path, h))
    if todo:
        from ..control.openloop import OpenLoop
        from ..control.pressure import PressureController
        from ..progress import compiling
        from ..sim.simulate import warm_up

        since = time.perf_counter()  # the stage's time includes the compilation
        with compiling("bench kernels", enabled=show):
            warm_up(OpenLoop().build(1000.0, 1), PressureController(np.zeros(1), 1.0).build(1000.0))
        if jobs > 1:
            with process_pool(min(jobs, len(todo))) as pool:
                list(progress(pool.map(_run_bench_job, todo), label="bench", total=len(todo),
                              enabled=show, since=since))
        else:
            list(progress(map(_run_bench_job, todo), label="bench", total=len(todo), enabled=show,
                          since=since))
    return paths


@dataclass
class IdentifiedModels:
    """The fitted estimators of a reproduction.

    Attributes
    ----------
    force : pneuhaptic.ident.force.PolynomialForceModel
        Eq. 4 fitted to the force test.
    volume : pneuhaptic.ident.volume.VolumeModel
        Volume and contact-area bounds from the sealed compression.
    flows : dict
        ``{"out": PowerFlowModel, "in": PowerFlowModel}``, eqs. 6 and 7.
    sweeps : dict
        PWM frequency key (``"10"``, ``"25"``, ``"40"`` [Hz]) -> SecondOrderFit (eq. 8).
    paths : dict
        Bench procedure name -> the log the fits were read from.
    """

    force: PolynomialForceModel
    volume: VolumeModel
    flows: dict[str, PowerFlowModel]
    sweeps: dict[str, SecondOrderFit]
    paths: dict[str, Path]

    def controller_models(self, params: TwinParams) -> ControllerModels:
        """The sliding-mode controller's models built from these fits.

        Parameters
        ----------
        params : pneuhaptic.sim.params.TwinParams
            Twin parameters (pressures of the environment, polytropic exponent).

        Returns
        -------
        pneuhaptic.models.controller.ControllerModels
        """
        env = params.environment
        alloc = AllocationParams(inlet=self.flows["in"].map_, outlet=self.flows["out"].map_,
                                 atmosphere_psia=env.atmosphere_psia, supply_psig=env.supply_psig,
                                 exhaust_psig=env.exhaust_psig)
        return ControllerModels.from_identified(
            self.force.model_, self.volume.model_, alloc,
            polytropic_exponent=params.bladder.polytropic_exponent)

    def save(self, out: str | Path) -> dict[str, Path]:
        """Save the force, volume and flow models as ``out/<name>.json`` (:data:`MODEL_FILES`).

        Parameters
        ----------
        out : str or pathlib.Path
            Output folder (created).

        Returns
        -------
        dict
            File stem -> path written.
        """
        written = {}
        Path(out).mkdir(parents=True, exist_ok=True)
        for stem, attr in MODEL_FILES:
            model: Any = self
            for part in attr.split("."):
                model = model[part] if isinstance(model, dict) else getattr(model, part)
            path = Path(out) / f"{stem}.json"
            model.save(path)
            written[stem] = path
        return written


def identify_logs(paths: dict[str, Path], params: TwinParams) -> IdentifiedModels:
    """Stage 2: identification on the written logs.

    Parameters
    ----------
    paths : dict
        Procedure name -> log, as :func:`run_bench` returns.
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (atmosphere [psia], supply [psi gauge], PWM [Hz], polytropic n).

    Returns
    -------
    IdentifiedModels
    """
    env = params.environment
    atm = env.atmosphere_psia
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        f = read_log(paths["force"], required=["z_mm", "pressure_psi", "force_N"], atmosphere_psia=atm,
                     experiment="force")
        force = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"])
        v = read_log(paths["volume"], required=["z_mm", "pressure_psi"], atmosphere_psia=atm,
                     experiment="volume")
        volume = VolumeModel(polytropic_exponent=params.bladder.polytropic_exponent,
                             atmosphere_psia=atm, force_model=force.model_).fit(v["z_mm"], v["pressure_psi"])
        flows = {}
        for valve in ("out", "in"):
            m = PowerFlowModel(valve, atmosphere_psia=atm, supply_psig=env.supply_psig,
                               pwm_hz=params.pwm_hz)
            frame = read_log(paths[f"flow_{valve}"], required=m.required_columns(), atmosphere_psia=atm,
                             experiment="flow", supply_psi=env.supply_psig)
            flows[valve] = m.fit(frame)
        sweeps = {}
        for hz in SWEEP_PWM_HZ:
            s = read_log(paths[f"sweep_{hz:g}hz"], required=["time_s", "pressure_des_psi", "pressure_psi"],
                         experiment="sweep", supply_psi=env.supply_psig)
            sweeps[f"{hz:g}"] = SecondOrderFit(pwm_hz=hz).fit(
                s["time_s"], s["pressure_des_psi"], s["pressure_psi"], source=str(paths[f"sweep_{hz:g}hz"]))
    return IdentifiedModels(force, volume, flows, sweeps, dict(paths))


def run(out: str | Path = "results", *, quick: bool = False, params: TwinParams | None = None,
        jobs: int = 1, force: bool = False, show: bool = True) -> IdentifiedModels:
    """Bench and identify: write the bench logs, fit every model, save the models.

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder (``logs/``, ``force_model.json``, ``volume_model.json``,
        ``flow_out.json``, ``flow_in.json``).
    quick : bool
        Shortened protocols.
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    jobs : int
        Parallel processes for the bench stage.
    force : bool
        Rerun every procedure even if its log is current.
    show : bool
        Draw a progress bar on stderr.

    Returns
    -------
    IdentifiedModels
    """
    params = TwinParams() if params is None else params
    Path(out).mkdir(parents=True, exist_ok=True)
    paths = run_bench(out, params, quick=quick, jobs=jobs, force=force, show=show)
    ident = identify_logs(paths, params)
    ident.save(out)
    return ident


def holdout_comparisons(ident: IdentifiedModels, params: TwinParams) -> dict[str, dict[str, Any]]:
    """Each identified model predicting a log it was not fitted to (MATLAB ``compare``).

    The force model and both flow maps predict the held-out logs (:data:`HOLDOUT_JOBS`:
    the same procedures with another noise seed); the 40 Hz eq. 8 model is compared with
    its own sweep, which is a consistency check, not a validation, and is labelled so.

    Parameters
    ----------
    ident : IdentifiedModels
        The fitted models and their log paths (including the held-out logs).
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (the atmosphere [psia] and supply [psi gauge] of the bench).

    Returns
    -------
    dict
        Model name -> ``{"model", "channel", "unit", "fit_pct", "rmse", "n_samples",
        "log", "held_out"}``.
    """
    from ..ident.compare import compare_flow, compare_force, compare_sweep

    env = params.environment
    atm = env.atmosphere_psia
    out: dict[str, dict[str, Any]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        path = ident.paths["holdout_force"]
        frame = read_log(path, required=["z_mm", "pressure_psi", "force_N"], atmosphere_psia=atm)
        out["eq. 4 force model"] = {**compare_force(ident.force.model_, frame).to_json_dict(),
                                    "log": path.name, "held_out": True}
        valves: tuple[tuple[Literal["in", "out"], int], ...] = (("out", 6), ("in", 7))
        for valve, eq in valves:
            path = ident.paths[f"holdout_flow_{valve}"]
            m = ident.flows[valve]
            frame = read_log(path, required=m.required_columns(), atmosphere_psia=atm)
            c = compare_flow(m.model_, frame, valve=valve, atmosphere_psia=atm,
                             supply_psig=env.supply_psig)
            out[f"eq. {eq} {valve}let map"] = {**c.to_json_dict(), "log": path.name, "held_out": True}
        key = f"{SWEEP_PWM_HZ[-1]:g}"
        path = ident.paths[f"sweep_{key}hz"]
        frame = read_log(path, required=["time_s", "pressure_des_psi", "pressure_psi"])
        c = compare_sweep(ident.sweeps[key].model_, frame)
        out[f"eq. 8 at {key} Hz PWM"] = {**c.to_json_dict(), "log": path.name, "held_out": False}
    return out


__all__ = ["HOLDOUT_JOBS", "HOLDOUT_SEED", "IdentifiedModels", "MODEL_FILES", "SWEEP_PWM_HZ",
           "bench_jobs", "holdout_comparisons", "identify_logs",
           "run", "run_bench"]
