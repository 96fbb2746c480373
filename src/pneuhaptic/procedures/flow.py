"""Flow tests (eqs. 6-7): outlet duty ramps at regulated pressures, inlet fills at fixed duties."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..control.openloop import OpenLoop
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.simulate import BenchSetup, simulate
from .log import BenchLog, Segments, Sink, log_frame


def outlet_flow_test(params: TwinParams | None = None, *, ramp_s: float = 20.0,
                     levels_psi: Sequence[float] = tuple(range(10, 0, -1)), seed: int = 0,
                     quick: bool = False, duty_from_pct: float = 0.0,
                     sink: Sink | None = None) -> BenchLog:
    """Outlet duty ramp 0 -> 100 -> 0 % at each regulated pressure, meter on the outlet (eq. 6).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    ramp_s : float
        Duration of the up-and-down ramp [s] (quick: at most 8).
    levels_psi : sequence of float
        Regulated pressures [psi gauge] (quick: every third one).
    seed : int
        Sensor noise seed of the first level (then +1 per level).
    quick : bool
        Shortened protocol.
    duty_from_pct : float
        Duty the ramp starts from [%] (0: the paper's ramp; the recommended protocol
        starts just below the valve's opening duty, :func:`opening_duty`).
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
        With ``supply_psi`` and ``regulator_psi`` columns.
    """
    params = TwinParams() if params is None else params
    if quick:
        ramp_s = min(ramp_s, 8.0)
        levels_psi = tuple(levels_psi)[::3]
    fs = params.sensors.sample_rate_hz
    n = int(round(ramp_s * fs))
    half = np.linspace(float(duty_from_pct), 100.0, n // 2)
    duty = np.concatenate([half, half[::-1], np.zeros(n - 2 * (n // 2))])
    parts = Segments(1.0 / fs, sink)
    for i, lvl in enumerate(levels_psi):
        setup = BenchSetup(regulator_psig=float(lvl), initial_psig=float(lvl), flow_meter="outlet")
        r = simulate(Profile.hold(ramp_s), OpenLoop(0.0, duty).build(fs, n), params=params,
                     setup=setup, seed=seed + i)
        f = log_frame(r)
        f["supply_psi"] = params.environment.supply_psig
        f["regulator_psi"] = float(lvl)
        parts.add(f)
    meta = {"procedure": "flow", "valve": "out", "pwm_hz": params.pwm_hz, "ramp_s": ramp_s,
            "duty_from_pct": float(duty_from_pct),
            "levels_psi": list(map(float, levels_psi)), "params": params.to_dict()}
    return BenchLog(parts.frame(), meta)


def inlet_flow_test(params: TwinParams | None = None, *, fill_s: float = 3.0,
                    duties_pct: Sequence[float] = tuple(range(10, 101, 10)), seed: int = 0,
                    quick: bool = False, sink: Sink | None = None) -> BenchLog:
    """Fill from atmospheric pressure at each fixed inlet duty, meter in the supply line (eq. 7).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    fill_s : float
        Duration of each fill [s] (quick: at most 1.5).
    duties_pct : sequence of float
        Inlet duties [%] (quick: the four lowest, which measure the dead band, then every
        second one).
    seed : int
        Sensor noise seed of the first fill (then +1 per fill).
    quick : bool
        Shortened protocol.
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
        With a ``supply_psi`` column.
    """
    params = TwinParams() if params is None else params
    if quick:
        fill_s = min(fill_s, 1.5)
        ordered = sorted(duties_pct)
        duties_pct = tuple(ordered[:4]) + tuple(ordered[4:][1::2])
    fs = params.sensors.sample_rate_hz
    n = int(round(fill_s * fs))
    parts = Segments(1.0 / fs, sink)
    for i, d in enumerate(duties_pct):
        setup = BenchSetup(flow_meter="inlet")
        r = simulate(Profile.hold(fill_s), OpenLoop(float(d), 0.0).build(fs, n), params=params,
                     setup=setup, seed=seed + i)
        f = log_frame(r)
        f["supply_psi"] = params.environment.supply_psig
        parts.add(f)
    meta = {"procedure": "flow", "valve": "in", "pwm_hz": params.pwm_hz, "fill_s": fill_s,
            "duties_pct": list(map(float, duties_pct)), "params": params.to_dict()}
    return BenchLog(parts.frame(), meta)


def opening_duty(params: TwinParams, valve: str, *, step_pct: float = 5.0, probe_s: float = 0.4,
                 floor_lpm: float = 0.4, seed: int = 0) -> float:
    """Threshold search: the lowest duty [%] at which a valve passes measurable flow.

    Short probes at duties rising by ``step_pct``: the inlet fills from atmospheric pressure
    (meter in the supply line), the outlet vents the bladder held at half the supply
    (meter on the outlet). The first duty whose median reading over the probe's second
    half exceeds ``floor_lpm`` (the flow estimator's floor,
    :class:`~pneuhaptic.ident.flow.PowerFlowModel`) is returned; 100 when none does.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (at the PWM frequency of the maps to measure).
    valve : {"in", "out"}
        The valve.
    step_pct : float
        Duty step of the search [%].
    probe_s : float
        Duration of each probe [s].
    floor_lpm : float
        Smallest reading counted as flow [L/min].
    seed : int
        Sensor noise seed.

    Returns
    -------
    float
        Opening duty [%], within ``step_pct`` above the true threshold.
    """
    fs = params.sensors.sample_rate_hz
    n = int(round(probe_s * fs))
    half_supply = 0.5 * params.environment.supply_psig  # a bench setting
    for d in np.arange(step_pct, 100.0 + 1e-9, step_pct):
        if valve == "in":
            setup, law = BenchSetup(flow_meter="inlet"), OpenLoop(float(d), 0.0)
        else:
            setup = BenchSetup(regulator_psig=half_supply, initial_psig=half_supply,
                               flow_meter="outlet")
            law = OpenLoop(0.0, float(d))
        r = simulate(Profile.hold(probe_s), law.build(fs, n), params=params, setup=setup, seed=seed)
        q = log_frame(r)["flow_lpm"].to_numpy(float)
        if float(np.median(q[q.size // 2:])) > floor_lpm:
            return float(d)
    return 100.0


__all__ = ["inlet_flow_test", "opening_duty", "outlet_flow_test"]
