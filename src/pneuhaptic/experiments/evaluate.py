"""The paper's closed-loop evaluation (Table 1, Figs. 12-14) on the twin.

Protocol (the paper does not spell it out; this is our reading of Sec. VI and Figs. 13-14):
start at atmospheric pressure and z = 0, hold 1 s, compress 20 mm at the rate, hold 1 s,
release at the rate, three cycles, then hold 1 s. The metric is the mean and standard
deviation of |F - F_des| (measured force) over the samples whose (z, F_des) lie inside the
workspace of the controller's force model, as in the paper; the number of those samples
is reported with them.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context

import numpy as np
import pandas as pd

from ..control.smc import ForceController, paper_gains
from ..models.controller import ControllerModels
from ..models.workspace import Workspace
from ..paper import heldout
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.simulate import BenchSetup, simulate
from ..terrain.curves import TerrainCurve, get_curve

PAPER_TABLE1 = heldout.TABLE1


@dataclass(frozen=True)
class EvaluationCase:
    """One curve at one rate."""

    curve: TerrainCurve
    rate_mm_s: float
    law: str = "smc"
    cycles: int = 3
    hold_s: float = 1.0
    depth_mm: float = 20.0
    seed: int = 0
    faults: tuple = ()


@dataclass
class CaseResult:
    """Tracking statistics and the log of one case."""

    curve: str
    rate_mm_s: float
    mean_n: float
    std_n: float
    n_samples: int
    frame: pd.DataFrame
    metadata: dict

    def stats(self) -> dict:
        """The Table 1 cell as JSON (with fault events when faults were injected)."""
        out = {"mean_N": self.mean_n, "std_N": self.std_n, "n_samples": self.n_samples}
        if "events" in self.metadata:
            out["events"] = self.metadata["events"]
        return out


def tracking_stats(frame: pd.DataFrame, workspace: Workspace) -> tuple[float, float, int]:
    """Mean and std of |F - F_des| [N] inside the workspace, and the sample count."""
    z = frame["z_mm"].to_numpy()
    fd = frame["force_des_N"].to_numpy()
    inside = workspace.contains(z, fd) & (z > 0.05)
    err = np.abs(frame["force_N"].to_numpy() - fd)[inside]
    if err.size == 0:
        return float("nan"), float("nan"), 0
    return float(err.mean()), float(err.std()), int(err.size)


def run_case(case: EvaluationCase, params: TwinParams, models: ControllerModels,
             gains: dict | None = None) -> CaseResult:
    """Simulate one case with the paper's gains for its curve and rate (or ``gains``)."""
    beta0, mu = paper_gains(case.curve.name, case.rate_mm_s)
    kw = {"beta0_m3_s": beta0, "mu_n": mu}
    kw.update(gains or {})
    ctrl = ForceController(case.curve, law=case.law, models=models, **kw)
    profile = Profile.afs_protocol(rate_mm_s=case.rate_mm_s, depth_mm=case.depth_mm,
                                   cycles=case.cycles, hold_s=case.hold_s)
    result = simulate(profile, ctrl.build(params.sensors.sample_rate_hz), params=params,
                      seed=case.seed, setup=BenchSetup(faults=tuple(case.faults)),
                      metadata={"experiment": "evaluate", "curve": case.curve.name,
                                "rate_mm_s": case.rate_mm_s, "cycles": case.cycles,
                                "hold_s": case.hold_s})
    frame = result.to_frame()
    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    mean, std, n = tracking_stats(frame, ws)
    return CaseResult(case.curve.name, case.rate_mm_s, mean, std, n, frame, result.metadata)


def _run_star(args):
    return run_case(*args)


def evaluate(curves: Sequence[str] = ("C1", "C2", "C3", "C4"),
             rates_mm_s: Sequence[float] = (2, 4, 8, 20), *, law: str = "smc",
             params: TwinParams | None = None, models: ControllerModels | None = None,
             cycles: int = 3, hold_s: float = 1.0, jobs: int = 1, seed: int = 0,
             progress=None, on_result=None, faults=(), gains: dict | None = None
             ) -> list[CaseResult]:
    """Run every curve at every rate; ``jobs`` processes in parallel.

    ``on_result(case_result)`` is called as each case finishes (e.g. to write its log at
    once, so an interrupted evaluation keeps the cases it completed).
    """
    params = TwinParams() if params is None else params
    models = ControllerModels() if models is None else models
    cases = [EvaluationCase(get_curve(c), float(r), law, cycles, hold_s, seed=seed,
                            faults=tuple(faults))
             for c in curves for r in rates_mm_s]
    work = [(c, params, models, gains) for c in cases]
    if jobs > 1 and len(cases) > 1:
        from ..sim.simulate import warm_up

        warm_up(ForceController(cases[0].curve, models=models).build(params.sensors.sample_rate_hz))
        with ProcessPoolExecutor(jobs, mp_context=get_context("fork")) as pool:
            it = pool.map(_run_star, work)
            results = _collect(progress(it, total=len(work)) if progress else it, on_result)
    else:
        it = (run_case(*w) for w in work)
        results = _collect(progress(it, total=len(work)) if progress else it, on_result)
    return results


def _collect(it, on_result) -> list[CaseResult]:
    out = []
    for r in it:
        if on_result is not None:
            on_result(r)
        out.append(r)
    return out


def table1(results: Sequence[CaseResult]) -> dict:
    """``{"C1": {"2": {"mean_N", "std_N", "n_samples"}, ...}, ...}``."""
    out: dict = {}
    for r in results:
        out.setdefault(r.curve, {})[_rate_key(r.rate_mm_s)] = r.stats()
    return out


def _rate_key(rate: float) -> str:
    return str(int(rate)) if float(rate).is_integer() else str(rate)


__all__ = ["EvaluationCase", "CaseResult", "evaluate", "run_case", "table1",
           "PAPER_TABLE1", "tracking_stats"]
