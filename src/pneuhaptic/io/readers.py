"""Reading logs: CSV, Parquet and MATLAB files into one frame in canonical units.

Long module: three formats (with ControlDesk's MAT layouts) and the curve table share one
path of renaming, unit conversion, range checks and cleaning.

Files: delimited text (``.csv``, ``.txt``, ``.tsv``) with one header row, Parquet, and
MATLAB ``.mat`` (v5 and v7.3, both through ``pymatreader``). Text files are read as labs
save them: the delimiter (comma, tab, semicolon or whitespace) is the one that splits the
header and the first rows into the same number of fields (:func:`sniff_text`), a decimal
comma (``1,5``) is recognised when the delimiter is not a comma, and a file whose first
row is all numbers is refused (no header row) unless ``columns`` names its columns by
position (``{"1": "time_s", ...}``). MAT files hold flat variables named like the columns
(1xN or Nx1), a numeric matrix beside a cell array with one name per column (``data`` and
``names``), or a ControlDesk export at any nesting: a struct with ``X`` (the time base,
``Data``) and ``Y`` an array of signals with ``Name`` (the block path; its last part is the
column) and ``Data``; in v7.3 files the struct array is one of references, which the
reader follows. Columns are converted to canonical units (:mod:`pneuhaptic.io.columns`,
``Name (unit)`` headers included); ``columns=`` is checked against the columns found;
impossible readings are refused naming the unit mistake (the sensor ranges can be set);
a bladder pressure whose reading at rest contradicts its gauge or absolute name is
refused; NaN rows and backwards timestamps are dropped with a count; channels recorded
at different rates can be aligned. :func:`read_curve_table` reads a terrain curve. Error
messages name the columns as they are in the file.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import LogFormatError, PneuhapticWarning
from .columns import DEFAULT_ATMOSPHERE_PSIA, UNIT_HINT, ColumnOrigin, Experiment, column_origin
from .gauge import check_gauge_at_rest
from .readings import check_ranges, sensor_ranges_canonical

__all__ = ["Experiment", "check_ranges", "read_curve_table", "read_log", "read_metadata", "sniff_text"]

_TEXT_SUFFIXES = (".csv", ".txt", ".tsv")
_SNIFF_LINES = 20
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d*,\d+(?:[eE][+-]?\d+)?\s*$")
_HEADER_FIX = ("add a header row with unit suffixes (time_s, z_mm, pressure_psi, force_N, ...) or name "
               "the columns by position with --columns 1=time_s,2=...")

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


def _is_number(text: str, decimal: str) -> bool:
    text = text.strip()
    if decimal == ",":
        text = text.replace(",", ".")
    try:
        float(text)
    except ValueError:
        return False
    return True


def _lines(path: Path, comment: str | None) -> list[tuple[int, str]]:
    """The first non-blank, non-comment lines of a text file, with their line index."""
    out = []
    with open(path, newline="", encoding="utf-8-sig", errors="replace") as fh:
        for i, line in enumerate(fh):
            text = line.rstrip("\r\n")
            if not text.strip() or (comment and text.lstrip().startswith(comment)):
                continue
            out.append((i, text))
            if len(out) > _SNIFF_LINES:
                break
    return out


def _whitespace_header(header: str) -> list[str]:
    """Header fields split at whitespace, a bracketed unit kept with its name
    (``Time (s) Pressure (bar)`` -> ``['Time (s)', 'Pressure (bar)']``)."""
    names: list[str] = []
    for word in header.split():
        if names and word[:1] in "([":
            names[-1] += " " + word
        else:
            names.append(word)
    return names


def sniff_text(path: str | Path, *, comment: str | None = None) -> tuple[str, str, list[str] | None]:
    r"""The delimiter, the decimal mark and the header of a delimited text log.

    The delimiter is the one of comma, semicolon and tab that splits the header and at
    least 80 % of the first 20 rows into the same number (> 1) of fields (the most fields
    wins; on a tie a semicolon, then a tab: a comma may be a decimal mark); failing all
    three, whitespace when the rows split into a constant number of fields and the header
    (a bracketed unit kept with its name, as in
    ``Time (s)``) into as many; else one column. The decimal mark is a comma when the
    delimiter is not one and a sampled field reads like ``1,5``.

    Parameters
    ----------
    path : str or Path
        The file.
    comment : str, optional
        Lines starting with it are skipped.

    Returns
    -------
    sep : str
        The delimiter (``r"\s+"`` for whitespace).
    decimal : str
        ``"."`` or ``","``.
    header : list of str or None
        The header's fields for a whitespace-delimited file (which pandas cannot split
        when a name holds a space), else None.

    Raises
    ------
    LogFormatError
        A whitespace-delimited header that does not split into as many names as the rows
        have fields.
    """
    path = Path(path)
    lines = [text for _, text in _lines(path, comment)]
    if not lines:
        return ",", ".", None
    best: tuple[int, str] | None = None
    for sep in (";", "\t", ","):  # on a tie, a comma is likelier a decimal mark
        counts = [len(row) for row in csv.reader(lines, delimiter=sep)]
        rows = counts[1:]
        same = sum(c == counts[0] for c in rows)
        if counts[0] > 1 and (not rows or same >= 0.8 * len(rows)) and (best is None or counts[0] > best[0]):
            best = (counts[0], sep)
    header: list[str] | None = None
    if best is not None:
        sep = best[1]
        fields = [f for line in lines[1:] for f in next(csv.reader([line], delimiter=sep))]
    else:
        widths = [len(line.split()) for line in lines[1:]]
        if widths and widths[0] > 1 and sum(w == widths[0] for w in widths) >= 0.8 * len(widths):
            sep, header = r"\s+", _whitespace_header(lines[0])
            if len(header) != widths[0] and not all(_is_number(f, ".") or _is_number(f, ",")
                                                      for f in lines[0].split()):
                raise LogFormatError(
                    f"{path}: the header splits into {len(header)} names at whitespace but the rows into "
                    f"{widths[0]} fields; separate the columns with a tab, ';' or ','")
            fields = [f for line in lines[1:] for f in line.split()]
        else:
            sep, fields = ",", []
    decimal = "," if sep != "," and any(_DECIMAL_COMMA.match(f) for f in fields) else "."
    return sep, decimal, header


def _read_text(path: Path, comment: str | None, positional: bool) -> pd.DataFrame:
    sep, decimal, header = sniff_text(path, comment=comment)
    lines = _lines(path, comment)
    first_fields = (lines[0][1].split() if sep == r"\s+" else
                    next(csv.reader([lines[0][1]], delimiter=sep))) if lines else []
    values = [f for f in first_fields if f.strip()]
    if values and all(_is_number(f, decimal) for f in values):
        if not positional:
            shown = lines[0][1] if len(lines[0][1]) <= 60 else lines[0][1][:57] + "..."
            raise LogFormatError(f"{path}: the first row ({shown!r}) is all numbers (no header row?); "
                                 f"{_HEADER_FIX}")
        names = [str(k + 1) for k in range(len(first_fields))]
        return pd.read_csv(path, sep=sep, decimal=decimal, comment=comment, header=None, names=names,
                           encoding_errors="replace")
    if header is not None:  # whitespace: the header is split here, the rows by pandas
        body = io.StringIO("\n".join(text for _, text in _all_lines(path, comment)[1:]))
        return pd.read_csv(body, sep=sep, decimal=decimal, header=None, names=header)
    return pd.read_csv(path, sep=sep, decimal=decimal, comment=comment, engine="c",
                       encoding_errors="replace")


def _all_lines(path: Path, comment: str | None) -> list[tuple[int, str]]:
    with open(path, newline="", encoding="utf-8-sig", errors="replace") as fh:
        return [(i, line.rstrip("\r\n")) for i, line in enumerate(fh)
                if line.strip() and not (comment and line.lstrip().startswith(comment))]


def _read_raw(path: Path, comment: str | None = None, *, positional: bool = False) -> pd.DataFrame:
    if not path.exists():
        raise LogFormatError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise LogFormatError(f"{path}: the file is empty; record a log with a header row and samples")
    suffix = path.suffix.lower()
    partial_line = _warn_if_truncated(path) if suffix in _TEXT_SUFFIXES else False
    try:
        if suffix in _TEXT_SUFFIXES:
            frame = _read_text(path, comment, positional)
        elif suffix in (".parquet", ".pq"):
            frame = pd.read_parquet(path)
        elif suffix == ".mat":
            frame = _read_mat(path)
        else:
            raise LogFormatError(
                f"{path}: unknown log format {suffix!r}; expected .csv, .txt, .tsv, .parquet or .mat")
    except LogFormatError:
        raise
    except pd.errors.EmptyDataError:
        raise LogFormatError(f"{path}: the file is empty; record a log with a header row") from None
    except Exception as exc:  # parser errors of pandas/pyarrow/scipy/h5py/csv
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


def _controldesk(node: dict[str, Any]) -> dict[str, np.ndarray]:
    """Named signals of a ControlDesk struct (``X`` time base, ``Y`` signals)."""
    x = node["X"]
    x = x[0] if isinstance(x, list) else x
    cols: dict[str, np.ndarray] = {}
    if isinstance(x, dict) and "Data" in x:
        cols["time_s"] = np.asarray(x["Data"], dtype=float).ravel()
    y = node["Y"]
    if isinstance(y, dict) and isinstance(y.get("Name"), list):  # struct array: fields of lists
        entries = [{"Name": n, "Data": d} for n, d in zip(y["Name"], y.get("Data", []), strict=False)]
    else:
        entries = y if isinstance(y, list) else [y]
    for sig in entries:
        if not (isinstance(sig, dict) and "Name" in sig and "Data" in sig):
            continue
        data = np.asarray(sig["Data"])
        if data.dtype.kind not in "fiub":
            continue
        name = str(sig["Name"]).split("/")[-1].strip().strip('"').strip()
        if name in cols:
            raise LogFormatError(f"two ControlDesk signals are both named {name!r}; rename one in "
                                 "the export")
        cols[name] = data.astype(float).ravel()
    return cols


def _names_list(value: Any) -> list[str] | None:
    """A MAT cell array of strings (as ``pymatreader`` gives it) as a list, else None."""
    if isinstance(value, np.ndarray) and value.dtype.kind in "OUS":
        value = value.ravel().tolist()
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return [v.strip() for v in value]
    return None


def _named_matrices(node: dict[str, Any], cols: dict[str, np.ndarray], unnamed: list[str]) -> set[str]:
    """Columns of the 2-D numeric matrices of a struct (or the file) that have a cell array
    of as many names beside them; returns the keys used. Matrices without names are listed
    in ``unnamed``."""
    used: set[str] = set()
    names = {k: v for k, v in ((k, _names_list(v)) for k, v in node.items()) if v is not None}
    for key, value in node.items():
        if not (isinstance(value, np.ndarray) and value.ndim == 2 and min(value.shape) > 1
                and value.dtype.kind in "fiub"):
            continue
        matches = [(k, n) for k, n in names.items() if len(n) in value.shape]
        if not matches:
            unnamed.append(f"{key!r} ({value.shape[0]}x{value.shape[1]})")
            used.add(str(key))
            continue
        name_key, labels = matches[0]
        data = value if value.shape[1] == len(labels) else value.T
        for label, column in zip(labels, data.T, strict=True):
            cols[label] = column.astype(float)
        used.update({str(key), str(name_key)})
    return used


def _mat_signals(tree: dict[str, Any], path: Path) -> dict[str, np.ndarray]:
    """Numeric leaves, named matrices and ControlDesk structs of a ``pymatreader`` tree, at
    any nesting."""
    cols: dict[str, np.ndarray] = {}
    unnamed: list[str] = []

    def visit(node: Any, name: str) -> None:
        if isinstance(node, dict):
            if "X" in node and "Y" in node:
                cols.update(_controldesk(node))
                return
            used = _named_matrices(node, cols, unnamed)
            for key, value in node.items():
                if not str(key).startswith("__") and str(key) not in used:
                    visit(value, str(key))
        elif isinstance(node, np.ndarray) and node.dtype.kind in "fiub" and node.size:
            cols[name] = node.astype(float).ravel()
        elif isinstance(node, (int, float, np.number)) and not isinstance(node, bool):
            cols[name] = np.atleast_1d(np.asarray(node, dtype=float))

    visit(tree, "")
    if unnamed:
        what = (f"{path}: matrix variable(s) {', '.join(unnamed)} without column names; save a cell "
                "array with one name per column beside each (names = {'time_s', 'force_N', ...})")
        if not cols:
            raise LogFormatError(what)
        warnings.warn(what + "; ignored", PneuhapticWarning, stacklevel=4)
    return cols


def _hdf5_datasets(path: Path) -> dict[str, np.ndarray]:
    import h5py

    cols: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu" and not name.startswith("#"):
                cols[name.split("/")[-1]] = np.asarray(obj[()], dtype=float).ravel()
        f.visititems(visit)
    return cols


def _read_mat(path: Path) -> pd.DataFrame:
    try:
        from pymatreader import read_mat
    except ImportError:  # pragma: no cover - a declared dependency
        raise LogFormatError(f"{path}: reading MAT files needs pymatreader "
                             "(pip install pymatreader)") from None
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head == b"\x89HDF\r\n\x1a\n":  # HDF5 without MATLAB's header: plain datasets
        cols = _hdf5_datasets(path)
    else:
        cols = _mat_signals(read_mat(str(path)), path)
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
                  rename: dict[str, str]) -> tuple[pd.DataFrame, dict[str, ColumnOrigin]]:
    """The frame in canonical columns and units, and where each column came from."""
    found = [str(c).strip() for c in frame.columns]
    frame = frame.rename(columns={c: str(c).strip() for c in frame.columns})
    unknown = [k for k in rename if k not in found]
    if unknown:
        near = {k: get_close_matches(k, found, n=1) for k in unknown}
        hint = "; ".join(f"{k!r} is not a column" + (f" (did you mean {m[0]!r}?)" if m else "")
                         for k, m in near.items())
        raise LogFormatError(f"{path}: --columns: {hint}. Found columns {found}")
    out: dict[str, pd.Series] = {}
    origins: dict[str, ColumnOrigin] = {}
    for col in frame.columns:
        found_name = str(col)
        named = str(rename.get(found_name, found_name)).strip()
        canon, origin = column_origin(found_name, named)
        series = pd.to_numeric(frame[col], errors="coerce")
        bad = int(series.isna().sum() - frame[col].isna().sum())
        if bad:
            warnings.warn(f"{path}: column {found_name!r} has {bad} non-numeric value(s); treated as "
                          "missing", PneuhapticWarning, stacklevel=4)
        values = series.to_numpy(dtype=float) * origin.scale
        if origin.absolute:
            values = values - atmosphere_psia
        if canon in out and canon != named:
            raise LogFormatError(f"{path}: columns {origins[canon].found!r} and {found_name!r} both map to "
                                 f"{canon!r}; keep one or rename with --columns")
        out[canon] = pd.Series(values)
        origins[canon] = origin
    return pd.DataFrame(out), origins


def _found(origins: Mapping[str, ColumnOrigin]) -> list[str]:
    return [o.found for o in origins.values()]


def read_log(paths: str | Path | Sequence[str | Path], *, required: Iterable[str] = (),
             columns: dict[str, str] | None = None, resample_hz: float | None = None,
             atmosphere_psia: float = DEFAULT_ATMOSPHERE_PSIA, experiment: Experiment | None = None,
             supply_psi: float | None = None,
             sensor_ranges: Mapping[str, tuple[float, float]] | None = None) -> pd.DataFrame:
    """Read one or more logs into one frame in canonical units (samples pooled).

    Parameters
    ----------
    paths : path or sequence of paths
        Delimited text (``.csv``, ``.txt``, ``.tsv``), Parquet or MAT files.
    required : iterable of str
        Canonical columns the caller needs; a missing one raises LogFormatError naming it
        and the unit expected.
    columns : dict of str to str, optional
        Renames applied before unit conversion (``{"old": "new"}``,
        :func:`~pneuhaptic.io.columns.parse_column_map`); a source name that matches no
        column is refused, listing the columns found. A text file without a header row is
        read only when every key is a column position from 1 (``{"1": "time_s"}``).
    resample_hz : float, optional
        Align every channel onto a uniform clock at this rate [Hz] by linear interpolation
        over its own valid samples (for channels recorded at different rates).
    atmosphere_psia : float
        Local atmosphere for absolute pressure columns [psia].
    experiment : {"force", "flow", "sweep", "volume"}, optional
        The experiment, for the range check against the supply (:func:`check_ranges`).
    supply_psi : float, optional
        Supply gauge pressure [psi] when the log has no ``supply_psi`` column.
    sensor_ranges : mapping of str to (float, float), optional
        The user's sensors: column name with its unit (``pressure_bar``, ``force_kN``) ->
        (lowest, highest) reading in that unit, replacing the defaults of
        :data:`~pneuhaptic.io.readings.SENSOR_RANGE` for that column
        (:func:`~pneuhaptic.io.readings.parse_sensor_ranges` reads ``NAME=LO:HI``).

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
    ranges = sensor_ranges_canonical(sensor_ranges, atmosphere_psia=atmosphere_psia)
    rename = columns or {}
    positional = bool(rename) and all(k.strip().isdigit() for k in rename)
    frames = []
    for i, p in enumerate(paths):
        path = Path(p)
        frame, origins = _canonicalise(_read_raw(path, positional=positional), path, atmosphere_psia,
                                       rename)
        missing = [c for c in required if c not in frame.columns]
        if missing:
            hints = "; ".join(f"{c}: {UNIT_HINT.get(c, c)}" for c in missing)
            raise LogFormatError(
                f"{path}: missing column(s) {missing}. Record {hints}. Found columns "
                f"{_found(origins)}; map other names with --columns old=new")
        check_gauge_at_rest(frame, path, origins=origins, atmosphere_psia=atmosphere_psia)
        check_ranges(frame, path, experiment=experiment, supply_psi=supply_psi, ranges=ranges,
                     origins=origins, atmosphere_psia=atmosphere_psia)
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
    if not rate_hz > 0 or "time_s" not in frame.columns:
        raise LogFormatError(f"{path}: --resample-hz={rate_hz}: expected a rate > 0 Hz and a time_s column")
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


