"""``calibrate``: fit the twin's physical parameters to a user's bench logs.

The twin is run through the same bench plumbing as each log (each log segment replayed:
:mod:`~pneuhaptic.workflows.calibrate_replay`) and its parameters are fitted stage by
stage, each stage to the experiment that pins them (:data:`STAGES`):

==========  ==================  ==============================================================
stage       log                 parameters
==========  ==================  ==============================================================
force       ``--force``         eq. 4 polynomial and z^3 P term, damping, hysteresis; force noise
volume      ``--volume``        V0, heat-transfer time; pressure noise
inlet       ``--flow-in``       inlet Lohm rating, coil rise/decay, armature opening/closing
outlet      ``--flow-out``      the outlet pair's Lohm rating and switching times; flow noise
step        ``--step``          pull-in (coil rise) times of both valves
sweep       ``--sweep``         line length (volume, delay) with V0, to the sweep and volume logs
==========  ==================  ==============================================================

A missing log drops its stage; the parameters it would fit keep the starting twin's values
and are listed under ``not_calibrated`` with the log that would fit them. Parameters a stage
cannot determine (their uncertainty is large or they lie in the null space of its Jacobian)
are listed under ``unidentified``; knobs confounded with another (the logs determine their
combination: the line length with V0 and the pull-in times) also under ``confounded``, and
the determined sums under ``combinations``. The pull-in and release current fractions of the valve
coils are not fitted: the logs see only the pull-in delay (rise time x ln(1/(1 - fraction)))
and the release delay, which the rise and decay times already set.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ..sim.params import TwinParams
from . import calibrate_replay as cr
from .calibrate_fit import StageResult, fit_stage
from .calibrate_sim import check_rate, quiet, run_replay
from .calibrate_space import apply
from .calibrate_stages import STAGES, Stage, rates_mm_s

LOGS = ("force", "volume", "flow_in", "flow_out", "step", "sweep")
"""Experiments calibrate reads, in stage order (CLI flags ``--force``, ``--volume``, ...)."""
FLAGS = {"force": "--force", "volume": "--volume", "flow_in": "--flow-in",
         "flow_out": "--flow-out", "step": "--step", "sweep": "--sweep", "holdout": "--holdout"}
SWEEP_WINDOW_S = 2.0
"""Sweep and step logs are replayed in windows of this length, each from its logged pressure [s]."""
MAX_FIT_REPLAYS = 3
"""Segments per experiment a stage fits to (evenly spread over the log: levels, fills,
windows); the reported residuals use every segment [-]."""


@dataclass
class Calibration:
    """The calibrated twin and everything said about it.

    Attributes
    ----------
    params : TwinParams
        The calibrated twin.
    stages : list of StageResult
        Per stage: fitted values, their standard deviations, identified flags.
    residuals : dict
        Experiment -> RMS of the calibrated twin's run minus the log [channel unit].
    not_calibrated : dict
        Knob -> the log flag that would calibrate it (its experiment was not given).
    holdout : dict
        ``rmse_N`` [N] and ``fit_pct`` [%] of the held-out tracking log (empty without one).
    replays : dict
        Experiment -> its replays (for the report).
    elapsed_s : float
        Wall time [s].
    """

    params: TwinParams
    stages: list[StageResult] = field(default_factory=list)
    residuals: dict[str, float] = field(default_factory=dict)
    not_calibrated: dict[str, str] = field(default_factory=dict)
    holdout: dict[str, float] = field(default_factory=dict)
    replays: dict[str, list[cr.Replay]] = field(default_factory=dict)
    elapsed_s: float = 0.0

    @property
    def uncertainty(self) -> dict[str, float]:
        """Knob -> standard deviation [its unit] (of the last stage that fitted it)."""
        return {k: v for s in self.stages for k, v in s.std.items()}

    @property
    def unidentified(self) -> list[str]:
        """Knobs the given logs do not determine."""
        last = {k: v for s in self.stages for k, v in s.identified.items()}
        return sorted(k for k, ok in last.items() if not ok)

    @property
    def confounded(self) -> dict[str, list[str]]:
        """Knob -> the knobs it is confounded with (last stage that fitted it; see
        :mod:`~pneuhaptic.workflows.calibrate_fit`)."""
        last = {k: v for s in self.stages for k, v in s.confounded.items()}
        return {k: v for k, v in sorted(last.items()) if v}

    @property
    def combinations(self) -> dict[str, dict[str, Any]]:
        """What the logs determine when the line is confounded with V0 and the pull-in.

        ``gas_volume_mL``: V0 + the line's volume (the sealed compression sees one gas
        volume); ``inlet_dead_time_ms`` and ``outlet_dead_time_ms``: the valve's pull-in
        delay + the line's transport delay (a step test sees one dead time). Each entry:
        ``value`` and ``std`` (a lower bound, from the stages' covariances; parts fitted in
        different stages taken as independent) [its unit], ``parts`` (the knobs it sums)
        and ``identified`` (std below 10 % of the value and every part fitted). Empty
        when no stage fitted the line length.
        """
        if not any("line.length_m" in s.values for s in self.stages):
            return {}
        cov: dict[tuple[str, str], float] = {}
        for s in self.stages:
            cov = {k: v for k, v in cov.items() if k[0] not in s.values and k[1] not in s.values}
            cov.update(s.cov)
        p, line = self.params, self.params.line
        area = math.pi * 0.25 * line.inner_diameter_m ** 2
        v_in = p.inlet.pull_in_delay_s
        v_out = float(np.mean([v.pull_in_delay_s for v in p.outlets]))
        ln_in = math.log(1.0 / (1.0 - p.inlet.pull_in_current_frac))
        ln_out = float(np.mean([math.log(1.0 / (1.0 - v.pull_in_current_frac))
                                for v in p.outlets]))
        c = 1.0 / line.sound_speed_m_s
        terms = {  # name -> (value, {knob: d value / d knob}, scale to the reported unit)
            "gas_volume_mL": (p.bladder.volume_uncompressed_m3 + line.volume_m3,
                              {"bladder.volume_uncompressed_m3": 1.0, "line.length_m": area},
                              1e6),
            "inlet_dead_time_ms": (v_in + line.delay_s,
                                   {"inlet.coil_rise_time_s": ln_in, "line.length_m": c}, 1e3),
            "outlet_dead_time_ms": (v_out + line.delay_s,
                                    {"outlets.coil_rise_time_s": ln_out, "line.length_m": c},
                                    1e3)}
        fitted = {k for s in self.stages for k in s.values}
        out: dict[str, dict[str, Any]] = {}
        for name, (value, grad, unit) in terms.items():
            var = sum(grad[a] * grad[b] * cov.get((a, b), 0.0) for a in grad for b in grad)
            std = math.sqrt(var) if np.isfinite(var) and var >= 0 else math.inf
            out[name] = {"value": value * unit, "std": std * unit, "parts": sorted(grad),
                         "identified": bool(std < 0.1 * value and set(grad) <= fitted)}
        return out

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object: params, residuals, uncertainty, holdout and the flags."""
        fitted = {k: v for s in self.stages for k, v in s.values.items()}
        return {"params": self.params.to_dict(), "fitted": fitted,
                "residuals": self.residuals, "uncertainty": self.uncertainty,
                "unidentified": self.unidentified, "confounded": self.confounded,
                "combinations": self.combinations, "not_calibrated": self.not_calibrated,
                "holdout": self.holdout,
                "stages": {s.name: {"rmse": s.rmse, "simulations": s.n_sim} for s in self.stages},
                "elapsed_s": self.elapsed_s}


