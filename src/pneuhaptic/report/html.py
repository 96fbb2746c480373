"""The reproduction report: one self-contained HTML page (figures embedded) plus files.

The page reads on any screen: the viewport follows the device, wide tables scroll inside
their box (Table 1 keeps its rate column in view), figures scale to the width (Fig. 12 has
a two-column layout for phones) and link to their SVG, colours are explained where they
are used, and the run's provenance is shown at the top and in full at the end. Beside the
paper's figures: Fig. 8 as a Bode plot (gain and phase, the fit and its band), Table 1 as
grouped bars per controller, and the identified values against the paper as a forest
plot. Numbers are written by :mod:`pneuhaptic.report.numbers`; no data dump is shown (the
twin's parameters and ``results.json`` are linked files).
"""

from __future__ import annotations

import html
import time
from concurrent.futures import as_completed
from functools import partial
from pathlib import Path

from .. import paper
from ..io.atomic import write_text_atomic
from ..io.logs import read_log
from ..models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP
from ..progress import progress, stage
from ..sim.params import TwinParams
from ..terrain.curves import get_curve
from ..workflows.cases import CURVES
from ..workflows.comparisons import kind_of
from ..workflows.pool import process_pool
from ..workflows.reproduce import ReproduceResult
from . import figures as F
from .controllers import controllers_html
from .figure_jobs import _FigureJob, draw_jobs, evaluation_jobs
from .numbers import fixed, interval, sig
from .sections import CSS, figure_html, provenance_html, provenance_line, provenance_of, table1_html
from .summary_figures import forest_figure, table1_bars_figure
from .tables import describe_protocol, summary_rows


def _figure_jobs(result: ReproduceResult) -> list[_FigureJob]:
    out, ident, ws = result.out, result.ident, result.workspace
    figs = out / "figures"

    def fig5() -> Path:
        frame = read_log(ident.paths["force"], required=["z_mm", "pressure_psi", "force_N"])
        return F.force_figure(frame, ident.force, figs / "fig05_force.png")

    curves = {c: get_curve(c) for c in CURVES}
    return [
        ("5", fig5,
         "Fig. 5: force model F(z, P) fitted to the quasi-static compressions at 0-10 psi "
         "(dots: measured, one colour per pressure level; dashed: the fitted eq. 4)."),
        ("6", partial(F.flow_figure, ident.flows["out"], figs / "fig06_outlet_flow.png",
                      paper_map=PAPER_OUTLET_MAP),
         "Fig. 6: outlet flow model, duty against effective Lohm (dots: bench data; red: "
         "the fit; dashed: the paper's eq. 6)."),
        ("7", partial(F.flow_figure, ident.flows["in"], figs / "fig07_inlet_flow.png",
                      paper_map=PAPER_INLET_MAP),
         "Fig. 7: inlet flow model (dots: bench data; red: the fit; dashed: the paper's eq. 7)."),
        ("8", partial(F.bandwidth_figure, {f"{k} Hz PWM": v for k, v in ident.sweeps.items()},
                      figs / "fig08_bandwidth.png", paper_fit=paper.FIG8_40HZ),
         "Fig. 8: Bode plot of the closed-loop pressure response at "
         + ", ".join(f"{k}" for k in ident.sweeps) + " Hz PWM: gain [dB] above, phase [degrees] "
         "below (dots: measured), the fitted second-order model (eq. 8 with its DC gain, delay "
         "and the PWM hold, lines) and its band (shaded: the fit over the corners of the 95 % "
         "intervals of its parameters); dotted lines mark the -3 dB bandwidth; black dashed: "
         "the paper's own 40 Hz fit (magnitude only, so no delay in its phase)."),
        ("11", partial(F.workspace_figure, ws, curves, figs / "fig11_workspace.png"),
         "Fig. 11: haptic workspace of the identified force model (green band: the forces "
         "reachable between 0 psi and the supply) and the curves C1-C4."),
        ("t1", partial(table1_bars_figure, result.doc, figs / "table1_bars.png"),
         "Table 1 as bars: mean |F - F_des| [N] per curve and rate, one bar per controller "
         "(whisker: the standard deviation), the paper's mean as a black diamond."),
        ("forest", partial(forest_figure, result.doc, figs / "identified_vs_paper.png"),
         "Identified models against the paper: each quantity's twin value over the paper's "
         "(dot; 1: the paper's value, log scale) with the twin's 95 % interval (bar; an arrow: "
         "the interval reaches past the axis; grey dot: no interval reported)."),
        ("cmp", partial(_compare_panels, result, figs / "compare_models.png"),
         "The models predicting logs (MATLAB compare): each model's prediction (black line) "
         "and the measured channel drawn over it (orange dots), and the residual beside it. Noise "
         "check: the procedure repeated with another noise seed, not fitted; consistency "
         "check: the log the model was fitted to."),
        *evaluation_jobs(ws, result.results["smc"], figs),
    ]