def read_curve_table(path: str | Path, columns: dict[str, str] | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """A terrain curve (force over compression) by the log column convention.

    Unit suffixes are converted (``z_m``, ``Force_kN``), ``columns`` renames other names
    (checked as in :func:`read_log`), ``#`` lines of a CSV are comments, and a value that
    is not a number is refused naming its line.

    Parameters
    ----------
    path : str or Path
        CSV (or Parquet, MAT) file with a compression and a force column.
    columns : dict of str to str, optional
        Renames ``{"old": "new"}`` applied before unit conversion.

    Returns
    -------
    z_mm : ndarray, shape (n,)
        Compression [mm].
    force_n : ndarray, shape (n,)
        Force [N].
    """
    p = Path(path)
    rename = columns or {}
    raw = _read_raw(p, comment="#", positional=bool(rename) and all(k.strip().isdigit() for k in rename))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)  # non-numeric values: refused below
        frame, origins = _canonicalise(raw, p, DEFAULT_ATMOSPHERE_PSIA, rename)
    missing = [c for c in ("z_mm", "force_N") if c not in frame.columns]
    if missing:
        raise LogFormatError(f"{p}: missing column(s) {missing}; a curve needs z_mm (compression, mm) and "
                             f"force_N (force, N). Found columns {_found(origins)}")
    z, f = frame["z_mm"].to_numpy(dtype=float), frame["force_N"].to_numpy(dtype=float)
    bad = ~(np.isfinite(z) & np.isfinite(f))
    if bad.any():
        row = int(np.argmax(bad))
        where = f"row {row + 1} of the table"
        if p.suffix.lower() == ".csv":  # the file's own line: comments, the header, then rows
            lines = p.read_text(errors="replace").splitlines()
            n_comments = next((i for i, line in enumerate(lines) if not line.startswith("#")), 0)
            where = f"line {row + 2 + n_comments}"
        raise LogFormatError(f"{p}: {where}: z and force must be numbers")
    return z, f
