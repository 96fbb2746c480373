"""Figures of the paper as files: a :class:`~matplotlib.figure.Figure` per figure (no pyplot
state, no display), drawn by :mod:`pneuhaptic.report.plots` and written by :func:`save_figure`
as PNG and, beside it, SVG.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from ..io.atomic import save_figure as _save_atomic
from ..models.workspace import Workspace
from ..terrain.curves import TerrainCurve
from ..workflows.evaluate import CaseResult
from . import plots
from .bode import plot_bode
from .sections import describe_runs

DPI = 110
#: Width of the single-panel figures [in]: 616 px at :data:`DPI`, so their text stays
#: legible when a phone scales them to its width.
WIDTH_IN = 5.6


def save_figure(fig: Figure, path: str | Path, *, layout: bool = True, svg: bool = True) -> Path:
    """Write ``fig`` as PNG (or the suffix's format) and, beside a PNG, SVG.

    Dense data layers drawn with ``rasterized=True`` stay bitmaps in the SVG.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        File to write; parent folders are created.
    layout : bool, optional
        Lay the figure out with ``tight_layout`` first (``False`` when the caller did).
    svg : bool, optional
        Also write the SVG beside a PNG.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if layout:
        fig.tight_layout()
    _save_atomic(fig, path, dpi=DPI)
    if svg and path.suffix.lower() == ".png":
        _save_atomic(fig, path.with_suffix(".svg"), dpi=DPI)
    return path


def force_figure(frame: pd.DataFrame, model: Any, path: str | Path, *,
                 title: str = "Fig. 5: force model F(z, P)") -> Path:
    """Fig. 5 as a file (see :func:`pneuhaptic.report.plots.plot_force`).

    Parameters
    ----------
    frame : pandas.DataFrame
        Force-test log (``z_mm`` [mm], ``pressure_psi`` [psi gauge], ``force_N`` [N]).
    model : pneuhaptic.ident.force.PolynomialForceModel
        Fitted force model.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str, optional
        Axes title.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(WIDTH_IN, 4.0))
    plots.plot_force(fig.subplots(), frame, model, title=title)
    return save_figure(fig, path)


def flow_figure(model: Any, path: str | Path, *, paper_map: Any = None,
                title: str | None = None) -> Path:
    """Fig. 6 (outlet) or Fig. 7 (inlet) as a file (see :func:`~pneuhaptic.report.plots.plot_flow`).

    Parameters
    ----------
    model : pneuhaptic.ident.flow.PowerFlowModel
        Fitted flow map.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    paper_map : pneuhaptic.models.flow.FlowMap, optional
        The paper's map, drawn dashed.
    title : str, optional
        Axes title.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(WIDTH_IN, 3.8))
    plots.plot_flow(fig.subplots(), model, paper_map=paper_map, title=title)
    return save_figure(fig, path)


def bandwidth_figure(fits: Mapping[str, Any], path: str | Path, *,
                     title: str = "Fig. 8: closed-loop pressure response",
                     paper_fit: Mapping[str, float] | None = None) -> Path:
    """Fig. 8 as a file: gain and phase (see :func:`~pneuhaptic.report.bode.plot_bode`).

    Parameters
    ----------
    fits : mapping of str to pneuhaptic.ident.sweep.SecondOrderFit
        Legend label -> fitted second-order model.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str, optional
        Axes title.
    paper_fit : mapping of str to float, optional
        The paper's eq. 8 to overlay (``zeta``, ``wn_rad_s``, ``bandwidth_hz``).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(WIDTH_IN, 5.6))
    ax_mag, ax_phase = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    plot_bode(ax_mag, ax_phase, fits, title=title, paper_fit=paper_fit)
    return save_figure(fig, path)


def workspace_figure(workspace: Workspace, curves: Mapping[str, TerrainCurve], path: str | Path, *,
                     title: str = "Fig. 11: haptic workspace and the desired curves") -> Path:
    """Fig. 11 as a file (see :func:`~pneuhaptic.report.plots.plot_workspace`).

    Parameters
    ----------
    workspace : pneuhaptic.models.workspace.Workspace
        Force band [N] over compression [mm].
    curves : mapping of str to pneuhaptic.terrain.curves.TerrainCurve
        Legend label -> desired curve.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str, optional
        Axes title.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(WIDTH_IN, 3.8))
    plots.plot_workspace(fig.subplots(), workspace, curves, title=title)
    return save_figure(fig, path)


