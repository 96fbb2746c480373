"""Bench logs: a facade over :mod:`~pneuhaptic.io.columns` (the column/unit convention),
:mod:`~pneuhaptic.io.readers` (reading, cleaning, resampling) and
:mod:`~pneuhaptic.io.writers` (logs and streaming logs), :mod:`~pneuhaptic.io.atomic` (atomic
writes) and :mod:`~pneuhaptic.io.strict_json` (strict JSON).

It re-exports their public names so that ``from pneuhaptic.io.logs import read_log`` and
the like keep working; new code may import from the modules themselves. Nothing is
defined here.
"""

from __future__ import annotations

from .columns import DEFAULT_ATMOSPHERE_PSIA, UNIT_HINT, canonical_name, parse_column_map
from .readers import read_log, read_metadata
from .strict_json import json_default
from .writers import StreamingLog, write_log

__all__ = [
    "DEFAULT_ATMOSPHERE_PSIA",
    "UNIT_HINT",
    "StreamingLog",
    "canonical_name",
    "json_default",
    "parse_column_map",
    "read_log",
    "read_metadata",
    "write_log",
]
