"""The twin driven by the compiled C controller: Table 1 cells from the exported library.

:func:`c_case` exports the controller of one evaluation case (its curve, rate and the
paper's gains, as :func:`pneuhaptic.workflows.cases.run_case` builds it), compiles it,
and runs the twin with it through the Python-controller path of the one tick
(:class:`~pneuhaptic.sim.backend.TwinBackend`): the twin, its sensors and the actuator
layer stay compiled, and each control sample calls ``pneuhaptic_step`` through cffi with
the readings in the paper's units, as a rig's firmware would. :func:`compare_cells` puts
each C cell against the spread of the Python kernel's over seeds.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..control.signals import C, M
from ..control.smc import ForceController
from ..errors import ParameterError
from ..models.controller import ControllerModels
from ..models.workspace import Workspace
from ..sim.backend import BenchSetup, TwinBackend, bench_actuator
from ..sim.layouts import CHANNELS
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..terrain.curves import get_curve
from ..units import M3S_PER_LPM, PA_PER_PSI
from ..workflows.cases import EvaluationCase, run_case, tracking_stats
from ..workflows.controllers import controller_kwargs, default_config
from .build import CController, load
from .codegen import export_controller


def evaluate_kwargs(law: str, curve: str, rate_mm_s: float, models: ControllerModels,
                    pwm_hz: float, sample_rate_hz: float) -> dict[str, Any]:
    """ForceController keyword arguments of a controller as ``pneuhaptic evaluate`` builds it.

    Without a controller config: the design from the models alone
    (:func:`~pneuhaptic.workflows.controllers.default_config`) for ``smc`` (the sound
    sliding mode, valve-capacity clip) and ``pd``; the paper's gains for ``smc-paper``.

    Parameters
    ----------
    law : str
        ``smc``, ``smc-paper`` or ``pd`` (``cascade`` has no C export).
    curve : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s] (the paper's beta0 and mu depend on it).
    models : ControllerModels
        The controller's models.
    pwm_hz, sample_rate_hz : float
        The valves' PWM frequency and the control rate [Hz].

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        ``cascade`` or an unknown controller.
    """
    if law == "cascade":
        raise ParameterError("--controller cascade: the cascade controller has no C export "
                             "(yet); export smc, smc-paper or pd")
    bench = SimpleNamespace(pwm_hz=pwm_hz, sensors=SimpleNamespace(sample_rate_hz=sample_rate_hz))
    config = None if law == "smc-paper" else default_config(models, bench, [get_curve(curve)])
    kw = controller_kwargs(law, curve, rate_mm_s, config)
    kw["pwm_hz"] = pwm_hz
    return kw


def case_controller(curve: str, rate_mm_s: float, params: TwinParams,
                    models: ControllerModels, law: str = "smc") -> ForceController:
    """The controller of an evaluation case, as :func:`pneuhaptic.workflows.cases.run_case`
    builds it without a config (:func:`evaluate_kwargs`; the twin's PWM and sample rate).

    Parameters
    ----------
    curve : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s].
    params : TwinParams
        The twin (its PWM frequency and sample rate).
    models : ControllerModels
        The controller's models.
    law : str
        ``smc`` (default), ``smc-paper`` or ``pd``.

    Returns
    -------
    ForceController
    """
    kw = evaluate_kwargs(law, curve, rate_mm_s, models, params.pwm_hz,
                         params.sensors.sample_rate_hz)
    return ForceController(get_curve(curve), models=models, **kw)


def run_c_controller(cc: CController, profile: Profile, params: TwinParams, *, seed: int = 0,
                     hard_limit_psig: float = 12.0) -> np.ndarray:
    """Run the twin with the C controller; the log (layout ``LOG``).

    Parameters
    ----------
    cc : CController
        The compiled library (reset here).
    profile : Profile
        Compression z(t).
    params : TwinParams
        The twin.
    seed : int
        Sensor noise seed.
    hard_limit_psig : float
        The actuator layer's hard limit [psi] (the controller's).

    Returns
    -------
    ndarray, shape (n_ticks, LOG.size)
    """
    backend = TwinBackend(params, profile, setup=BenchSetup(), seed=seed)
    backend.aprm = bench_actuator(params, hard_limit_psig=hard_limit_psig)
    cc.reset()
    seq = [0]

    def controller(t: float, meas: np.ndarray, out: np.ndarray) -> None:
        age = float(meas[M.AGE_S])
        cc.step(seq[0], t - age, t, float(meas[M.Z_M]) * 1e3, float(meas[M.FORCE_N]),
                float(meas[M.PRESSURE_PA]) / PA_PER_PSI)
        seq[0] += 1
        c = cc.cmd
        out[C.DUTY_IN] = c.duty_in_pct / 100.0
        out[C.DUTY_OUT] = c.duty_out_pct / 100.0
        out[C.Q_DES_M3S] = c.q_des_lpm * M3S_PER_LPM
        out[C.FORCE_DES_N] = c.force_des_N
        out[C.STATUS] = float(c.status)

    return backend.run(controller)


def c_case(curve: str, rate_mm_s: float, work_dir: str | Path, *, float32: bool = False,
           params: TwinParams | None = None, models: ControllerModels | None = None,
           seed: int = 0, cycles: int = 3, hold_s: float = 1.0) -> dict:
    """One Table 1 cell with the exported C controller in the loop.

    Parameters
    ----------
    curve : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s].
    work_dir : str or pathlib.Path
        Folder for the export and the build.
    float32 : bool
        The single-precision build.
    params : TwinParams, optional
        The twin (default the calibrated bench).
    models : ControllerModels, optional
        The controller's models (default the paper's).
    seed : int
        Sensor noise seed.
    cycles : int
        Compression cycles.
    hold_s : float
        Holds [s].

    Returns
    -------
    dict
        ``mean_N``, ``std_N`` (of ``|F - F_des|`` inside the workspace), ``n_samples``.
    """
    import pandas as pd

    params = TwinParams() if params is None else params
    models = ControllerModels() if models is None else models
    fs = params.sensors.sample_rate_hz
    ctrl = case_controller(curve, rate_mm_s, params, models)
    sub = Path(work_dir) / f"{curve}_{rate_mm_s:g}{'_f32' if float32 else ''}"
    export = export_controller(ctrl.build(fs), fs, sub, float32=float32,
                               summary=f"smc {curve} {rate_mm_s:g} mm/s")
    cc = load(export, sub)
    profile = Profile.afs_protocol(rate_mm_s=rate_mm_s, cycles=cycles, hold_s=hold_s)
    log = run_c_controller(cc, profile, params, seed=seed, hard_limit_psig=ctrl.hard_limit_psig)
    frame = pd.DataFrame(log, columns=list(CHANNELS))
    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    mean, std, n = tracking_stats(frame, ws)
    return {"mean_N": mean, "std_N": std, "n_samples": n}


def python_cells(curve: str, rate_mm_s: float, seeds: Sequence[int], *,
                 params: TwinParams | None = None, models: ControllerModels | None = None,
                 cycles: int = 3, hold_s: float = 1.0) -> list[dict]:
    """The Python kernel's cell at each seed (:func:`~pneuhaptic.workflows.cases.run_case`).

    Parameters
    ----------
    curve : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s].
    seeds : sequence of int
        Sensor noise seeds.
    params, models : optional
        Twin and controller models (defaults as :func:`c_case`).
    cycles : int
        Compression cycles.
    hold_s : float
        Holds [s].

    Returns
    -------
    list of dict
        ``mean_N``, ``std_N``, ``n_samples`` per seed.
    """
    params = TwinParams() if params is None else params
    models = ControllerModels() if models is None else models
    out = []
    for s in seeds:
        r = run_case(EvaluationCase(get_curve(curve), rate_mm_s, cycles=cycles, hold_s=hold_s,
                                    seed=s), params, models)
        out.append({"mean_N": r.mean_n, "std_N": r.std_n, "n_samples": r.n_samples})
    return out


def compare_cells(cells: Sequence[tuple[str, float]], work_dir: str | Path, *,
                  seeds: Sequence[int] = (0, 1, 2, 3, 4), cycles: int = 3,
                  hold_s: float = 1.0) -> list[dict]:
    """Each cell's C result (double and float32) against the Python kernel's spread over seeds.

    The Python kernel and both C builds run at every seed. A cell agrees when, for the mean
    and the std of ``|F - F_des|``, the C's mean over the seeds lies within the Python
    kernel's min-max over them and, at every seed, the C differs from the kernel's run at
    that seed (the same sensor noise) by less than that spread: what the C changes is
    smaller than what the noise does.

    Parameters
    ----------
    cells : sequence of (str, float)
        (curve, rate [mm/s]) pairs.
    work_dir : str or pathlib.Path
        Folder for the exports and builds.
    seeds : sequence of int
        Sensor noise seeds.
    cycles : int
        Compression cycles.
    hold_s : float
        Holds [s].

    Returns
    -------
    list of dict
        Per cell: ``curve``, ``rate_mm_s``, ``python`` (per statistic: ``mean``, ``min``,
        ``max`` over the seeds); ``c_double`` and ``c_float32`` (per statistic: ``mean``
        over the seeds and ``max_same_seed_diff``, the largest ``|C - Python|`` at one
        seed); and ``within``.
    """
    rows = []
    stats = ("mean_N", "std_N")
    for curve, rate in cells:
        py = python_cells(curve, rate, seeds, cycles=cycles, hold_s=hold_s)
        spread = {k: {"mean": float(np.mean([c[k] for c in py])), "min": min(c[k] for c in py),
                      "max": max(c[k] for c in py)} for k in stats}
        row: dict = {"curve": curve, "rate_mm_s": rate, "python": spread}
        ok = True
        for name, f32 in (("c_double", False), ("c_float32", True)):
            cs = [c_case(curve, rate, work_dir, float32=f32, seed=s, cycles=cycles, hold_s=hold_s)
                  for s in seeds]
            row[name] = {k: {"mean": float(np.mean([c[k] for c in cs])),
                             "max_same_seed_diff": max(abs(c[k] - p[k]) for c, p in zip(cs, py,
                                                                                       strict=True))}
                         for k in stats}
            for k in stats:
                width = spread[k]["max"] - spread[k]["min"]
                ok = (ok and spread[k]["min"] <= row[name][k]["mean"] <= spread[k]["max"]
                      and row[name][k]["max_same_seed_diff"] < width)
        row["within"] = ok
        rows.append(row)
    return rows
