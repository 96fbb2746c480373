"""The calibration report: each log overlaid with the calibrated twin's run of it.

:func:`plot_replay` draws one log segment and the twin's replay of it on an axis;
:func:`write_report` writes one PNG per experiment (its segments in a grid) and an
``index.html`` with the residuals, the fitted values with their standard deviations, and
the parameters the logs did not determine (with what each is confounded with, and the
combinations the logs do determine).
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..io.atomic import write_text_atomic
from ..workflows.calibrate import Calibration
from ..workflows.calibrate_replay import Replay
from ..workflows.calibrate_sim import quiet, run_replay
from .figures import save_figure

UNITS = {"force_N": "force [N]", "pressure_psi": "pressure [psi gauge]", "flow_lpm": "flow [L/min]"}
MAX_PANELS = 6
"""Segments drawn per experiment (evenly spread) [-]."""


def plot_replay(ax: Axes, replay: Replay, twin_y: np.ndarray, *, title: str | None = None) -> Axes:
    """One log segment (grey) and the calibrated twin's replay of it (blue).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axis.
    replay : Replay
        The log segment.
    twin_y : ndarray, shape (replay.n,)
        The twin's channel [unit of ``replay.channel``].
    title : str, optional
        Axis title (default: the segment's label).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax.plot(replay.time_s, np.where(replay.mask, replay.target, np.nan), color="0.6", lw=0.8,
            label="log", rasterized=True)
    ax.plot(replay.time_s, twin_y, color="C0", lw=1.0, label="calibrated twin")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(UNITS.get(replay.channel, replay.channel))
    ax.set_title(title or replay.label, fontsize=9)
    return ax


def _figure(replays: list[Replay], cal: Calibration, path: Path) -> Path:
    idx = np.unique(np.round(np.linspace(0, len(replays) - 1, min(MAX_PANELS, len(replays))))
                    .astype(int))
    cols = min(3, idx.size)
    rows = math.ceil(idx.size / cols)
    fig = Figure(figsize=(4.2 * cols, 2.8 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    twin = quiet(cal.params)
    for ax, i in zip(axes.flat, idx, strict=False):
        plot_replay(ax, replays[i], run_replay(replays[i], [twin])[0])
    for ax in list(axes.flat)[idx.size:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    return save_figure(fig, path, svg=False)


def _rows(items: list[tuple[Any, ...]]) -> str:
    return "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                   for row in items)


def write_report(cal: Calibration, folder: str | Path) -> Path:
    """Write the overlay figures and ``index.html``.

    Parameters
    ----------
    cal : Calibration
        The calibration (its replays and calibrated twin).
    folder : str or Path
        Output folder (created).

    Returns
    -------
    Path
        The HTML page.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figs = [(name, _figure(reps, cal, folder / f"{name}.png"))
            for name, reps in cal.replays.items() if reps]
    unid = set(cal.unidentified)
    fitted = [(s.name, k, f"{v:.5g}", f"{s.std[k]:.3g}", f"{s.start[k]:.5g}",
               ("no" if k in unid else "yes")
               + (f" (confounded with {', '.join(s.confounded[k])})" if s.confounded.get(k) else ""))
              for s in cal.stages for k, v in s.values.items()]
    combos = [(k, f"{c['value']:.5g}", f"{c['std']:.3g}", " + ".join(c["parts"]),
               "yes" if c["identified"] else "no") for k, c in cal.combinations.items()]
    res = [(k, f"{v:.4g}") for k, v in cal.residuals.items()]
    parts = ["<html><head><meta charset='utf-8'><title>pneuhaptic calibrate</title></head><body>",
             "<h1>Calibrated twin</h1>",
             f"<p>{len(cal.stages)} stage(s) in {cal.elapsed_s:.1f} s. Residual: RMS of the "
             "twin's replay minus the log (force N, pressure psi, flow L/min); fitted to these "
             "logs, so a consistency check.</p>",
             "<h2>Residuals</h2><table border=1><tr><th>log</th><th>RMS</th></tr>",
             _rows(res), "</table>",
             "<h2>Fitted parameters</h2><table border=1><tr><th>stage</th><th>parameter</th>"
             "<th>fitted</th><th>std (lower bound)</th><th>start</th><th>identified</th></tr>",
             _rows(fitted), "</table>"]
    if combos:
        parts += ["<h2>Identified combinations</h2><p>Confounded parameters: the logs determine "
                  "these sums, not the split.</p><table border=1><tr><th>combination</th>"
                  "<th>value</th><th>std (lower bound)</th><th>sum of</th><th>identified</th></tr>",
                  _rows(combos), "</table>"]
    if cal.not_calibrated:
        parts += ["<h2>Not calibrated (log missing)</h2><table border=1>",
                  _rows(sorted(cal.not_calibrated.items())), "</table>"]
    if cal.holdout:
        parts.append(f"<h2>Held-out tracking log</h2><p>fit {cal.holdout['fit_pct']:.1f} %, RMS "
                     f"error {cal.holdout['rmse_N']:.3g} N (not fitted).</p>")
    for name, path in figs:
        parts.append(f"<h2>{html.escape(name)}</h2><img src='{path.name}' alt='{name} overlay'>")
    parts.append("</body></html>")
    page = folder / "index.html"
    write_text_atomic(page, "\n".join(parts))
    return page


__all__ = ["plot_replay", "write_report"]
