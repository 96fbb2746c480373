"""Gauge or absolute pressure, judged at rest.

A gauge sensor reads about 0 when the bladder is at rest and an absolute one about an
atmosphere; a column whose name says the other is refused, naming the name to use. Only
the reading at rest is judged (:func:`rest_mask` states the rule), never the log's range:
14.7 psig is a normal working reading at a 20-30 psig supply.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import LogFormatError
from .columns import DEFAULT_ATMOSPHERE_PSIA, EXPLICIT_GAUGE_SUFFIXES, ColumnOrigin, suffix_form

__all__ = ["ABSOLUTE_AT_REST_MIN_PSIA", "ATMOSPHERE_AT_REST_PSIA", "REST_SAMPLES", "check_gauge_at_rest",
           "rest_mask"]

REST_SAMPLES = 20
"""Samples at the start of a log that count as rest when it has no command column."""

ATMOSPHERE_AT_REST_PSIA: tuple[float, float] = (10.0, 16.0)
"""Readings at rest that are one atmosphere [psi]: sea level in any weather up to about
3,000 m altitude. A gauge column reading this at rest is an absolute sensor."""

ABSOLUTE_AT_REST_MIN_PSIA = 5.0
"""An absolute column reading below this at rest [psia] is a gauge sensor (no bench reads
a third of an atmosphere at rest)."""

_PRESSURISING = ("duty_in_pct", "pressure_des_psi", "force_des_N")
"""Command columns whose non-zero value pressurises the bladder."""


def rest_mask(frame: pd.DataFrame) -> np.ndarray:
    """The samples of a log at which the bladder is at rest (unpressurised).

    The rule: when the log has a command that pressurises the bladder (``duty_in_pct``,
    ``pressure_des_psi`` or ``force_des_N``), rest is the leading samples before the first
    non-zero value of any of them or of ``duty_out_pct`` (all valves shut, nothing asked
    for). A log whose only command is ``duty_out_pct`` has no known rest (the outlet flow
    test holds its pressure with an unlogged regulator): no sample is. A log with no
    command column at all (a force or sealed compression test) is at rest for its first
    :data:`REST_SAMPLES` samples.

    Parameters
    ----------
    frame : DataFrame, shape (n, ...)
        Log in canonical columns.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    n = len(frame)
    out = np.zeros(n, dtype=bool)
    commands = [c for c in _PRESSURISING if c in frame.columns]
    if not commands:
        if "duty_out_pct" not in frame.columns:
            out[:REST_SAMPLES] = True
        return out
    if "duty_out_pct" in frame.columns:
        commands.append("duty_out_pct")
    values = frame[commands].to_numpy(dtype=float)
    active = np.any(np.abs(np.nan_to_num(values)) > 0, axis=1)
    first = int(np.argmax(active)) if active.any() else n
    out[:first] = True
    return out


def check_gauge_at_rest(frame: pd.DataFrame, path: str | Path, *,
                        origins: Mapping[str, ColumnOrigin] | None = None,
                        atmosphere_psia: float = DEFAULT_ATMOSPHERE_PSIA) -> None:
    """Refuse a bladder pressure whose reading at rest contradicts its gauge or absolute name.

    At rest (:func:`rest_mask`, at least 5 samples) a gauge sensor reads about 0 and an
    absolute one about an atmosphere. A ``pressure_*`` column named gauge (``_psi``,
    ``_kPa``, ``_Pa``, ``_bar``) whose median at rest is one atmosphere
    (:data:`ATMOSPHERE_AT_REST_PSIA`) and below which the log never reads by more than
    3 psi (no bench without a vacuum pump goes below an atmosphere absolute) is refused;
    so is a column named absolute whose median reading at rest is below
    :data:`ABSOLUTE_AT_REST_MIN_PSIA`. The range of the log is never judged (14.7 psig is a
    normal reading at a 20-30 psig supply); an explicitly gauge name (``_psig``,
    ``_kPag``, ``_barg``, ``_Pag``) is not judged.

    Parameters
    ----------
    frame : DataFrame
        Log in canonical columns and units (absolute columns already made gauge).
    path : str or Path
        The file, for the message.
    origins : mapping of str to ColumnOrigin, optional
        Canonical column -> its name and unit in the file.
    atmosphere_psia : float
        Local atmosphere subtracted from absolute columns [psia].

    Raises
    ------
    LogFormatError
        One line naming the file, the column, its reading at rest and the name to use.
    """
    if "pressure_psi" not in frame.columns:
        return
    o = (origins or {}).get("pressure_psi") or ColumnOrigin("pressure_psi", "pressure_psi", "_psi", 1.0,
                                                            False)
    if o.suffix in EXPLICIT_GAUGE_SUFFIXES:
        return
    p = frame["pressure_psi"].to_numpy(dtype=float)
    rest = rest_mask(frame) & np.isfinite(p)
    if rest.sum() < 5:
        return
    at_rest = float(np.median(p[rest]))
    rest_file = o.to_file_unit(at_rest, atmosphere_psia)
    commands = [c for c in (*_PRESSURISING, "duty_out_pct") if c in frame.columns]
    where = (f"at rest (median of the {int(rest.sum())} samples before the first command in "
             f"{', '.join(commands)})" if commands else
             f"at rest (median of the first {int(rest.sum())} samples; the log has no duty column)")
    base = suffix_form(o.named)[: -len(o.suffix)] if o.suffix else "pressure"
    lo, hi = ATMOSPHERE_AT_REST_PSIA
    if not o.absolute:
        lowest = float(np.nanmin(p))
        if lo <= at_rest <= hi and lowest >= at_rest - 3.0:
            fix = {"_kPa": "_kPa_abs", "_Pa": "_Pa_abs", "_bar": "_bar_abs"}.get(o.suffix, "_psia")
            raise LogFormatError(
                f"{path}: column {o.label} reads {rest_file:.4g} {o.unit} {where}, one atmosphere: a gauge "
                f"sensor reads about 0 there, so this one is absolute; name the column {base}{fix} "
                f"(or {base}{o.suffix}g if it is gauge and the log starts pressurised)")
    else:
        absolute_psia = at_rest + atmosphere_psia
        if absolute_psia < ABSOLUTE_AT_REST_MIN_PSIA:
            fix = {"_kPa_abs": "_kPa", "_Pa_abs": "_Pa", "_bar_abs": "_bar"}.get(o.suffix, "_psi")
            raise LogFormatError(
                f"{path}: column {o.label} reads {rest_file:.4g} {o.unit} {where}: an absolute sensor "
                f"reads about one atmosphere ({atmosphere_psia:.4g} psia) there, so this one is gauge; "
                f"name the column {base}{fix}")
