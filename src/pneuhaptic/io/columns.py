"""The log column convention: unit suffixes, their canonical units and the ``--columns`` map.

Column names carry their unit as a suffix. Readers convert every understood suffix to the
canonical unit of the paper, so the identification code sees one convention:

==============  ===========================================================
canonical       also understood
==============  ===========================================================
``*_s``         ``*_ms``
``*_mm``        ``*_m``
``*_psi``       gauge: ``*_kPa``, ``*_Pa``, ``*_bar``;
                absolute (converted with the local atmosphere): ``*_psia``,
                ``*_kPa_abs``, ``*_Pa_abs``
``*_N``         ``*_kN``
``*_lpm``       ``*_slpm`` (standard litres per minute)
``*_pct``       ``*_frac`` (0-1)
==============  ===========================================================

Suffixes are matched case-insensitively (``Pressure_KPA`` is ``pressure_kPa``), and a
base name that differs from a canonical one only in case takes the canonical spelling
(``Pressure_kPa`` -> ``pressure_psi``). :data:`SENSOR_RANGE` holds the readings a bench
sensor can give; :func:`unit_mistake` names the unit mistake that would explain a reading
beyond a limit.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Literal, get_args

import numpy as np
import pandas as pd

from ..errors import LogFormatError
from ..units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA

__all__ = ["DEFAULT_ATMOSPHERE_PSIA", "SENSOR_RANGE", "UNIT_HINT", "Experiment", "canonical_name",
           "check_ranges", "parse_column_map", "unit_mistake"]

Experiment = Literal["force", "flow", "sweep", "volume"]
"""The bench experiment a log comes from (for the range checks): regulated force, flow and
sweep tests stay at or below the supply; a sealed compression (volume) may exceed it."""

SUPPLY_MARGIN_PSI = 1.0
"""How far a regulated test's pressure may read above the supply (sensor error) [psi]."""


DEFAULT_ATMOSPHERE_PSIA: float = STANDARD_ATMOSPHERE_PSIA
"""Atmosphere assumed for absolute pressure columns unless told otherwise [psia]."""

