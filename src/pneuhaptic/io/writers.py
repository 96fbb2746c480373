"""Writing logs: atomic files with a JSON metadata sidecar, and streaming (crash-safe) CSV."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import LogFormatError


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


def _write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, default=json_default))
    os.replace(tmp, path)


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
        Written as the sidecar ``<path>.json`` (also atomically).

    Returns
    -------
    Path
        The written log.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        frame.to_csv(tmp, index=False, float_format="%.9g")
    elif suffix == ".parquet":
        frame.to_parquet(tmp, index=False)
    else:
        raise LogFormatError(f"{path}: unknown log format {suffix!r}; use .csv or .parquet")
    os.replace(tmp, path)
    if metadata is not None:
        _write_json_atomic(path.with_name(path.name + ".json"), metadata)
    return path


class StreamingLog:
    """A CSV log that grows on disk while it is recorded (readable after a crash).

    Samples go to ``<path>.partial.csv``: a header row, then rows appended and flushed to
    disk (``fsync``) with every :meth:`append`. The metadata sidecar
    ``<path>.partial.csv.json`` is written at the start with ``"status": "recording"`` and
    updated by :meth:`close`. :func:`~pneuhaptic.io.readers.read_log` reads such a file and
    warns that it was truncated.

    Parameters
    ----------
    path : str or Path
        The final log's path (the caller writes it when the run ends).
    channels : sequence of str, length n_channels
        Column names of the header row.
    metadata : dict
        Sidecar content; ``status`` and ``final_log`` are added.

    Attributes
    ----------
    final : Path
        The final log's path.
    path : Path
        The partial CSV being written.
    metadata : dict
        The sidecar content.
    """

    def __init__(self, path: str | Path, channels: Sequence[str], metadata: dict[str, Any]) -> None:
        self.final = Path(path)
        self.path = self.final.with_name(self.final.name + ".partial.csv")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.metadata = dict(metadata, status="recording", final_log=self.final.name)
        self._write_sidecar()
        self._fh = open(self.path, "w", newline="")  # noqa: SIM115 (kept open while recording)
        self._fh.write(",".join(channels) + "\n")
        self._flush()

    def _write_sidecar(self) -> None:
        _write_json_atomic(self.path.with_name(self.path.name + ".json"), self.metadata)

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
        np.savetxt(self._fh, rows, delimiter=",", fmt="%.9g")
        self._flush()

    def close(self, *, complete: bool) -> None:
        """Close the file and record the outcome in the sidecar.

        Parameters
        ----------
        complete : bool
            True when the recording ended normally; False marks it ``interrupted``.
        """
        if not self._fh.closed:
            self._flush()
            self._fh.close()
        self.metadata["status"] = "complete" if complete else "interrupted"
        self._write_sidecar()

    def remove_partial(self) -> None:
        """Delete the partial file and its sidecar once the final log is written."""
        for p in (self.path, self.path.with_name(self.path.name + ".json")):
            p.unlink(missing_ok=True)
