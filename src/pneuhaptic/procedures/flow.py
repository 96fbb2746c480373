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
                     quick: bool = False, sink: Sink | None = None) -> BenchLog:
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
    half = np.linspace(0.0, 100.0, n // 2)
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


__all__ = ["inlet_flow_test", "outlet_flow_test"]
