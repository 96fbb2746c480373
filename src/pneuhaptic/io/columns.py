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
"""

from __future__ import annotations

import re

from ..errors import LogFormatError
from ..units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA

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
    """
    for suf in _SUFFIXES:
        if name.endswith(suf) and len(name) > len(suf):
            canon, scale, absolute = _UNITS[suf]
            return name[: -len(suf)] + canon, scale, absolute
    return name, 1.0, False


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
