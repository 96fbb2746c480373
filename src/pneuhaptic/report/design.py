"""The design-study report: partial dependence, the Pareto front, the designs reaching 10 Hz.

``plot_*(ax, ...)`` draw on a given axes; :func:`write_design_report` saves the figures
(:func:`~pneuhaptic.report.figures.save_figure`) and an HTML page in the shared report style
(:mod:`pneuhaptic.report.page`) that shows them, with the summary linked as JSON.
Units at this edge: psi gauge, Lohm, Hz, mL, standard mL per compression, N.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from ..io.atomic import write_text_atomic
from ..studies.analysis import GOAL_HZ, ok_rows, pareto, partial_dependence, swept_levers
from ..studies.levers import LEVERS
from .figures import WIDTH_IN, save_figure
from .numbers import sig
from .page import figure, json_link, page
from .page import table as html_table

_METRICS = (("bandwidth_hz", "bandwidth [Hz]", 3), ("track_mean_N", "tracking mean [N]", 3),
            ("track_std_N", "tracking std [N]", 3),
            ("air_ml_per_compression", "air [standard mL/compression]", 3),
            ("switching_hz", "switching [1/s]", 3), ("peak_pressure_psi", "peak [psi gauge]", 3),
            ("sweep_max_hz", "swept to [Hz]", 3))
"""Table columns: (column, heading with unit, significant digits)."""


def lever_label(lever: str) -> str:
    """An axis label in words with the unit: ``"PWM frequency of the valve drivers [Hz]"``.

    Parameters
    ----------
    lever : str
        Lever name (:data:`~pneuhaptic.studies.levers.LEVERS`).

    Returns
    -------
    str
    """
    lv = LEVERS[lever]
    words = lv.doc.split(";")[0].strip() or lever
    return f"{words} [{lv.unit}]"


def plot_partial_dependence(ax: Axes, table: pd.DataFrame, lever: str, *,
                            goal_hz: float = GOAL_HZ, start: float | None = None) -> Axes:
    """Mean (+- sd) bandwidth [Hz] against one lever, with the goal and the starting value.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    table : pandas.DataFrame
        Sweep table.
    lever : str
        Lever name (its unit from :data:`~pneuhaptic.studies.levers.LEVERS`).
    goal_hz : float
        Goal line [Hz].
    start : float, optional
        The starting design's value of the lever (a vertical line).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ok = ok_rows(table)
    ax.scatter(ok[lever], ok["bandwidth_hz"], s=8, alpha=0.3, color="0.5", label="designs",
               rasterized=True)
    pdp = partial_dependence(table, lever)
    ax.errorbar(pdp["value"], pdp["bandwidth_hz"], yerr=pdp["bandwidth_sd_hz"].fillna(0.0),
                marker="o", color="C0", capsize=3, label="mean +- sd (partial dependence)")
    ax.axhline(goal_hz, color="C3", ls="--", lw=1, label=f"{goal_hz:g} Hz goal")
    if start is not None:
        ax.axvline(start, color="k", ls=":", lw=1, label="start")
    ax.set_xlabel(lever_label(lever))
    ax.set_ylabel("bandwidth [Hz]")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)
    return ax


