"""Fitted duty-cycle flow maps of the PWM valves (paper eqs. 6-7) and what the flow
allocation knows about the pressures: frozen values that the flow estimator produces and
the controllers consume.

A map gives the duty cycle for an effective Lee resistance, ``DC = a L^(-b) + c`` [%].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import paper
from ..errors import ParameterError
from ..physics.lee import K_AIR
from ..units import STANDARD_ATMOSPHERE_PSIA


@dataclass(frozen=True)
class FlowMap:
    """Power-law duty map ``DC = a * L^(-b) + c`` [%] of one valve (paper eqs. 6-7).

    Attributes
    ----------
    a : float
        Scale [% Lohm^b].
    b : float
        Exponent [-].
    c : float
        Dead-band offset [%].
    """

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        for name in ("a", "b"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"FlowMap.{name}={v!r}: expected a finite number > 0")
        if not (np.isfinite(self.c) and 0 <= self.c < 100):
            raise ParameterError(f"FlowMap.c={self.c!r}: expected a dead band within 0-100 %")

    def duty_pct(self, lohm):
        """Duty [%] for an effective resistance ``lohm`` [Lohm] (not saturated)."""
        return self.a * np.asarray(lohm, dtype=float) ** (-self.b) + self.c

    def lohm(self, duty_pct):
        """Effective resistance [Lohm] at ``duty_pct`` [%]; inf inside the dead band."""
        d = np.asarray(duty_pct, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(d > self.c, ((d - self.c) / self.a) ** (-1.0 / self.b), np.inf)


PAPER_OUTLET_MAP = FlowMap(*paper.EQ6_OUTLET)
"""The paper's eq. 6 (both outlet valves)."""

PAPER_INLET_MAP = FlowMap(*paper.EQ7_INLET)
"""The paper's eq. 7 (the inlet valve)."""


@dataclass(frozen=True)
class AllocationParams:
    """What the allocation knows about the valves and pressures.

    Attributes
    ----------
    inlet, outlet : FlowMap
        Identified maps (default: the paper's eqs. 7 and 6).
    atmosphere_psia, supply_psig, exhaust_psig : float
        Pressures the controller assumes [psia, psi gauge].
    lee_k, f_t : float
        Lee law constants (271 for air, 1 at 70 degF).
    """

    inlet: FlowMap = PAPER_INLET_MAP
    outlet: FlowMap = PAPER_OUTLET_MAP
    atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA
    supply_psig: float = paper.SUPPLY_PSIG
    exhaust_psig: float = 0.0
    lee_k: float = K_AIR
    f_t: float = 1.0
