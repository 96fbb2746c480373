"""A bench log with its units, sample rate, experiment and source file (like MATLAB's ``iddata``).

:class:`BenchLog` holds every column in SI (s, m, Pa gauge, N, m^3/s standard, fraction)
and shows it at the edge in the log convention of :mod:`pneuhaptic.io.columns` (``z_mm``,
``pressure_psi``, ...), the units the estimators and the CLI read. It is built from a file
(:meth:`BenchLog.read`, through :func:`pneuhaptic.io.readers.read_log`, so every reading
rule applies: unit suffixes, ``--columns``, sensor ranges, gauge or absolute at rest), a
DataFrame (:meth:`BenchLog.from_frame`) or arrays (:meth:`BenchLog.from_arrays`);
:meth:`~BenchLog.resample`, :meth:`~BenchLog.select` and :meth:`~BenchLog.plot` keep the
units. Estimators of :mod:`pneuhaptic.ident` and ``compare`` accept a BenchLog wherever
they accept a path or a DataFrame (:func:`pneuhaptic.ident.base.as_frame`). Each column's
unit is a :class:`~pneuhaptic.io.column_units.ColumnUnit`.

Long module: one class, with its three constructors, its access at the edge and in SI, and
its resampling, selection and plot, which share the SI columns and their units.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
import pandas as pd

from ..errors import LogFormatError
from .column_units import ColumnUnit
from .columns import DEFAULT_ATMOSPHERE_PSIA, Experiment, canonical_name

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["BenchLog", "ColumnUnit", "ExperimentType"]  # ColumnUnit: from .column_units

ExperimentType = Literal["force", "flow", "sealed", "step", "sweep", "closed-loop", "open-loop"]
"""What a log records: quasi-static force tests, valve flow tests, a sealed compression,
valve step responses, a pressure sweep, a closed-loop (controller) run or an open-loop run."""

#: The reading checks' experiment (:data:`pneuhaptic.io.columns.Experiment`) of each type.
_CHECKED: dict[str, Experiment | None] = {"force": "force", "flow": "flow", "sweep": "sweep",
                                          "sealed": "volume", "step": None, "closed-loop": None,
                                          "open-loop": None}

def _experiment(value: str | None) -> ExperimentType | None:
    if value is not None and value not in get_args(ExperimentType):
        raise LogFormatError(f"BenchLog experiment={value!r}: expected one of "
                             f"{', '.join(get_args(ExperimentType))} (or None: unknown)")
    return value  # type: ignore[return-value]


class BenchLog:
    """A bench log: columns held in SI, shown in the log convention, with their units, the
    sample rate, the experiment and the source file.

    Build one with :meth:`read` (a file), :meth:`from_frame` or :meth:`from_arrays`; it is
    not changed in place (:meth:`resample` and :meth:`select` return new logs).

    Parameters
    ----------
    si : mapping of str to ndarray, shape (n,)
        Each column in SI, keyed by its name in the log convention (``"z_mm"`` holds m).
    experiment : {"force", "flow", "sealed", "step", "sweep", "closed-loop", "open-loop"} or None
        What the log records (None: not known).
    source : str or None
        The file it was read from (None: built in memory).

    Examples
    --------
    >>> log = BenchLog.from_arrays({"time_s": [0.0, 0.01, 0.02], "z_mm": [0.0, 1.0, 2.0]})
    >>> log.sample_rate_hz, float(log.si("z_mm")[-1]), log.units["z_mm"].label
    (100.0, 0.002, 'compression [mm]')
    """

    def __init__(self, si: Mapping[str, Any], *, experiment: ExperimentType | None = None,
                 source: str | None = None) -> None:
        arrays = {str(k): np.asarray(v, dtype=float).reshape(-1) for k, v in si.items()}
        sizes = {k: a.size for k, a in arrays.items()}
        if len(set(sizes.values())) > 1:
            raise LogFormatError(f"BenchLog: columns of different lengths {sizes}; expected one "
                                 "length (time first, one sample per row)")
        self._si = arrays
        self.units: dict[str, ColumnUnit] = {k: ColumnUnit.of(k) for k in arrays}
        """Column -> its :class:`ColumnUnit`."""
        self.experiment = _experiment(experiment)
        self.source = source

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_frame(cls, frame: pd.DataFrame, *, experiment: ExperimentType | None = None,
                   source: str | None = None) -> BenchLog:
        """A log from a DataFrame whose columns carry unit suffixes.

        Parameters
        ----------
        frame : DataFrame, shape (n, k)
            Columns in the log convention or in any understood unit (``z_m``,
            ``pressure_kPa``; converted as the readers do, gauge units only: an absolute
            column needs :meth:`read`, which knows the atmosphere).
        experiment : str, optional
            What the log records (:data:`ExperimentType`).
        source : str, optional
            Where the frame came from.

        Returns
        -------
        BenchLog
        """
        si: dict[str, np.ndarray] = {}
        for col in frame.columns:
            name, scale, absolute = canonical_name(str(col))
            if absolute:
                raise LogFormatError(f"BenchLog.from_frame: column {col!r} is an absolute pressure; "
                                     "read the file with BenchLog.read (it subtracts the atmosphere) "
                                     "or give gauge values")
            if name in si:
                raise LogFormatError(f"BenchLog.from_frame: two columns map to {name!r}; keep one")
            values = pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=float) * scale
            si[name] = values * ColumnUnit.of(name).to_si
        return cls(si, experiment=experiment, source=source)

    @classmethod
    def from_arrays(cls, columns: Mapping[str, Any], *, experiment: ExperimentType | None = None,
                    source: str | None = None) -> BenchLog:
        """A log from arrays named in the log convention.

        Parameters
        ----------
        columns : mapping of str to array_like, shape (n,)
            ``{"time_s": t, "z_mm": z, ...}``; every name must end in a unit suffix of
            :mod:`pneuhaptic.io.columns` (``source``, ``segment`` and ``cycle`` are labels).
        experiment : str, optional
            What the log records (:data:`ExperimentType`).
        source : str, optional
            Where the arrays came from.

        Returns
        -------
        BenchLog
        """
        labels = {"source", "segment", "cycle", "valid"}
        unknown = [c for c in columns if not ColumnUnit.of(c).unit and c not in labels
                   and canonical_name(c)[0] == c]
        if unknown:
            raise LogFormatError(f"BenchLog.from_arrays: column(s) {unknown} have no unit suffix; "
                                 "expected names such as time_s, z_mm, pressure_psi, force_N, "
                                 "flow_lpm, duty_in_pct")
        return cls.from_frame(pd.DataFrame({k: np.asarray(v, float).reshape(-1) for k, v in columns.items()}),
                              experiment=experiment, source=source)

    @classmethod
    def read(cls, path: str | Path, *, experiment: ExperimentType | None = None,
             required: Iterable[str] = (), columns: Mapping[str, str] | None = None,
             resample_hz: float | None = None, atmosphere_psia: float = DEFAULT_ATMOSPHERE_PSIA,
             supply_psi: float | None = None,
             sensor_ranges: Mapping[str, tuple[float, float]] | None = None) -> BenchLog:
        """Read a log file through :func:`pneuhaptic.io.readers.read_log` (every reading rule).

        Parameters
        ----------
        path : str or Path
            CSV, Parquet or MAT log.
        experiment : str, optional
            What it records (:data:`ExperimentType`); also selects the readers' check
            against the supply (force, flow, sweep) or its absence (sealed).
        required : iterable of str
            Canonical columns that must be present.
        columns : mapping of str to str, optional
            Renames ``{"old": "new"}`` before the units are read (``--columns``).
        resample_hz : float, optional
            Align the channels onto one clock at this rate [Hz] (``--resample-hz``).
        atmosphere_psia : float
            Local atmosphere for absolute pressure columns [psia].
        supply_psi : float, optional
            Supply gauge pressure [psi] when the log has no ``supply_psi`` column.
        sensor_ranges : mapping of str to (float, float), optional
            The user's sensor ranges (``--sensor-range``), in each named column's unit.

        Returns
        -------
        BenchLog
        """
        from .readers import read_log

        kind = _experiment(experiment)
        frame = read_log(path, required=required, columns=dict(columns or {}), resample_hz=resample_hz,
                         atmosphere_psia=atmosphere_psia,
                         experiment=_CHECKED[kind] if kind else None, supply_psi=supply_psi,
                         sensor_ranges=sensor_ranges)
        return cls.from_frame(frame.drop(columns=["source"]), experiment=kind, source=str(path))

    # -- access -------------------------------------------------------------------------
    @property
    def columns(self) -> list[str]:
        """The columns in the log convention, in order."""
        return list(self._si)

    def __len__(self) -> int:
        return next(iter(self._si.values())).size if self._si else 0

    def __contains__(self, column: object) -> bool:
        return column in self._si

    def __getitem__(self, column: str) -> pd.Series:
        """A column at the edge, in its log-convention unit (``log["z_mm"]`` in mm)."""
        return pd.Series(self._edge(column), name=column)

    def __repr__(self) -> str:
        rate = f"{self.sample_rate_hz:.4g} Hz" if self.sample_rate_hz else "no uniform rate"
        return (f"BenchLog({len(self)} samples, {rate}, experiment={self.experiment!r}, "
                f"source={self.source!r}, columns={self.columns})")

    def _check(self, column: str) -> None:
        if column not in self._si:
            raise LogFormatError(f"{self.source or 'BenchLog'}: no column {column!r}; has {self.columns}")

    def _edge(self, column: str) -> np.ndarray:
        self._check(column)
        return self._si[column] / self.units[column].to_si

    def si(self, column: str) -> np.ndarray:
        """A column in SI (``si("z_mm")`` in m, ``si("pressure_psi")`` in Pa gauge).

        Parameters
        ----------
        column : str
            The column in the log convention.

        Returns
        -------
        ndarray, shape (n,)
            A copy.
        """
        self._check(column)
        return self._si[column].copy()

    def to_frame(self, *, si: bool = False) -> pd.DataFrame:
        """The log as a DataFrame.

        Parameters
        ----------
        si : bool
            Columns in SI named with SI suffixes (``z_m``, ``pressure_Pa``, ``flow_m3_s``,
            ``duty_in_frac``) instead of the log convention.

        Returns
        -------
        DataFrame, shape (n, k)
        """
        if si:
            return pd.DataFrame({self.units[c].si_column: a.copy() for c, a in self._si.items()})
        return pd.DataFrame({c: self._edge(c) for c in self._si})

    @property
    def sample_rate_hz(self) -> float | None:
        """The sample rate [Hz] from the median time step, None without ``time_s`` or steps."""
        if "time_s" not in self._si or len(self) < 2:
            return None
        dt = np.diff(self._si["time_s"])
        dt = dt[np.isfinite(dt) & (dt > 0)]
        return float(1.0 / np.median(dt)) if dt.size else None

    # -- operations ---------------------------------------------------------------------
    def _like(self, si: Mapping[str, np.ndarray]) -> BenchLog:
        return BenchLog(si, experiment=self.experiment, source=self.source)

    def select(self, t0_s: float | None = None, t1_s: float | None = None, *,
               columns: Iterable[str] | None = None) -> BenchLog:
        """A time window and/or some columns.

        Parameters
        ----------
        t0_s, t1_s : float, optional
            Keep samples with ``t0_s <= time_s <= t1_s`` [s] (None: no bound).
        columns : iterable of str, optional
            Keep these columns (``time_s`` is kept with them when present).

        Returns
        -------
        BenchLog
        """
        keep = list(self._si) if columns is None else list(dict.fromkeys(columns))
        for c in keep:
            self._check(c)
        if "time_s" in self._si and "time_s" not in keep:
            keep.insert(0, "time_s")
        mask = np.ones(len(self), dtype=bool)
        if t0_s is not None or t1_s is not None:
            if "time_s" not in self._si:
                raise LogFormatError(f"{self.source or 'BenchLog'}: select by time needs a time_s column")
            t = self._si["time_s"]
            if t0_s is not None:
                mask &= t >= t0_s
            if t1_s is not None:
                mask &= t <= t1_s
        return self._like({c: self._si[c][mask] for c in keep})

    def resample(self, rate_hz: float) -> BenchLog:
        """The log on a uniform clock at ``rate_hz`` from its first to its last sample.

        Physical columns are interpolated linearly over their finite samples; label
        columns (no unit: ``source``, ``segment``, ``cycle``) take the previous sample's
        value. A pooled log (a ``source`` column) is resampled file by file.

        Parameters
        ----------
        rate_hz : float
            The new sample rate [Hz], > 0.

        Returns
        -------
        BenchLog
        """
        where = self.source or "BenchLog"
        if not (np.isfinite(rate_hz) and rate_hz > 0) or "time_s" not in self._si:
            raise LogFormatError(f"{where}: resample({rate_hz!r}): expected a rate > 0 Hz and a "
                                 "time_s column")
        groups = (np.unique(self._si["source"][np.isfinite(self._si["source"])])
                  if "source" in self._si else [None])
        parts: list[dict[str, np.ndarray]] = []
        for g in groups:
            rows = np.ones(len(self), bool) if g is None else self._si["source"] == g
            parts.append(self._resample_rows(rows, float(rate_hz), where))
        return self._like({c: np.concatenate([p[c] for p in parts]) for c in self._si})

    def _resample_rows(self, rows: np.ndarray, rate_hz: float, where: str) -> dict[str, np.ndarray]:
        t = self._si["time_s"][rows]
        ok_t = np.isfinite(t)
        if ok_t.sum() < 2:
            raise LogFormatError(f"{where}: fewer than 2 timed samples to resample")
        t0, t1 = float(t[ok_t].min()), float(t[ok_t].max())
        grid = t0 + np.arange(int(np.floor((t1 - t0) * rate_hz + 1e-9)) + 1) / rate_hz
        out = {"time_s": grid}
        for c, a in self._si.items():
            if c == "time_s":
                continue
            v = a[rows]
            ok = ok_t & np.isfinite(v)
            if ok.sum() < 2:
                raise LogFormatError(f"{where}: column {c!r} has fewer than 2 valid samples to resample")
            order = np.argsort(t[ok], kind="stable")
            tt, vv = t[ok][order], v[ok][order]
            if self.units[c].unit:
                out[c] = np.interp(grid, tt, vv)
            else:
                out[c] = vv[np.clip(np.searchsorted(tt, grid, side="right") - 1, 0, tt.size - 1)]
        return out

    def plot(self, columns: Iterable[str] | None = None, *, axes: Any = None) -> list[Axes]:
        """Each column against time, one panel each, labelled in words with units.

        matplotlib is imported here. Without ``axes`` a pyplot figure is made (shown by
        the caller's ``plt.show()`` or a notebook; the library never shows it).

        Parameters
        ----------
        columns : iterable of str, optional
            Columns to draw (default: every physical column but ``time_s``).
        axes : sequence of matplotlib.axes.Axes, optional
            One per column.

        Returns
        -------
        list of matplotlib.axes.Axes
        """
        names = ([c for c in self._si if c != "time_s" and self.units[c].unit] if columns is None
                 else list(columns))
        for c in names:
            self._check(c)
        if not names:
            raise LogFormatError(f"{self.source or 'BenchLog'}: no column to plot")
        if axes is None:
            import matplotlib.pyplot as plt

            fig, grid = plt.subplots(len(names), 1, sharex=True, squeeze=False,
                                     figsize=(7.0, 1.6 + 1.5 * len(names)), layout="constrained")
            axes = list(grid[:, 0])
            title = ", ".join(x for x in (self.experiment and f"{self.experiment} log",
                                          self.source and Path(self.source).name) if x)
            if title:
                fig.suptitle(title)
        axes = list(axes)
        if len(axes) != len(names):
            raise LogFormatError(f"BenchLog.plot: {len(axes)} axes for {len(names)} columns")
        has_t = "time_s" in self._si
        x = self._si["time_s"] if has_t else np.arange(len(self), dtype=float)
        for ax, c in zip(axes, names, strict=True):
            ax.plot(x, self._edge(c), lw=0.8)
            ax.set_ylabel(self.units[c].label)
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel("time [s]" if has_t else "sample")
        return axes
