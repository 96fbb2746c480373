"""The bench log: a procedure's frame in the log convention plus its metadata."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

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


#: ``sink(frame)``: receives each finished segment of a procedure (its final columns).
Sink = Callable[[pd.DataFrame], None]


class Segments:
    """Segment logs joined on one continuous clock as they finish, each passed to a sink.

    Parameters
    ----------
    sample_dt : float
        Sample period [s] between the end of one segment and the start of the next.
    sink : callable, optional
        Called with each segment (time shifted, ``segment`` numbered) as it is added.
    """

    def __init__(self, sample_dt: float, sink: Sink | None = None) -> None:
        self.sample_dt = sample_dt
        self.sink = sink
        self.parts: list[pd.DataFrame] = []
        self._t0 = 0.0

    def add(self, part: pd.DataFrame) -> None:
        """Append a segment that starts at ``time_s`` = 0.

        Parameters
        ----------
        part : pandas.DataFrame
            The segment's log.
        """
        part = part.copy()
        part["time_s"] = part["time_s"] + self._t0
        part["segment"] = len(self.parts)
        self._t0 = float(part["time_s"].iloc[-1]) + self.sample_dt
        self.parts.append(part)
        if self.sink is not None:
            self.sink(part)

    def frame(self) -> pd.DataFrame:
        """All segments as one frame."""
        return pd.concat(self.parts, ignore_index=True)


class BenchStream:
    """A procedure's log streamed to disk segment by segment (:class:`~pneuhaptic.io.writers.StreamingLog`).

    Use as the procedures' ``sink``; the stream opens with the first segment's columns.
    :meth:`finish` makes the final log (rename) with the procedure's metadata; leaving a
    ``with`` block by an exception marks the partial log interrupted.

    Parameters
    ----------
    path : str or Path
        The final log (``.csv`` or ``.parquet``).
    metadata : dict
        Sidecar content known at the start (updated by :meth:`finish`).
    """

    def __init__(self, path: str | Path, metadata: dict[str, Any]) -> None:
        self.path = Path(path)
        self.metadata = dict(metadata)
        self._log: Any = None

    def __call__(self, frame: pd.DataFrame) -> None:
        from ..io.writers import StreamingLog

        if self._log is None:
            self._log = StreamingLog(self.path, [str(c) for c in frame.columns], self.metadata)
        self._log.append_frame(frame)

    def finish(self, metadata: dict[str, Any]) -> Path:
        """Make the final log and its sidecar (status complete).

        Parameters
        ----------
        metadata : dict
            The procedure's metadata.

        Returns
        -------
        Path
        """
        if self._log is None:
            raise RuntimeError(f"{self.path}: the procedure recorded no samples")
        self._log.metadata.update(metadata)
        return self._log.finish()

    def __enter__(self) -> BenchStream:
        return self

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        if exc_type is not None and self._log is not None:
            self._log.close(complete=False)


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


__all__ = ["LOG_COLUMNS", "BenchLog", "BenchStream", "Segments", "Sink", "concat_segments",
           "log_frame"]
