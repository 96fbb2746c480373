"""The unit of a log column at the edge and in SI, and its axis label in words.

A column in the log convention (:mod:`pneuhaptic.io.columns`: ``z_mm``, ``pressure_psi``
gauge, ``force_N``, ``flow_lpm`` standard, ``duty_in_pct``, ``time_s``) is held in SI by
:class:`~pneuhaptic.io.benchlog.BenchLog` (m, Pa gauge, N, m^3/s standard, fraction, s);
:class:`ColumnUnit` gives the factor, the SI name (``z_m``) and the label (``compression
[mm]``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..units import PA_PER_PSI
from .columns import canonical_name, unit_suffix

__all__ = ["ColumnUnit"]

# canonical suffix -> (unit at the edge, SI unit, factor edge -> SI, SI suffix)
_SI: dict[str, tuple[str, str, float, str]] = {
    "_s": ("s", "s", 1.0, "_s"),
    "_mm": ("mm", "m", 1e-3, "_m"),
    "_psi": ("psi", "Pa", PA_PER_PSI, "_Pa"),
    "_N": ("N", "N", 1.0, "_N"),
    "_lpm": ("L/min", "m^3/s", 1e-3 / 60.0, "_m3_s"),
    "_pct": ("%", "1", 1e-2, "_frac"),
}

#: Quantities in words for axis labels, by column base.
_WORDS: dict[str, str] = {
    "time": "time", "z": "compression", "z_des": "desired compression",
    "pressure": "bladder pressure (gauge)", "pressure_des": "desired pressure (gauge)",
    "supply": "supply pressure (gauge)", "force": "force", "force_des": "desired force",
    "flow": "flow (standard)", "duty_in": "inlet valve duty", "duty_out": "outlet valve duty",
}


@dataclass(frozen=True)
class ColumnUnit:
    """A column's unit at the edge and in SI.

    Attributes
    ----------
    column : str
        The column in the log convention (``"z_mm"``).
    unit : str
        Its unit at the edge (``"mm"``; ``""`` for a label such as ``source``).
    si_unit : str
        The SI unit it is held in (``"m"``; ``"1"`` for a fraction).
    to_si : float
        Factor from ``unit`` to ``si_unit`` [-].
    """

    column: str
    unit: str
    si_unit: str
    to_si: float

    @classmethod
    def of(cls, column: str) -> ColumnUnit:
        """The unit of a column in the log convention (read from its suffix).

        Parameters
        ----------
        column : str
            Canonical column name (``"pressure_psi"``); a name without an understood unit
            suffix is a label (unit ``""``, held as it is).

        Returns
        -------
        ColumnUnit
        """
        suffix = unit_suffix(column)
        if suffix in _SI and canonical_name(column)[0] == column:
            unit, si, factor, _ = _SI[suffix]
            return cls(column, unit, si, factor)
        return cls(column, "", "", 1.0)

    @property
    def base(self) -> str:
        """The column without its unit suffix (``"duty_in"``)."""
        return self.column[: -len(unit_suffix(self.column))] if self.unit else self.column

    @property
    def si_column(self) -> str:
        """The column's name in SI (``"z_m"``, ``"pressure_Pa"``, ``"flow_m3_s"``)."""
        return self.base + _SI[unit_suffix(self.column)][3] if self.unit else self.column

    @property
    def label(self) -> str:
        """An axis label in words with the unit (``"compression [mm]"``)."""
        words = _WORDS.get(self.base, self.base.replace("_", " "))
        return f"{words} [{self.unit}]" if self.unit else words
