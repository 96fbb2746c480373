"""The reproduction report: one self-contained HTML page (figures embedded) plus files."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np

from ..experiments.cases import CURVES
from ..experiments.reproduce import ReproduceResult
from ..io.logs import read_log
from ..models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP
from ..sim.params import TwinParams
from ..terrain.curves import get_curve
from . import figures as F
from .tables import summary_rows

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}th{background:#f3f3f3}
td.l,th.l{text-align:left}figure{margin:1em 0}figcaption{font-size:.9em;color:#444}
img{max-width:100%;border:1px solid #eee}.bad{color:#b00}.ok{color:#070}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.8em;max-height:24em}
.wide{overflow-x:auto;max-width:100%}
"""


def _png_b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode()


def _make_figures(result: ReproduceResult) -> dict[str, tuple[Path, str]]:
    out, ident, ws = result.out, result.ident, result.workspace
    figs = out / "figures"
    made: dict[str, tuple[Path, str]] = {}
    force_frame = read_log(ident.paths["force"], required=["z_mm", "pressure_psi", "force_N"])
    made["5"] = (F.force_figure(force_frame, ident.force, figs / "fig05_force.png"),
                 "Fig. 5: force model F(z, P) fitted to the quasi-static compressions at 0-10 psi.")
    made["6"] = (F.flow_figure(ident.flows["out"], figs / "fig06_outlet_flow.png",
                               paper_map=PAPER_OUTLET_MAP),
                 "Fig. 6: outlet flow model, duty against effective Lohm (dashed: the paper's eq. 6).")
    made["7"] = (F.flow_figure(ident.flows["in"], figs / "fig07_inlet_flow.png",
                               paper_map=PAPER_INLET_MAP),
                 "Fig. 7: inlet flow model (dashed: the paper's eq. 7).")
    made["8"] = (F.bandwidth_figure({f"{k} Hz PWM": v for k, v in ident.sweeps.items()},
                                    figs / "fig08_bandwidth.png"),
                 "Fig. 8: closed-loop pressure response at 10, 25 and 40 Hz PWM with the fitted "
                 "second-order model (eq. 8); dotted lines mark the -3 dB bandwidth.")
    curves = {c: get_curve(c) for c in CURVES}
    made["11"] = (F.workspace_figure(ws, curves, figs / "fig11_workspace.png"),
                  "Fig. 11: haptic workspace of the identified force model (green) and the curves "
                  "C1-C4.")
    made.update(F.evaluation_figures(ws, result.results["smc"], figs))
    return made


def _diff_cell(ours: float, paper: float | None, fmt: str = "{:.4g}") -> str:
    if paper is None:
        return f"<td>{fmt.format(ours)}</td><td>-</td><td>-</td>"
    rel = (ours - paper) / abs(paper) * 100 if paper else float("nan")
    return f"<td>{fmt.format(ours)}</td><td>{fmt.format(paper)}</td><td>{rel:+.1f} %</td>"


