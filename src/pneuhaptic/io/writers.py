"""Writing logs: a log with its JSON metadata sidecar, and streaming (crash-safe) logs.

Files are written through :mod:`pneuhaptic.io.atomic` (atomic writes) and JSON through
:mod:`pneuhaptic.io.strict_json` (no ``NaN`` or ``Infinity``).

Crash safety, for every log the package writes:

* a log is written under a temporary name (or ``<log>.partial.csv`` while recorded) and
  renamed to its final name when complete: the final name never holds a partial file;
* the sidecar ``<log>.json`` says ``"status": "complete"`` only after the final file exists
  (an older sidecar of the same name is removed before the rename);
* a run that starts a log first removes what a killed run left for it (``.partial.csv``
  and sidecar) and hidden temporary files in the folder whose writer is gone (a warning
  names them); every sidecar carries ``"provenance"`` (:func:`pneuhaptic.provenance.collect`).
"""

from __future__ import annotations

import copy
import json
import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import LogFormatError, PneuhapticWarning
from .atomic import atomic_write, fsync_dir, write_error, write_json_atomic

FORMATS = (".csv", ".parquet")
_TEMP = re.compile(r"^\..+\.tmp(\d+)(\.[a-z]+)?$")
_PROVENANCE: dict[str, Any] = {}


def provenance() -> dict[str, Any]:
    """:func:`pneuhaptic.provenance.collect`, with the git lookup done once per process.

    Returns
    -------
    dict
        Version, commit, date (now), command line, Python and NumPy versions.
    """
    import datetime as dt

    from ..provenance import collect

    if not _PROVENANCE:
        _PROVENANCE.update(collect())
    return dict(_PROVENANCE, date_utc=dt.datetime.now(dt.UTC).isoformat(timespec="seconds"))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(path: str | Path) -> list[Path]:
    """Remove what a killed run left for the log ``path``, and dead temporary files beside it.

    Parameters
    ----------
    path : str or Path
        A log about to be written.

    Returns
    -------
    list of Path
        The files removed (a warning names them).
    """
    final = Path(path)
    removed = []
    partial = final.with_name(final.name + ".partial.csv")
    side = partial.with_name(partial.name + ".json")
    try:
        pid = int(json.loads(side.read_text()).get("writer_pid", 0)) if side.exists() else 0
    except (ValueError, TypeError, AttributeError, OSError):
        pid = 0
    if not pid or not _alive(pid):
        for p in (partial, side):
            if p.exists():
                p.unlink(missing_ok=True)
                removed.append(p)
    if final.parent.is_dir():
        for p in final.parent.iterdir():
            m = _TEMP.match(p.name)
            if m and not _alive(int(m.group(1))):
                p.unlink(missing_ok=True)
                removed.append(p)
    if removed:
        warnings.warn(f"removed {len(removed)} file(s) left by an interrupted run: "
                      f"{', '.join(p.name for p in removed)}", PneuhapticWarning, stacklevel=3)
    return removed


def _check_format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise LogFormatError(f"{path}: unknown log format {suffix!r}; use .csv or .parquet")
    return suffix


def _finish(tmp: Path, final: Path, metadata: dict[str, Any] | None) -> None:
    """Rename a complete log into place, then write its sidecar (status complete)."""
    side = final.with_name(final.name + ".json")
    side.unlink(missing_ok=True)  # never an old sidecar beside the new file
    os.replace(tmp, final)
    fsync_dir(final.parent)
    if metadata is not None:
        meta = dict(metadata, status="complete")
        meta.setdefault("provenance", provenance())
        write_json_atomic(side, meta)


def write_log(frame: pd.DataFrame, path: str | Path, *,
              metadata: dict[str, Any] | None = None) -> Path:
    """Write a log atomically (temporary name, then rename) with a JSON metadata sidecar.

    Parameters
    ----------
    frame : DataFrame, shape (n_samples, n_columns)
        Samples in the column convention of :mod:`pneuhaptic.io.columns`.
    path : str or Path
        Destination; the format follows the suffix, ``.csv`` or ``.parquet``.
    metadata : dict, optional
        Written as the sidecar ``<path>.json`` after the log, with ``"status": "complete"``
        and ``"provenance"``.

    Returns
    -------
    Path
        The written log.
    """
    path = Path(path)
    suffix = _check_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(path)
    side = path.with_name(path.name + ".json")

    def write(tmp: Path) -> None:
        if suffix == ".csv":
            frame.to_csv(tmp, index=False, float_format="%.9g")
        else:
            frame.to_parquet(tmp, index=False)
        side.unlink(missing_ok=True)  # never an old sidecar beside the new file

    atomic_write(path, write)
    if metadata is not None:
        meta = dict(metadata, status="complete")
        meta.setdefault("provenance", provenance())
        write_json_atomic(side, meta)
    return path


PARQUET_ROW_GROUP_ROWS = 131072
"""Rows buffered per Parquet row group of a :class:`StreamingLog` (19 float64 channels:
20 MB at most; one simulated hour at 1 kHz is 28 groups)."""


