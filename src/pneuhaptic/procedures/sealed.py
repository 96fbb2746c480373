"""Sealed compressions at two rates with holds: the log that gives V0 and the heat-transfer time.

With every valve closed the air mass is fixed. A fast compression heats the gas (nearly
adiabatic), a slow one much less; during the hold at constant volume the gas temperature
relaxes to the walls' (ambient) temperature with the heat-transfer time constant, and the
pressure with it. The pressure after the relaxation is the isothermal one, which together
with the swept volume of the contact area gives V0; the shape of the relaxation gives the
heat-transfer time. :class:`~pneuhaptic.ident.sealed.SealedChamberModel` fits both.

Each rate is one segment (``segment`` column; ``rate_mm_s`` column): rest at z = 0
(``rest_s``, the baseline P0), compress by ``depth_mm`` at the rate, hold ``hold_s``,
release at the same rate, rest ``rest_s`` again. Each segment starts from the atmosphere at
ambient temperature: between segments the bench vents the bladder and lets it rest (on the
twin: a fresh run). The default depth (15 mm) keeps a fast compression of a bladder down to
about 50 mL below the pressure sensor's range; compress less for a smaller bladder.

Bench settings used (what a user knows about their own bench, not the twin's physics):
the sample rate and the pressure sensor's range (for the actuator's limit). The procedure
runs without the relief valve (nobody on the device; it would vent the sealed bladder) and
says so in the metadata (``relief_valve``).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..control.openloop import OpenLoop
from ..errors import ParameterError
from ..sim.backend import bench_actuator
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..sim.relief import relief_metadata, without_relief
from ..sim.simulate import simulate
from .log import BenchLog, Segments, Sink, log_frame

SEALED_RATES_MM_S: tuple[float, float] = (20.0, 2.0)
"""Default compression rates [mm/s]: fast (20 mm/s, the AFS robot's fastest evaluation
rate; about adiabatic) and slow (2 mm/s, much closer to isothermal)."""


def sealed_profile(rate_mm_s: float, *, depth_mm: float, hold_s: float,
                   rest_s: float) -> Profile:
    """Rest, compress, hold, release, rest: one segment of :func:`sealed_test`.

    Parameters
    ----------
    rate_mm_s : float
        Compression and release rate [mm/s].
    depth_mm : float
        Compression depth [mm].
    hold_s : float
        Hold at ``depth_mm`` [s].
    rest_s : float
        Rest at z = 0 before and after [s].

    Returns
    -------
    pneuhaptic.sim.profiles.Profile
    """
    return (Profile.hold(rest_s)
            .then(Profile.ramp(depth_mm, rate_mm_s=rate_mm_s))
            .then(Profile.hold(hold_s, depth_mm))
            .then(Profile.ramp(-depth_mm, rate_mm_s=rate_mm_s, start_mm=depth_mm))
            .then(Profile.hold(rest_s)))


def sealed_test(params: TwinParams | None = None, *,
                rates_mm_s: Sequence[float] = SEALED_RATES_MM_S, depth_mm: float = 15.0,
                hold_s: float = 12.0, rest_s: float = 0.5, seed: int = 0, quick: bool = False,
                sink: Sink | None = None) -> BenchLog:
    """Sealed compressions at each rate, each held so that the pressure relaxation shows.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    rates_mm_s : sequence of float
        Compression rates [mm/s], one segment each (at least two different rates identify
        the heat-transfer time from the compressions as well as from the holds).
    depth_mm : float
        Compression depth [mm].
    hold_s : float
        Hold at depth [s]; several heat-transfer times (quick: at most 6 s).
    rest_s : float
        Rest at z = 0 before and after each compression [s].
    seed : int
        Sensor noise seed of the first segment (then +1 per segment).
    quick : bool
        Shortened protocol (shorter holds).
    sink : callable, optional
        Receives each segment of the log as it finishes (:class:`~pneuhaptic.procedures.log.BenchStream`).

    Returns
    -------
    BenchLog
        Segments per rate, with ``rate_mm_s`` and ``segment`` columns.
    """
    params = TwinParams() if params is None else params
    rates = tuple(float(r) for r in rates_mm_s)
    if not rates or not all(r > 0 for r in rates):
        raise ParameterError(f"sealed test: rates_mm_s={rates_mm_s!r}: expected rates > 0 mm/s")
    if not (depth_mm > 0 and hold_s > 0 and rest_s > 0):
        raise ParameterError(f"sealed test: depth_mm={depth_mm!r}, hold_s={hold_s!r}, "
                             f"rest_s={rest_s!r}: expected each > 0")
    if quick:
        hold_s = min(hold_s, 6.0)
    fs = params.sensors.sample_rate_hz  # bench setting: the logging rate
    sealed = without_relief(params)  # nobody on the device; a sealed bladder would vent
    # nobody on the device: the actuator's limit sits just below the pressure sensor's range
    actuator = bench_actuator(sealed, hard_limit_psig=0.9 * params.sensors.pressure_max_psig)
    parts = Segments(1.0 / fs, sink)
    for i, rate in enumerate(rates):
        profile = sealed_profile(rate, depth_mm=depth_mm, hold_s=hold_s, rest_s=rest_s)
        r = simulate(profile, OpenLoop().build(fs, 1), params=sealed, seed=seed + i,
                     person_on_device=False, actuator=actuator)
        f = log_frame(r)
        f["rate_mm_s"] = rate
        parts.add(f)
    meta = {"procedure": "sealed", "rates_mm_s": list(rates), "depth_mm": depth_mm,
            "hold_s": hold_s, "rest_s": rest_s, "params": sealed.to_dict(),
            "relief_valve": relief_metadata(sealed, "bench procedure with no person on the "
                                                    "device: sealed compressions")}
    return BenchLog(parts.frame(), meta)


__all__ = ["SEALED_RATES_MM_S", "sealed_profile", "sealed_test"]
