"""Text of the report: what was evaluated, in words (figure titles and captions), and the
HTML blocks of the page (style sheet, figures, Table 1 with its colour legend, the
provenance of the run), each an escaped fragment."""

from __future__ import annotations

import base64
import datetime as _dt
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import provenance as _provenance
from ..workflows.cases import CaseResult
from .numbers import fixed

#: Ratio (twin / paper mean error) inside which a Table 1 cell counts as reproduced.
RATIO_BAND = (0.5, 2.0)
#: Screens up to this width [CSS px] get the narrow layouts (Fig. 12 in two columns).
NARROW_PX = 640

CSS = f"""
*,*::before,*::after{{box-sizing:border-box}}
body{{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45;overflow-wrap:break-word}}
h1{{font-size:1.6em}}h2{{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}}
table{{border-collapse:collapse;margin:.6em 0;font-size:.92em}}
th,td{{border:1px solid #ccc;padding:.25em .6em;text-align:right}}th{{background:#f3f3f3}}
td.l,th.l{{text-align:left}}figure{{margin:1em 0;max-width:100%}}
figcaption{{font-size:.9em;color:#444;max-width:52em}}
img{{display:block;max-width:100%;height:auto;border:1px solid #eee}}
.ok{{color:#0a5d0a;background:#e2f3df}}.bad{{color:#a40000;background:#fbe1e1}}
.swatch{{display:inline-block;padding:0 .45em;border:1px solid #ccc;font-size:.9em}}
pre{{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.8em;max-height:24em}}
.wide{{overflow-x:auto;max-width:100%}}
.t1 tr>:first-child{{position:sticky;left:0;background:#f3f3f3;z-index:1;box-shadow:inset -1px 0 #bbb}}
th[colspan]{{text-align:center}}
.prov{{font-size:.9em;color:#444}}code{{overflow-wrap:anywhere}}
details{{margin:.6em 0}}summary{{cursor:pointer;font-weight:600}}
.verdict{{padding:.6em;font-size:1.15em}}.better{{color:#0a5d0a;background:#e2f3df}}
.worse{{color:#8a4b00;background:#fdf0dc}}small.cost{{white-space:nowrap}}table.compact{{font-size:.82em}}
@media (max-width:{NARROW_PX}px){{body{{margin:1em auto;padding:0 .7em}}h1{{font-size:1.35em}}
th,td{{padding:.2em .35em}}table{{font-size:.85em}}}}
"""


_LAW_NAMES = {"smc": "sliding-mode", "pd": "PD"}


