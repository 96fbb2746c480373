"""Strict JSON for stdout and files.

:func:`to_json` replaces every non-finite float by ``null`` and records why in a sibling
key ``"<key>_note"`` (``"NaN"``, ``"Infinity"``, ``"-Infinity"``; in a list, the list's key
gets ``"<key>_note"`` naming the indices), then encodes with ``allow_nan=False``, so no
``NaN`` or ``Infinity`` ever reaches a strict parser.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def json_default(obj: Any) -> Any:
    """``json.dumps(default=...)`` for NumPy values (and anything else as text).

    Parameters
    ----------
    obj : object
        A value ``json`` cannot encode itself.

    Returns
    -------
    object
        A Python scalar for NumPy scalars, a list for arrays, else ``str(obj)``.
    """
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def _finite(obj: Any) -> Any:
    """``obj`` with NumPy values as Python ones and non-finite floats as None, each noted in
    a sibling ``"<key>_note"`` (module docstring)."""
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    elif isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        out: dict[Any, Any] = {}
        notes: dict[str, str] = {}
        for k, v in obj.items():
            raw = v.item() if isinstance(v, np.generic) else v
            if isinstance(raw, float) and not math.isfinite(raw):
                notes[f"{k}_note"] = _why(raw)
            elif isinstance(raw, list | tuple | np.ndarray):
                items = raw.ravel().tolist() if isinstance(raw, np.ndarray) else raw
                bad = [i for i, x in enumerate(items)
                       if isinstance(x, float | np.floating) and not math.isfinite(float(x))]
                if bad:
                    notes[f"{k}_note"] = (f"non-finite values (NaN or infinite) at indices "
                                          f"{bad[:20]}{' ...' if len(bad) > 20 else ''} "
                                          "written as null")
            out[k] = _finite(v)
        for k, why in notes.items():
            out.setdefault(k, why)
        return out
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def _why(x: float) -> str:
    return "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")


def to_json(obj: Any, *, indent: int | None = 2, sort_keys: bool = False) -> str:
    """Strict JSON text: non-finite floats as null with a ``"<key>_note"`` sibling, NumPy
    values as Python ones, anything else unknown as its text; never ``NaN`` or ``Infinity``.

    Parameters
    ----------
    obj : object
        JSON-serialisable apart from NumPy values and non-finite floats.
    indent : int, optional
        Indentation.
    sort_keys : bool
        Sort the keys.

    Returns
    -------
    str

    Examples
    --------
    >>> to_json({"bandwidth_hz": float("nan"), "n": 3}, indent=None)
    '{"bandwidth_hz": null, "n": 3, "bandwidth_hz_note": "NaN"}'
    """
    def default(o: Any) -> Any:
        return _finite(json_default(o))

    return json.dumps(_finite(obj), indent=indent, sort_keys=sort_keys, default=default,
                      allow_nan=False)
