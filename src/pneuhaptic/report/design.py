"""The design-study report: partial dependence, the Pareto front, the designs reaching 10 Hz.

``plot_*(ax, ...)`` draw on a given axes; :func:`write_design_report` saves the figures
(:func:`~pneuhaptic.report.figures.save_figure`) and an HTML page that embeds them.
Units at this edge: psi gauge, Lohm, Hz, mL, standard mL per compression, N.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..io.atomic import write_text_atomic
from ..studies.analysis import GOAL_HZ, ok_rows, pareto, partial_dependence, swept_levers
from ..studies.levers import LEVERS
from .figures import WIDTH_IN, save_figure

_METRICS = (("bandwidth_hz", "bandwidth [Hz]", "{:.2f}"), ("track_mean_N", "tracking mean [N]", "{:.2f}"),
            ("track_std_N", "tracking std [N]", "{:.2f}"),
            ("air_ml_per_compression", "air [std mL/compression]", "{:.0f}"),
            ("switching_hz", "switching [1/s]", "{:.1f}"), ("peak_pressure_psi", "peak [psig]", "{:.2f}"),
            ("sweep_max_hz", "swept to [Hz]", "{:.1f}"))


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
    ax.set_xlabel(f"{lever} [{LEVERS[lever].unit}]")
    ax.set_ylabel("bandwidth [Hz]")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)
    return ax


def plot_pareto(ax: Axes, table: pd.DataFrame, *, goal_hz: float = GOAL_HZ) -> Axes:
    """Bandwidth [Hz] against air per compression, coloured by PWM frequency; front ringed.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    table : pandas.DataFrame
        Sweep table.
    goal_hz : float
        Goal line [Hz].

    Returns
    -------
    matplotlib.axes.Axes
    """
    ok = ok_rows(table)
    sc = ax.scatter(ok["air_ml_per_compression"], ok["bandwidth_hz"], c=ok["pwm_hz"], s=12,
                    cmap="viridis", rasterized=True)
    front = pareto(table)
    ax.scatter(front["air_ml_per_compression"], front["bandwidth_hz"], s=40, facecolors="none",
               edgecolors="C3", label="Pareto front (bandwidth, air, PWM)")
    start = table[table["n_changes"] == 0]
    ax.scatter(start["air_ml_per_compression"], start["bandwidth_hz"], marker="*", s=160,
               color="k", label="start")
    ax.axhline(goal_hz, color="C3", ls="--", lw=1)
    ax.figure.colorbar(sc, ax=ax, label="PWM [Hz]")
    ax.set_xlabel("air per compression [standard mL]")
    ax.set_ylabel("bandwidth [Hz]")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, alpha=0.3)
    return ax


def _fmt(v: Any, f: str) -> str:
    return "" if isinstance(v, float) and math.isnan(v) else f.format(v)


def _table_html(rows: pd.DataFrame, levers: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in
                   ["changes", *[f"{lv} [{LEVERS[lv].unit}]" for lv in levers], *(m[1] for m in _METRICS)])
    body = []
    for _, r in rows.iterrows():
        cells = [str(int(r["n_changes"]))] + [f"{r[lv]:.4g}" for lv in levers]
        cells += [_fmt(r[c], f) for c, _, f in _METRICS]
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def write_design_report(table: pd.DataFrame, summary: dict[str, Any], out: str | Path) -> Path:
    """Write ``out/design_report.html`` with its figures (``out/fig_design_*.png``).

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
    levers = swept_levers(table)
    start = table[table["n_changes"] == 0].iloc[0]
    figs = []
    for lv in levers:
        fig = Figure(figsize=(WIDTH_IN, 3.6))
        plot_partial_dependence(fig.add_subplot(), table, lv, start=float(start[lv]))
        figs.append((save_figure(fig, out / f"fig_design_pd_{lv}.png", svg=False),
                     f"Bandwidth against {lv} (every other lever averaged)"))
    fig = Figure(figsize=(WIDTH_IN, 4.2))
    plot_pareto(fig.add_subplot(), table)
    figs.append((save_figure(fig, out / "fig_design_pareto.png", svg=False),
                 "Bandwidth against air per compression and PWM frequency"))
    effects = summary["lever_effects_hz"]
    eff_rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{v:.2f}</td></tr>" for k, v in effects.items())
    reach = table[table["design_id"].isin([d["design_id"] for d in summary["reach_10hz"]])]
    reach = reach.sort_values(["n_changes", "air_ml_per_compression"])
    verdict = (f"{summary['n_reach_10hz']} designs reach {summary['goal_hz']:g} Hz with a tracking "
               f"error no worse than the start's" if summary["n_reach_10hz"] else
               f"No design reaches {summary['goal_hz']:g} Hz with a tracking error no worse than the "
               f"start's; the highest bandwidth is {summary['max_bandwidth_hz']:.2f} Hz")
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>Design study</title>",
        "<style>body{font-family:sans-serif;max-width:60em;margin:auto;padding:1em}"
        "table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #ccc;padding:2px 5px}"
        "img{max-width:100%}</style></head><body>",
        "<h1>Design study</h1>",
        f"<p>{summary['n_designs']} designs, {summary['n_ok']} evaluated. {html.escape(verdict)}.</p>",
        f"<p>Bandwidth: eq. 8 fitted to each design's sweep (Fig. 8); for "
        f"{summary['n_bandwidth_measured']} designs whose sweep eq. 8 cannot describe (its fit "
        "refused: an overdamped or delay-dominated loop) the -3 dB frequency read off the "
        "measured gains (column bandwidth_source).</p>",
        "<h2>Starting design</h2>", _table_html(table[table["n_changes"] == 0], levers),
        "<h2>Lever effects (spread of the partial dependence) [Hz]</h2>",
        f"<table><tr><th>lever</th><th>effect [Hz]</th></tr>{eff_rows}</table>",
        f"<h2>Cheapest designs reaching {summary['goal_hz']:g} Hz</h2>", _table_html(reach, levers),
        "<h2>Pareto front</h2>", _table_html(pareto(table).head(20), levers),
    ]
    for path, caption in figs:
        parts.append(f"<figure><img src='{path.name}' alt='{html.escape(caption)}'>"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append(f"<h2>Summary (JSON)</h2><pre>{html.escape(json.dumps(summary, indent=1))}</pre>")
    parts.append("</body></html>")
    page = out / "design_report.html"
    write_text_atomic(page, "\n".join(parts))
    return page


__all__ = ["plot_pareto", "plot_partial_dependence", "write_design_report"]