# suffix -> (canonical suffix, scale, absolute?)
_UNITS: dict[str, tuple[str, float, bool]] = {
    "_kPa_abs": ("_psi", 1e3 / PA_PER_PSI, True),
    "_Pa_abs": ("_psi", 1.0 / PA_PER_PSI, True),
    "_psia": ("_psi", 1.0, True),
    "_kPa": ("_psi", 1e3 / PA_PER_PSI, False),
    "_bar": ("_psi", 1e5 / PA_PER_PSI, False),
    "_psi": ("_psi", 1.0, False),
    "_Pa": ("_psi", 1.0 / PA_PER_PSI, False),
    "_slpm": ("_lpm", 1.0, False),
    "_lpm": ("_lpm", 1.0, False),
    "_pct": ("_pct", 1.0, False),
    "_frac": ("_pct", 100.0, False),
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

SENSOR_RANGE: dict[str, tuple[float, float, str]] = {
    "z_mm": (-10.0, 100.0, "mm"),
    "force_N": (-200.0, 5000.0, "N"),
    "pressure_psi": (-15.0, 60.0, "psi gauge"),
    "supply_psi": (-15.0, 150.0, "psi gauge"),
    "flow_lpm": (-1.0, 200.0, "L/min"),
    "duty_in_pct": (-0.5, 100.5, "%"),
    "duty_out_pct": (-0.5, 100.5, "%"),
}
"""Readings a bench sensor can give, per canonical column: (lowest, highest, unit). Beyond
them the column is in another unit (the readers refuse it, naming the likely mistake)."""

# canonical column -> (factor the values are too large by, the unit they then are in, suffix)
_MISTAKES: dict[str, tuple[tuple[float, str, str], ...]] = {
    "pressure_psi": ((1e3 / 145.0377 * 1.0, "kPa", "_kPa"), (1e5 / 1450.377, "mbar", ""),
                     (6894.757, "Pa", "_Pa")),
    "supply_psi": ((1e3 / 145.0377, "kPa", "_kPa"), (6894.757, "Pa", "_Pa")),
    "z_mm": ((1e3, "um", ""),),
    "force_N": ((1e3, "mN", ""), (101.97, "grams-force", "")),
    "flow_lpm": ((1e3, "standard cm^3/min (sccm)", ""),),
    "duty_in_pct": ((10.0, "per mille", ""), (100.0, "basis points", "")),
    "duty_out_pct": ((10.0, "per mille", ""), (100.0, "basis points", "")),
}


def canonical_name(name: str) -> tuple[str, float, bool]:
    """Canonical column name, scale factor and absolute flag for a column name.

    Parameters
    ----------
    name : str
        Column name as found in a log, ending in its unit (``z_m``, ``pressure_kPa``).

    Returns
    -------
    canonical : str
        The name in the canonical unit (``z_mm``, ``pressure_psi``); unchanged when the
        suffix is not understood.
    scale : float
        Factor from the found unit to the canonical one.
    absolute : bool
        True for absolute pressures (the caller subtracts the atmosphere) [-].

    Examples
    --------
    >>> canonical_name("z_m")
    ('z_mm', 1000.0, False)
    >>> canonical_name("Pressure_KPA")[0]
    'pressure_psi'
    """
    low = name.lower()
    for suf_low, suf in _SUFFIX_LOWER.items():
        if low.endswith(suf_low) and len(name) > len(suf):
            canon, scale, absolute = _UNITS[suf]
            base = name[: -len(suf)]
            return _BASES.get(base.lower(), base) + canon, scale, absolute
    return name, 1.0, False


def unit_mistake(column: str, value: float, limit: float) -> str:
    """The unit mistake that would explain ``value`` beyond ``limit`` in a canonical column.

    Parameters
    ----------
    column : str
        Canonical column (``pressure_psi``).
    value : float
        The reading beyond the limit, in the canonical unit.
    limit : float
        The largest possible magnitude, in the canonical unit.

    Returns
    -------
    str
        A phrase such as ``"kPa read as psi (name the column ..._kPa)"``, or a generic one.
    """
    unit = column.rsplit("_", 1)[-1]
    for factor, wrong, suffix in _MISTAKES.get(column, ()):
        if abs(value) / factor <= limit:
            fix = f"; name the column {column.rsplit('_', 1)[0]}{suffix}" if suffix else ""
            return f"it looks like {wrong} read as {unit} (/{factor:.4g} brings it within range{fix})"
    return f"check the column's unit (expected {unit})"


def parse_column_map(text: str | None) -> dict[str, str]:
    """Parse ``old=new,old2=new2`` (the ``--columns`` flag).

    Parameters
    ----------
    text : str or None
        The flag's value; empty or None gives no renames.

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


def check_ranges(frame: pd.DataFrame, path: str | Path, *, experiment: Experiment | None = None,
                 supply_psi: float | None = None, sources: dict[str, str] | None = None) -> None:
    """Refuse channels whose readings are impossible, naming the likely unit mistake.

    Every canonical column of :data:`~pneuhaptic.io.columns.SENSOR_RANGE` must lie within
    its sensor's range; for a regulated experiment (force, flow, sweep) the bladder
    pressure must also stay within ``SUPPLY_MARGIN_PSI`` of the supply (the ``supply_psi``
    column, else the argument). A sealed compression (``"volume"``) may exceed the supply.

    Parameters
    ----------
    frame : DataFrame
        Log in canonical columns and units.
    path : str or Path
        The file, for the message.
    experiment : {"force", "flow", "sweep", "volume"}, optional
        The experiment (None: the sensor ranges only).
    supply_psi : float, optional
        Supply gauge pressure [psi] if the log has no ``supply_psi`` column.
    sources : dict of str to str, optional
        Canonical name -> the column it was renamed from (quoted in the message).

    Raises
    ------
    LogFormatError
        One line naming the file, the column, the reading and the likely mistake.
    """
    if experiment is not None and experiment not in get_args(Experiment):
        raise LogFormatError(f"experiment={experiment!r}: expected one of {list(get_args(Experiment))}")
    sources = sources or {}

    def name(col: str) -> str:
        return f"{col} (from {sources[col]!r})" if col in sources else col

    for col, (lo, hi, unit) in SENSOR_RANGE.items():
        if col not in frame.columns:
            continue
        v = frame[col].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if v.size and (v.max() > hi or v.min() < lo):
            bad = float(v.max() if v.max() > hi else v.min())
            raise LogFormatError(f"{path}: column {name(col)} reads {bad:.4g} {unit}, beyond the sensor's "
                                 f"range {lo:g}..{hi:g} {unit}; {unit_mistake(col, bad, hi)}")
    if experiment in (None, "volume") or "pressure_psi" not in frame.columns:
        return
    if "supply_psi" in frame.columns and np.isfinite(frame["supply_psi"]).any():
        supply = float(np.nanmax(frame["supply_psi"].to_numpy(dtype=float)))
    elif supply_psi is not None:
        supply = float(supply_psi)
    else:
        return
    p = frame["pressure_psi"].to_numpy(dtype=float)
    top = float(np.nanmax(p)) if np.isfinite(p).any() else -np.inf
    if top > supply + SUPPLY_MARGIN_PSI:
        hint = unit_mistake("pressure_psi", top, supply + SUPPLY_MARGIN_PSI)
        raise LogFormatError(
            f"{path}: column {name('pressure_psi')} reaches {top:.4g} psi in a regulated {experiment} test "
            f"whose supply is {supply:g} psi; {hint}")
