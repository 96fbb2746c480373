"""The paper's bench procedures, run on the twin; each writes the log that identification reads.

* :func:`force_test`: quasi-static 20 mm compressions at regulated 0, 1, ..., 10 psi (eq. 4).
* :func:`outlet_flow_test`: bladder held at regulated 10, 9, ..., 1 psi while the outlet duty
  ramps 0 -> 100 -> 0 % over 20 s, flow meter on the outlet port (eq. 6).
* :func:`inlet_flow_test`: from atmospheric pressure, fill from the supply at fixed duties
  of 10-100 %, flow meter in the supply line (eq. 7).
* :func:`sweep_test`: closed-loop pressure control of the uncompressed bladder tracking a
  stepped sine whose frequency rises from 0.5 Hz until the gain is below -10 dB (eq. 8).
* :func:`volume_test`: sealed compression of 20 mm from atmospheric pressure (one rate;
  the polytropic approximation of :class:`~pneuhaptic.ident.volume.VolumeModel`).
* :func:`~pneuhaptic.procedures.sealed.sealed_test`: sealed compressions at two rates, each held
  so the pressure relaxes (V0 and the heat-transfer time,
  :class:`~pneuhaptic.ident.sealed.SealedChamberModel`).
* :func:`~pneuhaptic.procedures.step.step_test`: a duty step on one valve with the bladder held
  (its dead time, :class:`~pneuhaptic.ident.valve_delay.ValveDelayModel`).

Each returns a DataFrame in the log convention (columns with unit suffixes) plus a
metadata dict; ``quick=True`` shortens the protocols for tests.

The procedures hand the twin's parameters to the twin (``simulate``) and record them in
the metadata (provenance); their own code reads only bench settings a user knows of their
rig: the sample rate, the PWM frequency, the supply regulator's set point (written to the
flow logs' ``supply_psi`` column), the atmosphere and the pressure sensor's range
(:mod:`pneuhaptic.procedures.settings`). Controllers they build (the sweep's) get identified
values (``tests/test_truths.py`` enforces both).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

from ..control.openloop import OpenLoop
from ..errors import PneuhapticError
from ..sim.backend import bench_actuator
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.relief import relief_metadata, without_relief
from ..sim.simulate import BenchSetup, simulate
from .flow import inlet_flow_test, outlet_flow_test
from .log import LOG_COLUMNS, BenchLog, Segments, Sink, log_frame
from .sealed import sealed_test
from .step import step_test
from .sweep import identified_allocation, stepped_sine, sweep_levels, sweep_test

Procedure = Literal["force", "flow", "sweep", "volume", "sealed", "step"]
PROCEDURES: tuple[str, ...] = ("force", "flow", "sweep", "volume", "sealed", "step")


def force_test(params: TwinParams | None = None, *, rate_mm_s: float = 2.0,
               depth_mm: float = 20.0, levels_psi: Sequence[float] = tuple(range(11)), seed: int = 0,
               quick: bool = False, sink: Sink | None = None) -> BenchLog:
    """Quasi-static compress-and-release at each regulated gauge pressure (eq. 4, Fig. 5).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    rate_mm_s : float
        Compression rate [mm/s] (quick: at least 5).
    depth_mm : float
        Compression depth [mm].
    levels_psi : sequence of float
        Regulated pressures [psi gauge] (quick: every second one).
    seed : int
        Sensor noise seed of the first level (then +1 per level).
    quick : bool
        Shortened protocol.
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
        Segments per level, with a ``regulator_psi`` column.
    """
    params = TwinParams() if params is None else params
    if quick:
        rate_mm_s = max(rate_mm_s, 5.0)
        levels_psi = tuple(levels_psi)[::2]
    parts = Segments(1.0 / params.sensors.sample_rate_hz, sink)
    profile = Profile.triangle(depth_mm, rate_mm_s=rate_mm_s, cycles=1, hold_s=0.5)
    for i, lvl in enumerate(levels_psi):
        setup = BenchSetup(regulator_psig=float(lvl), initial_psig=float(lvl))
        r = simulate(profile, OpenLoop().build(params.sensors.sample_rate_hz, 1), params=params,
                     setup=setup, seed=seed + i)
        f = log_frame(r)
        f["regulator_psi"] = float(lvl)
        parts.add(f)
    meta = {"procedure": "force", "rate_mm_s": rate_mm_s, "depth_mm": depth_mm,
            "levels_psi": list(map(float, levels_psi)), "params": params.to_dict()}
    return BenchLog(parts.frame(), meta)


def volume_test(params: TwinParams | None = None, *, rate_mm_s: float = 2.0,
                depth_mm: float = 20.0, seed: int = 0, quick: bool = False,
                sink: Sink | None = None) -> BenchLog:
    """Sealed compression (all valves closed) of ``depth_mm`` from atmospheric pressure.

    It runs without the relief valve (no person on the device; it would vent the sealed
    bladder), and says so in the metadata (``relief_valve``).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    rate_mm_s : float
        Compression rate [mm/s] (quick: at least 5).
    depth_mm : float
        Compression depth [mm].
    seed : int
        Sensor noise seed.
    quick : bool
        Shortened protocol.
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
    """
    params = TwinParams() if params is None else params
    sealed = without_relief(params)  # no person on the device; it reaches ~41 psig
    if quick:
        rate_mm_s = max(rate_mm_s, 5.0)
    profile = Profile.hold(0.5).then(Profile.ramp(depth_mm, rate_mm_s=rate_mm_s)).then(
        Profile.hold(0.5))
    # nobody on the device: the sealed bladder may exceed the 12 psig limit of a worn rig,
    # so the actuator's limit sits just below the pressure sensor's range instead
    r = simulate(profile, OpenLoop().build(params.sensors.sample_rate_hz, 1), params=sealed,
                 seed=seed, person_on_device=False,
                 actuator=bench_actuator(sealed, hard_limit_psig=0.9 * params.sensors.pressure_max_psig))
    meta = {"procedure": "volume", "rate_mm_s": rate_mm_s, "depth_mm": depth_mm,
            "params": sealed.to_dict(),
            "relief_valve": relief_metadata(sealed, "bench procedure with no person on the "
                                                    "device: sealed compression to ~41 psig")}
    frame = log_frame(r)
    if sink is not None:
        sink(frame)
    return BenchLog(frame, meta)


def run_procedure(procedure: str, params: TwinParams | None = None, *, valve: str = "out",
                  offset_psi: float = 5.0, amplitude_psi: float = 1.0, seed: int = 0,
                  quick: bool = False, sink: Sink | None = None) -> BenchLog:
    """Run one procedure by name (``pneuhaptic bench PROCEDURE``).

    Parameters
    ----------
    procedure : {"force", "flow", "sweep", "volume", "sealed", "step"}
        The procedure.
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    valve : {"out", "in"}
        Valve of the flow test and of the step test.
    offset_psi, amplitude_psi : float
        Sweep reference offset and amplitude [psi gauge].
    seed : int
        Sensor noise seed.
    quick : bool
        Shortened protocol.
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
    """
    if procedure == "force":
        return force_test(params, seed=seed, quick=quick, sink=sink)
    if procedure == "flow":
        if valve not in ("out", "in"):
            raise PneuhapticError(f"flow test valve {valve!r}: expected one of out, in")
        test = outlet_flow_test if valve == "out" else inlet_flow_test
        return test(params, seed=seed, quick=quick, sink=sink)
    if procedure == "sweep":
        return sweep_test(params, offset_psi=offset_psi, amplitude_psi=amplitude_psi, seed=seed,
                          quick=quick, sink=sink)
    if procedure == "volume":
        return volume_test(params, seed=seed, quick=quick, sink=sink)
    if procedure == "sealed":
        return sealed_test(params, seed=seed, quick=quick, sink=sink)
    if procedure == "step":
        return step_test(params, valve=valve, seed=seed, quick=quick, sink=sink)
    raise PneuhapticError(f"bench procedure {procedure!r}: expected one of {', '.join(PROCEDURES)}")


__all__ = ["LOG_COLUMNS", "PROCEDURES", "BenchLog", "Procedure", "force_test", "identified_allocation",
           "inlet_flow_test", "outlet_flow_test", "run_procedure", "sealed_test", "step_test",
           "stepped_sine", "sweep_levels", "sweep_test", "volume_test"]
