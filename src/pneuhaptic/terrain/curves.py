"""Haptic force-displacement curves: the paper's C1-C4 and a small terrain library.

A :class:`TerrainCurve` maps bladder compression z [mm] to the force the bladder should
display F_des [N] (the lookup table of the paper's Fig. 10); between table points it is
linear, beyond the table it holds the end values' slope.

The paper's curves (Fig. 11):

* C1, ``concrete_foam_sole``: 28.1 N/mm from contact (a soft shoe sole on concrete, one of
  four heel bladders in parallel giving 112.5 N/mm).
* C2, ``beside_stone``: the same from a 5 mm offset (Fig. 9: the bladders beside a stone).
* C3, ``dry_sand``: a shoe pressed into sand. The paper used a measured curve we do not
  have. Substitute: Bekker's pressure-sinkage law ``p = k z^n`` with the exponent of dry
  sand, n = 1.1 (Wong, *Theory of Ground Vehicles*, 4th ed., Table 2.3, LLL dry sand),
  the modulus fixed so that the bladder's share of a heel strike, 250 N (a ~1,000 N heel
  peak over four heel bladders, the top of the workspace), sinks the shoe by 20 mm, a
  sinkage typical of walking on dry beach sand. Assumptions: one homogeneous layer, no
  rate effects, loading branch only. The curve was fixed before any tracking result was
  looked at; it starts below the bladder's wall force (F(3 mm) = 31 N), so the beginning
  of C3 lies outside the workspace, as the paper reports for its own C3.
* C4, ``stiff_offset``: 56.2 N/mm from a 9 mm offset.

Further library entries: ``stone`` (the bladder on a stone: sole stiffness from contact)
and ``grass_on_soil`` (a 6 mm turf layer at 4 N/mm over loam with Bekker n = 0.8 reaching
220 N at 20 mm). Users add curves from CSV files with columns ``z_mm, force_N``.

Curves are not capped: samples whose (z, F_des) lie outside the workspace are excluded
from the tracking statistics, as in the paper.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import PneuhapticError
from ..io.readers import read_curve_table

SAND_EXPONENT = 1.1
MAX_CURVE_FORCE_N = 1e5
"""Largest force a curve file may give [N] (10 t: beyond it the file is in another unit)."""
SAND_FORCE_AT_20MM_N = 250.0


def linear_offset_n(z_mm: ArrayLike, stiffness_n_per_mm: float, offset_mm: float) -> np.ndarray:
    """Linear stiffness from an offset [N]: ``k (z - d)`` for z > d, else 0.

    Parameters
    ----------
    z_mm : array_like
        Compression [mm].
    stiffness_n_per_mm : float
        Stiffness k [N/mm].
    offset_mm : float
        Compression d at which the force starts [mm].

    Returns
    -------
    ndarray
        Force [N], the shape of ``z_mm``.
    """
    z = np.asarray(z_mm, float)
    return stiffness_n_per_mm * np.clip(z - offset_mm, 0.0, None)


def bekker_sand_n(z_mm: ArrayLike, *, exponent: float = SAND_EXPONENT,
                  force_at_20mm_n: float = SAND_FORCE_AT_20MM_N) -> np.ndarray:
    """Bekker pressure-sinkage ``F = F20 (z / 20 mm)^n`` [N] (see module doc).

    Parameters
    ----------
    z_mm : array_like
        Sinkage (compression) [mm]; negative values give 0.
    exponent : float
        Bekker sinkage exponent n [-] (dry sand: 1.1).
    force_at_20mm_n : float
        Force at 20 mm [N].

    Returns
    -------
    ndarray
        Force [N], the shape of ``z_mm``.
    """
    z = np.clip(np.asarray(z_mm, float), 0.0, None)
    return force_at_20mm_n * (z / 20.0) ** exponent


def grass_on_soil_n(z_mm: ArrayLike, *, turf_mm: float = 6.0, turf_n_per_mm: float = 4.0,
                    soil_exponent: float = 0.8, force_at_20mm_n: float = 220.0) -> np.ndarray:
    """Turf layer then soil [N]: linear and soft through the turf, Bekker beyond it.

    Parameters
    ----------
    z_mm : array_like
        Compression [mm]; negative values give 0.
    turf_mm : float
        Turf thickness [mm].
    turf_n_per_mm : float
        Turf stiffness [N/mm].
    soil_exponent : float
        Bekker exponent of the soil [-].
    force_at_20mm_n : float
        Force at 20 mm [N].

    Returns
    -------
    ndarray
        Force [N], the shape of ``z_mm``.
    """
    z = np.clip(np.asarray(z_mm, float), 0.0, None)
    turf = turf_n_per_mm * np.minimum(z, turf_mm)
    f_turf = turf_n_per_mm * turf_mm
    soil_depth = 20.0 - turf_mm
    soil = (force_at_20mm_n - f_turf) * (np.clip(z - turf_mm, 0, None) / soil_depth) ** soil_exponent
    return turf + soil


@dataclass(frozen=True)
class TerrainCurve:
    """A desired force-displacement curve (lookup table).

    Attributes
    ----------
    name : str
        Curve name (C1-C4, a library entry or the CSV file's stem).
    z_mm : ndarray, shape (n,)
        Increasing compressions [mm], starting at 0, spanning at least 1 mm, at most 100 mm.
    force_n : ndarray, shape (n,)
        Desired force at each compression [N], >= 0.
    description : str
        One line on what the curve represents (a CSV file's first comment line).
    """

    name: str
    z_mm: np.ndarray
    force_n: np.ndarray
    description: str = ""

    def __post_init__(self) -> None:
        z = np.asarray(self.z_mm, float)
        f = np.asarray(self.force_n, float)
        where = f"curve {self.name!r}"
        if z.ndim != 1 or z.shape != f.shape or z.size < 2:
            raise PneuhapticError(f"{where}: expected at least 2 points of z_mm and force_N of equal length")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(f))):
            raise PneuhapticError(f"{where}: z_mm and force_N must be finite (found NaN/inf)")
        if np.any(np.diff(z) <= 0):
            i = int(np.argmax(np.diff(z) <= 0)) + 1
            raise PneuhapticError(f"{where}: z_mm must increase; point {i} ({z[i]} mm) follows "
                                  f"{z[i - 1]} mm")
        if np.any(f < 0):
            raise PneuhapticError(f"{where}: force_N must be >= 0 (found {f.min():.4g} N)")
        if z[0] > 0 or z[-1] < 1.0:
            raise PneuhapticError(f"{where}: z_mm must start at 0 mm and span at least 1 mm "
                                  f"(found {z[0]:.4g} to {z[-1]:.4g} mm)")
        if z[-1] > 100:
            raise PneuhapticError(f"{where}: z_mm reaches {z[-1]:.4g} mm; is the column in um or m?")
        object.__setattr__(self, "z_mm", z)
        object.__setattr__(self, "force_n", f)

    def force_at(self, z_mm: ArrayLike) -> np.ndarray:
        """Desired force at compression(s), linear between points, the last segment extrapolated.

        Parameters
        ----------
        z_mm : array_like
            Compression [mm]; at or below 0 the first force is returned.

        Returns
        -------
        ndarray
            Desired force [N], the shape of ``z_mm``.
        """
        z = np.asarray(z_mm, float)
        f = np.interp(z, self.z_mm, self.force_n)
        hi = z > self.z_mm[-1]
        if np.any(hi):
            slope = (self.force_n[-1] - self.force_n[-2]) / (self.z_mm[-1] - self.z_mm[-2])
            f = np.where(hi, self.force_n[-1] + slope * (z - self.z_mm[-1]), f)
        return np.where(z <= 0, self.force_n[0], f)

    def extended(self, z_max_mm: float = 25.0) -> TerrainCurve:
        """The table extended linearly to ``z_max_mm`` (for the controller's lookup).

        Parameters
        ----------
        z_max_mm : float
            Compression the table must reach [mm]; a longer table is returned unchanged.

        Returns
        -------
        TerrainCurve
        """
        if self.z_mm[-1] >= z_max_mm:
            return self
        z = np.append(self.z_mm, z_max_mm)
        return TerrainCurve(self.name, z, self.force_at(z), self.description)

    @classmethod
    def from_csv(cls, path: str | Path, name: str | None = None, *,
                 columns: dict[str, str] | None = None) -> TerrainCurve:
        """Read a curve from a table with a compression and a force column.

        The columns follow the log convention (a unit suffix on each name: ``z_mm`` or
        ``z_m``, ``force_N`` or ``force_kN``); ``#`` lines are comments, and a first ``#``
        line becomes the description.

        Parameters
        ----------
        path : str or Path
            CSV (or Parquet, MAT) file: compression [mm or m] and desired force [N or kN].
        name : str, optional
            Curve name; default the file's stem.
        columns : dict of str to str, optional
            Renames ``{"old": "new"}`` for other column names (``--curve-columns``).

        Returns
        -------
        TerrainCurve

        Raises
        ------
        PneuhapticError
            Missing file or column, non-numeric values, or a table that is not a curve.
        """
        p = Path(path)
        if not p.exists():
            raise PneuhapticError(f"{p}: curve file not found")
        z, f = read_curve_table(p, columns=columns)
        if np.abs(f).max(initial=0.0) > MAX_CURVE_FORCE_N:
            raise PneuhapticError(f"{p}: force_N reaches {np.abs(f).max():.3g} N: expected at most "
                                  f"{MAX_CURVE_FORCE_N:g} N (a foot on a bladder; kN or mN "
                                  "written as N?)")
        desc = ""
        if p.suffix.lower() == ".csv":
            lines = p.read_text(errors="replace").splitlines()
            if lines and lines[0].startswith("#"):
                desc = lines[0].lstrip("# ").strip()
        return cls(name or p.stem, z, f, desc)


def library() -> dict[str, TerrainCurve]:
    """Every curve shipped in ``terrain/data`` (read once per process).

    Returns
    -------
    dict of str to TerrainCurve
        Library name -> curve (a new dict; the curves' arrays are read-only, shared).
    """
    return dict(_library())


@functools.lru_cache(maxsize=1)
def _library() -> dict[str, TerrainCurve]:
    out = {}
    data = resources.files("pneuhaptic.terrain") / "data"
    for entry in sorted(data.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".csv"):
            with resources.as_file(entry) as path:
                curve = TerrainCurve.from_csv(path)
            curve.z_mm.flags.writeable = False
            curve.force_n.flags.writeable = False
            out[curve.name] = curve
    return out


PAPER_CURVES = {"C1": "concrete_foam_sole", "C2": "beside_stone", "C3": "dry_sand",
                "C4": "stiff_offset"}
"""The paper's curve names and their library entries."""


def get_curve(name: str, *, columns: dict[str, str] | None = None) -> TerrainCurve:
    """A curve by paper name (C1-C4), library name, or path to a CSV file.

    Parameters
    ----------
    name : str
        ``"C1"``-``"C4"`` (any case), a :func:`library` name, or a CSV file
        (:meth:`TerrainCurve.from_csv`).
    columns : dict of str to str, optional
        Column renames for a curve file (see :meth:`TerrainCurve.from_csv`).

    Returns
    -------
    TerrainCurve

    Raises
    ------
    PneuhapticError
        For a name that is none of these (the message lists the library).
    """
    lib = library()
    key = PAPER_CURVES.get(name.upper(), name) if len(name) == 2 else name
    if key in lib:
        c = lib[key]
        return TerrainCurve(name if name in PAPER_CURVES else c.name, c.z_mm, c.force_n,
                            c.description)
    if name.endswith(".csv") or Path(name).exists():
        return TerrainCurve.from_csv(name, columns=columns)
    raise PneuhapticError(f"unknown curve {name!r}; expected C1-C4, one of {sorted(lib)}, or a "
                          "CSV file with z_mm, force_N")
