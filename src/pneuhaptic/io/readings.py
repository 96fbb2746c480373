"""What a log's columns can read: the sensor ranges (defaults and the user's) and the unit
mistakes that explain a reading beyond them.

:data:`SENSOR_RANGE` holds the default readings a bench sensor can give (a user's sensor
sets its own with ``sensor_ranges`` / ``--sensor-range``, :func:`parse_sensor_ranges`);
:func:`check_ranges` refuses a column beyond its range naming the unit mistake that would
explain it (:func:`unit_mistake`); :func:`check_gauge_at_rest` refuses a bladder pressure
whose reading at rest (:func:`rest_mask`) contradicts its gauge or absolute name. Messages
name the column as it is in the file (:class:`~pneuhaptic.io.columns.ColumnOrigin`) and
give readings in its own unit.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import get_args

import numpy as np
import pandas as pd

from ..errors import LogFormatError
from ..units import PA_PER_PSI
from .columns import (
    DEFAULT_ATMOSPHERE_PSIA,
    ColumnOrigin,
    Experiment,
    canonical_name,
    column_origin,
    suffix_form,
    unit_suffix,
    unit_words,
)

__all__ = ["MISTAKE_MIN_FRACTION", "SENSOR_RANGE", "SUPPLY_MARGIN_PSI", "check_ranges", "parse_sensor_ranges",
           "sensor_ranges_canonical", "unit_mistake"]

SUPPLY_MARGIN_PSI = 1.0
"""How far a regulated test's pressure may read above the supply (sensor error) [psi]."""


SENSOR_RANGE: dict[str, tuple[float, float, str]] = {
    "z_mm": (-10.0, 100.0, "mm"),
    "force_N": (-200.0, 5000.0, "N"),
    "pressure_psi": (-15.0, 60.0, "psi gauge"),
    "supply_psi": (-15.0, 150.0, "psi gauge"),
    "flow_lpm": (-1.0, 200.0, "L/min"),
    "duty_in_pct": (-0.5, 100.5, "%"),
    "duty_out_pct": (-0.5, 100.5, "%"),
}
"""Default readings a bench sensor can give, per canonical column: (lowest, highest, unit).
Beyond them the column is in another unit (the readers refuse it, naming the likely
mistake) or the sensor's range is wider: then pass it (``sensor_ranges`` of
:func:`~pneuhaptic.io.readers.read_log`, ``--sensor-range NAME=LO:HI``)."""

# unit suffix as written -> (factor the values are too large by, the unit they then are in,
# the suffix that reads them); the smallest factor that brings a reading within range wins
_MISTAKES: dict[str, tuple[tuple[float, str, str], ...]] = {
    "_psi": ((PA_PER_PSI / 1e3, "kPa", "_kPa"), (PA_PER_PSI / 1e2, "mbar", ""), (PA_PER_PSI, "Pa", "_Pa")),
    "_psig": ((PA_PER_PSI / 1e3, "kPa", "_kPag"), (PA_PER_PSI, "Pa", "_Pag")),
    "_psia": ((PA_PER_PSI / 1e3, "kPa", "_kPa_abs"), (PA_PER_PSI, "Pa", "_Pa_abs")),
    "_bar": ((100.0, "kPa", "_kPa"), (1e3, "mbar", ""), (1e5, "Pa", "_Pa")),
    "_barg": ((100.0, "kPa", "_kPag"), (1e3, "mbar", ""), (1e5, "Pa", "_Pag")),
    "_kPag": ((1e3, "Pa", "_Pag"),),
    "_bar_abs": ((100.0, "kPa", "_kPa_abs"), (1e5, "Pa", "_Pa_abs")),
    "_kPa": ((1e3, "Pa", "_Pa"),),
    "_kPa_abs": ((1e3, "Pa", "_Pa_abs"),),
    "_mm": ((1e3, "um", ""),),
    "_m": ((1e3, "mm", "_mm"),),
    "_N": ((1e3, "mN", ""), (101.97, "grams-force", "")),
    "_kN": ((1e3, "N", "_N"),),
    "_lpm": ((1e3, "standard cm^3/min (sccm)", ""),),
    "_slpm": ((1e3, "standard cm^3/min (sccm)", ""),),
    "_frac": ((100.0, "%", "_pct"),),
}

MISTAKE_MIN_FRACTION = 0.05
"""Smallest fraction of the range limit a reading corrected for a unit mistake must reach
for the mistake to be named [-]."""


