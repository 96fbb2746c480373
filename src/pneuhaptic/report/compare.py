"""The ``compare`` figure: a log's channel and a model's prediction of it, with the residual.

The upper panel draws the prediction first and the measurement on top of it; the lower one
the residual (measured - predicted). The title names the model, what the log is to the
model (:data:`pneuhaptic.ident.compare_checks.ROLE_WORDS`: the fitted log, a consistency
check, or a held-out log, a validation) and the fit.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from ..ident.compare_checks import ROLE_WORDS
from ..io.column_units import ColumnUnit

MEASURED_COLOR = "#ff8c1a"
PREDICTED_COLOR = "#222222"

_KIND_TITLE = {"force": "eq. 4 force model", "flow": "flow map (eqs. 6-7)", "sweep": "eq. 8 pressure loop"}


def compare_title(comparison: Any, role: str = "unknown") -> str:
    """The figure title: the model, what the log is to it, and the fit.

    For example ``"eq. 4 force model on the held-out log (validation): fit 91.3 %"``.

    Parameters
    ----------
    comparison : pneuhaptic.ident.compare.Comparison
        The scored prediction.
    role : {"fitted", "held-out", "unknown"}
        What the log is to the model (:func:`pneuhaptic.ident.compare_checks.provenance`).

    Returns
    -------
    str
    """
    c = comparison
    return (f"{_KIND_TITLE.get(c.kind, c.kind)} on the {ROLE_WORDS.get(role, role)}: "
            f"fit {c.fit_pct:.1f} %")


def _thin(n: int, max_points: int) -> int:
    return max(1, int(np.ceil(n / max_points)))


def plot_compare(ax: Axes, comparison: Any, *, title: str | None = None, role: str = "unknown",
                 max_points: int = 20000) -> Axes:
    """Draw the prediction and, on top of it, the measured channel over time.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    comparison : pneuhaptic.ident.compare.Comparison
        ``x`` (time [s] or sample), ``measured`` and ``predicted`` (in ``unit``),
        ``channel``, ``kind``, ``fit_pct`` [%], ``rmse``.
    title : str, optional
        Axes title (default: :func:`compare_title`).
    role : {"fitted", "held-out", "unknown"}
        What the log is to the model, for the default title.
    max_points : int
        At most this many samples are drawn (evenly thinned).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    c = comparison
    step = _thin(c.measured.size, max_points)
    x = c.x[::step]
    ax.plot(x, c.predicted[::step], "-", lw=1.0, color=PREDICTED_COLOR, zorder=2,
            label=f"predicted (RMSE {c.rmse:.3g} {c.unit})")
    ax.plot(x, c.measured[::step], ".", ms=1.5, color=MEASURED_COLOR, zorder=3, label="measured")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ColumnUnit.of(c.channel).label or f"{c.channel} [{c.unit}]")
    ax.set_title(title or compare_title(c, role), fontsize="medium")
    ax.legend(loc="best", fontsize="small", markerscale=6)
    ax.grid(True, alpha=0.3)
    return ax


def plot_residual(ax: Axes, comparison: Any, *, max_points: int = 20000) -> Axes:
    """Draw the residual (measured - predicted) over time.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    comparison : pneuhaptic.ident.compare.Comparison
        The scored prediction.
    max_points : int
        At most this many samples are drawn.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    c = comparison
    step = _thin(c.measured.size, max_points)
    ax.axhline(0.0, color=PREDICTED_COLOR, lw=0.8)
    ax.plot(c.x[::step], (c.measured - c.predicted)[::step], ".", ms=1.5, color=MEASURED_COLOR)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"residual [{c.unit}]")
    ax.grid(True, alpha=0.3)
    return ax


def compare_figure(comparison: Any, path: str | Path, *, role: str = "unknown") -> Path:
    """Write the overlay and residual panels (PNG or SVG, by the suffix).

    Parameters
    ----------
    comparison : pneuhaptic.ident.compare.Comparison
        The scored prediction.
    path : str or Path
        The figure file.
    role : {"fitted", "held-out", "unknown"}
        What the log is to the model (the title).

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.figure import Figure

    from .figures import save_figure

    fig = Figure(figsize=(8, 5.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    plot_compare(top, comparison, role=role)
    top.set_xlabel("")
    plot_residual(bottom, comparison)
    save_figure(fig, path, layout=False)
    return Path(path)


def comparisons_figure(items: list[tuple[Any, str]], path: str | Path) -> Path:
    """Several comparisons in one figure: a row each, the overlay beside its residual.

    Parameters
    ----------
    items : list of (pneuhaptic.ident.compare.Comparison, str)
        Each scored prediction and its panel's title.
    path : str or Path
        The figure file (PNG or SVG, by the suffix).

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.figure import Figure

    from .figures import save_figure

    fig = Figure(figsize=(9, 2.6 * max(len(items), 1)), layout="constrained")
    axes = fig.subplots(max(len(items), 1), 2, squeeze=False, width_ratios=(3, 1))
    for (c, title), (left, right) in zip(items, axes, strict=False):
        plot_compare(left, c, title=title, max_points=12000)
        plot_residual(right, c, max_points=12000)
        right.set_title("measured - predicted", fontsize="medium")
    save_figure(fig, path, layout=False)
    return Path(path)
