"""Reading logs: CSV, Parquet and MATLAB files into one frame in canonical units.

Files: CSV with one header row, Parquet, and MATLAB ``.mat`` (v5 via SciPy, v7.3 via
h5py) holding flat variables named like the columns (1xN or Nx1) or a ControlDesk-style
struct (``X`` with the time base, ``Y`` an array of signals with ``Name`` and ``Data``).
Columns are converted to the canonical units of :mod:`pneuhaptic.io.columns`; rows with
NaN in a required column and duplicate or backwards timestamps are dropped with a warning
that counts them; channels recorded at different rates can be aligned onto one clock.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import LogFormatError, PneuhapticWarning
from .columns import DEFAULT_ATMOSPHERE_PSIA, UNIT_HINT, canonical_name


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The JSON sidecar of a log, or an empty dict if there is none.

    Parameters
    ----------
    path : str or Path
        The log; its sidecar is ``<path>.json``.

    Returns
    -------
    dict
        The sidecar's content.
    """
    side = Path(str(path) + ".json")
    if not side.exists():
        return {}
    try:
        return json.loads(side.read_text())
    except json.JSONDecodeError as exc:
        raise LogFormatError(f"{side}: metadata sidecar is not valid JSON ({exc})") from None


def _read_raw(path: Path) -> pd.DataFrame:
    if not path.exists():
        raise LogFormatError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise LogFormatError(f"{path}: the file is empty; record a log with a header row and samples")
    suffix = path.suffix.lower()
    partial_line = _warn_if_truncated(path) if suffix == ".csv" else False
    try:
        if suffix in (".csv", ".txt", ".tsv"):
            frame = pd.read_csv(path, sep=None if suffix != ".csv" else ",", engine="python"
                                if suffix != ".csv" else "c")
        elif suffix in (".parquet", ".pq"):
            frame = pd.read_parquet(path)
        elif suffix == ".mat":
            frame = _read_mat(path)
        else:
            raise LogFormatError(
                f"{path}: unknown log format {suffix!r}; expected .csv, .parquet or .mat")
    except LogFormatError:
        raise
    except pd.errors.EmptyDataError:
        raise LogFormatError(f"{path}: the file is empty; record a log with a header row") from None
    except Exception as exc:  # parser errors of pandas/pyarrow/scipy/h5py
        raise LogFormatError(f"{path}: cannot read as {suffix[1:]} ({exc})") from None
    if partial_line:
        frame = frame.iloc[:-1]
    if frame.shape[0] == 0:
        raise LogFormatError(f"{path}: the log has a header but no samples")
    return frame


def _warn_if_truncated(path: Path) -> bool:
    """Warn when a CSV comes from an interrupted recording or ends in a partial line;
    returns True when the last line is partial (the caller drops it)."""
    side = read_metadata(path) if Path(str(path) + ".json").exists() else {}
    status = side.get("status")
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - 1))
        last = fh.read(1)
    if status in ("recording", "interrupted") or path.name.endswith(".partial.csv"):
        warnings.warn(f"{path}: truncated log from an interrupted recording (status "
                      f"{status or 'unknown'}); it holds the samples up to the last flushed chunk",
                      PneuhapticWarning, stacklevel=4)
    if size and last not in (b"\n", b"\r"):
        warnings.warn(f"{path}: the last line is incomplete (truncated file); it is ignored",
                      PneuhapticWarning, stacklevel=4)
        return True
    return False


def _mat_columns_v5(path: Path) -> dict[str, np.ndarray]:
    from scipy.io import loadmat

    raw = loadmat(path, squeeze_me=True, struct_as_record=False)
    cols: dict[str, np.ndarray] = {}
    for key, value in raw.items():
        if key.startswith("__"):
            continue
        if hasattr(value, "_fieldnames"):
            cols.update(_struct_signals(value))
        elif isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
            cols[key] = np.asarray(value, dtype=float).ravel()
        elif np.isscalar(value):
            cols[key] = np.atleast_1d(np.asarray(value, dtype=float))
    return cols


def _struct_signals(st: Any) -> dict[str, np.ndarray]:
    names = list(st._fieldnames)
    cols: dict[str, np.ndarray] = {}
    if "X" in names and "Y" in names:  # ControlDesk export
        x = st.X
        x = x if not isinstance(x, np.ndarray) else x.ravel()[0]
        cols["time_s"] = np.asarray(x.Data, dtype=float).ravel()
        for sig in np.atleast_1d(st.Y):
            cols[str(sig.Name).split("/")[-1].strip('"')] = np.asarray(sig.Data, dtype=float).ravel()
        return cols
    for name in names:
        value = getattr(st, name)
        if isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
            cols[name] = np.asarray(value, dtype=float).ravel()
    return cols


def _mat_columns_v73(path: Path) -> dict[str, np.ndarray]:
    import h5py

    cols: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu" and not name.startswith("#"):
                cols[name.split("/")[-1]] = np.asarray(obj[()], dtype=float).ravel()
        f.visititems(visit)
    return cols


def _read_mat(path: Path) -> pd.DataFrame:
    with open(path, "rb") as fh:
        head = fh.read(128)
    cols = _mat_columns_v73(path) if b"MATLAB 7.3" in head or head[:8] == b"\x89HDF\r\n\x1a\n" \
        else _mat_columns_v5(path)
    if not cols:
        raise LogFormatError(f"{path}: no numeric variables found in the MAT file")
    n = len(cols["time_s"]) if "time_s" in cols else max(len(v) for v in cols.values())
    out = {}
    for name, v in cols.items():
        if len(v) == n:
            out[name] = v
        elif len(v) > 1:
            # recorded at another rate over the same span: align onto the main clock
            warnings.warn(f"{path}: {name} has {len(v)} samples, the time base {n}; "
                          "aligned by linear interpolation over the same time span",
                          PneuhapticWarning, stacklevel=3)
            out[name] = np.interp(np.linspace(0, 1, n), np.linspace(0, 1, len(v)), v)
    return pd.DataFrame(out)