def unit_mistake(column: str, value: float, limit: float, *, suffix: str | None = None) -> str:
    """The unit mistake that would explain ``value`` beyond ``limit`` in a column.

    Parameters
    ----------
    column : str
        The column as named (``pressure_psi``, ``pressure_bar``).
    value : float
        The reading beyond the limit, in the column's unit.
    limit : float
        The largest possible magnitude, in the column's unit.
    suffix : str, optional
        The column's unit suffix (default: read from ``column``).

    Returns
    -------
    str
        A phrase such as ``"it looks like kPa read as psi (/6.895 brings it within range;
        name the column pressure_kPa)"``, or a generic one. A mistake is named only when
        the corrected reading lands within the range and uses at least
        :data:`MISTAKE_MIN_FRACTION` of it (5 bar is not "kPa read as bar": 0.05 bar would
        sit at 1 % of the range, and a wider sensor is likelier). A percent column reading
        up to 255 is named as an 8-bit PWM command (``_u8``).
    """
    suf = unit_suffix(column) if suffix is None else suffix
    base = suffix_form(column)[: -len(suf)] if suf else column.rsplit("_", 1)[0]
    unit = (unit_words(suf) or column.rsplit("_", 1)[-1]).replace(" gauge", "").replace(" abs", "")
    if suf == "_pct" and 100.0 < abs(value) <= 255.5:
        return (f"it looks like an 8-bit PWM command (0-255) read as %; name the column {base}_u8 "
                "(scaled to percent)")
    for factor, wrong, fix_suffix in _MISTAKES.get(suf, ()):
        if MISTAKE_MIN_FRACTION * limit <= abs(value) / factor <= limit:
            fix = f"; name the column {base}{fix_suffix}" if fix_suffix else ""
            return f"it looks like {wrong} read as {unit} (/{factor:.4g} brings it within range{fix})"
    return f"check the column's unit (expected {unit})"


def parse_sensor_ranges(items: str | Iterable[str] | None) -> dict[str, tuple[float, float]]:
    """Parse ``NAME=LO:HI`` items (the ``--sensor-range`` flag, repeated or comma-separated).

    Parameters
    ----------
    items : str, iterable of str, or None
        ``pressure_bar=0:10`` and the like; ``LO`` and ``HI`` are in the unit of
        ``NAME``'s suffix (``pressure_bar=0:10`` is 0-10 bar gauge).

    Returns
    -------
    dict of str to (float, float)
        Column name -> (lowest, highest) reading, in that column's unit.

    Raises
    ------
    LogFormatError
        An item is not ``NAME=LO:HI`` with numbers ``LO < HI`` (the message quotes it).

    Examples
    --------
    >>> parse_sensor_ranges(["pressure_bar=0:10", "force_N=-50:500"])
    {'pressure_bar': (0.0, 10.0), 'force_N': (-50.0, 500.0)}
    """
    if items is None:
        return {}
    texts = [items] if isinstance(items, str) else list(items)
    out: dict[str, tuple[float, float]] = {}
    for text in texts:
        for item in text.split(","):
            if not item.strip():
                continue
            m = re.fullmatch(r"\s*([^=]+?)\s*=\s*([^:=]+?)\s*:\s*([^:=]+?)\s*", item)
            try:
                lo, hi = (float(m.group(2)), float(m.group(3))) if m else (np.nan, np.nan)
            except ValueError:
                lo = hi = np.nan
            if not m or not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise LogFormatError(f"--sensor-range: cannot use {item.strip()!r}; expected NAME=LO:HI "
                                     "with numbers LO < HI in NAME's unit (pressure_bar=0:10)")
            out[m.group(1)] = (lo, hi)
    return out


def sensor_ranges_canonical(ranges: Mapping[str, tuple[float, float]] | None, *,
                            atmosphere_psia: float = DEFAULT_ATMOSPHERE_PSIA
                            ) -> dict[str, tuple[float, float]]:
    """Sensor ranges named in any unit, in the canonical column and unit.

    Parameters
    ----------
    ranges : mapping of str to (float, float), optional
        Column name with its unit (``pressure_bar``, ``Force (kN)``, ``duty_in_u8``) ->
        (lowest, highest) reading in that unit.
    atmosphere_psia : float
        Local atmosphere [psia], for a range given for an absolute column.

    Returns
    -------
    dict of str to (float, float)
        Canonical column of :data:`SENSOR_RANGE` -> (lowest, highest) in its canonical unit.

    Raises
    ------
    LogFormatError
        A name whose column has no sensor range, or ``lo >= hi``.
    """
    out: dict[str, tuple[float, float]] = {}
    for name, (lo, hi) in (ranges or {}).items():
        canon, scale, absolute = canonical_name(name)
        if canon not in SENSOR_RANGE:
            raise LogFormatError(
                f"--sensor-range {name}={lo:g}:{hi:g}: {name!r} is not a range-checked column; expected "
                f"one of {', '.join(SENSOR_RANGE)} (in any unit they are read in, e.g. pressure_bar)")
        if not lo < hi:
            raise LogFormatError(f"--sensor-range {name}={lo:g}:{hi:g}: expected LO < HI")
        shift = atmosphere_psia if absolute else 0.0
        out[canon] = (lo * scale - shift, hi * scale - shift)
    return out


