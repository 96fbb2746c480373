"""The sweep's results: a Parquet dataset that grows as designs finish.

``DIR/designs/`` holds ``part-*.parquet`` files, one per batch of finished designs, each
written to a temporary name and renamed into place (a reader never sees half a file, a
kill loses at most the designs still running). A design is identified by its
``design_id`` (:func:`~pneuhaptic.studies.spec.design_id`): a rerun skips the ids already
stored, so an interrupted sweep resumes where it stopped. :meth:`DesignStore.compact`
merges the parts into one file at the end; a kill during the merge leaves duplicates,
which :meth:`DesignStore.table` drops.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ParameterError
from ..io.atomic import atomic_write
from .levers import LEVERS

#: Result columns after the lever values: name -> dtype.
RESULT_COLUMNS: dict[str, str] = {
    "design_id": "str", "n_changes": "int64", "status": "str", "error": "str",
    "flow_degenerate": "str", "v0_ml": "float64", "heat_tau_s": "float64",
    "dead_in_ms": "float64", "dead_out_ms": "float64", "bandwidth_hz": "float64",
    "bandwidth_source": "str", "bandwidth_eq8_hz": "float64", "bandwidth_measured_hz": "float64",
    "fit_note": "str", "zeta": "float64",
    "wn_rad_s": "float64", "crossover_rad_s": "float64", "sweep_max_hz": "float64",
    "track_mean_N": "float64", "track_std_N": "float64", "track_n": "int64",
    "air_ml_per_compression": "float64", "switching_hz": "float64",
    "peak_pressure_psi": "float64", "safe_frac": "float64", "eval_s": "float64",
    "cpu_s": "float64",
}
COLUMNS = ["design_id", *LEVERS, *[c for c in RESULT_COLUMNS if c != "design_id"]]
"""Every column of the table, in order (levers in their units: psi gauge, Lohm, Hz, mL)."""


def rows_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """Rows as a frame with every column of :data:`COLUMNS` in its dtype.

    Missing metrics (a failed design) are NaN, counts 0 and texts empty.

    Parameters
    ----------
    rows : sequence of dict
        Result rows.

    Returns
    -------
    pandas.DataFrame
    """
    frame = pd.DataFrame(list(rows), columns=COLUMNS)
    for col in COLUMNS:
        kind = RESULT_COLUMNS.get(col, "float64")
        if kind == "str":
            frame[col] = frame[col].astype(object).where(frame[col].notna(), "").astype(str)
        elif kind == "int64":
            frame[col] = frame[col].fillna(0).astype(np.int64)
        else:
            frame[col] = frame[col].astype(np.float64)
    return frame


class DesignStore:
    """The Parquet dataset of a sweep's finished designs.

    Parameters
    ----------
    path : str or pathlib.Path
        The dataset folder (created).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"{self.path}: cannot create the results folder ({exc.strerror})") from None

    def parts(self) -> list[Path]:
        """The part files, oldest first."""
        return sorted(self.path.glob("part-*.parquet"))

    def append(self, rows: Sequence[dict[str, Any]]) -> Path | None:
        """Write finished designs as a new part (atomically).

        Parameters
        ----------
        rows : sequence of dict
            Result rows.

        Returns
        -------
        pathlib.Path or None
            The part written (None for no rows).
        """
        if not rows:
            return None
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        frame = rows_frame(rows)
        return atomic_write(self.path / name, lambda tmp: frame.to_parquet(tmp, index=False))

    def table(self) -> pd.DataFrame:
        """Every stored design, one row per ``design_id`` (the first stored kept).

        Returns
        -------
        pandas.DataFrame
            Columns :data:`COLUMNS`.
        """
        frames = [pd.read_parquet(p) for p in self.parts()]
        if not frames:
            return rows_frame([])
        frame = pd.concat(frames, ignore_index=True)
        return frame.drop_duplicates("design_id", keep="first").reset_index(drop=True)

    def done_ids(self) -> set[str]:
        """Ids of the stored designs."""
        return set(self.table()["design_id"])

    def compact(self) -> Path | None:
        """Merge every part into one (written before the old parts are removed).

        Returns
        -------
        pathlib.Path or None
            The merged part (None when the store is empty).
        """
        old = self.parts()
        if len(old) <= 1:
            return old[0] if old else None
        merged = self.append([{str(k): v for k, v in r.items()} for r in self.table().to_dict("records")])
        for p in old:
            p.unlink(missing_ok=True)
        return merged


def select(table: pd.DataFrame, ids: Iterable[str]) -> pd.DataFrame:
    """The rows of ``ids`` in that order (those stored).

    Parameters
    ----------
    table : pandas.DataFrame
        A store's table.
    ids : iterable of str
        Design ids.

    Returns
    -------
    pandas.DataFrame
    """
    order = {d: i for i, d in enumerate(ids)}
    sub = table[table["design_id"].isin(order)].copy()
    sub["_order"] = sub["design_id"].map(order)
    return sub.sort_values("_order").drop(columns="_order").reset_index(drop=True)


__all__ = ["COLUMNS", "DesignStore", "RESULT_COLUMNS", "rows_frame", "select"]