def _canonicalise(frame: pd.DataFrame, path: Path, atmosphere_psia: float,
                  rename: dict[str, str]) -> pd.DataFrame:
    frame = frame.rename(columns={k: v for k, v in rename.items() if k in frame.columns})
    out: dict[str, pd.Series] = {}
    for col in frame.columns:
        name = str(col).strip()
        canon, scale, absolute = canonical_name(name)
        series = pd.to_numeric(frame[col], errors="coerce")
        bad = int(series.isna().sum() - frame[col].isna().sum())
        if bad:
            warnings.warn(f"{path}: column {name!r} has {bad} non-numeric value(s); treated as "
                          "missing", PneuhapticWarning, stacklevel=4)
        values = series.to_numpy(dtype=float) * scale
        if absolute:
            values = values - atmosphere_psia
        if canon in out and canon != name:
            raise LogFormatError(f"{path}: columns {name!r} and another both map to {canon!r}; "
                                 "keep one or rename with --columns")
        out[canon] = pd.Series(values)
    return pd.DataFrame(out)


def read_log(paths: str | Path | Sequence[str | Path], *, required: Iterable[str] = (),
             columns: dict[str, str] | None = None, resample_hz: float | None = None,
             atmosphere_psia: float = DEFAULT_ATMOSPHERE_PSIA) -> pd.DataFrame:
    """Read one or more logs into one frame in canonical units (samples pooled).

    Parameters
    ----------
    paths : path or sequence of paths
        CSV, Parquet or MAT files.
    required : iterable of str
        Canonical columns the caller needs; a missing one raises LogFormatError naming it
        and the unit expected.
    columns : dict of str to str, optional
        Renames applied before unit conversion (``{"old": "new"}``,
        :func:`~pneuhaptic.io.columns.parse_column_map`).
    resample_hz : float, optional
        Align every channel onto a uniform clock at this rate [Hz] by linear interpolation
        over its own valid samples (for channels recorded at different rates).
    atmosphere_psia : float
        Local atmosphere for absolute pressure columns [psia].

    Returns
    -------
    DataFrame
        With a ``source`` column (file index) when several files are pooled. Rows with
        NaN in a required column are dropped with a warning that counts them; duplicate
        or backwards timestamps are dropped with a warning.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise LogFormatError("no log file given")
    required = list(required)
    frames = []
    for i, p in enumerate(paths):
        path = Path(p)
        frame = _canonicalise(_read_raw(path), path, atmosphere_psia, columns or {})
        missing = [c for c in required if c not in frame.columns]
        if missing:
            hints = "; ".join(f"{c}: {UNIT_HINT.get(c, c)}" for c in missing)
            raise LogFormatError(
                f"{path}: missing column(s) {missing}. Record {hints}. Found columns "
                f"{list(frame.columns)}; map other names with --columns old=new")
        if resample_hz is not None:
            frame = _resample(frame, path, resample_hz)
        frame = _clean(frame, path, required)
        frame["source"] = i
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def _clean(frame: pd.DataFrame, path: Path, required: list[str]) -> pd.DataFrame:
    check = [c for c in required if c in frame.columns]
    if check:
        finite = np.isfinite(frame[check].to_numpy(dtype=float)).all(axis=1)
        n_bad = int((~finite).sum())
        if n_bad:
            warnings.warn(f"{path}: excluded {n_bad} of {len(frame)} sample(s) with NaN or "
                          f"non-finite values in {check}", PneuhapticWarning, stacklevel=3)
            frame = frame.loc[finite].reset_index(drop=True)
    if "time_s" in frame.columns and len(frame) > 1:
        t = frame["time_s"].to_numpy()
        running_max = np.maximum.accumulate(np.where(np.isfinite(t), t, -np.inf))
        ok = np.ones(len(t), dtype=bool)
        ok[1:] = t[1:] > running_max[:-1]
        n_bad = int((~ok).sum())
        if n_bad:
            warnings.warn(f"{path}: excluded {n_bad} sample(s) with duplicate or backwards "
                          "timestamps", PneuhapticWarning, stacklevel=3)
            frame = frame.loc[ok].reset_index(drop=True)
    if len(frame) == 0:
        raise LogFormatError(f"{path}: no valid samples left after excluding NaN rows")
    return frame


def _resample(frame: pd.DataFrame, path: Path, rate_hz: float) -> pd.DataFrame:
    if not rate_hz > 0:
        raise LogFormatError(f"--resample-hz={rate_hz}: expected a rate > 0 Hz")
    if "time_s" not in frame.columns:
        raise LogFormatError(f"{path}: resampling needs a time_s column")
    t = frame["time_s"].to_numpy(dtype=float)
    valid_t = np.isfinite(t)
    t0, t1 = np.min(t[valid_t]), np.max(t[valid_t])
    grid = np.arange(t0, t1 + 0.5 / rate_hz, 1.0 / rate_hz)
    out = {"time_s": grid}
    for col in frame.columns:
        if col == "time_s":
            continue
        v = frame[col].to_numpy(dtype=float)
        ok = valid_t & np.isfinite(v)
        if ok.sum() < 2:
            raise LogFormatError(f"{path}: column {col!r} has fewer than 2 valid samples to resample")
        order = np.argsort(t[ok])
        out[col] = np.interp(grid, t[ok][order], v[ok][order])
    return pd.DataFrame(out)
