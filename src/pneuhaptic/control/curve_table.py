"""The desired-force lookup table of Fig. 10, packed into a controller's parameter array.

Layout (:func:`curve_layout`): ``n_points``, then the compressions ``z_m`` [m] (n values,
increasing), then the desired forces ``force_n`` [N] (n values). The offsets of
``n_points`` and ``z_m`` do not depend on n; ``force_n`` starts ``n`` after ``z_m``
(:data:`T`, the enum kernels index with).
"""

from __future__ import annotations

import numpy as np

from ..jit import njit
from ..layout import Layout
from ..terrain.curves import TerrainCurve


def curve_layout(n_points: int) -> Layout:
    """Layout of a lookup table with ``n_points`` points.

    Parameters
    ----------
    n_points : int
        Number of table points (>= 2 for a usable table).

    Returns
    -------
    Layout
        Fields ``n_points`` (1), ``z_m`` (n) [m], ``force_n`` (n) [N].
    """
    return Layout("CURVE", [("n_points", 1), ("z_m", n_points), ("force_n", n_points)])


T = curve_layout(1).enum
"""Offsets that do not depend on the table length (``T.N_POINTS``, ``T.Z_M``)."""


def pack_curve(curve: TerrainCurve) -> np.ndarray:
    """The table of ``curve`` in the layout :func:`curve_layout`.

    Parameters
    ----------
    curve : TerrainCurve
        Desired force [N] against compression [mm].

    Returns
    -------
    ndarray, shape (1 + 2 n,)
    """
    n = int(curve.z_mm.size)
    return curve_layout(n).pack(n_points=n, z_m=curve.z_mm * 1e-3, force_n=curve.force_n)


@njit(cache=True, inline="always")
def lookup(z: float, params: np.ndarray, base: int) -> tuple[float, float]:
    """Desired force and its slope at compression ``z`` by linear interpolation.

    Below the first point the table holds its first value (slope 0); beyond the last it
    extrapolates the last segment.

    Parameters
    ----------
    z : float
        Compression [m].
    params : ndarray
        Array holding a packed table (:func:`pack_curve`) at ``base``.
    base : int
        Offset of the table in ``params``.

    Returns
    -------
    f_des : float
        Desired force [N].
    slope : float
        dF_des/dz [N/m].
    """
    n = int(params[base + T.N_POINTS])
    z0 = base + T.Z_M
    zs = params[z0: z0 + n]
    fs = params[z0 + n: z0 + 2 * n]
    if z <= zs[0]:
        return fs[0], 0.0
    i = int(np.searchsorted(zs, z)) - 1
    if i >= n - 1:
        i = n - 2
    slope = (fs[i + 1] - fs[i]) / (zs[i + 1] - zs[i])
    return fs[i] + slope * (z - zs[i]), slope