def replays_of(logs: dict[str, pd.DataFrame], params: TwinParams,
               sources: dict[str, str] | None = None) -> dict[str, list[cr.Replay]]:
    """Every given log cut into replays (refusing a sample rate the twin does not run at).

    Parameters
    ----------
    logs : dict
        Experiment (:data:`LOGS` or ``holdout``) -> log frame in the log convention.
    params : TwinParams
        The starting twin (its sample rate and flow meter full scale).
    sources : dict, optional
        Experiment -> file name for errors.

    Returns
    -------
    dict
        Experiment -> list of Replay.
    """
    src = {k: (sources or {}).get(k, k) for k in logs}
    fs = params.sensors.flow_full_scale_lpm
    make = {"force": lambda f, s: cr.force_replays(f, s),
            "volume": lambda f, s: cr.volume_replays(f, s),
            "flow_in": lambda f, s: cr.flow_in_replays(f, s, fs),
            "flow_out": lambda f, s: cr.flow_out_replays(f, s, fs),
            "step": lambda f, s: cr.step_replays(f, s),
            "sweep": lambda f, s: cr.window_replays(f, s, "sweep", window_s=SWEEP_WINDOW_S),
            "holdout": lambda f, s: cr.window_replays(f, s, "holdout", window_s=math.inf,
                                                      channel="force_N")}
    out = {}
    for name, frame in logs.items():
        reps = make[name](frame, src[name])
        for r in reps:
            check_rate(r, params, src[name])
        out[name] = reps
    return out


