"""The bench settings: what a user knows about their own bench without any identification.

Identification and the controllers built from it may use these and nothing else of the
twin's parameters (:class:`~pneuhaptic.sim.params.TwinParams`); everything else (V0, the
heat-transfer time, the valves' delays and ratings, ...) comes from the logs. They are
settings of the rig, read off its instruments or its configuration:

* the local atmosphere (a barometer),
* the PWM frequency of the valve driver and the logging (controller) sample rate,
* the exhaust behind the outlet valves (0 psig: vented to the room),
* the supply regulator's set point, which the flow tests record in their ``supply_psi``
  column (identification reads it from there, as from a user's log).

:func:`bench_settings` is the one place that reads them from a twin's parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ..sim.params import TwinParams
from ..units import STANDARD_ATMOSPHERE_PSIA


@dataclass(frozen=True)
class BenchSettings:
    """Settings of a bench that a user knows (see the module doc).

    Attributes
    ----------
    atmosphere_psia : float
        Local atmosphere [psia].
    pwm_hz : float
        PWM frequency of the valve driver [Hz].
    sample_rate_hz : float
        Logging and controller sample rate [Hz].
    exhaust_psig : float
        Pressure behind the outlet valves [psi gauge].
    """

    atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA
    pwm_hz: float = 40.0
    sample_rate_hz: float = 1000.0
    exhaust_psig: float = 0.0

    def __post_init__(self) -> None:
        for name in ("atmosphere_psia", "pwm_hz", "sample_rate_hz"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0):
                raise ParameterError(f"BenchSettings.{name}={v!r}: expected a number > 0")


def bench_settings(params: TwinParams) -> BenchSettings:
    """The settings of the twin's bench (nothing else of ``params`` is read).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The twin.

    Returns
    -------
    BenchSettings
    """
    env = params.environment
    return BenchSettings(atmosphere_psia=env.atmosphere_psia, pwm_hz=params.pwm_hz,
                         sample_rate_hz=params.sensors.sample_rate_hz,
                         exhaust_psig=env.exhaust_psig)


__all__ = ["BenchSettings", "bench_settings"]