def write_report(result: ReproduceResult) -> Path:
    """Write the figures (``figures/``, PNG and SVG) and ``report.html`` into the run's folder.

    Parameters
    ----------
    result : pneuhaptic.experiments.reproduce.ReproduceResult
        What :func:`pneuhaptic.experiments.reproduce.run` returned.

    Returns
    -------
    pathlib.Path
        The report (``result.out / "report.html"``).
    """
    out, doc = result.out, result.doc
    made = _make_figures(result)
    parts = ["<!doctype html><html><head><meta charset='utf-8'>"
             "<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>pneuhaptic reproduction</title><style>{CSS}</style></head><body>",
             "<h1>Smart Shoe bladder: the paper reproduced on the digital twin</h1>",
             f"<p>{html.escape(doc['software'])}. Bench procedures run on the twin, models "
             "identified from the logs they wrote, and the closed-loop evaluation run with "
             "controllers built from those identified models."
             + (" <b>Quick mode</b>: shortened protocols." if doc.get("quick") else "") + "</p>",
             "<h2>Identified models against the paper</h2><table><tr><th class='l'>quantity</th>"
             "<th>twin</th><th>paper</th><th>difference</th></tr>"]
    for name, ours, paper in summary_rows(doc):
        parts.append(f"<tr><td class='l'>{html.escape(name)}</td>{_diff_cell(ours, paper)}</tr>")
    parts.append("</table>")
    vm = doc["volume_model"]
    parts.append(f"<p>Volume from the sealed compression: V0 = {vm['V0_mL']:.2f} mL, "
                 f"V_min = {vm['V_min_mL']:.2f} mL, A_b,u = {vm['A_max_mm2']:.0f} mm&sup2;.</p>")
    parts.append("<h2>Table 1: tracking error [N], mean (std)</h2>")
    parts.append(_table1_html(doc))
    for key in ("5", "6", "7", "8", "11", "12", "13", "14"):
        if key in made:
            path, caption = made[key]
            parts.append(f"<figure><img alt='Fig. {key}' src='data:image/png;base64,"
                         f"{_png_b64(path)}'><figcaption>{html.escape(caption)} "
                         f"(<a href='figures/{path.name}'>{path.name}</a>)</figcaption></figure>")
    events = [(c, r, e) for c, row in doc["table1"].items() for r, cell in row.items()
              for e in cell.get("events", [])]
    if events:
        parts.append("<h2>Injected faults and what the controller did</h2><table><tr>"
                     "<th class='l'>run</th><th class='l'>fault</th><th>start [s]</th><th>end [s]</th>"
                     "<th>detected [s]</th><th>safe state [s]</th><th>recovered [s]</th></tr>")
        for c, r, e in events:
            def cell(v: float | None) -> str:
                return "-" if v is None else f"{v:.3f}"
            parts.append(f"<tr><td class='l'>{c}, {r} mm/s</td><td class='l'>{html.escape(e['kind'])}</td>"
                         f"<td>{cell(e['start_s'])}</td><td>{cell(e.get('end_s'))}</td>"
                         f"<td>{cell(e.get('detected_s'))}</td><td>{cell(e.get('safe_state_s'))}</td>"
                         f"<td>{cell(e.get('recovered_s'))}</td></tr>")
        parts.append("</table>")
    outside = doc.get("workspace_outside", {})
    if outside:
        parts.append("<h2>Where the curves leave the workspace</h2><ul>")
        for c, ranges in outside.items():
            text = ", ".join(f"{r['from_mm']:.2f}-{r['to_mm']:.2f} mm {r['side']}" for r in ranges)
            parts.append(f"<li>{c}: {html.escape(text or 'inside throughout')}</li>")
        parts.append("</ul>")
    toml = TwinParams.from_dict(doc["params"]).to_toml()
    parts.append(f"<h2>Twin parameters</h2><pre>{html.escape(toml)}</pre>")
    parts.append("</body></html>")
    path = out / "report.html"
    page = "\n".join(parts)  # wide tables scroll inside their box, not the page (phones)
    path.write_text(page.replace("<table>", "<div class='wide'><table>").replace(
        "</table>", "</table></div>"))
    return path


def _table1_html(doc: dict) -> str:
    ours, pd_, paper = doc["table1"], doc.get("table1_pd", {}), doc["paper"]["table1"]
    curves = list(ours)
    rates = sorted({r for c in curves for r in ours[c]}, key=float)
    buf = io.StringIO()
    buf.write("<table><tr><th>rate [mm/s]</th>")
    for c in curves:
        buf.write(f"<th colspan='4'>{c}</th>")
    buf.write("</tr><tr><th></th>" + "<th>twin SMC</th><th>paper</th><th>ratio</th><th>twin PD</th>"
              * len(curves) + "</tr>")
    for r in rates:
        buf.write(f"<tr><td>{r}</td>")
        for c in curves:
            o, p, q = ours[c].get(r), paper.get(c, {}).get(r), pd_.get(c, {}).get(r)
            ratio = o["mean_N"] / p["mean_N"] if o and p else np.nan
            cls = "ok" if 0.5 <= ratio <= 2 else "bad"
            buf.write(f"<td>{o['mean_N']:.1f} ({o['std_N']:.1f})</td>" if o else "<td>-</td>")
            buf.write(f"<td>{p['mean_N']:.1f} ({p['std_N']:.1f})</td>" if p else "<td>-</td>")
            buf.write(f"<td class='{cls}'>{ratio:.2f}</td>")
            buf.write(f"<td>{q['mean_N']:.1f} ({q['std_N']:.1f})</td>" if q else "<td>-</td>")
        buf.write("</tr>")
    buf.write("</table><p>Samples are counted where (z, F_des) lies inside the workspace of the "
              "identified force model, as in the paper; ratio = twin / paper mean.</p>")
    return buf.getvalue()