def plot_pareto(ax: Axes, table: pd.DataFrame, *, goal_hz: float = GOAL_HZ,
                ax_track: Axes | None = None) -> Axes:
    """The Pareto front of its three objectives: bandwidth [Hz] against air per compression
    (and, on ``ax_track``, against the tracking error), PWM frequency as the colour.

    The front is non-dominated in bandwidth (max), air (min) and PWM frequency (min)
    together (:func:`~pneuhaptic.studies.analysis.pareto`); seen in one plane, a ringed
    design can look dominated there by a design of higher PWM frequency (its colour).
    Tracking is the goal's constraint: a design counts as reaching the goal when its mean
    error is no worse than the start's (the dashed vertical line on ``ax_track``).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes: bandwidth against air.
    table : pandas.DataFrame
        Sweep table.
    goal_hz : float
        Goal line [Hz].
    ax_track : matplotlib.axes.Axes, optional
        Axes for bandwidth against the mean tracking error [N] (sharing the colour scale);
        with it the legend goes below the figure (a figure with ``layout="constrained"``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    ok = ok_rows(table)
    front = pareto(table)
    start = table[table["n_changes"] == 0]
    norm = Normalize(float(ok["pwm_hz"].min()), float(max(ok["pwm_hz"].max(), ok["pwm_hz"].min() + 1)))
    panels = [(ax, "air_ml_per_compression", "air per compression [standard mL]")]
    if ax_track is not None:
        panels.append((ax_track, "track_mean_N", "mean tracking error |F - F_des| [N]"))
    sc = None
    for a, col, label in panels:
        sc = a.scatter(ok[col], ok["bandwidth_hz"], c=ok["pwm_hz"], s=12, cmap="viridis", norm=norm,
                       rasterized=True)
        a.scatter(front[col], front["bandwidth_hz"], s=40, facecolors="none", edgecolors="C3",
                  label="Pareto front (max bandwidth, min air, min PWM)")
        a.scatter(start[col], start["bandwidth_hz"], marker="*", s=160, color="k", label="start")
        a.axhline(goal_hz, color="C3", ls="--", lw=1, label=f"{goal_hz:g} Hz goal")
        a.set_xlabel(label)
        a.set_ylabel("bandwidth [Hz]")
        a.grid(True, alpha=0.3)
    if ax_track is not None and len(start):
        ax_track.axvline(float(start["track_mean_N"].iloc[0]), color="k", ls="--", lw=1,
                         label="start's error (goal: at or left of it)")
    if sc is not None:
        ax.figure.colorbar(sc, ax=[a for a, _, _ in panels], label="PWM frequency [Hz] (3rd objective)")
    handles, labels = (ax_track or ax).get_legend_handles_labels()
    if ax_track is not None:
        ax.figure.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=7)
    else:
        ax.legend(handles, labels, fontsize=7, loc="lower right")
    return ax


def _cell(v: Any, digits: int) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else sig(v, digits)


def _table_html(rows: pd.DataFrame, levers: list[str]) -> str:
    head = ["levers changed", *[f"{lv} [{LEVERS[lv].unit}]" for lv in levers], *(m[1] for m in _METRICS)]
    body = [[str(int(r["n_changes"])), *[_cell(r[lv], 4) for lv in levers],
             *[_cell(r[c], d) for c, _, d in _METRICS]] for _, r in rows.iterrows()]
    return html_table(head, body, left=0, cls="compact")


GLOSSARY = ("<p class='legend'><b>levers changed</b>: how many levers differ from the starting "
            "design; <b>bandwidth</b>: -3 dB frequency of the closed pressure loop (eq. 8 fitted "
            "to the design's sweep, or read off the measured gains); <b>tracking mean / std</b>: "
            "|F - F_des| over the Table 1 cases the study runs; <b>air</b>: supply air per "
            "compression; <b>switching [1/s]</b>: coil on/off edges per second, inlet plus outlet "
            "drivers (two per PWM period with a duty strictly between 0 and 100 %); <b>peak</b>: "
            "largest true bladder pressure; <b>swept to</b>: the sweep's highest frequency (a "
            "bandwidth above it is extrapolated).</p>")


def write_design_report(table: pd.DataFrame, summary: dict[str, Any], out: str | Path) -> Path:
    """Write ``out/design_report.html`` with its figures (``out/fig_design_*.png``) and the
    summary as ``out/design_summary.json`` (linked, not shown).

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.
    summary : dict
        :func:`~pneuhaptic.studies.analysis.summary` of the table.
    out : str or pathlib.Path
        Folder.

    Returns
    -------
    pathlib.Path
        The HTML page.
    """
    out = Path(out)
    t = table
    levers = swept_levers(t)
    start = t[t["n_changes"] == 0].iloc[0]
    figs = []
    for lv in levers:
        fig = Figure(figsize=(WIDTH_IN, 3.6))
        plot_partial_dependence(fig.add_subplot(), t, lv, start=float(start[lv]))
        figs.append((save_figure(fig, out / f"fig_design_pd_{lv}.png", svg=False),
                     f"Bandwidth against {lv} [{LEVERS[lv].unit}]: every design (grey) and the "
                     "mean +- standard deviation over the other levers (partial dependence)."))
    fig = Figure(figsize=(WIDTH_IN * 1.6, 4.4), layout="constrained")
    a, b = fig.subplots(1, 2, sharey=True)
    plot_pareto(a, t, ax_track=b)
    pareto_fig = (save_figure(fig, out / "fig_design_pareto.png", svg=False, layout=False),
                  "The Pareto front of the study's three objectives (bandwidth up, air down, PWM "
                  "frequency down; ringed), drawn in two planes with the PWM frequency as the "
                  "colour: left against air per compression, right against the mean tracking "
                  "error, the goal's constraint (dashed: the start's error). A ringed design that "
                  "looks dominated in one plane is better in the third objective (colour).")
    effects = summary["lever_effects_hz"]
    reach = t[t["design_id"].isin([d["design_id"] for d in summary["reach_10hz"]])]
    reach = reach.sort_values(["n_changes", "air_ml_per_compression"])
    verdict = (f"{summary['n_reach_10hz']} designs reach {summary['goal_hz']:g} Hz with a tracking "
               f"error no worse than the start's" if summary["n_reach_10hz"] else
               f"No design reaches {summary['goal_hz']:g} Hz with a tracking error no worse than the "
               f"start's; the highest bandwidth is {sig(summary['max_bandwidth_hz'], 3)} Hz")
    front = pareto(t)
    parts = [
        f"<p>{summary['n_designs']} designs, {summary['n_ok']} evaluated. {html.escape(verdict)}.</p>",
        f"<p>Bandwidth: eq. 8 fitted to each design's sweep (Fig. 8); for "
        f"{summary['n_bandwidth_measured']} designs whose sweep eq. 8 cannot describe (its fit "
        "refused: an overdamped or delay-dominated loop) the -3 dB frequency read off the "
        "measured gains (column bandwidth_source of the sweep table).</p>", GLOSSARY,
        "<h2>Starting design</h2>", _table_html(t[t["n_changes"] == 0], levers),
        "<h2>Lever effects</h2>",
        html_table(["lever", "effect: spread of the partial dependence [Hz]"],
              [[k, sig(v, 3)] for k, v in effects.items()]),
        f"<h2>Cheapest designs reaching {summary['goal_hz']:g} Hz</h2>",
        _table_html(reach, levers) if len(reach) else "<p>None.</p>",
        "<h2>Pareto front</h2>", figure(pareto_fig[0], out, pareto_fig[1], alt="Pareto front"),
        f"<p>The front has {len(front)} designs; the {min(len(front), 20)} of highest bandwidth:</p>",
        _table_html(front.head(20), levers),
        "<h2>Partial dependence</h2>",
        *[figure(path, out, caption, alt=f"partial dependence {k}")
          for k, (path, caption) in enumerate(figs)],
        json_link(summary, out / "design_summary.json", out,
                  "The summary (the --json object)"),
    ]
    path = out / "design_report.html"
    write_text_atomic(path, page("Design study", parts))
    return path


__all__ = ["GLOSSARY", "lever_label", "plot_pareto", "plot_partial_dependence", "write_design_report"]
