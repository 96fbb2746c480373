"""The twin's calibrated parameters by name: read, write, scale and bound each one.

A knob is one physical parameter of :class:`~pneuhaptic.sim.params.TwinParams` addressed
by a dotted name (``inlet.lohm``, ``bladder.force_poly_mm_psi[2]``). ``outlets.*`` moves
both outlet valves together (one PWM signal and one meter cannot tell them apart; their
ratio is kept). ``bladder.heat_transfer_rate_1_s`` is 1 / ``heat_transfer_time_s`` (0 =
adiabatic walls), so that the optimiser can reach the adiabatic end. Positive quantities
are searched in log space (relative steps), signed ones around their start value.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..sim.params import TwinParams

_INDEXED = re.compile(r"^(\w+)\.(\w+)\[(\d)\]$")


@dataclass(frozen=True)
class Knob:
    """One calibrated parameter.

    Attributes
    ----------
    name : str
        Dotted name in :class:`TwinParams` (its unit is in the field name).
    log : bool
        Searched in log space (a positive quantity) [-].
    lo, hi : float
        Bounds in the parameter's unit.
    scale : float
        Typical size of a linear knob [its unit] (unused in log space).
    """

    name: str
    log: bool = True
    lo: float = 0.0
    hi: float = math.inf
    scale: float = 1.0


def get(params: TwinParams, name: str) -> float:
    """Value of a knob [its unit].

    Parameters
    ----------
    params : TwinParams
        The twin.
    name : str
        Dotted name.

    Returns
    -------
    float
    """
    if name == "bladder.heat_transfer_rate_1_s":
        return 1.0 / params.bladder.heat_transfer_time_s
    m = _INDEXED.match(name)
    if m:
        return float(getattr(getattr(params, m[1]), m[2])[int(m[3])])
    part, field = name.split(".")
    if part == "outlets":
        return float(np.mean([getattr(v, field) for v in params.outlets]))
    return float(getattr(getattr(params, part), field))


def apply(params: TwinParams, values: dict[str, float]) -> TwinParams:
    """A copy of ``params`` with the knobs set (validated by the dataclasses).

    Parameters
    ----------
    params : TwinParams
        The twin.
    values : dict
        Dotted name -> value [its unit].

    Returns
    -------
    TwinParams
    """
    parts: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        if name == "bladder.heat_transfer_rate_1_s":
            parts.setdefault("bladder", {})["heat_transfer_time_s"] = (
                math.inf if value <= 1e-9 else 1.0 / value)
            continue
        m = _INDEXED.match(name)
        if m:
            poly = list(parts.get(m[1], {}).get(m[2], getattr(getattr(params, m[1]), m[2])))
            poly[int(m[3])] = float(value)
            parts.setdefault(m[1], {})[m[2]] = tuple(poly)
            continue
        part, field = name.split(".")
        parts.setdefault(part, {})[field] = float(value)
    changes: dict[str, Any] = {}
    for part, fields in parts.items():
        if part == "outlets":
            mean = {f: float(np.mean([getattr(v, f) for v in params.outlets])) for f in fields}
            changes["outlets"] = tuple(dataclasses.replace(
                v, **{f: getattr(v, f) * fields[f] / mean[f] for f in fields})
                for v in params.outlets)
        else:
            changes[part] = dataclasses.replace(getattr(params, part), **fields)
    return params.replace(**changes)


def exists(params: TwinParams, name: str) -> bool:
    """Whether this twin has the knob's field (mechanisms added later appear here).

    Parameters
    ----------
    params : TwinParams
        The twin.
    name : str
        Dotted name.

    Returns
    -------
    bool
    """
    try:
        get(params, name)
    except AttributeError:
        return False
    return True


class Space:
    """Knobs of one fit stage and the map between their values and the search vector.

    Parameters
    ----------
    knobs : sequence of Knob
        The stage's parameters.
    start : TwinParams
        The twin the stage starts from (its values are the origin of the search).
    """

    def __init__(self, knobs: list[Knob], start: TwinParams) -> None:
        self.knobs = list(knobs)
        self.start = start
        self.x0_values = np.array([get(start, k.name) for k in self.knobs])
        for i, k in enumerate(self.knobs):
            if k.log and not 0 < self.x0_values[i] < math.inf:
                # e.g. adiabatic walls (inf): start at the upper bound (or 1), inside the box
                self.x0_values[i] = k.hi if math.isfinite(k.hi) else max(k.lo, 1.0)

    @property
    def names(self) -> list[str]:
        """Dotted names of the knobs."""
        return [k.name for k in self.knobs]

    def values(self, x: np.ndarray) -> np.ndarray:
        """Parameter values [their units] of a search vector.

        Parameters
        ----------
        x : ndarray, shape (n_knobs,)
            Search vector (log ratio or scaled offset per knob).

        Returns
        -------
        ndarray
        """
        return np.array([v0 * math.exp(xi) if k.log else v0 + xi * k.scale
                         for k, v0, xi in zip(self.knobs, self.x0_values, x, strict=True)])

    def dvalue_dx(self, x: np.ndarray) -> np.ndarray:
        """Derivative of each value by its search coordinate [unit per unit of x].

        Parameters
        ----------
        x : ndarray, shape (n_knobs,)
            Search vector.

        Returns
        -------
        ndarray
        """
        v = self.values(x)
        return np.array([vi if k.log else k.scale for k, vi in zip(self.knobs, v, strict=True)])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the search vector."""
        lo, hi = [], []
        for k, v0 in zip(self.knobs, self.x0_values, strict=True):
            if k.log:
                lo.append(math.log(k.lo / v0) if k.lo > 0 else -np.inf)
                hi.append(math.log(k.hi / v0) if math.isfinite(k.hi) else np.inf)
            else:
                lo.append((k.lo - v0) / k.scale if math.isfinite(k.lo) else -np.inf)
                hi.append((k.hi - v0) / k.scale if math.isfinite(k.hi) else np.inf)
        return np.array(lo), np.array(hi)

    def params(self, x: np.ndarray) -> TwinParams:
        """The twin at a search vector (may raise ParameterError for an invalid twin).

        Parameters
        ----------
        x : ndarray, shape (n_knobs,)
            Search vector.

        Returns
        -------
        TwinParams
        """
        return apply(self.start, dict(zip(self.names, self.values(x), strict=True)))


__all__ = ["Knob", "Space", "apply", "exists", "get"]