def _join(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def describe_runs(results: Sequence[CaseResult]) -> str:
    """What was evaluated, in words: ``"sliding-mode control of C1-C4 at 2, 4, 8 and 20 mm/s"``.

    Parameters
    ----------
    results : sequence of pneuhaptic.workflows.evaluate.CaseResult
        The evaluation runs (curves and rates in the order evaluated).

    Returns
    -------
    str
        The controller (from the runs' metadata, when recorded), the curves and the rates.
    """
    curves = list(dict.fromkeys(r.curve for r in results))
    rates = sorted({r.rate_mm_s for r in results})
    laws = {str(r.metadata.get("controller", {}).get("kind", "")) for r in results}
    law = _LAW_NAMES.get(laws.pop(), "") if len(laws) == 1 else ""
    names = "C1-C4" if curves == ["C1", "C2", "C3", "C4"] else _join(curves) if curves else "no curve"
    what = f"{names} at {_join([f'{r:g}' for r in rates])} mm/s" if rates else names
    return f"{law} control of {what}" if law else what


def _png_b64(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def figure_html(path: Path, caption: str, *, alt: str, narrow: Path | None = None,
                anchor: str | None = None) -> str:
    """One embedded figure: the PNG inline, linked to its SVG, with its caption.

    Parameters
    ----------
    path : pathlib.Path
        The PNG (an SVG of the same name beside it is linked, for zooming).
    caption : str
        Caption text (escaped here).
    alt : str
        The image's alternative text (``"Fig. 12"``).
    narrow : pathlib.Path, optional
        A PNG laid out for narrow screens (up to :data:`NARROW_PX` wide), shown there instead.
    anchor : str, optional
        ``id`` of the figure element.

    Returns
    -------
    str
    """
    img = f"<img alt='{html.escape(alt)}' src='{_png_b64(path)}'>"
    if narrow is not None:
        img = (f"<picture><source media='(max-width: {NARROW_PX}px)' srcset='{_png_b64(narrow)}'>"
               f"{img}</picture>")
    svg = path.with_suffix(".svg")
    links = [f"<a href='figures/{path.name}'>PNG</a>"]
    if svg.exists():
        img = f"<a href='figures/{svg.name}' title='open the scalable SVG'>{img}</a>"
        links.append(f"<a href='figures/{svg.name}'>SVG</a>")
    ident = f" id='{html.escape(anchor)}'" if anchor else ""
    return (f"<figure{ident}>{img}<figcaption>{html.escape(caption)} "
            f"({', '.join(links)})</figcaption></figure>")


def _cell(stats: Mapping[str, Any] | None) -> str:
    return (f"<td>{fixed(stats['mean_N'], 1)} ({fixed(stats['std_N'], 1)})</td>" if stats
            else "<td>-</td>")


def table1_html(doc: Mapping[str, Any]) -> str:
    """Table 1 side by side (twin SMC, paper, ratio, twin PD per curve) with its colour legend.

    Parameters
    ----------
    doc : mapping
        The results document (``table1``, optional ``table1_pd``, ``paper["table1"]``).

    Returns
    -------
    str
    """
    ours, pd_, paper = doc["table1"], doc.get("table1_pd", {}), doc["paper"]["table1"]
    curves = list(ours)
    rates = sorted({r for c in curves for r in ours[c]}, key=float)
    hi = RATIO_BAND[1]
    parts = [f"<p class='legend'>Each cell: mean (standard deviation) of |F - F_des| [N]. "
             f"<b>ratio</b> = twin SMC mean / paper mean, coloured by which side tracks more "
             f"closely: <span class='swatch better'>green</span> at or below 1 (the twin tracks "
             f"at least as closely as the paper's bench), <span class='swatch worse'>amber</span> "
             f"above 1 but within a factor of two of the paper (up to {hi:g}), "
             f"<span class='swatch bad'>red</span> worse than the paper by more than a factor of "
             f"two; '-': no value (the paper did not report that case). PD: the baseline "
             "controller on the twin.</p>",
             "<table class='t1'><tr><th>rate [mm/s]</th>"]
    parts += [f"<th colspan='4'>{html.escape(c)}</th>" for c in curves]
    parts.append("</tr><tr><th></th>" + "<th>twin SMC</th><th>paper</th><th>ratio</th><th>twin PD</th>"
                 * len(curves) + "</tr>")
    for r in rates:
        parts.append(f"<tr><td>{html.escape(str(r))}</td>")
        for c in curves:
            o, p, q = ours[c].get(r), paper.get(c, {}).get(r), pd_.get(c, {}).get(r)
            parts.append(_cell(o) + _cell(p))
            if o and p and p["mean_N"]:
                ratio = o["mean_N"] / p["mean_N"]
                cls, word = (("better", "the twin tracks at least as closely as the paper")
                             if ratio <= 1.0 else ("worse", "worse than the paper, within a "
                                                   "factor of two") if ratio <= hi else
                             ("bad", "worse than the paper by more than a factor of two"))
                parts.append(f"<td class='{cls}' title='{word}'>{fixed(ratio, 2)}</td>")
            else:
                parts.append("<td>-</td>")
            parts.append(_cell(q))
        parts.append("</tr>")
    parts.append("</table><p>Samples are counted where (z, F_des) lies inside the workspace of "
                 "the identified force model, as in the paper.</p>")
    return "".join(parts)


def provenance_of(doc: Mapping[str, Any]) -> tuple[dict[str, Any], bool]:
    """The run's provenance: ``doc["provenance"]`` or, without it, this process's.

    Parameters
    ----------
    doc : mapping
        The results document.

    Returns
    -------
    (dict, bool)
        The provenance (:func:`pneuhaptic.provenance.collect`'s keys) and whether it was
        recorded with the results (``False``: collected when the report was written).
    """
    rec = doc.get("provenance")
    return (dict(rec), True) if isinstance(rec, Mapping) and rec else (_provenance.collect(), False)


def _when(iso: str | None) -> str:
    try:
        t = _dt.datetime.fromisoformat(str(iso))
    except ValueError:
        return str(iso or "-")
    return t.strftime("%Y-%m-%d %H:%M UTC") if t.utcoffset() == _dt.timedelta(0) else t.isoformat()


def provenance_line(prov: Mapping[str, Any]) -> str:
    """One line for the top of the page: version, commit, date and command line.

    Parameters
    ----------
    prov : mapping
        Provenance (:func:`provenance_of`).

    Returns
    -------
    str
    """
    commit = prov.get("commit")
    short = "not a git checkout" if not commit else "commit " + str(commit)[:10] + (
        " (modified)" if str(commit).endswith("+dirty") else "")
    bits = [f"{prov.get('software', 'pneuhaptic')} {prov.get('version', '')}".strip(), short,
            _when(prov.get("date_utc"))]
    text = " &middot; ".join(html.escape(b) for b in bits)
    return (f"<p class='prov'>{text} &middot; <code>{html.escape(str(prov.get('command', '')))}"
            "</code> (<a href='#provenance'>provenance</a>)</p>")


def provenance_html(prov: Mapping[str, Any], *, recorded: bool,
                    timing_s: Mapping[str, float] | None = None) -> str:
    """The provenance section: every field, and the stage times when known.

    Parameters
    ----------
    prov : mapping
        Provenance (:func:`provenance_of`).
    recorded : bool
        Whether it came with the results (else it says it was collected for the report).
    timing_s : mapping of str to float, optional
        Stage wall times [s] (``doc["timing_s"]``).

    Returns
    -------
    str
    """
    names = {"software": "software", "version": "version", "commit": "git commit",
             "date_utc": "date (UTC)", "command": "command line", "python": "Python",
             "numpy": "NumPy", "platform": "platform"}
    rows = [(names.get(k, k), "-" if v is None else str(v)) for k, v in prov.items()]
    if timing_s:
        rows.append(("wall time [s]", ", ".join(f"{k} {fixed(v, 1)}" for k, v in timing_s.items())))
    note = "" if recorded else (" <i>Not recorded with these results: collected when the report "
                                "was written.</i>")
    body = "".join(f"<tr><th class='l'>{html.escape(k)}</th><td class='l'><code>{html.escape(v)}"
                   "</code></td></tr>" for k, v in rows)
    return (f"<section id='provenance'><h2>Provenance</h2><p>Where these results came from.{note}"
            f"</p><table>{body}</table></section>")


__all__ = ["CSS", "NARROW_PX", "RATIO_BAND", "describe_runs", "figure_html", "provenance_html",
           "provenance_line", "provenance_of", "table1_html"]