class StreamingLog:
    """A log that grows on disk while it is recorded (readable after a crash).

    Samples go to ``<path>.partial.csv``: a header row, then rows appended and flushed to
    disk (``fsync``) with every :meth:`append`. Its sidecar ``<path>.partial.csv.json`` is
    written at the start with ``"status": "recording"`` and the writer's process id.
    :meth:`finish` makes the final log from the stream, never from memory: a CSV log is the
    partial file renamed; a Parquet log is written row group by row group alongside (a
    hidden temporary file, :data:`PARQUET_ROW_GROUP_ROWS` rows per group, so the memory
    stays bounded however long the log) and renamed. Then the sidecar ``<path>.json`` is written with
    ``"status": "complete"`` and the partial files are removed.
    :func:`~pneuhaptic.io.readers.read_log` reads a partial file and warns that it was
    truncated. Starting a log removes what a killed run left for it (:func:`remove_stale`).

    Parameters
    ----------
    path : str or Path
        The final log's path (``.csv`` or ``.parquet``).
    channels : sequence of str, length n_channels
        Column names of the header row.
    metadata : dict
        Sidecar content; ``status``, ``final_log``, ``writer_pid`` and ``provenance`` are
        added.

    Attributes
    ----------
    final : Path
        The final log's path.
    path : Path
        The partial CSV being written.
    metadata : dict
        The sidecar content (update it before :meth:`finish`).
    n_rows : int
        Rows written so far.
    """

    def __init__(self, path: str | Path, channels: Sequence[str], metadata: dict[str, Any]) -> None:
        self.final = Path(path)
        self._suffix = _check_format(self.final)
        self.path = self.final.with_name(self.final.name + ".partial.csv")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(self.final)
        self.channels = tuple(channels)
        self.n_rows = 0
        self.metadata = dict(copy.deepcopy(metadata), status="recording",
                             final_log=self.final.name, writer_pid=os.getpid())
        self.metadata.setdefault("provenance", provenance())
        self._write_sidecar()
        try:
            self._fh = open(self.path, "w", newline="")  # noqa: SIM115 (kept open while recording)
            self._fh.write(",".join(self.channels) + "\n")
            self._flush()
        except OSError as exc:
            raise write_error(self.path, exc) from None
        self._tmp = self.final.with_name(f".{self.final.name}.tmp{os.getpid()}")
        self._pq: Any = None
        self._buf: list[np.ndarray] = []  # rows not yet in a Parquet row group
        self._buf_rows = 0

    def _write_sidecar(self) -> None:
        write_json_atomic(self.path.with_name(self.path.name + ".json"), self.metadata)

    def _flush(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def append(self, rows: np.ndarray) -> None:
        """Append rows and flush them to disk.

        Parameters
        ----------
        rows : ndarray, shape (n_samples, n_channels)
            Samples in the header's channel order.
        """
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != len(self.channels):
            raise ValueError(f"rows of shape {rows.shape}; expected (n, {len(self.channels)})")
        try:
            # what np.savetxt(fmt="%.9g", delimiter=",") writes, formatted as one block
            line = ",".join(["%.9g"] * rows.shape[1]) + "\n"
            self._fh.write((line * rows.shape[0]) % tuple(rows.ravel().tolist()))
            self._flush()
            if self._suffix == ".parquet":
                self._buf.append(rows.copy())
                self._buf_rows += rows.shape[0]
                if self._buf_rows >= PARQUET_ROW_GROUP_ROWS:
                    self._write_row_group()
        except OSError as exc:  # the partial log keeps the rows flushed before
            raise write_error(self.path, exc) from None
        self.n_rows += rows.shape[0]

    def _write_row_group(self) -> None:
        """Write the buffered rows as one Parquet row group (a writer keeps every row
        group's metadata in memory until it closes: few large groups keep it flat)."""
        if not self._buf:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = np.concatenate(self._buf)
        self._buf, self._buf_rows = [], 0
        table = pa.table({c: rows[:, i] for i, c in enumerate(self.channels)})
        if self._pq is None:
            self._pq = pq.ParquetWriter(self._tmp, table.schema)
        self._pq.write_table(table, row_group_size=max(1, rows.shape[0]))

    def append_frame(self, frame: pd.DataFrame) -> None:
        """Append a frame's rows (its columns in the header's order).

        Parameters
        ----------
        frame : DataFrame, shape (n_samples, n_channels)
            Samples with (at least) the header's columns.
        """
        self.append(frame[list(self.channels)].to_numpy(dtype=float))

    def finish(self) -> Path:
        """Make the final log from the stream and write its sidecar (status complete).

        Returns
        -------
        Path
            The final log.
        """
        try:
            return self._finish_files()
        except OSError as exc:
            self._tmp.unlink(missing_ok=True)
            raise write_error(self.final, exc) from None

    def _finish_files(self) -> Path:
        self._close_files()
        meta = {k: v for k, v in self.metadata.items() if k not in ("final_log", "writer_pid")}
        meta["n_samples"] = self.n_rows
        if self._suffix == ".csv":
            _finish(self.path, self.final, meta)
        else:
            if not self._tmp.exists():  # no rows: an empty table with the header's columns
                pd.DataFrame(columns=list(self.channels), dtype=float).to_parquet(self._tmp)
            _finish(self._tmp, self.final, meta)
            self.path.unlink(missing_ok=True)
        self.path.with_name(self.path.name + ".json").unlink(missing_ok=True)
        return self.final

    def _close_files(self) -> None:
        if not self._fh.closed:
            self._flush()
            self._fh.close()
        if self._buf:
            self._write_row_group()
        if self._pq is not None:
            self._pq.close()
            self._pq = None

    def close(self, *, complete: bool) -> None:
        """Close the files and record the outcome in the partial sidecar.

        Parameters
        ----------
        complete : bool
            True when the recording ended normally; False marks it ``interrupted`` (the
            partial CSV stays, readable and flagged truncated).
        """
        self._close_files()
        if not complete:
            self._tmp.unlink(missing_ok=True)
        self.metadata["status"] = "complete" if complete else "interrupted"
        self._write_sidecar()

    def remove_partial(self) -> None:
        """Delete the partial file and its sidecar."""
        self.path.unlink(missing_ok=True)
        self.path.with_name(self.path.name + ".json").unlink(missing_ok=True)