def tracking_grid_figure(workspace: Workspace, results: Sequence[CaseResult], path: str | Path, *,
                         title: str | None = None, columns: int | None = None) -> Path:
    """Fig. 12 as a file: one :func:`~pneuhaptic.report.plots.plot_tracking` panel per curve
    and rate, with a legend of the colours.

    Parameters
    ----------
    workspace : pneuhaptic.models.workspace.Workspace
        Force band [N] over compression [mm] of the controller's force model.
    results : sequence of pneuhaptic.workflows.evaluate.CaseResult
        The evaluation runs.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str, optional
        Figure title (default: ``"Fig. 12: "`` and :func:`describe_runs` of ``results``).
    columns : int, optional
        Panels per row, filled curve by curve (a narrow layout for phones); default: the
        paper's grid, one row per curve and one column per rate. The narrow layout has
        smaller panels, a wrapped title and no SVG.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    curves = list(dict.fromkeys(r.curve for r in results))
    rates = sorted({r.rate_mm_s for r in results})
    cells = [(c, rate) for c in curves for rate in rates]
    ncol = len(rates) if columns is None else max(1, min(columns, len(cells)))
    nrow = max(1, -(-len(cells) // ncol))
    narrow = columns is not None
    heading = title or f"Fig. 12: {describe_runs(results)}"
    if narrow:
        heading = "\n".join(textwrap.wrap(heading, 22 * ncol))
    legend_rows = 3 if narrow else 1
    # fixed margins [in] instead of tight_layout (which costs a second on a 4 x 4 grid)
    pw, ph = (1.85, 1.55) if narrow else (2.6, 2.2)
    left, right, gap_w, gap_h = 0.5, 0.12, 0.12, 0.32
    top = 0.25 + 0.17 * (heading.count("\n") + 1) + 0.12
    bottom = 0.55 + 0.17 * legend_rows  # tick labels and x label, then the legend
    width = left + right + ncol * pw + (ncol - 1) * gap_w
    height = top + bottom + nrow * ph + (nrow - 1) * gap_h
    fig = Figure(figsize=(width, height))
    axes = fig.subplots(nrow, ncol, squeeze=False, sharex=True, sharey=True, gridspec_kw={
        "left": left / width, "right": 1 - right / width, "top": 1 - top / height,
        "bottom": bottom / height, "wspace": gap_w / pw, "hspace": gap_h / ph})
    by = {(r.curve, r.rate_mm_s): r for r in results}
    for k, (c, rate) in enumerate(cells):
        i, j = divmod(k, ncol)
        last = i == nrow - 1 or k + ncol >= len(cells)
        plots.plot_tracking(axes[i][j], workspace, by.get((c, rate)), curve=c, rate_mm_s=rate,
                            xlabel=last, ylabel=j == 0, title_size=7.5 if narrow else 8.0)
        if last:  # also above an empty cell of the last row
            axes[i][j].xaxis.set_tick_params(labelbottom=True)
    for k in range(len(cells), nrow * ncol):
        axes[k // ncol][k % ncol].set_visible(False)
    fig.suptitle(heading, fontsize=9 if narrow else 10, y=1 - 0.12 / height, va="top")
    fig.legend(handles=plots.tracking_legend_handles(), loc="lower center", fontsize=8,
               ncol=1 if narrow else 3, frameon=False, bbox_to_anchor=(0.5, 0.04 / height))
    return save_figure(fig, path, layout=False, svg=not narrow)


def time_response_figure(result: CaseResult, path: str | Path, *, title: str,
                         svg: bool = True) -> Path:
    """Fig. 13 or 14 as a file (see :func:`~pneuhaptic.report.plots.plot_time_response`).

    Parameters
    ----------
    result : pneuhaptic.workflows.evaluate.CaseResult
        The run to plot.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str
        Title of the upper panel.
    svg : bool, optional
        Also write the SVG beside the PNG.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(WIDTH_IN, 4.2))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    plots.plot_time_response(a1, a2, result, title=title)
    return save_figure(fig, path, svg=svg)


def time_response_figures(results: Sequence[CaseResult], folder: str | Path, *,
                          curves: Sequence[str] | None = None) -> dict[str, tuple[Path, str]]:
    """Time responses: the paper's Figs. 13 and 14 and the same plot for the other curves.

    Figs. 13 and 14 are the runs :func:`~pneuhaptic.workflows.evaluate.time_response_runs`
    picks (C3 at 2 and 20 mm/s), those present in ``results``. Every other chosen curve gets
    the same plot at its slowest and its fastest evaluated rate.

    Parameters
    ----------
    results : sequence of pneuhaptic.workflows.evaluate.CaseResult
        The sliding-mode evaluation runs.
    folder : str or pathlib.Path
        Folder for ``fig13_c3_2mms.png``, ``fig14_c3_20mms.png`` (SVG beside each) and
        ``time_<curve>_<rate>mms.png`` (PNG only: the page folds them away).
    curves : sequence of str, optional
        Curves that get time responses (default: every evaluated curve); the paper's
        Figs. 13 and 14 are drawn whenever their runs were evaluated.

    Returns
    -------
    dict
        ``"13"`` and ``"14"`` for the paper's figures, ``"<curve> at <rate> mm/s"`` for the
        others, each ``(path, caption)``, in the order curve by curve, slow before fast.
    """
    from .figure_jobs import draw_jobs, time_response_jobs  # it draws with this module

    return draw_jobs(time_response_jobs(results, folder, curves=curves))


def evaluation_figures(workspace: Workspace, results: Sequence[CaseResult], folder: str | Path, *,
                       time_curves: Sequence[str] | None = None) -> dict[str, tuple[Path, str]]:
    """Fig. 12 (the paper's grid and, when it has more than two rates, as ``"12-narrow"`` a
    two-column layout for narrow screens) and the time responses of
    :func:`time_response_figures`.

    Parameters
    ----------
    workspace : pneuhaptic.models.workspace.Workspace
        Band of the controller's force model.
    results : sequence of pneuhaptic.workflows.evaluate.CaseResult
        Sliding-mode evaluation runs.
    folder : str or pathlib.Path
        Folder for the PNG and SVG files.
    time_curves : sequence of str, optional
        Curves that get time responses (default: every evaluated curve).

    Returns
    -------
    dict
        Figure key -> (path, caption).
    """
    from .figure_jobs import draw_jobs, evaluation_jobs  # it draws with this module

    return draw_jobs(evaluation_jobs(workspace, results, folder, time_curves=time_curves))


__all__ = ["bandwidth_figure", "describe_runs", "evaluation_figures", "flow_figure", "force_figure",
           "save_figure", "time_response_figure", "time_response_figures", "tracking_grid_figure",
           "workspace_figure"]
