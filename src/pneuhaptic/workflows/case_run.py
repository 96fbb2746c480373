"""One evaluation case on the twin: prepare it, run it, score it.

:func:`run_case` is :func:`prepare_case` (the controller built from identified models, its
actuator layer, the AFS protocol), one run of the single-bladder loop, and
:func:`case_result` (Table 1's statistics inside the controller model's workspace). Callers
that run many cases of one law and curve at once (a design study) prepare them, run them
together in the batch loop and score each with :func:`case_result`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control.smc import ForceController
from ..models.controller import ControllerModels
from ..models.workspace import Workspace
from ..sim.backend import bench_actuator
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.result import SimulationResult
from ..sim.simulate import BenchSetup, simulate
from .case_types import CaseResult, EvaluationCase
from .controllers import controller_kwargs, default_config
from .metrics import counted_samples, run_metrics, tracking_stats

LOG_CHUNK_S = 10.0
"""Simulated time between two flushes of a case's streamed log [s]. The twin runs this in
about 10 ms, while every flush costs a few (an fsync), so a killed case loses little more
than with 1 s chunks and a case is not mostly flushing."""


@dataclass(frozen=True)
class CaseRun:
    """A case prepared to run (:func:`prepare_case`); :func:`case_result` scores its run.

    Attributes
    ----------
    controller : pneuhaptic.control.base.CompiledController
        The built force controller.
    actuator : ndarray
        Its actuator layer (``ACTUATOR`` layout: the controller's hard limit).
    profile : pneuhaptic.sim.profiles.Profile
        The AFS compression protocol.
    setup : pneuhaptic.sim.backend.BenchSetup
        The case's faults.
    metadata : dict
        Run metadata the log records.
    """

    controller: Any
    actuator: Any
    profile: Profile
    setup: BenchSetup
    metadata: dict


def prepare_case(case: EvaluationCase, params: TwinParams, models: ControllerModels,
                 gains: dict | None = None, config: dict | None = None,
                 overrides: dict | None = None) -> CaseRun:
    """The controller, actuator layer, profile and setup of one case, not yet run.

    Cases of one law and curve on twins that share a sample rate run together in the batch
    loop (:func:`~pneuhaptic.sim.simulate.simulate_batch`); see :func:`run_case` for the
    parameters.

    Parameters
    ----------
    case : EvaluationCase
        Curve, rate and protocol.
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (its bench settings: PWM, supply, sensor range, sample rate).
    models : pneuhaptic.models.controller.ControllerModels
        Models the controller is built from.
    gains, config, overrides : dict, optional
        As for :func:`run_case`.

    Returns
    -------
    CaseRun
    """
    if config is None and case.law != "smc-paper":
        config = default_config(models, params, [case.curve])
    kw: dict[str, Any] = controller_kwargs(case.law, case.curve.name, case.rate_mm_s, config,
                                           overrides)
    kw.update(gains or {})
    kw.setdefault("pwm_hz", params.pwm_hz)  # the mass-balance check assumes the valves' PWM
    rate_vent = kw.get("safe_state") == "rate"  # the controller vents, the actuator ramps it
    if rate_vent:
        kw["safe_state"] = "vent"
    ctrl = ForceController(case.curve, models=models, **kw)
    actuator = bench_actuator(params, hard_limit_psig=ctrl.hard_limit_psig,
                              safe_mode="rate" if rate_vent else "vent")
    profile = Profile.afs_protocol(rate_mm_s=case.rate_mm_s, depth_mm=case.depth_mm,
                                   cycles=case.cycles, hold_s=case.hold_s)
    meta = {"experiment": "evaluate", "curve": case.curve.name, "rate_mm_s": case.rate_mm_s,
            "cycles": case.cycles, "hold_s": case.hold_s}
    return CaseRun(ctrl.build(params.sensors.sample_rate_hz), actuator, profile,
                   BenchSetup(faults=tuple(case.faults)), meta)


def case_result(case: EvaluationCase, models: ControllerModels, result: SimulationResult
                ) -> CaseResult:
    """Score a case's run: Table 1's statistics inside the controller model's workspace.

    Parameters
    ----------
    case : EvaluationCase
        The case.
    models : pneuhaptic.models.controller.ControllerModels
        The controller's models (their force model and supply give the workspace).
    result : pneuhaptic.sim.result.SimulationResult
        The case's run (``force_N``, ``force_des_N``, ``z_mm`` and the channels of
        :func:`~pneuhaptic.workflows.metrics.run_metrics`).

    Returns
    -------
    CaseResult
    """
    frame = result.to_frame()
    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    mean, std, n = tracking_stats(frame, ws)
    metrics = run_metrics(frame, case.cycles, counted_samples(frame, ws))
    return CaseResult(case.curve.name, case.rate_mm_s, mean, std, n, frame,
                      {**result.metadata, "controller_name": case.law}, metrics)


def run_case(case: EvaluationCase, params: TwinParams, models: ControllerModels,
             gains: dict | None = None, log_path: str | Path | None = None,
             config: dict | None = None, overrides: dict | None = None) -> CaseResult:
    """Simulate one case with its controller's gains (the paper's, or the design's).

    Parameters
    ----------
    case : EvaluationCase
        Curve, rate and protocol.
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters.
    models : pneuhaptic.models.controller.ControllerModels
        Models the controller is built from.
    gains : dict, optional
        Further controller keyword arguments (e.g. ``safe_state``: ``"vent"``, ``"hold"``,
        or ``"rate"`` for the actuator layer's rate-limited vent; ``hard_limit_psig``
        [psi] is the limit the actuator layer holds too).
    log_path : str or pathlib.Path, optional
        Stream the run's log here while it runs (``.parquet`` or ``.csv``; a killed run
        leaves ``<log>.partial.csv``, readable and flagged truncated).
    config : dict, optional
        Controller config (``pneuhaptic tune``); default: the design from ``models``
        alone (:func:`pneuhaptic.workflows.controllers.default_config`).
    overrides : dict, optional
        ``--gain NAME=VALUE`` values, applied last.

    Returns
    -------
    CaseResult
    """
    run = prepare_case(case, params, models, gains, config, overrides)
    result = simulate(run.profile, run.controller, params=params, seed=case.seed,
                      setup=run.setup, metadata=run.metadata, stream_to=log_path,
                      chunk_s=LOG_CHUNK_S, keep_log=True, actuator=run.actuator)
    return case_result(case, models, result)


__all__ = ["LOG_CHUNK_S", "CaseRun", "case_result", "prepare_case", "run_case"]
