"""Valve step test: a duty step on one valve with the bladder held, pressure logged.

The log gives the valve's dead time (:class:`~pneuhaptic.ident.valve_delay.ValveDelayModel`):
the time from the commanded step to the first pressure change the sensor can see.

Each repeat is one segment (``segment`` column): the AFS holds the bladder at ``hold_mm``
(default 0, uncompressed), the valves stay shut for ``baseline_s`` (the noise band of the
pressure reading), then the valve's duty steps from 0 to ``duty_pct`` and stays for
``record_s``. For the inlet the bladder starts at the atmosphere and fills from the
supply; for the outlet it starts sealed at ``initial_psig`` and vents. The step is
commanded at the start of a PWM period (the driver latches a new duty there), so the
measured delay is the valve's own and not the wait for the next period; on a real bench
synchronise the step with the PWM counter the same way. ``record_s`` is short (50 ms) so
that an inlet step from a 30 psig supply stays below the relief valve's cracking pressure.

Bench settings used (what a user knows about their own bench): the sample rate and the
PWM frequency. The step is where the valve's duty column (``duty_in_pct`` or
``duty_out_pct``) rises; the metadata name the valve.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.openloop import OpenLoop
from ..errors import ParameterError
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.simulate import BenchSetup, simulate
from .log import BenchLog, Segments, Sink, log_frame


def step_test(params: TwinParams | None = None, *, valve: str = "in", duty_pct: float = 100.0,
              repeats: int = 5, baseline_s: float = 0.2, record_s: float = 0.05,
              hold_mm: float = 0.0, initial_psig: float = 8.0, seed: int = 0,
              quick: bool = False, sink: Sink | None = None) -> BenchLog:
    """Duty steps on one valve with the bladder held; one segment per repeat.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    valve : {"in", "out"}
        The valve stepped.
    duty_pct : float
        Duty after the step [%], 0 < duty <= 100 (100: the coil stays energised).
    repeats : int
        Steps, one segment each (quick: at most 3).
    baseline_s : float
        Valves shut before the step [s] (rounded up to a whole PWM period).
    record_s : float
        Logged after the step [s].
    hold_mm : float
        Compression at which the AFS holds the bladder [mm].
    initial_psig : float
        Starting pressure of an outlet step [psi gauge] (an inlet step starts at 0).
    seed : int
        Sensor noise seed of the first repeat (then +1 per repeat).
    quick : bool
        Shortened protocol (fewer repeats).
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
        With a ``segment`` column (one step each).
    """
    params = TwinParams() if params is None else params
    if valve not in ("in", "out"):
        raise ParameterError(f"step test valve {valve!r}: expected one of in, out")
    if not 0 < duty_pct <= 100:
        raise ParameterError(f"step test duty_pct={duty_pct!r}: expected 0 < duty <= 100 %")
    if not (isinstance(repeats, int) and repeats >= 1):
        raise ParameterError(f"step test repeats={repeats!r}: expected an integer >= 1")
    if not (baseline_s > 0 and record_s > 0):
        raise ParameterError(f"step test baseline_s={baseline_s!r}, record_s={record_s!r}: "
                             "expected each > 0")
    if valve == "out" and not initial_psig > 0:
        raise ParameterError(f"step test initial_psig={initial_psig!r}: an outlet step needs a "
                             "pressure above the atmosphere to vent")
    if quick:
        repeats = min(repeats, 3)
    fs = params.sensors.sample_rate_hz  # bench settings: logging rate and PWM frequency
    pwm = params.pwm_hz
    t_step = math.ceil(baseline_s * pwm - 1e-9) / pwm  # a PWM period start
    k_step = int(round(t_step * fs))
    duration = t_step + record_s
    n = int(round(duration * fs)) + 1
    duty = np.zeros(n)
    duty[k_step:] = duty_pct
    zero = np.zeros(n)
    ctrl = OpenLoop(duty, zero) if valve == "in" else OpenLoop(zero, duty)
    setup = BenchSetup() if valve == "in" else BenchSetup(initial_psig=float(initial_psig))
    profile = Profile.hold(duration, hold_mm)
    parts = Segments(1.0 / fs, sink)
    for i in range(repeats):
        r = simulate(profile, ctrl.build(fs, n), params=params, setup=setup, seed=seed + i)
        parts.add(log_frame(r))
    meta = {"procedure": "step", "valve": valve, "duty_pct": duty_pct, "repeats": repeats,
            "baseline_s": baseline_s, "record_s": record_s, "hold_mm": hold_mm,
            "initial_psig": initial_psig if valve == "out" else 0.0, "pwm_hz": pwm,
            "step_after_s": t_step, "params": params.to_dict()}
    return BenchLog(parts.frame(), meta)


__all__ = ["step_test"]
