"""What ``compare`` says about the log besides the fit: its provenance and its range.

:func:`provenance` says whether the compared log is one the model was fitted on (the
``fitted_logs`` that ``identify --save`` records with :func:`fitted_logs`: a consistency
check) or not (a validation); :func:`outside_fitted_range` counts the compared samples
beyond the model's fitted ``z_range_mm`` / ``p_range_psi`` (an extrapolation, which
``compare`` warns about and ``compare --strict`` refuses).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .base import LogInput, as_frame
from .compare import ModelKind, contact_mask

__all__ = ["RANGE_TOLERANCE", "ROLE_WORDS", "Role", "fitted_logs", "outside_fitted_range", "provenance"]

Role = Literal["fitted", "held-out", "unknown"]
"""The compared log against the model's fitting data: one of its fitted logs, another log, or
not known (the model file records no fitted logs)."""

ROLE_WORDS: dict[str, str] = {
    "fitted": "fitted log (consistency check)",
    "held-out": "held-out log (validation)",
    "unknown": "log of unknown provenance (no fitted logs recorded)",
}
"""How a figure title and the console name a :data:`Role`."""

RANGE_TOLERANCE = 0.02
"""Fraction of a fitted range's span a sample may lie beyond it before it counts as outside
(sensor noise at the range's ends) [-]."""

_RANGE_COLUMNS = {"z_range_mm": ("z_mm", "mm"), "p_range_psi": ("pressure_psi", "psi gauge")}


def _sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def fitted_logs(paths: Iterable[str | Path]) -> list[dict[str, str]]:
    """The record of the logs a model is fitted on (saved as the model file's ``fitted_logs``).

    Parameters
    ----------
    paths : iterable of str or Path
        The log files.

    Returns
    -------
    list of dict
        ``{"file": name, "path": absolute path, "sha256": content digest}`` per log.
    """
    return [{"file": Path(p).name, "path": str(Path(p).resolve()), "sha256": _sha256(p)} for p in paths]


def provenance(raw: dict[str, Any], log: str | Path | None) -> Role:
    """Whether ``log`` is one of the logs the model was fitted on.

    Parameters
    ----------
    raw : dict
        The model's JSON object; its ``fitted_logs`` (:func:`fitted_logs`) decide.
    log : str, Path or None
        The compared log file (None: built in memory).

    Returns
    -------
    {"fitted", "held-out", "unknown"}
        ``"fitted"`` when the file's content (or its path) is that of a fitted log,
        ``"held-out"`` when the model names its fitted logs and this is none of them,
        ``"unknown"`` when the model names none or the log is not a file.
    """
    record = raw.get("fitted_logs")
    if not isinstance(record, list) or not record or log is None or not Path(log).is_file():
        return "unknown"
    digest, where = _sha256(log), str(Path(log).resolve())
    hit = any(isinstance(r, dict) and (r.get("sha256") == digest or r.get("path") == where)
              for r in record)
    return "fitted" if hit else "held-out"


def outside_fitted_range(raw: dict[str, Any], frame: LogInput, kind: ModelKind) -> list[str]:
    """The compared samples beyond the model's fitted ranges, one phrase per range.

    Parameters
    ----------
    raw : dict
        The model's JSON object (``z_range_mm``, ``p_range_psi`` where it records them).
    frame : DataFrame, BenchLog or path
        The compared log.
    kind : {"force", "flow", "sweep"}
        The model (a force model is judged on the samples it is compared on, z > 0).

    Returns
    -------
    list of str
        Such as ``"412 of 5000 samples have z_mm outside the fitted 0..20 mm (up to 31.2)"``;
        empty when every sample is within :data:`RANGE_TOLERANCE` of the ranges.
    """
    frame, _ = as_frame(frame)
    rows = contact_mask(frame) if kind == "force" else np.ones(len(frame), dtype=bool)
    out = []
    for key, (col, unit) in _RANGE_COLUMNS.items():
        rng = raw.get(key)
        if col not in frame.columns or not (isinstance(rng, list) and len(rng) == 2):
            continue
        lo, hi = float(rng[0]), float(rng[1])
        tol = RANGE_TOLERANCE * max(hi - lo, 1e-9)
        v = frame[col].to_numpy(float)[rows]
        v = v[np.isfinite(v)]
        bad = (v < lo - tol) | (v > hi + tol)
        if bad.any():
            worst = float(v[bad][np.argmax(np.abs(v[bad] - (lo + hi) / 2))])
            out.append(f"{int(bad.sum())} of {v.size} compared samples have {col} outside the fitted "
                       f"{lo:.4g}..{hi:.4g} {unit} (reaching {worst:.4g})")
    return out
