"""The ``compare`` figure: a held-out log's channel and a model's prediction of it."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes

MEASURED_COLOR = "#ff8c1a"
PREDICTED_COLOR = "#222222"

_KIND_TITLE = {"force": "eq. 4 force model", "flow": "flow map (eqs. 6-7)", "sweep": "eq. 8 pressure loop"}


def plot_compare(ax: Axes, comparison: Any, *, title: str | None = None, max_points: int = 20000) -> Axes:
    """Draw the measured channel and its prediction over time, with the fit in the legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    comparison : pneuhaptic.ident.compare.Comparison
        ``x`` (time [s] or sample), ``measured`` and ``predicted`` (in ``unit``),
        ``channel``, ``kind``, ``fit_pct`` [%], ``rmse``.
    title : str, optional
        Axes title (default: the model and its fit).
    max_points : int
        At most this many samples are drawn (evenly thinned).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    c = comparison
    step = max(1, int(np.ceil(c.measured.size / max_points)))
    x = c.x[::step]
    ax.plot(x, c.measured[::step], ".", ms=1.5, color=MEASURED_COLOR, label=f"measured {c.channel}")
    ax.plot(x, c.predicted[::step], "-", lw=1.0, color=PREDICTED_COLOR,
            label=f"predicted: fit {c.fit_pct:.1f} %, RMSE {c.rmse:.3g} {c.unit}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{c.channel} [{c.unit}]")
    ax.set_title(title or f"{_KIND_TITLE.get(c.kind, c.kind)} on a held-out log")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax
