"""The log column convention: unit suffixes, their canonical units and the ``--columns`` map.

Column names carry their unit as a suffix. Readers convert every understood suffix to the
canonical unit of the paper, so the identification code sees one convention:

==============  ===========================================================
canonical       also understood
==============  ===========================================================
``*_s``         ``*_ms``
``*_mm``        ``*_m``
``*_psi``       gauge: ``*_kPa``, ``*_Pa``, ``*_bar``; explicitly gauge (not judged
                at rest): ``*_psig``, ``*_kPag``, ``*_barg``, ``*_Pag``;
                absolute (converted with the local atmosphere): ``*_psia``,
                ``*_kPa_abs``, ``*_Pa_abs``, ``*_bar_abs``
``*_N``         ``*_kN``
``*_lpm``       ``*_slpm`` (standard litres per minute)
``*_pct``       ``*_frac`` (0-1), ``*_u8`` (an 8-bit PWM command, 0-255)
==============  ===========================================================

Suffixes are matched case-insensitively (``Pressure_KPA`` is ``pressure_kPa``), and a
base name that differs from a canonical one only in case takes the canonical spelling
(``Pressure_kPa`` -> ``pressure_psi``). A unit in brackets is read as the suffix
(``Pressure (bar)`` is ``pressure_bar``, ``Force [N]`` is ``force_N``, ``Duty in (%)`` is
``duty_in_pct``); the base's spaces become underscores. :class:`ColumnOrigin` records a
column's name and unit in the file, for messages. The checks of what a column reads
(sensor ranges, unit mistakes, gauge or absolute at rest) are in
:mod:`pneuhaptic.io.readings`; ``check_ranges``, ``unit_mistake`` and ``SENSOR_RANGE``
are still importable from here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Literal

from ..errors import LogFormatError
from ..units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA

__all__ = ["DEFAULT_ATMOSPHERE_PSIA", "EXPLICIT_GAUGE_SUFFIXES", "UNIT_HINT", "ColumnOrigin",
           "Experiment", "canonical_name", "column_origin", "parse_column_map", "suffix_form",
           "unit_suffix", "unit_words"]

Experiment = Literal["force", "flow", "sweep", "volume"]
"""The bench experiment a log comes from (for the range checks): regulated force, flow and
sweep tests stay at or below the supply; a sealed compression (volume) may exceed it."""

DEFAULT_ATMOSPHERE_PSIA: float = STANDARD_ATMOSPHERE_PSIA
"""Atmosphere assumed for absolute pressure columns unless told otherwise [psia]."""

_BAR_PSI = 1e5 / PA_PER_PSI
_KPA_PSI = 1e3 / PA_PER_PSI

# suffix -> (canonical suffix, scale, absolute?)
_UNITS: dict[str, tuple[str, float, bool]] = {
    "_kPa_abs": ("_psi", _KPA_PSI, True),
    "_Pa_abs": ("_psi", 1.0 / PA_PER_PSI, True),
    "_bar_abs": ("_psi", _BAR_PSI, True),
    "_psia": ("_psi", 1.0, True),
    "_psig": ("_psi", 1.0, False),
    "_kPag": ("_psi", _KPA_PSI, False),
    "_barg": ("_psi", _BAR_PSI, False),
    "_Pag": ("_psi", 1.0 / PA_PER_PSI, False),
    "_kPa": ("_psi", _KPA_PSI, False),
    "_bar": ("_psi", _BAR_PSI, False),
    "_psi": ("_psi", 1.0, False),
    "_Pa": ("_psi", 1.0 / PA_PER_PSI, False),
    "_slpm": ("_lpm", 1.0, False),
    "_lpm": ("_lpm", 1.0, False),
    "_pct": ("_pct", 1.0, False),
    "_frac": ("_pct", 100.0, False),
    "_u8": ("_pct", 100.0 / 255.0, False),
    "_kN": ("_N", 1e3, False),
    "_N": ("_N", 1.0, False),
    "_mm": ("_mm", 1.0, False),
    "_ms": ("_s", 1e-3, False),
    "_m": ("_mm", 1e3, False),
    "_s": ("_s", 1.0, False),
}
_SUFFIXES = sorted(_UNITS, key=len, reverse=True)
_SUFFIX_LOWER: dict[str, str] = {}
for _suf in _SUFFIXES:  # case-insensitive lookup; longer suffixes first
    _SUFFIX_LOWER.setdefault(_suf.lower(), _suf)

EXPLICIT_GAUGE_SUFFIXES = frozenset({"_psig", "_kPag", "_barg", "_Pag"})
"""Suffixes that declare a gauge sensor: the check at rest
(:func:`pneuhaptic.io.readings.check_gauge_at_rest`) does not judge them."""

#: How each understood suffix is written in a message.
_UNIT_WORDS: dict[str, str] = {
    "_kPa_abs": "kPa abs", "_Pa_abs": "Pa abs", "_bar_abs": "bar abs", "_psia": "psia",
    "_psig": "psi gauge", "_kPag": "kPa gauge", "_barg": "bar gauge", "_Pag": "Pa gauge", "_kPa": "kPa gauge",
    "_bar": "bar gauge", "_psi": "psi gauge", "_Pa": "Pa gauge", "_slpm": "standard L/min",
    "_lpm": "L/min", "_pct": "%", "_frac": "(fraction, 0-1)", "_u8": "(8-bit count, 0-255)",
    "_kN": "kN", "_N": "N", "_mm": "mm", "_ms": "ms", "_m": "m", "_s": "s",
}

#: Units written in brackets (``Pressure (bar)``) that are spelt otherwise as a suffix.
_BRACKET_UNITS: dict[str, str] = {"%": "pct", "l/min": "lpm", "sl/min": "slpm", "nl/min": "slpm",
                                  "kpa abs": "kPa_abs", "pa abs": "Pa_abs", "bar abs": "bar_abs"}
_BRACKET = re.compile(r"^(?P<base>.*?\S)\s*[\(\[]\s*(?P<unit>[^()\[\]]+?)\s*[\)\]]\s*$")

UNIT_HINT: dict[str, str] = {
    "time_s": "time [s]",
    "z_mm": "compression [mm] (or z_m)",
    "pressure_psi": "bladder gauge pressure [psi] (or _kPa, _Pa; _psia for absolute)",
    "force_N": "bladder force [N]",
    "flow_lpm": "flow meter reading [standard L/min]",
    "duty_in_pct": "inlet valve duty [%]",
    "duty_out_pct": "outlet valve duty [%]",
    "supply_psi": "supply gauge pressure [psi]",
    "pressure_des_psi": "desired gauge pressure [psi]",
    "force_des_N": "desired force [N]",
}
"""What to record for each canonical column (quoted in missing-column errors)."""

_BASES: dict[str, str] = {c.rsplit("_", 1)[0].lower(): c.rsplit("_", 1)[0] for c in UNIT_HINT}

@dataclass(frozen=True)
class ColumnOrigin:
    """Where a canonical column came from: its name in the file and its unit there.

    Attributes
    ----------
    found : str
        The name as it is in the file (stripped of surrounding spaces).
    named : str
        The name after ``--columns`` (equal to ``found`` when not renamed); its unit
        suffix was read.
    suffix : str
        The unit suffix understood (``"_kPa"``); empty when none was.
    scale : float
        Factor from the file's unit to the canonical one [-].
    absolute : bool
        An absolute pressure (the atmosphere was subtracted).
    """

    found: str
    named: str
    suffix: str
    scale: float
    absolute: bool

    @property
    def label(self) -> str:
        """The column as a message names it: ``'pressure_bar'``, or ``pressure_psi (from 'P')``
        when ``--columns`` renamed it."""
        return f"{self.named} (from {self.found!r})" if self.named != self.found else repr(self.found)

    @property
    def unit(self) -> str:
        """The file's unit in words (``"kPa gauge"``, ``"%"``); empty when not understood."""
        return _UNIT_WORDS.get(self.suffix, "")

    def to_file_unit(self, value: float, atmosphere_psia: float) -> float:
        """A value in the canonical unit, in the file's unit.

        Parameters
        ----------
        value : float
            In the canonical unit (psi gauge for pressures).
        atmosphere_psia : float
            Local atmosphere [psia] (for absolute columns).

        Returns
        -------
        float
        """
        return (value + (atmosphere_psia if self.absolute else 0.0)) / self.scale


def suffix_form(name: str) -> str:
    """A column name with a bracketed unit written as a suffix (``Pressure (bar)`` ->
    ``Pressure_bar``); other names unchanged.

    Parameters
    ----------
    name : str
        Column name as found in a log.

    Returns
    -------
    str

    Examples
    --------
    >>> suffix_form("Force [N]"), suffix_form("Duty in (%)"), suffix_form("z_mm")
    ('Force_N', 'Duty_in_pct', 'z_mm')
    """
    m = _BRACKET.match(name.strip())
    if not m:
        return name
    unit = m.group("unit").strip()
    unit = _BRACKET_UNITS.get(unit.lower(), unit)
    base = re.sub(r"[\s\-]+", "_", m.group("base").strip())
    unit = re.sub(r"\s+", "_", unit)
    return f"{base}_{unit}"


def _parse(name: str) -> tuple[str, float, bool, str]:
    """(canonical name, scale, absolute, the suffix understood or "")."""
    text = suffix_form(name)
    low = text.lower()
    for suf_low, suf in _SUFFIX_LOWER.items():
        if low.endswith(suf_low) and len(text) > len(suf):
            canon, scale, absolute = _UNITS[suf]
            base = text[: -len(suf)]
            return _BASES.get(base.lower(), base) + canon, scale, absolute, suf
    return name, 1.0, False, ""


def canonical_name(name: str) -> tuple[str, float, bool]:
    """Canonical column name, scale factor and absolute flag for a column name.

    Parameters
    ----------
    name : str
        Column name as found in a log, ending in its unit (``z_m``, ``pressure_kPa``) or
        with the unit in brackets (``Pressure (bar)``, ``Force [N]``).

    Returns
    -------
    canonical : str
        The name in the canonical unit (``z_mm``, ``pressure_psi``); unchanged when the
        unit is not understood.
    scale : float
        Factor from the found unit to the canonical one.
    absolute : bool
        True for absolute pressures (the caller subtracts the atmosphere) [-].

    Examples
    --------
    >>> canonical_name("z_m")
    ('z_mm', 1000.0, False)
    >>> canonical_name("Pressure_KPA")[0], canonical_name("Time (s)")[0]
    ('pressure_psi', 'time_s')
    """
    canon, scale, absolute, _ = _parse(name)
    return canon, scale, absolute


def unit_suffix(name: str) -> str:
    """The unit suffix understood in a column name (``"_kPa"`` for ``Pressure (kPa)``), or "".

    Parameters
    ----------
    name : str
        Column name.

    Returns
    -------
    str
    """
    return _parse(name)[3]


def unit_words(suffix: str) -> str:
    """A unit suffix in words for messages (``"_kPa"`` -> ``"kPa gauge"``), or "".

    Parameters
    ----------
    suffix : str
        A suffix of the table above.

    Returns
    -------
    str
    """
    return _UNIT_WORDS.get(suffix, "")


def column_origin(found: str, named: str) -> tuple[str, ColumnOrigin]:
    """The canonical name of a column and where it came from.

    Parameters
    ----------
    found : str
        The name in the file.
    named : str
        The name after ``--columns`` (``found`` when not renamed).

    Returns
    -------
    canonical : str
    origin : ColumnOrigin
    """
    canon, scale, absolute, suffix = _parse(named)
    return canon, ColumnOrigin(found, named, suffix, scale, absolute)


def parse_column_map(text: str | None) -> dict[str, str]:
    """Parse ``old=new,old2=new2`` (the ``--columns`` flag).

    Parameters
    ----------
    text : str or None
        The flag's value; empty or None gives no renames. For a file without a header
        row the old names are the columns' positions, from 1 (``1=time_s,2=force_N``).

    Returns
    -------
    dict of str to str
        Old name -> new name.

    Raises
    ------
    LogFormatError
        An item is not of the form ``old=new`` (the message quotes it).
    """
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        m = re.fullmatch(r"\s*([^=]+?)\s*=\s*([^=]+?)\s*", item)
        if not m:
            raise LogFormatError(f"--columns: cannot parse {item!r}; expected old=new")
        out[m.group(1)] = m.group(2)
    return out


_MOVED = frozenset({"SENSOR_RANGE", "SUPPLY_MARGIN_PSI", "check_ranges", "unit_mistake"})


def __getattr__(name: str) -> Any:
    """The range checks moved to :mod:`pneuhaptic.io.readings`, still importable from here."""
    if name in _MOVED:
        from . import readings

        return getattr(readings, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
