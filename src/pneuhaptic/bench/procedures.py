"""The paper's bench procedures, run on the twin; each writes the log that identification reads.

* :func:`force_test`: quasi-static 20 mm compressions at regulated 0, 1, ..., 10 psi (eq. 4).
* :func:`outlet_flow_test`: bladder held at regulated 10, 9, ..., 1 psi while the outlet duty
  ramps 0 -> 100 -> 0 % over 20 s, flow meter on the outlet port (eq. 6).
* :func:`inlet_flow_test`: from atmospheric pressure, fill from the supply at fixed duties
  of 10-100 %, flow meter in the supply line (eq. 7).
* :func:`sweep_test`: closed-loop pressure control of the uncompressed bladder tracking a
  stepped sine whose frequency rises from 0.5 Hz until the gain is below -10 dB (eq. 8).
* :func:`volume_test`: sealed compression of 20 mm from atmospheric pressure.

Each returns a DataFrame in the log convention (columns with unit suffixes) plus a
metadata dict; ``quick=True`` shortens the protocols for tests.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..control.openloop import OpenLoop
from ..control.pressure import PressureController, tune_crossover
from ..errors import ParameterError, PneuhapticWarning
from ..ident.flow import PowerFlowModel
from ..models.flow import AllocationParams
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.simulate import BenchSetup, simulate

LOG_COLUMNS = ("time_s", "z_mm", "force_N", "pressure_psi", "flow_lpm", "duty_in_pct",
               "duty_out_pct", "q_des_lpm", "force_des_N", "z_true_mm", "force_true_N",
               "pressure_true_psi", "flow_in_lpm", "flow_out_lpm")


@dataclass
class BenchLog:
    """A procedure's log and its metadata."""

    frame: pd.DataFrame
    metadata: dict


def _concat(parts: list[pd.DataFrame], sample_dt: float) -> pd.DataFrame:
    out, t0 = [], 0.0
    for seg, part in enumerate(parts):
        part = part.copy()
        part["time_s"] = part["time_s"] + t0
        part["segment"] = seg
        t0 = float(part["time_s"].iloc[-1]) + sample_dt
        out.append(part)
    return pd.concat(out, ignore_index=True)


def _frame(result) -> pd.DataFrame:
    return result.to_frame()[list(LOG_COLUMNS)]


def force_test(params: TwinParams | None = None, *, rate_mm_s: float = 2.0,
               depth_mm: float = 20.0, levels_psi=tuple(range(11)), seed: int = 0,
               quick: bool = False) -> BenchLog:
    """Quasi-static compress-and-release at each regulated gauge pressure [psi]."""
    params = TwinParams() if params is None else params
    if quick:
        rate_mm_s = max(rate_mm_s, 5.0)
        levels_psi = tuple(levels_psi)[::2]
    parts = []
    profile = Profile.triangle(depth_mm, rate_mm_s=rate_mm_s, cycles=1, hold_s=0.5)
    for i, lvl in enumerate(levels_psi):
        setup = BenchSetup(regulator_psig=float(lvl), initial_psig=float(lvl))
        r = simulate(profile, OpenLoop().build(params.sensors.sample_rate_hz, 1), params=params,
                     setup=setup, seed=seed + i)
        f = _frame(r)
        f["regulator_psi"] = float(lvl)
        parts.append(f)
    meta = {"procedure": "force", "rate_mm_s": rate_mm_s, "depth_mm": depth_mm,
            "levels_psi": list(map(float, levels_psi)), "params": params.to_dict()}
    return BenchLog(_concat(parts, 1.0 / params.sensors.sample_rate_hz), meta)


