"""The bench log: a procedure's frame in the log convention plus its metadata."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import pandas as pd

if TYPE_CHECKING:
    from ..sim.result import SimulationResult

LOG_COLUMNS = ("time_s", "z_mm", "force_N", "pressure_psi", "flow_lpm", "duty_in_pct",
               "duty_out_pct", "q_des_lpm", "force_des_N", "z_true_mm", "force_true_N",
               "pressure_true_psi", "flow_in_lpm", "flow_out_lpm")


@dataclass
class BenchLog:
    """A procedure's log and its metadata.

    Attributes
    ----------
    frame : pandas.DataFrame
        Samples in the log convention (:data:`LOG_COLUMNS` and procedure extras such as
        ``regulator_psi``, ``segment``).
    metadata : dict
        Procedure, its settings and the twin parameters (written to the JSON sidecar).
    """

    frame: pd.DataFrame
    metadata: dict


def concat_segments(parts: list[pd.DataFrame], sample_dt: float) -> pd.DataFrame:
    """Join segment logs on one continuous clock, numbering them in a ``segment`` column.

    Parameters
    ----------
    parts : list of pandas.DataFrame
        Segment logs, each starting at ``time_s`` = 0.
    sample_dt : float
        Sample period [s] between the end of one segment and the start of the next.

    Returns
    -------
    pandas.DataFrame
    """
    out, t0 = [], 0.0
    for seg, part in enumerate(parts):
        part = part.copy()
        part["time_s"] = part["time_s"] + t0
        part["segment"] = seg
        t0 = float(part["time_s"].iloc[-1]) + sample_dt
        out.append(part)
    return pd.concat(out, ignore_index=True)


def log_frame(result: SimulationResult) -> pd.DataFrame:
    """A simulation's samples restricted to the bench log columns.

    Parameters
    ----------
    result : pneuhaptic.sim.result.SimulationResult
        The run.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`LOG_COLUMNS`.
    """
    return result.to_frame()[list(LOG_COLUMNS)]


__all__ = ["LOG_COLUMNS", "BenchLog", "concat_segments", "log_frame"]