def check_ranges(frame: pd.DataFrame, path: str | Path, *, experiment: Experiment | None = None,
                 supply_psi: float | None = None, sources: Mapping[str, str] | None = None,
                 ranges: Mapping[str, tuple[float, float]] | None = None,
                 origins: Mapping[str, ColumnOrigin] | None = None,
                 atmosphere_psia: float = DEFAULT_ATMOSPHERE_PSIA) -> None:
    """Refuse channels whose readings are impossible, naming the likely unit mistake.

    Every canonical column of :data:`SENSOR_RANGE` must lie within
    its sensor's range (``ranges`` where given, else the default); for a regulated
    experiment (force, flow, sweep) the bladder pressure must also stay within
    ``SUPPLY_MARGIN_PSI`` of the supply (the ``supply_psi`` column, else the argument). A
    sealed compression (``"volume"``) may exceed the supply. Messages name the column as
    in the file and give the reading and the range in the file's unit.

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
    sources : mapping of str to str, optional
        Canonical name -> the column it was renamed from (quoted in the message), for
        callers without ``origins``.
    ranges : mapping of str to (float, float), optional
        Canonical column -> (lowest, highest) in its canonical unit, replacing the default
        (:func:`sensor_ranges_canonical`).
    origins : mapping of str to ColumnOrigin, optional
        Canonical column -> its name and unit in the file.
    atmosphere_psia : float
        Local atmosphere [psia], to quote absolute columns in their own unit.

    Raises
    ------
    LogFormatError
        One line naming the file, the column, the reading and the likely mistake.
    """
    if experiment is not None and experiment not in get_args(Experiment):
        raise LogFormatError(f"experiment={experiment!r}: expected one of {list(get_args(Experiment))}")
    origins = dict(origins or {})
    for col, src in (sources or {}).items():
        origins.setdefault(col, column_origin(src, col)[1])
    ranges = ranges or {}

    def origin(col: str) -> ColumnOrigin:
        return origins.get(col) or ColumnOrigin(col, col, unit_suffix(col), 1.0, False)

    for col, (lo0, hi0, unit0) in SENSOR_RANGE.items():
        if col not in frame.columns:
            continue
        lo, hi = ranges.get(col, (lo0, hi0))
        v = frame[col].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if not (v.size and (v.max() > hi or v.min() < lo)):
            continue
        bad = float(v.max() if v.max() > hi else v.min())
        o = origin(col)
        unit = o.unit or unit0
        own = (o.scale, o.absolute) != (1.0, False)
        bad_f, lo_f, hi_f = ((o.to_file_unit(x, atmosphere_psia) for x in (bad, lo, hi)) if own
                             else (bad, lo, hi))
        was = "set" if col in ranges else "default"
        also = f" ({bad:.4g} {unit0})" if own else ""
        span = f"{lo_f:.4g}..{hi_f:.4g} {unit}"
        if own or col in ranges:
            span += f" ({was}: {lo:.4g}..{hi:.4g} {unit0})"
        mistake = unit_mistake(o.named, bad_f, max(abs(hi_f), abs(lo_f)), suffix=o.suffix)
        raise LogFormatError(
            f"{path}: column {o.label} reads {bad_f:.4g} {unit}{also}, beyond the sensor's range "
            f"{span}; {mistake}; or, if the sensor reads that far, set its range with --sensor-range "
            f"{suffix_form(o.named)}=LO:HI")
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
        o = origin("pressure_psi")
        own = (o.scale, o.absolute) != (1.0, False)
        if own:
            reading = f"{o.to_file_unit(top, atmosphere_psia):.4g} {o.unit} ({top:.4g} psi)"
            limit = o.to_file_unit(supply + SUPPLY_MARGIN_PSI, atmosphere_psia)
            hint = unit_mistake(o.named, o.to_file_unit(top, atmosphere_psia), limit, suffix=o.suffix)
        else:
            reading = f"{top:.4g} psi"
            hint = unit_mistake(o.named, top, supply + SUPPLY_MARGIN_PSI, suffix=o.suffix or "_psi")
        raise LogFormatError(
            f"{path}: column {o.label} reaches {reading} in a regulated {experiment} test "
            f"whose supply is {supply:g} psi; {hint}")