_FORKED_JOBS: list[_FigureJob] = []
"""The figure jobs a forked worker draws by index (set only while the pool runs, so that the
runs' logs reach the workers through the fork instead of a pickle)."""


def _draw_forked(index: int) -> Path:
    return _FORKED_JOBS[index][1]()


def _make_figures(result: ReproduceResult, *, jobs: int, show: bool
                  ) -> dict[str, tuple[Path, str]]:
    """Draw the report's figures, ``jobs`` processes in parallel, with a progress bar."""
    global _FORKED_JOBS
    todo = _figure_jobs(result)
    label = f"report: {len(todo)} figures"
    if jobs <= 1:
        return draw_jobs(progress(todo, label=label, total=len(todo), enabled=show))
    since = time.perf_counter()
    _FORKED_JOBS = todo
    try:
        with process_pool(min(jobs, len(todo))) as pool:
            futures = {pool.submit(_draw_forked, i): i for i in range(len(todo))}
            paths = {futures[f]: f.result() for f in progress(
                as_completed(futures), label=label, total=len(todo), enabled=show, since=since)}
    finally:
        _FORKED_JOBS = []
    return {key: (paths[i], caption) for i, (key, _, caption) in enumerate(todo)}


def _diff_cell(ours: float, paper: float | None) -> str:
    if paper is None:
        return f"<td>{sig(ours)}</td><td>-</td><td>-</td>"
    rel = (ours - paper) / abs(paper) * 100 if paper else float("nan")
    return f"<td>{sig(ours)}</td><td>{sig(paper)}</td><td>{fixed(rel, 1, sign=True)} %</td>"


def _fig(made: dict[str, tuple[Path, str]], key: str, alt: str | None = None) -> str:
    if key not in made:
        return ""
    path, caption = made[key]
    narrow = made.get(f"{key}-narrow")
    return figure_html(path, caption, alt=alt or f"Fig. {key}",
                       narrow=narrow[0] if narrow else None, anchor=f"fig{key}")


def _time_responses(made: dict[str, tuple[Path, str]]) -> list[str]:
    """Figs. 13-14 shown, the other curves' time responses folded, one fold per curve."""
    parts = [_fig(made, "13"), _fig(made, "14")]
    per_curve: dict[str, list[tuple[str, str]]] = {}
    for key, (path, caption) in made.items():
        if " at " in key:
            curve, rate = key.split(" at ", 1)
            per_curve.setdefault(curve, []).append(
                (rate, figure_html(path, caption, alt=f"Time response: {key}")))
    if per_curve:
        parts.append("<p>The same plot for " + ("the other evaluated curves" if parts != ["", ""]
                     else "the evaluated curves") + ", at the slowest and fastest rate (click to "
                     "open):</p>")
    for curve, figs in per_curve.items():
        rates = " and ".join(r.removesuffix(" mm/s") for r, _ in figs) + " mm/s"
        parts.append(f"<details><summary>{html.escape(curve)} at {html.escape(rates)}</summary>"
                     + "".join(f for _, f in figs) + "</details>")
    return parts


REPEAT_WORDS = "not fitted: the procedure repeated, another noise seed (noise check)"
"""How the page names a comparison on a held-out log (the same procedure, another seed)."""
FITTED_WORDS = "its own fit (consistency check)"
"""How the page names a comparison on the log the model was fitted to."""


