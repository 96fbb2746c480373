"""The paper's closed-loop evaluation (Table 1, Figs. 12-14) on the twin.

Protocol (the paper does not spell it out; this is our reading of Sec. VI and Figs. 13-14):
start at atmospheric pressure and z = 0, hold 1 s, compress 20 mm at the rate, hold 1 s,
release at the rate, three cycles, then hold 1 s. The metric is the mean and standard
deviation of ``|F - F_des|`` (measured force) over the samples whose (z, F_des) lie inside the
workspace of the controller's force model, as in the paper; the number of those samples
is reported with them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

from ..control.smc import ForceController
from ..models.controller import ControllerModels
from ..sim.params import TwinParams
from ..sim.relief import check_protected
from ..terrain.curves import TerrainCurve, get_curve
from .case_run import CaseRun, case_result, prepare_case, run_case
from .case_types import CURVES, CaseResult, EvaluationCase, Law
from .controllers import default_config
from .metrics import counted_samples, tracking_stats
from .pool import process_pool

#: ``progress(iterable, total=n)`` wrapping an iterable (a progress bar).
Progress = Callable[..., Iterable[Any]]


def _run_star(args: tuple) -> CaseResult:
    return run_case(*args)


def _path(log_dir: str | Path | None, prefix: str, case: EvaluationCase) -> Path | None:
    if log_dir is None:
        return None
    return Path(log_dir) / f"{prefix}_{case.curve.name}_{case.rate_mm_s:g}mms.parquet"


def as_curve(curve: str | TerrainCurve) -> TerrainCurve:
    """A curve given by name or file (:func:`~pneuhaptic.terrain.curves.get_curve`) or as itself.

    Parameters
    ----------
    curve : str or TerrainCurve
        Curve name, file, or curve.

    Returns
    -------
    TerrainCurve
    """
    return curve if isinstance(curve, TerrainCurve) else get_curve(curve)


def evaluate(curves: Sequence[str | TerrainCurve] = CURVES, rates_mm_s: Sequence[float] = (2, 4, 8, 20), *,
             law: Law = "smc", params: TwinParams | None = None,
             models: ControllerModels | None = None, cycles: int = 3, hold_s: float = 1.0,
             jobs: int = 1, seed: int = 0, progress: Progress | None = None,
             on_result: Callable[[CaseResult], object] | None = None, faults: Sequence[Any] = (),
             gains: dict | None = None, log_dir: str | Path | None = None,
             log_prefix: str = "evaluate", config: dict | None = None,
             overrides: dict | None = None) -> list[CaseResult]:
    """Run every curve at every rate; ``jobs`` processes in parallel.

    Parameters
    ----------
    curves : sequence of str
        Curve names: C1-C4, library names or CSV files (z_mm, force_N).
    rates_mm_s : sequence of float
        Compression rates [mm/s].
    law : str
        Controller name (:data:`Law`).
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    models : pneuhaptic.models.controller.ControllerModels, optional
        Controller models (default: the paper's).
    cycles : int
        Compression cycles per run.
    hold_s : float
        Holds [s].
    jobs : int
        Parallel processes.
    seed : int
        Sensor noise seed.
    progress : callable, optional
        ``progress(iterable, total)`` wrapping the finished cases (a progress bar).
    on_result : callable, optional
        Called with each :class:`CaseResult` as it finishes (e.g. to write its log at
        once, so an interrupted evaluation keeps the cases it completed).
    faults : sequence of pneuhaptic.sim.faults.Fault
        Faults injected into every run.
    gains : dict, optional
        Controller keyword arguments overriding the paper's gains.
    log_dir : str or pathlib.Path, optional
        Stream each run's log to ``log_dir/<log_prefix>_<curve>_<rate>mms.parquet`` while
        it runs (the final file appears when the run completes).
    log_prefix : str
        Start of the log names.
    config : dict, optional
        Controller config (``pneuhaptic tune``); default: designed from ``models``.
    overrides : dict, optional
        ``--gain NAME=VALUE`` values.

    Returns
    -------
    list of CaseResult
        In the order curve-major, rate-minor.

    Raises
    ------
    pneuhaptic.errors.ParameterError
        The twin cannot hold the 12 psig hard limit at the fastest rate (the protection
        gate, :mod:`pneuhaptic.sim.protection`).
    """
    params = TwinParams() if params is None else params
    # the protection gate at the fastest rate, before any case starts (each run passes it too)
    check_protected(params, rate_mm_s=max((float(r) for r in rates_mm_s), default=0.0))
    models = ControllerModels() if models is None else models
    cases = [EvaluationCase(as_curve(c), float(r), law, cycles, hold_s, seed=seed,
                            faults=tuple(faults))
             for c in curves for r in rates_mm_s]
    if config is None and law != "smc-paper":
        config = default_config(models, params, [c.curve for c in cases])
    work = [(c, params, models, gains, _path(log_dir, log_prefix, c), config, overrides)
            for c in cases]
    if cases:
        from ..progress import compiling
        from ..sim.simulate import warm_up

        with compiling(f"{law} controller kernels", enabled=progress is not None):
            warm_up(ForceController(cases[0].curve, models=models,
                                    pwm_hz=params.pwm_hz).build(params.sensors.sample_rate_hz))
    if jobs > 1 and len(cases) > 1:
        with process_pool(jobs) as pool:
            it = pool.map(_run_star, work)
            results = _collect(progress(it, total=len(work)) if progress else it, on_result)
    else:
        it = (run_case(*w) for w in work)
        results = _collect(progress(it, total=len(work)) if progress else it, on_result)
    return results


def duration_s(case: EvaluationCase) -> float:
    """Simulated length of a case's protocol [s]: ``cycles`` times (hold, compress, hold,
    release), then a hold.

    Parameters
    ----------
    case : EvaluationCase
        The case.

    Returns
    -------
    float
    """
    return case.cycles * (2.0 * case.depth_mm / case.rate_mm_s + 2.0 * case.hold_s) + case.hold_s


def evaluate_laws(laws: Sequence[Law], curves: Sequence[str | TerrainCurve] = CURVES,
                  rates_mm_s: Sequence[float] = (2, 4, 8, 20), *,
                  params: TwinParams | None = None, models: ControllerModels | None = None,
                  cycles: int = 3, hold_s: float = 1.0, jobs: int = 1, seed: int = 0,
                  progress: Progress | None = None,
                  faults: Mapping[str, Sequence[Any]] | None = None,
                  log_dir: str | Path | None = None, log_prefix: str = "evaluate",
                  config: dict | None = None,
                  overrides: dict | None = None) -> dict[str, list[CaseResult]]:
    """:func:`evaluate` for several controllers at once, their cases in one worker pool.

    Each case is the run :func:`evaluate` makes of it (same seed, gains and log), so the
    results are the same; the pool starts once, and the cases go to it longest first, so
    no worker waits at the end of one controller for the other's slow 2 mm/s run.

    Parameters
    ----------
    laws : sequence of str
        Controller names (:data:`Law`).
    curves, rates_mm_s, params, models, cycles, hold_s, jobs, seed, config, overrides
        As for :func:`evaluate` (one config for every tuned controller).
    progress : callable, optional
        ``progress(iterable, total)`` wrapping the finished cases of every controller, in
        the order they finish.
    faults : mapping of str to sequence of pneuhaptic.sim.faults.Fault, optional
        Controller name -> faults injected into its runs (default none).
    log_dir : str or pathlib.Path, optional
        Stream each run's log to ``log_dir/<log_prefix>_<law>_<curve>_<rate>mms.parquet``.
    log_prefix : str
        Start of the log names.

    Returns
    -------
    dict
        Controller name -> its results, curve-major, rate-minor.
    """
    params = TwinParams() if params is None else params
    check_protected(params)
    models = ControllerModels() if models is None else models
    faults = {} if faults is None else faults
    curve_objs = [as_curve(c) for c in curves]
    if config is None and any(law != "smc-paper" for law in laws):
        config = default_config(models, params, curve_objs)
    slots: list[tuple[str, int]] = []
    work = []
    for law in laws:
        for k, case in enumerate(EvaluationCase(c, float(r), law, cycles, hold_s, seed=seed,
                                                faults=tuple(faults.get(law, ())))
                                 for c in curve_objs for r in rates_mm_s):
            slots.append((law, k))
            work.append((case, params, models, None, _path(log_dir, f"{log_prefix}_{law}", case),
                         config, overrides))
    out: dict[str, list[Any]] = {law: [None] * (len(curve_objs) * len(rates_mm_s)) for law in laws}
    if not work:
        return out
    from ..progress import compiling
    from ..sim.simulate import warm_up

    with compiling("controller kernels", enabled=progress is not None):
        warm_up(ForceController(curve_objs[0], models=models,
                                pwm_hz=params.pwm_hz).build(params.sensors.sample_rate_hz))
    order = sorted(range(len(work)), key=lambda i: -duration_s(work[i][0]))
    if jobs > 1 and len(work) > 1:
        with process_pool(min(jobs, len(work))) as pool:
            futures = {pool.submit(_run_star, work[i]): i for i in order}
            done = ((futures[f], f.result()) for f in as_completed(futures))
            for i, r in (progress(done, total=len(work)) if progress else done):
                out[slots[i][0]][slots[i][1]] = r
    else:
        done = ((i, _run_star(work[i])) for i in order)
        for i, r in (progress(done, total=len(work)) if progress else done):
            out[slots[i][0]][slots[i][1]] = r
    return out


def _collect(it: Iterable[CaseResult],
             on_result: Callable[[CaseResult], object] | None) -> list[CaseResult]:
    out = []
    for r in it:
        if on_result is not None:
            on_result(r)
        out.append(r)
    return out


def table1(results: Sequence[CaseResult]) -> dict:
    """Table 1 as JSON: ``{"C1": {"2": {"mean_N", "std_N", "n_samples"}, ...}, ...}``.

    Parameters
    ----------
    results : sequence of CaseResult
        Evaluation runs.

    Returns
    -------
    dict
        Curve -> rate key (``"2"``, ``"20"``, ``"2.5"``) -> :meth:`CaseResult.stats`.
    """
    out: dict = {}
    for r in results:
        out.setdefault(r.curve, {})[_rate_key(r.rate_mm_s)] = r.stats()
    return out


def _rate_key(rate: float) -> str:
    return str(int(rate)) if float(rate).is_integer() else str(rate)


__all__ = ["CURVES", "CaseResult", "CaseRun", "EvaluationCase", "Law", "Progress", "as_curve",
           "case_result", "counted_samples", "duration_s", "evaluate", "evaluate_laws",
           "prepare_case", "run_case", "table1", "tracking_stats"]
