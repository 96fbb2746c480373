"""Saved model JSON files: reading with clear errors."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError


def load_json(path: str | Path, required: Iterable[str]) -> dict[str, Any]:
    """Read a model JSON object and check it has the ``required`` keys.

    Parameters
    ----------
    path : str or Path
        Model JSON file.
    required : iterable of str
        Keys the object must have.

    Returns
    -------
    dict
        The JSON object.

    Raises
    ------
    PneuhapticError
        The file cannot be read, is not a JSON object or lacks a key; the message names
        the file.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except OSError as exc:
        raise PneuhapticError(f"{p}: cannot read model file ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise PneuhapticError(f"{p}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise PneuhapticError(f"{p}: expected a JSON object, found {type(data).__name__}")
    missing = [k for k in required if k not in data]
    if missing:
        raise PneuhapticError(f"{p}: missing key(s) {missing}; is this the right kind of model file?")
    return data
