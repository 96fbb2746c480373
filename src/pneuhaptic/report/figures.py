"""Figures of the paper as files: a :class:`~matplotlib.figure.Figure` per figure (no pyplot
state, no display), drawn by :mod:`pneuhaptic.report.plots` and written by :func:`save_figure`
as PNG and, beside it, SVG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from ..experiments.evaluate import CaseResult, time_response_runs
from ..models.workspace import Workspace
from ..terrain.curves import TerrainCurve
from . import plots

DPI = 110


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG (or the suffix's format) and, beside a PNG, SVG.

    Dense data layers drawn with ``rasterized=True`` stay bitmaps in the SVG.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (laid out with ``tight_layout`` before writing).
    path : str or pathlib.Path
        File to write; parent folders are created.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    if path.suffix.lower() == ".png":
        fig.savefig(path.with_suffix(".svg"), dpi=DPI)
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
    fig = Figure(figsize=(6.4, 4.4))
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
    fig = Figure(figsize=(6.4, 4.2))
    plots.plot_flow(fig.subplots(), model, paper_map=paper_map, title=title)
    return save_figure(fig, path)


def bandwidth_figure(fits: Mapping[str, Any], path: str | Path, *,
                     title: str = "Fig. 8: closed-loop pressure response") -> Path:
    """Fig. 8 as a file (see :func:`~pneuhaptic.report.plots.plot_bandwidth`).

    Parameters
    ----------
    fits : mapping of str to pneuhaptic.ident.sweep.SecondOrderFit
        Legend label -> fitted second-order model.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str, optional
        Axes title.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(6.4, 4.2))
    plots.plot_bandwidth(fig.subplots(), fits, title=title)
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
    fig = Figure(figsize=(6.4, 4.2))
    plots.plot_workspace(fig.subplots(), workspace, curves, title=title)
    return save_figure(fig, path)


def tracking_grid_figure(workspace: Workspace, results: Sequence[CaseResult], path: str | Path, *,
                         title: str = "Fig. 12: force tracking on the four curves") -> Path:
    """Fig. 12 as a file: one :func:`~pneuhaptic.report.plots.plot_tracking` panel per curve
    (rows) and rate (columns).

    Parameters
    ----------
    workspace : pneuhaptic.models.workspace.Workspace
        Force band [N] over compression [mm] of the controller's force model.
    results : sequence of pneuhaptic.experiments.evaluate.CaseResult
        The evaluation runs.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str, optional
        Figure title (the colour legend is appended).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    curves = sorted({r.curve for r in results})
    rates = sorted({r.rate_mm_s for r in results})
    fig = Figure(figsize=(2.6 * len(rates), 2.2 * len(curves)))
    axes = fig.subplots(len(curves), len(rates), squeeze=False, sharex=True, sharey=True)
    by = {(r.curve, r.rate_mm_s): r for r in results}
    for i, c in enumerate(curves):
        for j, rate in enumerate(rates):
            plots.plot_tracking(axes[i][j], workspace, by.get((c, rate)), curve=c, rate_mm_s=rate,
                                xlabel=i == len(curves) - 1, ylabel=j == 0)
    fig.suptitle(title + " (green: workspace, black: desired, orange: measured)", fontsize=9)
    return save_figure(fig, path)


def time_response_figure(result: CaseResult, path: str | Path, *, title: str) -> Path:
    """Fig. 13 or 14 as a file (see :func:`~pneuhaptic.report.plots.plot_time_response`).

    Parameters
    ----------
    result : pneuhaptic.experiments.evaluate.CaseResult
        The run to plot.
    path : str or pathlib.Path
        PNG to write (SVG beside it).
    title : str
        Title of the upper panel.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(6.4, 4.6))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    plots.plot_time_response(a1, a2, result, title=title)
    return save_figure(fig, path)


def time_response_figures(results: Sequence[CaseResult], folder: str | Path) -> dict[str, tuple[Path, str]]:
    """Figs. 13 and 14 for the runs :func:`~pneuhaptic.experiments.evaluate.time_response_runs`
    picks (C3 at 2 and 20 mm/s), those present in ``results``.

    Parameters
    ----------
    results : sequence of pneuhaptic.experiments.evaluate.CaseResult
        The sliding-mode evaluation runs.
    folder : str or pathlib.Path
        Folder for ``fig13_c3_2mms.png`` and ``fig14_c3_20mms.png`` (SVG beside).

    Returns
    -------
    dict
        ``{"13": (path, caption), "14": (path, caption)}`` for the figures written.
    """
    made: dict[str, tuple[Path, str]] = {}
    for no, r in time_response_runs(results):
        name = f"fig{no}_{r.curve.lower()}_{r.rate_mm_s:g}mms.png"
        path = time_response_figure(r, Path(folder) / name,
                                    title=f"Fig. {no}: {r.curve} at {r.rate_mm_s:g} mm/s")
        made[str(no)] = (path, f"Fig. {no}: desired flow, desired and measured force against "
                               f"time for {r.curve} at {r.rate_mm_s:g} mm/s.")
    return made


def evaluation_figures(workspace: Workspace, results: Sequence[CaseResult],
                       folder: str | Path) -> dict[str, tuple[Path, str]]:
    """Fig. 12 and, where their runs were evaluated, Figs. 13 and 14.

    Parameters
    ----------
    workspace : pneuhaptic.models.workspace.Workspace
        Band of the controller's force model.
    results : sequence of pneuhaptic.experiments.evaluate.CaseResult
        Sliding-mode evaluation runs.
    folder : str or pathlib.Path
        Folder for the PNG and SVG files.

    Returns
    -------
    dict
        Figure number -> (path, caption).
    """
    made = {"12": (tracking_grid_figure(workspace, results, Path(folder) / "fig12_tracking.png"),
                   "Fig. 12: sliding-mode tracking of C1-C4 at 2, 4, 8 and 20 mm/s.")}
    made.update(time_response_figures(results, folder))
    return made


__all__ = ["bandwidth_figure", "evaluation_figures", "flow_figure", "force_figure", "save_figure",
           "time_response_figure", "time_response_figures", "tracking_grid_figure", "workspace_figure"]
