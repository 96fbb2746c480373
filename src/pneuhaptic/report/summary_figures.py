"""The reproduction's tables as figures: Table 1 as grouped bars per controller with the
paper's means as markers, and the identified parameters against the paper as a forest plot.

Both read the results document (``results.json``); ``plot_*(ax, doc)`` draw on given axes
and ``*_figure(doc, path)`` write the file (:func:`~pneuhaptic.report.figures.save_figure`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .controllers import CONTROLLER_NAMES
from .figures import WIDTH_IN, save_figure
from .tables import summary_rows


def _tables(doc: Mapping[str, Any]) -> dict[str, Any]:
    """Controller name -> Table 1 (``controllers``, else the sliding mode's ``table1``)."""
    return dict(doc.get("controllers") or {}) or {"smc": doc["table1"]}


def plot_table1_bars(axes: Any, doc: Mapping[str, Any]) -> None:
    """Per curve (one axes each): mean ``|F - F_des|`` [N] per rate, one bar per controller
    (whisker: the standard deviation), the paper's mean as a black diamond.

    Parameters
    ----------
    axes : sequence of matplotlib.axes.Axes
        One per curve, in the order of ``doc["table1"]``.
    doc : mapping
        The results document.
    """
    tabs, paper = _tables(doc), doc["paper"]["table1"]
    names = list(tabs)
    width = 0.8 / max(len(names), 1)
    for ax, curve in zip(axes, list(doc["table1"]), strict=False):
        rates = sorted({r for t in tabs.values() for r in t.get(curve, {})}, key=float)
        x = np.arange(len(rates))
        for k, n in enumerate(names):
            cells = [tabs[n].get(curve, {}).get(r) for r in rates]
            mean = [c["mean_N"] if c else np.nan for c in cells]
            std = [c["std_N"] if c else np.nan for c in cells]
            ax.bar(x - 0.4 + width * (k + 0.5), mean, width, yerr=std, color=f"C{k}",
                   error_kw={"lw": 0.7, "capsize": 1.5}, label=CONTROLLER_NAMES.get(n, n))
        ref = [paper.get(curve, {}).get(r) for r in rates]
        ax.plot(x, [p["mean_N"] if p else np.nan for p in ref], "D", color="k", ms=5,
                label="paper's mean")
        ax.set_xticks(x, [f"{float(r):g}" for r in rates])
        ax.set_title(curve, fontsize=9)
        ax.set_xlabel("compression rate [mm/s]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("mean tracking error |F - F_des| [N]", fontsize=8)


def table1_bars_figure(doc: Mapping[str, Any], path: str | Path) -> Path:
    """Table 1 as grouped bars, one panel per curve (see :func:`plot_table1_bars`).

    Parameters
    ----------
    doc : mapping
        The results document.
    path : str or pathlib.Path
        PNG to write (SVG beside it).

    Returns
    -------
    pathlib.Path
    """
    curves = list(doc["table1"])
    ncol = min(2, len(curves))
    nrow = -(-len(curves) // ncol)
    fig = Figure(figsize=(WIDTH_IN, 2.3 * nrow + 0.9))
    axes = fig.subplots(nrow, ncol, squeeze=False, sharey=True)
    flat = list(axes.flat)
    plot_table1_bars(flat, doc)
    for ax in flat[len(curves):]:
        ax.set_visible(False)
    for ax in flat[ncol:len(curves)]:
        ax.set_ylabel("")
    handles, labels = flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.1 if len(labels) > 3 else 0.06, 1, 1))
    return save_figure(fig, path, layout=False)


FOREST_RANGE = (0.05, 20.0)
"""Ratio axis of the forest plot [-]; an interval reaching past it ends in an arrow."""


def plot_forest(ax: Axes, doc: Mapping[str, Any]) -> Axes:
    """Identified values against the paper's: twin / paper per quantity on a log axis, with
    the twin's 95 % interval as a bar; the paper at 1.

    Quantities whose twin value has the other sign than the paper's are listed at the left
    edge in grey (a ratio below zero has no place on a log axis).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    doc : mapping
        The results document (:func:`~pneuhaptic.report.tables.summary_rows`).

    Returns
    -------
    matplotlib.axes.Axes
    """
    lo_lim, hi_lim = FOREST_RANGE
    rows = [(n, o, p, ci) for n, o, p, ci in summary_rows(dict(doc)) if p]
    y = np.arange(len(rows))[::-1]
    for yi, (_, ours, paper, ci) in zip(y, rows, strict=True):
        ratio = ours / paper
        if ci is not None:
            a, b = sorted((ci[0] / paper, ci[1] / paper))
            ax.plot([max(a, lo_lim), min(b, hi_lim)], [yi, yi], "-", color="C0", lw=2.2,
                    alpha=0.6, solid_capstyle="butt")
            if a < lo_lim:
                ax.plot(lo_lim, yi, "<", color="C0", ms=5)
            if b > hi_lim:
                ax.plot(hi_lim, yi, ">", color="C0", ms=5)
        ax.plot(min(max(ratio, lo_lim), hi_lim), yi, "o", ms=4,
                color="C0" if ci is not None and ratio > 0 else "0.5")
    ax.axvline(1.0, color="k", lw=1.0)
    ax.set_yticks(y, [n for n, *_ in rows], fontsize=7)
    ax.set_xscale("log")
    ax.set_xlim(lo_lim, hi_lim)
    ticks = [0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel("twin value / paper value (log scale; 1: the paper's value)")
    ax.set_title("Identified models against the paper", fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    ax.tick_params(axis="x", labelsize=7)
    return ax


def forest_figure(doc: Mapping[str, Any], path: str | Path) -> Path:
    """The forest plot of :func:`plot_forest` as a file.

    Parameters
    ----------
    doc : mapping
        The results document.
    path : str or pathlib.Path
        PNG to write (SVG beside it).

    Returns
    -------
    pathlib.Path
    """
    n = sum(1 for r in summary_rows(dict(doc)) if r[2])
    fig = Figure(figsize=(WIDTH_IN, 0.9 + 0.2 * n))
    plot_forest(fig.subplots(), doc)
    return save_figure(fig, path)


__all__ = ["FOREST_RANGE", "forest_figure", "plot_forest", "plot_table1_bars", "table1_bars_figure"]
