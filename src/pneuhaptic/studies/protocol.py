"""How long one design's procedures run (:class:`Protocol`) and what it tracks (:class:`Tracking`)."""

from __future__ import annotations

from dataclasses import dataclass

from ..ident.bootstrap import DEFAULT_RESAMPLES
from ..workflows.cases import Law


@dataclass(frozen=True)
class Protocol:
    """How long the procedures of one design run.

    Attributes
    ----------
    name : str
        ``"full"`` (the bench procedures' defaults) or ``"short"``.
    outlet_ramp_s : float
        Duration of each outlet duty ramp [s] (the procedure's default: 20).
    outlet_level_step : int
        Every n-th of the outlet test's regulated levels 10, 9, ..., 1 psi is run.
    inlet_quick : bool
        The inlet flow test's quick protocol.
    quick_identification : bool
        Quick force and sealed-compression tests (their ``quick=True`` protocols).
    quick_steps : bool
        Quick valve step tests (the inlet dead time they give sets the sweep's crossover).
    sweep_f_start_hz : float
        First frequency of the pressure sweep [Hz].
    sweep_f_ratio : float
        Ratio of successive sweep frequencies [-].
    sweep_quick : bool
        The sweep's quick protocol (4 cycles per frequency instead of 6).
    n_resamples : int
        Bootstrap resamples of the fits' confidence intervals (0: point estimates only).
    """

    name: str
    outlet_ramp_s: float
    outlet_level_step: int
    inlet_quick: bool
    quick_identification: bool
    quick_steps: bool = False
    sweep_f_start_hz: float = 0.5
    sweep_f_ratio: float = 1.25
    sweep_quick: bool = False
    n_resamples: int = 0


PROTOCOLS = {
    "full": Protocol("full", 20.0, 1, False, False, n_resamples=DEFAULT_RESAMPLES),
    "short": Protocol("short", 12.0, 1, False, True),
}
"""The protocols by name. ``short`` keeps the sweep of ``full`` (the bandwidth's own
procedure), the inlet flow test and the valve step tests, runs the outlet ramps in 12 s
instead of 20 s (every level), and the quick force and sealed-compression tests, and
skips the bootstrap. The outlet ramps were 8 s until a design with a 12 ms valve dead time
at 138 Hz PWM (the period shorter than the dead time) came out 3.4 % above the full
protocol: its outlet map, and the pressure loop's allocation with it, depends on the ramp
rate; 12 s brings it to 1.7 % for 0.06 s more per design. ``docs/design.md`` gives the
measured agreement of the bandwidths."""


@dataclass(frozen=True)
class Tracking:
    """The Table 1 subset run for every design.

    Attributes
    ----------
    curves : tuple of str
        Curve names (C1-C4 or library names).
    rates_mm_s : tuple of float
        Compression rates [mm/s].
    cycles : int
        Compression cycles per case.
    hold_s : float
        Holds [s].
    law : str
        Force controller (:data:`pneuhaptic.workflows.controllers.CONTROLLERS`); default
        the sound sliding mode ``"smc"``, tuned per design from its identified models.
    """

    curves: tuple[str, ...] = ("C1",)
    rates_mm_s: tuple[float, ...] = (20.0,)
    cycles: int = 1
    hold_s: float = 0.5
    law: Law = "smc"


__all__ = ["PROTOCOLS", "Protocol", "Tracking"]