def _compare_panels(result: ReproduceResult, path: Path) -> Path:
    """The models predicting logs, overlay and residual (the table's comparisons drawn)."""
    from ..workflows.identify import holdout_series
    from .compare import comparisons_figure

    items = [(c, f"{name} on {log} ({'noise check' if held else 'consistency check'}): "
                 f"fit {fixed(c.fit_pct, 1)} %")
             for name, (c, log, held) in holdout_series(result.ident).items()]
    return comparisons_figure(items, path)


def holdout_html(doc: dict) -> str:
    """The table of each identified model predicting a log (``doc["holdout"]``).

    Parameters
    ----------
    doc : dict
        The results.json document.

    Returns
    -------
    str
        An HTML section ("" when the document has no comparisons).
    """
    rows = doc.get("holdout") or {}
    if not rows:
        return ""
    parts = ["<h3>The models predicting logs (MATLAB <code>compare</code>'s fit)</h3>"
             "<div class='wide'><table><tr><th class='l'>model</th><th class='l'>log</th>"
             "<th class='l'>channel</th><th>fit [%]</th><th>RMSE</th><th class='l'>data</th></tr>"]
    for name, c in rows.items():
        kind = REPEAT_WORDS if c.get("held_out") else FITTED_WORDS
        parts.append(f"<tr><td class='l'>{html.escape(name)}</td><td class='l'>"
                     f"{html.escape(str(c.get('log', '')))}</td><td class='l'>"
                     f"{html.escape(str(c['channel']))}</td><td>{fixed(c['fit_pct'], 1)}</td>"
                     f"<td>{sig(c['rmse'], 3)} {html.escape(str(c['unit']))}</td>"
                     f"<td class='l'>{kind}</td></tr>")
    parts.append("</table></div><p class='prov'>fit = 100 (1 - |y - y_hat| / |y - mean(y)|); "
                 "the logs not fitted are the quick force and flow procedures run again with "
                 "another noise seed: they check the fits against noise, not against another "
                 "procedure or plant.</p>")
    return "".join(parts)


def write_report(result: ReproduceResult, *, jobs: int | None = None,
                 show: bool | None = None) -> Path:
    """Write the figures (``figures/``, PNG and SVG) and ``report.html`` into the run's folder.

    The provenance shown is ``result.doc["provenance"]`` when the results carry it, else
    :func:`pneuhaptic.provenance.collect` of this process (and the page says so).

    Parameters
    ----------
    result : pneuhaptic.workflows.reproduce.ReproduceResult
        What :func:`pneuhaptic.workflows.reproduce.run` returned.
    jobs : int, optional
        Processes drawing the figures (default: the run's ``result.jobs``).
    show : bool, optional
        Progress on stderr (default: as the run, ``result.show``).

    Returns
    -------
    pathlib.Path
        The report (``result.out / "report.html"``).
    """
    show = result.show if show is None else show
    made = _make_figures(result, jobs=result.jobs if jobs is None else jobs, show=show)
    with stage("report: the page", enabled=show):
        return _write_page(result, made)