def _spread(replays: list[cr.Replay]) -> list[cr.Replay]:
    """At most MAX_FIT_REPLAYS segments, evenly spread (first and last kept)."""
    if len(replays) <= MAX_FIT_REPLAYS:
        return replays
    idx = np.unique(np.round(np.linspace(0, len(replays) - 1, MAX_FIT_REPLAYS)).astype(int))
    return [replays[i] for i in idx]


def _force_start(start: TwinParams, replays: list[cr.Replay], frame: pd.DataFrame) -> TwinParams:
    """Linear least squares of eq. 4 plus the z^3 P term on the force log: the stage's start."""
    z = frame["z_mm"].to_numpy(float)
    p = frame["pressure_psi"].to_numpy(float)
    f = frame["force_N"].to_numpy(float)
    a = np.column_stack([z, z**2, z * p, z**3, z**2 * p, z**3 * p])
    coef = np.linalg.lstsq(a, f, rcond=None)[0]
    values = {f"bladder.force_poly_mm_psi[{i}]": float(coef[i]) for i in range(5)}
    values["bladder.force_z3p_n_per_mm3_psi"] = float(coef[5])
    try:
        return apply(start, values)
    except Exception:  # an invalid linear start (e.g. a short log): keep the given twin
        return start


def _noise(params: TwinParams, residuals: dict[str, float]) -> TwinParams:
    """Sensor noise from the residuals (what the model does not explain, less quantisation)."""
    s = params.sensors
    changes = {}
    for exp, field_name, res in (("force", "force_noise_n", s.force_resolution_n),
                                 ("volume", "pressure_noise_psi", s.pressure_resolution_psi),
                                 ("flow_out", "flow_noise_lpm", 0.0)):
        if exp in residuals:
            changes[field_name] = float(math.sqrt(max(residuals[exp] ** 2 - res**2 / 12.0, 0.0)))
    return apply(params, {f"sensors.{k}": v for k, v in changes.items()}) if changes else params


def holdout_fit(params: TwinParams, replays: list[cr.Replay]) -> dict[str, float]:
    """RMS error and MATLAB-``compare`` fit of the twin's force on a held-out log.

    Parameters
    ----------
    params : TwinParams
        The calibrated twin.
    replays : list of Replay
        The held-out log (one replay: its recorded duties and compression).

    Returns
    -------
    dict
        ``rmse_N`` [N] and ``fit_pct`` = ``100 (1 - ||y - yhat|| / ||y - mean(y)||)`` [%].
    """
    ys, yh = [], []
    for rep in replays:
        ys.append(rep.target[rep.mask])
        yh.append(run_replay(rep, [quiet(params)])[0][rep.mask])
    y, yhat = np.concatenate(ys), np.concatenate(yh)
    spread = max(float(np.linalg.norm(y - y.mean())), 1e-12)
    fit = 100.0 * (1.0 - float(np.linalg.norm(y - yhat)) / spread)
    return {"rmse_N": float(np.sqrt(np.mean((y - yhat) ** 2))), "fit_pct": float(fit)}


