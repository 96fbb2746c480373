"""Closed-loop pressure sweep (eq. 8, Fig. 8): a stepped sine tracked by the pressure controller.

The controller is built from identified models only, as on a user's bench: flow maps
identified at the sweep's PWM frequency, the volume V0 from sealed compressions and the
inlet's dead time from a step test. :func:`sweep_test` takes V0 and the dead time
explicitly (``reproduce`` passes those it identified from its own logs); given none, it
identifies them first on the twin (:func:`identified_pressure_plant`). From the twin's
parameters it reads only bench settings (sample rate, PWM frequency, supply set point,
atmosphere, exhaust).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..control.base import CompiledController
from ..control.pressure import PressureController, tune_crossover
from ..errors import ParameterError, PneuhapticWarning
from ..ident.force import PolynomialForceModel
from ..ident.sealed import SealedChamberModel
from ..ident.valve_delay import ValveDelayModel
from ..models.flow import AllocationParams
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.result import SimulationResult
from ..sim.simulate import BenchSetup, simulate
from .adapt import adaptive_allocation, identified_allocation, sweep_levels
from .log import BenchLog, Sink, log_frame
from .sealed import sealed_test
from .step import step_test


def stepped_sine(frequencies_hz: Sequence[float], *, offset_psi: float, amplitude_psi: float,
                 sample_hz: float, cycles: int = 6, min_duration_s: float = 1.0,
                 lead_in_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Reference samples [psi] and the frequency of each sample [Hz] (0 in the lead-in).

    Each frequency plays for ``max(cycles / f, min_duration_s)`` rounded to whole cycles;
    segments start at zero phase so the reference is continuous.

    Parameters
    ----------
    frequencies_hz : sequence of float
        Frequencies played in order [Hz].
    offset_psi, amplitude_psi : float
        Offset and amplitude of the reference [psi gauge].
    sample_hz : float
        Sample rate [Hz].
    cycles : int
        Minimum cycles per frequency.
    min_duration_s : float
        Minimum duration per frequency [s].
    lead_in_s : float
        Constant reference at the offset before the first frequency [s].

    Returns
    -------
    tuple of numpy.ndarray
        ``(reference [psi], frequency per sample [Hz])``, each of shape (n,).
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


def identified_pressure_plant(params: TwinParams, *, seed: int = 0) -> tuple[float, float]:
    """V0 and the inlet's dead time identified on the twin through its bench procedures.

    A quick force test (the contact area), quick sealed compressions
    (:class:`~pneuhaptic.ident.sealed.SealedChamberModel`) and quick inlet steps
    (:class:`~pneuhaptic.ident.valve_delay.ValveDelayModel`), fitted from their logs.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters.
    seed : int
        Sensor noise seed of the procedures.

    Returns
    -------
    tuple of float
        ``(V0 [m^3], inlet dead time [s])``.
    """
    from .catalog import force_test  # catalog imports this module

    atm = params.environment.atmosphere_psia  # bench setting: the barometer
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        f = force_test(params, seed=seed, quick=True).frame
        force = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"])
        vol = SealedChamberModel(atmosphere_psia=atm, force_model=force.model_).fit(
            sealed_test(params, seed=seed, quick=True).frame)
        delay = ValveDelayModel("in").fit(step_test(params, valve="in", seed=seed, quick=True).frame)
    return vol.v0_m3_, delay.dead_time_s_


@dataclass(frozen=True)
class SweepRun:
    """A pressure sweep prepared to run (:func:`prepare_sweep`), finished by :func:`finish_sweep`.

    Attributes
    ----------
    controller : pneuhaptic.control.base.CompiledController
        The tuned pressure controller with its reference.
    profile : pneuhaptic.sim.profiles.Profile
        The uncompressed hold the sweep runs on.
    setup : pneuhaptic.sim.backend.BenchSetup
        The bench's setup (initial pressure at the offset).
    reference_psi : ndarray
        Reference per sample [psi gauge].
    frequency_hz : ndarray
        Sweep frequency per sample [Hz] (0 in the lead-in).
    metadata : dict
        The log's metadata (without ``frequencies_hz``, which the cut sets).
    """

    controller: CompiledController
    profile: Profile
    setup: BenchSetup
    reference_psi: np.ndarray
    frequency_hz: np.ndarray
    metadata: dict


def prepare_sweep(params: TwinParams, *, offset_psi: float = 5.0, amplitude_psi: float = 1.0,
                  f_start_hz: float = 0.5, f_ratio: float = 1.25, f_max_hz: float = 40.0,
                  crossover_rad_s: float | None = None,
                  allocation: AllocationParams | None = None, volume_m3: float | None = None,
                  valve_delay_s: float | None = None, seed: int = 0,
                  quick: bool = False) -> SweepRun:
    """The controller, reference and setup of :func:`sweep_test`, not yet run.

    Sweeps of designs that share a sample rate and a protocol have one profile and one
    reference length, so they run together in the batch loop
    (:func:`~pneuhaptic.sim.simulate.simulate_batch`); :func:`finish_sweep` turns each run
    into the log :func:`sweep_test` returns.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters.
    offset_psi, amplitude_psi, f_start_hz, f_ratio, f_max_hz : float
        As for :func:`sweep_test` [psi gauge, Hz].
    crossover_rad_s, allocation, volume_m3, valve_delay_s, seed, quick
        As for :func:`sweep_test`.

    Returns
    -------
    SweepRun
    """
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
    if volume_m3 is None or valve_delay_s is None:
        v0_id, delay_id = identified_pressure_plant(params, seed=seed)
        volume_m3 = v0_id if volume_m3 is None else volume_m3
        valve_delay_s = delay_id if valve_delay_s is None else valve_delay_s
    w_c = crossover_rad_s or tune_crossover(params.pwm_hz, valve_delay_s)
    flow_protocol: dict = {"protocol": "given"}
    if allocation is None:
        alloc, flow_protocol = adaptive_allocation(params, seed=seed)
    else:
        alloc = allocation
    cycles = 4 if quick else 6
    ref, fcol = stepped_sine(freqs, offset_psi=offset_psi, amplitude_psi=amplitude_psi,
                             sample_hz=fs, cycles=cycles)
    ctrl = PressureController(ref, w_c, volume_m3=volume_m3, allocation=alloc)
    meta = {"procedure": "sweep", "pwm_hz": params.pwm_hz, "offset_psi": offset_psi,
            "amplitude_psi": amplitude_psi, "crossover_rad_s": w_c,
            "volume_m3": volume_m3, "valve_delay_s": valve_delay_s,
            "inlet_map": dataclasses.asdict(alloc.inlet),
            "outlet_map": dataclasses.asdict(alloc.outlet), "flow_protocol": flow_protocol,
            "params": params.to_dict()}
    return SweepRun(ctrl.build(fs), Profile.hold(ref.size / fs), BenchSetup(initial_psig=offset_psi),
                    ref, fcol, meta)


def finish_sweep(run: SweepRun, result: SimulationResult, *, stop_gain_db: float = -10.0,
                 sink: Sink | None = None) -> BenchLog:
    """The sweep's log from its run, cut after the first frequency below ``stop_gain_db``.

    Parameters
    ----------
    run : SweepRun
        The prepared sweep.
    result : pneuhaptic.sim.result.SimulationResult
        Its run (every bench log column, one sample per reference sample).
    stop_gain_db : float
        Gain [dB] below which the sweep stops.
    sink : callable, optional
        Receives the cut log (one segment).

    Returns
    -------
    BenchLog
        With ``pressure_des_psi`` and ``sweep_freq_hz`` columns.
    """
    frame = log_frame(result)
    frame["pressure_des_psi"] = run.reference_psi
    frame["sweep_freq_hz"] = run.frequency_hz
    frame = _truncate_sweep(frame, stop_gain_db)
    if sink is not None:
        sink(frame)
    meta = {**run.metadata, "frequencies_hz": sorted(set(frame["sweep_freq_hz"]) - {0.0})}
    return BenchLog(frame, meta)


def sweep_test(params: TwinParams | None = None, *, offset_psi: float = 5.0,
               amplitude_psi: float = 1.0, f_start_hz: float = 0.5, f_ratio: float = 1.25,
               f_max_hz: float = 40.0, stop_gain_db: float = -10.0,
               crossover_rad_s: float | None = None,
               allocation: AllocationParams | None = None, volume_m3: float | None = None,
               valve_delay_s: float | None = None, seed: int = 0,
               quick: bool = False, sink: Sink | None = None) -> BenchLog:
    """Closed-loop pressure frequency sweep of the uncompressed bladder.

    Frequencies rise geometrically by ``f_ratio`` from ``f_start_hz``; the sweep stops
    after the first frequency whose gain is below ``stop_gain_db`` (or at ``f_max_hz``).
    The pressure controller is tuned by :func:`~pneuhaptic.control.pressure.tune_crossover`
    for the PWM frequency and the identified inlet dead time unless ``crossover_rad_s`` is
    given. It allocates flow with ``allocation`` (identified flow maps) and scales it with
    the identified ``volume_m3``; whatever is not given is identified first on the twin
    (:func:`identified_allocation` at the same PWM frequency, :func:`identified_pressure_plant`),
    as on a real bench.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    offset_psi, amplitude_psi : float
        Offset and amplitude of the reference [psi gauge]; it must stay within 0 psi ..
        supply.
    f_start_hz : float
        First frequency [Hz].
    f_ratio : float
        Ratio of successive frequencies (quick: at least 1.6).
    f_max_hz : float
        Highest frequency [Hz].
    stop_gain_db : float
        Gain [dB] below which the sweep stops.
    crossover_rad_s : float, optional
        Pressure loop crossover [rad/s] (default: tuned for the PWM frequency).
    allocation : pneuhaptic.models.flow.AllocationParams, optional
        Flow maps the controller allocates with (default: identified first).
    volume_m3 : float, optional
        Identified V0 the controller assumes [m^3] (default: identified first).
    valve_delay_s : float, optional
        Identified inlet dead time the tuning uses [s] (default: identified first).
    seed : int
        Sensor noise seed.
    quick : bool
        Shortened protocol (4 cycles per frequency instead of 6).
    sink : callable, optional
        Receives the log once the sweep is cut at its stop frequency (one segment).

    Returns
    -------
    BenchLog
        With ``pressure_des_psi`` and ``sweep_freq_hz`` columns.
    """
    params = TwinParams() if params is None else params
    run = prepare_sweep(params, offset_psi=offset_psi, amplitude_psi=amplitude_psi,
                        f_start_hz=f_start_hz, f_ratio=f_ratio, f_max_hz=f_max_hz,
                        crossover_rad_s=crossover_rad_s, allocation=allocation,
                        volume_m3=volume_m3, valve_delay_s=valve_delay_s, seed=seed, quick=quick)
    result = simulate(run.profile, run.controller, params=params, setup=run.setup, seed=seed)
    return finish_sweep(run, result, stop_gain_db=stop_gain_db, sink=sink)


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


__all__ = ["SweepRun", "adaptive_allocation", "finish_sweep", "identified_allocation",
           "identified_pressure_plant", "prepare_sweep", "stepped_sine", "sweep_levels", "sweep_test"]
