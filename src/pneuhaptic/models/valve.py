"""The identified dead time of one valve: a frozen value that the valve step estimator
(:mod:`pneuhaptic.ident.valve_delay`) produces and the pressure controller's tuning
(:func:`pneuhaptic.control.pressure.tune_crossover`) consumes."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..io.atomic import write_json_atomic
from ..io.models import load_json


@dataclass(frozen=True)
class ValveDelay:
    """Dead time of a valve from duty steps.

    Attributes
    ----------
    valve : str
        ``"in"`` or ``"out"``.
    dead_time_s : float
        From the commanded step to the onset of the pressure change (back-extrapolated) [s];
        the median over the steps.
    crossing_s : float
        From the step to the first crossing of the noise band [s] (median); later than
        the onset by the time the change takes to exceed the band.
    dead_time_std_s : float
        Standard deviation of the dead time over the steps [s] (NaN for one step).
    band_psi : float
        Half-width of the noise band [psi] (median over the steps).
    n_steps : int
        Steps used.
    opening_time_s : float
        Opening time of the onset model (lift ramp) [s] (median; NaN if unknown).
    """

    valve: str
    dead_time_s: float
    crossing_s: float
    dead_time_std_s: float = math.nan
    band_psi: float = math.nan
    n_steps: int = 1
    opening_time_s: float = math.nan

    def __post_init__(self) -> None:
        if self.valve not in ("in", "out"):
            raise ParameterError(f"ValveDelay.valve={self.valve!r}: expected in or out")
        for name in ("dead_time_s", "crossing_s"):
            v = getattr(self, name)
            number = isinstance(v, (int, float)) and not isinstance(v, bool)
            if not (number and math.isfinite(v) and 0 <= v < 1):
                raise ParameterError(f"ValveDelay.{name}={v!r}: expected a dead time in [0, 1) s")

    def __repr__(self) -> str:
        return (f"ValveDelay({self.valve}let: dead time {self.dead_time_s * 1e3:.2f} ms, "
                f"band crossing {self.crossing_s * 1e3:.2f} ms, opening "
                f"{self.opening_time_s * 1e3:.2f} ms, {self.n_steps} steps)")

    def to_json_dict(self) -> dict[str, Any]:
        """The saved object (times in ms; unknown values are null)."""
        def opt(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {"valve": self.valve, "dead_time_ms": self.dead_time_s * 1e3,
                "crossing_ms": self.crossing_s * 1e3,
                "dead_time_std_ms": opt(self.dead_time_std_s * 1e3),
                "band_psi": opt(self.band_psi), "n_steps": self.n_steps,
                "opening_time_ms": opt(self.opening_time_s * 1e3)}

    def save(self, path: str | Path) -> None:
        """Write the fit as JSON.

        Parameters
        ----------
        path : str or Path
            File to write.
        """
        write_json_atomic(path, self.to_json_dict())

    @classmethod
    def load(cls, path: str | Path) -> ValveDelay:
        """Read a fit written by :meth:`save`; errors name the file and the key.

        Parameters
        ----------
        path : str or Path
            Model JSON file.

        Returns
        -------
        ValveDelay
        """
        d = load_json(path, ("valve", "dead_time_ms", "crossing_ms"))

        def num(key: str) -> float:
            v = d.get(key)
            if v is None:
                return math.nan
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{path}: {key!r}={v!r}: expected a number")
            return float(v)

        try:
            return cls(str(d["valve"]), num("dead_time_ms") * 1e-3, num("crossing_ms") * 1e-3,
                       num("dead_time_std_ms") * 1e-3, num("band_psi"),
                       int(num("n_steps")) if d.get("n_steps") is not None else 1,
                       num("opening_time_ms") * 1e-3)
        except ParameterError as exc:
            raise ParameterError(str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}") from None


__all__ = ["ValveDelay"]
