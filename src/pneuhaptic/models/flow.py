"""Fitted duty-cycle flow maps of the PWM valves (paper eqs. 6-7) and what the flow
allocation knows about the pressures: frozen values that the flow estimator produces and
the controllers consume.

A map gives the duty cycle for an effective Lee resistance, ``DC = a L^(-b) + c`` [%].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .. import paper
from ..errors import ParameterError
from ..io.models import load_json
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

    def __repr__(self) -> str:
        return f"FlowMap(DC = {self.a:.5g} * L^(-{self.b:.4g}) + {self.c:.4g} %)"

    def duty_pct(self, lohm: Any) -> np.ndarray:
        """Duty [%] for an effective resistance (not saturated at 100 %).

        Parameters
        ----------
        lohm : array_like
            Effective Lee resistance [Lohm] (> 0).

        Returns
        -------
        ndarray
            Same shape as ``lohm``.
        """
        return self.a * np.asarray(lohm, dtype=float) ** (-self.b) + self.c

    def lohm(self, duty_pct: Any) -> np.ndarray:
        """Effective resistance at a duty: the inverse of :meth:`duty_pct`.

        Parameters
        ----------
        duty_pct : array_like
            Duty [%].

        Returns
        -------
        ndarray
            Effective resistance [Lohm]; inf inside the dead band (``duty_pct <= c``).
        """
        d = np.asarray(duty_pct, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.where(d > self.c, ((d - self.c) / self.a) ** (-1.0 / self.b), np.inf)

    @classmethod
    def load(cls, path: str | Path, *, valve: Literal["in", "out"] | None = None) -> FlowMap:
        """Read the map from a flow model file (written by ``identify flow --save``).

        The file is the JSON object of :meth:`pneuhaptic.ident.flow.PowerFlowModel.to_json_dict`
        (keys ``valve``, ``a``, ``b``, ``c`` and the fit's statistics); the dead band is
        clipped to 0-99 %, as the estimator's ``model_`` is.

        Parameters
        ----------
        path : str or Path
            Model JSON file.
        valve : {"in", "out"}, optional
            The valve the caller expects; a file for the other valve is refused.

        Returns
        -------
        FlowMap

        Raises
        ------
        ParameterError
            A missing or invalid key, or the wrong valve; the message names the file.
        """
        d = load_json(path, ("valve", "a", "b", "c"))
        if d["valve"] not in ("in", "out"):
            raise ParameterError(f"{path}: valve={d['valve']!r}: expected 'in' or 'out'")
        if valve is not None and d["valve"] != valve:
            raise ParameterError(f"{path}: a map of the {d['valve']}let valve; expected the "
                                 f"{valve}let valve's")
        for key in ("a", "b", "c"):
            v = d[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{path}: {key!r}={v!r}: expected a number")
        try:
            return cls(float(d["a"]), float(d["b"]), min(max(float(d["c"]), 0.0), 99.0))
        except ParameterError as exc:
            raise ParameterError(str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}") from None


@dataclass(frozen=True)
class FlowSelection:
    """Counts of the samples the fit used and excluded.

    Attributes
    ----------
    n_total : int
        Samples in the log.
    n_used : int
        Samples the fit used.
    n_saturated : int
        Excluded: the flow meter at its full scale.
    n_below_floor : int
        Excluded: the flow at or below the meter's noise floor.
    n_closed : int
        Excluded: the valve's duty 0.
    n_small_drop : int
        Excluded: the pressure drop across the valve below ``min_drop_psi``.
    n_settling : int
        Excluded: within ``settle_s`` of a duty step.
    """

    n_total: int
    n_used: int
    n_saturated: int
    n_below_floor: int
    n_closed: int
    n_small_drop: int
    n_settling: int = 0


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
    atmosphere_psia : float
        Local atmosphere the controller assumes [psia].
    supply_psig, exhaust_psig : float
        Supply and exhaust pressures the controller assumes [psi gauge].
    lee_k : float
        Lee gas constant (271 for air) [-].
    f_t : float
        Lee temperature factor (1 at 70 degF) [-].
    """

    inlet: FlowMap = PAPER_INLET_MAP
    outlet: FlowMap = PAPER_OUTLET_MAP
    atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA
    supply_psig: float = paper.SUPPLY_PSIG
    exhaust_psig: float = 0.0
    lee_k: float = K_AIR
    f_t: float = 1.0