def calibrate(logs: dict[str, pd.DataFrame], *, start: TwinParams | None = None,
              sources: dict[str, str] | None = None,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Fit the twin to the given bench logs, stage by stage.

    Parameters
    ----------
    logs : dict
        Experiment (:data:`LOGS`, and ``holdout``) -> log frame in the log convention
        (``time_s``, ``z_mm``, ``force_N``, ``pressure_psi`` [psi gauge], ``flow_lpm``,
        ``duty_in_pct``/``duty_out_pct`` [%], ``regulator_psi``, ``segment``).
    start : TwinParams, optional
        Starting twin (default: the paper's bench); also sample rate and meter range.
    sources : dict, optional
        Experiment -> file name for errors.
    progress : callable, optional
        Receives one line per finished stage.

    Returns
    -------
    Calibration
    """
    t0 = time.perf_counter()
    twin = TwinParams() if start is None else start
    reps = replays_of(logs, twin, sources)
    have = {k for k in logs if k != "holdout"}
    cal = Calibration(twin, replays=reps)
    for stage in STAGES:
        knobs = stage.knobs(twin, have)
        given = [e for e in stage.logs if e in have]
        if stage.logs[0] not in have:  # a stage runs when its own log is given
            for k in knobs:
                cal.not_calibrated.setdefault(k.name, FLAGS[stage.logs[0]])
            continue
        if not knobs:
            continue
        if stage.name == "force":
            twin = _force_start(twin, reps["force"], logs["force"])
            rates = rates_mm_s(reps["force"])
            if not rates or max(rates) < 1.5 * min(rates):
                # at one rate, damping x rate is a constant offset on loading and unloading,
                # the same as the hysteresis offset: only several rates separate them
                knobs = [k for k in knobs if k.name != "bladder.damping_n_s_per_m"]
                cal.not_calibrated["bladder.damping_n_s_per_m"] = (
                    "--force with compressions at two or more rates")
        t_stage = time.perf_counter()
        twin, res = fit_stage(stage.name, knobs, [r for e in given for r in _spread(reps[e])], twin,
                              derivative_free=stage.derivative_free,
                              grid=stage.grid(twin) if stage.grid else None,
                              max_nfev=stage.max_nfev)
        cal.stages.append(res)
        if progress is not None:
            progress(f"{stage.name}: rms error {', '.join(f'{k} {v:.4g}' for k, v in res.rmse.items())}"
                     f" ({res.n_sim} runs, {time.perf_counter() - t_stage:.1f} s)")
    fitted = {k for s in cal.stages for k in s.values}
    cal.not_calibrated = {k: v for k, v in cal.not_calibrated.items() if k not in fitted}
    twin = quiet(twin)
    for exp in LOGS:
        if exp in reps:
            e = [((run_replay(r, [twin])[0] - r.target)[r.mask]) for r in reps[exp]]
            cal.residuals[exp] = float(np.sqrt(np.mean(np.concatenate(e) ** 2)))
    cal.params = _noise(apply(twin, {f"sensors.{k}": getattr(cal.params.sensors, k) for k in
                                     ("force_noise_n", "pressure_noise_psi", "z_noise_mm",
                                      "flow_noise_lpm")}), cal.residuals)
    if "holdout" in reps:
        cal.holdout = holdout_fit(cal.params, reps["holdout"])
    cal.elapsed_s = time.perf_counter() - t0
    return cal


__all__ = ["FLAGS", "LOGS", "STAGES", "Calibration", "Stage", "calibrate", "holdout_fit",
           "replays_of"]