def _write_page(result: ReproduceResult, made: dict[str, tuple[Path, str]]) -> Path:
    out, doc = result.out, result.doc
    prov, recorded = provenance_of(doc)
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>"
             "<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>pneuhaptic reproduction</title><style>{CSS}</style></head><body>",
             "<h1>Smart Shoe bladder: the paper reproduced on the digital twin</h1>",
             provenance_line(prov),
             "<p>Bench procedures run on the twin, models identified from the logs they wrote, and "
             "the closed-loop evaluation run with controllers built from those identified models."
             + (" <b>Quick mode</b>: shortened protocols." if doc.get("quick") else "")
             + (f" {html.escape(describe_protocol(doc))}" if doc.get("protocol") else "") + "</p>",
             "<h2>Identified models against the paper</h2><div class='wide'><table><tr>"
             "<th class='l'>quantity</th><th>twin</th><th>paper</th><th>difference</th>"
             "<th>twin 95 % interval</th><th class='l'>kind</th></tr>"]
    for name, ours, theirs, ci in summary_rows(doc):
        kind = kind_of(name) if theirs is not None else "-"
        parts.append(f"<tr><td class='l'>{html.escape(name)}</td>{_diff_cell(ours, theirs)}"
                     f"<td>{html.escape(interval(ci, words=True))}</td><td class='l'>{kind}</td></tr>")
    parts.append("</table></div><p class='prov'>Intervals: block bootstrap over the experiment's "
                 "compression cycles, duty steps or sweep frequencies (95 %). Kind: a calibration "
                 "target agrees by construction (a twin parameter was fitted to give it); a "
                 "validation is a number nothing was fitted to.</p>")
    parts.append(holdout_html(doc))
    parts.append(_fig(made, "cmp", "The models predicting logs"))
    vm = doc["volume_model"]
    parts.append(_fig(made, "forest", "Identified models against the paper"))
    parts.append(f"<p>Volume from the sealed compression: V0 = {fixed(vm['V0_mL'], 2)} mL, "
                 f"V_min = {fixed(vm['V_min_mL'], 2)} mL, A_b,u = {fixed(vm['A_max_mm2'], 0)} "
                 "mm&sup2;.</p>")
    parts += [_fig(made, k) for k in ("5", "6", "7", "8")]
    parts.append("<h2>Table 1 (validation: held out): tracking error [N], mean (std)</h2>")
    parts.append(table1_html(doc))
    parts.append(_fig(made, "t1", "Table 1 as bars"))
    parts.append(controllers_html(doc))
    parts += [_fig(made, "11"), _fig(made, "12")]
    parts.append("<h2>Time responses</h2>")
    parts += _time_responses(made)
    events = [(c, r, e) for c, row in doc["table1"].items() for r, cell in row.items()
              for e in cell.get("events", [])]
    if events:
        parts.append("<h2>Injected faults and what the controller did</h2><table><tr>"
                     "<th class='l'>run</th><th class='l'>fault</th><th>start [s]</th><th>end [s]</th>"
                     "<th>detected [s]</th><th>safe state [s]</th><th>recovered [s]</th></tr>")
        for c, r, e in events:
            def cell(v: float | None) -> str:
                return fixed(v, 3)
            parts.append(f"<tr><td class='l'>{c}, {r} mm/s</td><td class='l'>{html.escape(e['kind'])}</td>"
                         f"<td>{cell(e['start_s'])}</td><td>{cell(e.get('end_s'))}</td>"
                         f"<td>{cell(e.get('detected_s'))}</td><td>{cell(e.get('safe_state_s'))}</td>"
                         f"<td>{cell(e.get('recovered_s'))}</td></tr>")
        parts.append("</table>")
    outside = doc.get("workspace_outside", {})
    if outside:
        parts.append("<h2>Where the curves leave the workspace</h2><ul>")
        for c, ranges in outside.items():
            text = ", ".join(f"{fixed(r['from_mm'], 2)}-{fixed(r['to_mm'], 2)} mm {r['side']}"
                             for r in ranges)
            parts.append(f"<li>{c}: {html.escape(text or 'inside throughout')}</li>")
        parts.append("</ul>")
    write_text_atomic(out / "twin_params.toml", TwinParams.from_dict(doc["params"]).to_toml())
    parts.append("<h2>Data files</h2><p>The twin's parameters as TOML (pass to "
                 "<code>--params</code>): <a href='twin_params.toml'><code>twin_params.toml</code>"
                 "</a>; every number of this page at full precision: <a href='results.json'>"
                 "<code>results.json</code></a>; the bench logs: <code>logs/</code>.</p>")
    parts.append(provenance_html(prov, recorded=recorded, timing_s=doc.get("timing_s")))
    parts.append("</body></html>")
    path = out / "report.html"
    page = "\n".join(p for p in parts if p)  # wide tables scroll inside their box, not the page
    write_text_atomic(path, page.replace("<table", "<div class='wide'><table").replace(
        "</table>", "</table></div>"))
    return path


__all__ = ["write_report"]