def outlet_flow_test(params: TwinParams | None = None, *, ramp_s: float = 20.0,
                     levels_psi=tuple(range(10, 0, -1)), seed: int = 0,
                     quick: bool = False) -> BenchLog:
    """Outlet duty ramp 0 -> 100 -> 0 % over ``ramp_s`` at each regulated pressure [psi]."""
    params = TwinParams() if params is None else params
    if quick:
        ramp_s = min(ramp_s, 8.0)
        levels_psi = tuple(levels_psi)[::3]
    fs = params.sensors.sample_rate_hz
    n = int(round(ramp_s * fs))
    half = np.linspace(0.0, 100.0, n // 2)
    duty = np.concatenate([half, half[::-1], np.zeros(n - 2 * (n // 2))])
    parts = []
    for i, lvl in enumerate(levels_psi):
        setup = BenchSetup(regulator_psig=float(lvl), initial_psig=float(lvl), flow_meter="outlet")
        r = simulate(Profile.hold(ramp_s), OpenLoop(0.0, duty).build(fs, n), params=params,
                     setup=setup, seed=seed + i)
        f = _frame(r)
        f["supply_psi"] = params.environment.supply_psig
        f["regulator_psi"] = float(lvl)
        parts.append(f)
    meta = {"procedure": "flow", "valve": "out", "pwm_hz": params.pwm_hz, "ramp_s": ramp_s,
            "levels_psi": list(map(float, levels_psi)), "params": params.to_dict()}
    return BenchLog(_concat(parts, 1.0 / fs), meta)


def inlet_flow_test(params: TwinParams | None = None, *, fill_s: float = 3.0,
                    duties_pct=tuple(range(10, 101, 10)), seed: int = 0,
                    quick: bool = False) -> BenchLog:
    """Fill from atmospheric pressure at each fixed inlet duty [%] for ``fill_s`` [s]."""
    params = TwinParams() if params is None else params
    if quick:
        fill_s = min(fill_s, 1.5)
        duties_pct = tuple(duties_pct)[1::2]
    fs = params.sensors.sample_rate_hz
    n = int(round(fill_s * fs))
    parts = []
    for i, d in enumerate(duties_pct):
        setup = BenchSetup(flow_meter="inlet")
        r = simulate(Profile.hold(fill_s), OpenLoop(float(d), 0.0).build(fs, n), params=params,
                     setup=setup, seed=seed + i)
        f = _frame(r)
        f["supply_psi"] = params.environment.supply_psig
        parts.append(f)
    meta = {"procedure": "flow", "valve": "in", "pwm_hz": params.pwm_hz, "fill_s": fill_s,
            "duties_pct": list(map(float, duties_pct)), "params": params.to_dict()}
    return BenchLog(_concat(parts, 1.0 / fs), meta)


def stepped_sine(frequencies_hz, *, offset_psi: float, amplitude_psi: float,
                 sample_hz: float, cycles: int = 6, min_duration_s: float = 1.0,
                 lead_in_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Reference samples [psi] and the frequency of each sample [Hz] (0 in the lead-in).

    Each frequency plays for ``max(cycles / f, min_duration_s)`` rounded to whole cycles;
    segments start at zero phase so the reference is continuous.
    """
    refs = [np.full(int(round(lead_in_s * sample_hz)), offset_psi)]
    freqs = [np.zeros(refs[0].size)]
    for f in frequencies_hz:
        n_cyc = max(cycles, int(np.ceil(min_duration_s * f)))
        n = int(round(n_cyc / f * sample_hz))
        t = np.arange(n) / sample_hz
        refs.append(offset_psi + amplitude_psi * np.sin(2 * np.pi * f * t))
        freqs.append(np.full(n, f))
    return np.concatenate(refs), np.concatenate(freqs)


def identified_allocation(params: TwinParams, *, seed: int = 0) -> AllocationParams:
    """Flow maps identified on the twin at its PWM frequency (the full flow tests).

    The maps' dead band and curvature depend on the PWM frequency (the valves' switching
    times are fixed), so a controller at another frequency needs maps measured there.
    """
    env = params.environment
    with warnings.catch_warnings():  # the outlet test saturates the meter by design
        warnings.simplefilter("ignore", PneuhapticWarning)
        out = PowerFlowModel("out", atmosphere_psia=env.atmosphere_psia).fit(
            outlet_flow_test(params, seed=seed).frame)
        inl = PowerFlowModel("in", atmosphere_psia=env.atmosphere_psia,
                             supply_psig=env.supply_psig).fit(
            inlet_flow_test(params, seed=seed).frame)
    return AllocationParams(inlet=inl.map_, outlet=out.map_, atmosphere_psia=env.atmosphere_psia,
                            supply_psig=env.supply_psig, exhaust_psig=env.exhaust_psig)


def sweep_test(params: TwinParams | None = None, *, offset_psi: float = 5.0,
               amplitude_psi: float = 1.0, f_start_hz: float = 0.5, f_ratio: float = 1.25,
               f_max_hz: float = 40.0, stop_gain_db: float = -10.0,
               crossover_rad_s: float | None = None,
               allocation: AllocationParams | None = None, seed: int = 0,
               quick: bool = False) -> BenchLog:
    """Closed-loop pressure frequency sweep of the uncompressed bladder.

    Frequencies rise geometrically by ``f_ratio`` from ``f_start_hz``; the sweep stops
    after the first frequency whose gain is below ``stop_gain_db`` (or at ``f_max_hz``).
    The pressure controller is tuned by :func:`~pneuhaptic.control.pressure.tune_crossover`
    for the PWM frequency unless ``crossover_rad_s`` is given. It allocates flow with
    ``allocation`` (identified flow maps); by default the maps are identified first on the
    twin at the same PWM frequency (:func:`identified_allocation`), as on a real bench.
    """
    params = TwinParams() if params is None else params
    if amplitude_psi <= 0 or offset_psi - amplitude_psi < 0:
        raise ParameterError(
            f"sweep: offset {offset_psi} psi and amplitude {amplitude_psi} psi must keep the "
            "reference above 0 psi")
    if offset_psi + amplitude_psi >= params.environment.supply_psig:
        raise ParameterError(
            f"sweep: offset + amplitude = {offset_psi + amplitude_psi} psi must stay below the "
            f"supply ({params.environment.supply_psig} psi)")
    fs = params.sensors.sample_rate_hz
    if quick:
        f_ratio = max(f_ratio, 1.6)
    freqs = [f_start_hz]
    while freqs[-1] * f_ratio <= f_max_hz:
        freqs.append(freqs[-1] * f_ratio)
    w_c = crossover_rad_s or tune_crossover(params.pwm_hz, params.inlet.pull_in_delay_s)
    alloc = allocation or identified_allocation(params, seed=seed)
    cycles = 4 if quick else 6
    ref, fcol = stepped_sine(freqs, offset_psi=offset_psi, amplitude_psi=amplitude_psi,
                             sample_hz=fs, cycles=cycles)
    ctrl = PressureController(ref, w_c, volume_m3=params.bladder.volume_uncompressed_m3,
                              allocation=alloc)
    r = simulate(Profile.hold(ref.size / fs), ctrl.build(fs), params=params,
                 setup=BenchSetup(initial_psig=offset_psi), seed=seed)
    frame = _frame(r)
    frame["pressure_des_psi"] = ref
    frame["sweep_freq_hz"] = fcol
    frame = _truncate_sweep(frame, stop_gain_db)
    meta = {"procedure": "sweep", "pwm_hz": params.pwm_hz, "offset_psi": offset_psi,
            "amplitude_psi": amplitude_psi, "crossover_rad_s": w_c,
            "inlet_map": dataclasses.asdict(alloc.inlet),
            "outlet_map": dataclasses.asdict(alloc.outlet),
            "frequencies_hz": sorted(set(frame["sweep_freq_hz"]) - {0.0}),
            "params": params.to_dict()}
    return BenchLog(frame, meta)


def _truncate_sweep(frame: pd.DataFrame, stop_gain_db: float) -> pd.DataFrame:
    """Keep the sweep up to the first frequency whose gain is below ``stop_gain_db``."""
    f = frame["sweep_freq_hz"].to_numpy()
    t = frame["time_s"].to_numpy()
    ref = frame["pressure_des_psi"].to_numpy()
    out = frame["pressure_psi"].to_numpy()
    end = len(frame)
    for freq in np.unique(f[f > 0]):
        idx = np.flatnonzero(f == freq)
        half = idx[idx.size // 3:]  # skip the transient
        basis = np.exp(-2j * np.pi * freq * t[half])
        g = abs(np.dot(out[half] - out[half].mean(), basis)) / abs(
            np.dot(ref[half] - ref[half].mean(), basis))
        if 20 * np.log10(max(g, 1e-12)) < stop_gain_db:
            end = idx[-1] + 1
            break
    return frame.iloc[:end].reset_index(drop=True)


def volume_test(params: TwinParams | None = None, *, rate_mm_s: float = 2.0,
                depth_mm: float = 20.0, seed: int = 0, quick: bool = False) -> BenchLog:
    """Sealed compression (all valves closed) of ``depth_mm`` from atmospheric pressure."""
    params = TwinParams() if params is None else params
    if quick:
        rate_mm_s = max(rate_mm_s, 5.0)
    profile = Profile.hold(0.5).then(Profile.ramp(depth_mm, rate_mm_s=rate_mm_s)).then(
        Profile.hold(0.5))
    r = simulate(profile, OpenLoop().build(params.sensors.sample_rate_hz, 1), params=params,
                 seed=seed)
    meta = {"procedure": "volume", "rate_mm_s": rate_mm_s, "depth_mm": depth_mm,
            "polytropic_exponent": params.bladder.polytropic_exponent,
            "params": params.to_dict()}
    return BenchLog(_frame(r), meta)
