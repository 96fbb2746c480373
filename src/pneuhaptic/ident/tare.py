"""Sensor tare (offset) from a rest segment: what a sensor reads when the true value is 0.

At rest the force is 0 without contact (z <= 0) and the flow is 0 with both valves shut;
the median reading there is the sensor's offset, its standard deviation the noise. The
force estimator reports the load cell's tare in its JSON (``"tare"``) and can subtract it
(``subtract_tare=True``); :func:`rest_segment` finds the leading rest of any log.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["MIN_REST_SAMPLES", "Tare", "estimate_tare", "rest_segment"]

MIN_REST_SAMPLES = 20
"""Fewest rest samples an offset is estimated from."""


@dataclass(frozen=True)
class Tare:
    """The offset of one sensor, estimated at rest.

    Attributes
    ----------
    channel : str
        Canonical column (``force_N``, ``flow_lpm``).
    offset : float
        Median reading at rest, in the channel's unit (NaN with too few samples).
    noise : float
        Standard deviation of the reading at rest, in the channel's unit.
    n_samples : int
        Rest samples used.
    """

    channel: str
    offset: float
    noise: float
    n_samples: int

    def to_json_dict(self) -> dict[str, Any]:
        """``{"offset", "noise", "n_samples"}`` (the channel is the key it is stored under;
        None for an offset that could not be estimated)."""
        d = asdict(self)
        d.pop("channel")
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()}


def estimate_tare(values: Any, rest: Any, *, channel: str) -> Tare:
    """Offset and noise of a sensor from its readings at rest.

    Parameters
    ----------
    values : array_like, shape (n,)
        Readings, in the channel's unit.
    rest : array_like of bool, shape (n,)
        True where the true value is 0.
    channel : str
        Canonical column, for the record.

    Returns
    -------
    Tare
        NaN offset and noise when fewer than :data:`MIN_REST_SAMPLES` rest samples exist.
    """
    v = np.asarray(values, float)
    r = np.asarray(rest, bool) & np.isfinite(v)
    n = int(r.sum())
    if n < MIN_REST_SAMPLES:
        return Tare(channel, float("nan"), float("nan"), n)
    return Tare(channel, float(np.median(v[r])), float(np.std(v[r])), n)


def rest_segment(frame: pd.DataFrame, *, z_tol_mm: float = 0.1) -> np.ndarray:
    """The leading rest of a log: samples before the first contact or valve opening.

    Parameters
    ----------
    frame : DataFrame, shape (n, ...)
        Log in canonical columns (``z_mm``, ``duty_in_pct``, ``duty_out_pct`` when present).
    z_tol_mm : float
        Compression still counted as no contact [mm].

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    still = np.ones(len(frame), dtype=bool)
    if "z_mm" in frame.columns:
        still &= frame["z_mm"].to_numpy(float) <= z_tol_mm
    for col in ("duty_in_pct", "duty_out_pct"):
        if col in frame.columns:
            still &= frame[col].to_numpy(float) <= 0
    first_move = int(np.argmin(still)) if not still.all() else len(frame)
    out = np.zeros(len(frame), dtype=bool)
    out[:first_move] = True
    return out
