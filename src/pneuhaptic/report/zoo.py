"""The zoo's table (console) and page (``zoo.html``) from ``zoo.json`` (issue #26).

One row per plant: the effective truth beside the identified value (gas volume,
heat-transfer time, inlet dead time), the 40 Hz bandwidth, the largest valve reversals per
second of each law over the 16 Table 1 cells, the cells where the tuned sliding mode is at
or below the paper's law, the C export's replay, and the failure's message where the chain
stopped. The criteria are issue #26's (<= 4 valve reversals/s for every tuned law, >= 14 of 16
cells); a plant that misses them is marked, not hidden.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

from ..io.atomic import write_text_atomic
from .sections import CSS

LAWS = ("smc-paper", "smc", "pd", "cascade")


def _f(v: Any, fmt: str = "{:.3g}") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def zoo_rows(doc: dict[str, Any]) -> list[dict[str, str]]:
    """The table's cells as text, one dict per plant.

    Parameters
    ----------
    doc : dict
        The zoo.json document (:func:`pneuhaptic.workflows.zoo.run_zoo`).

    Returns
    -------
    list of dict
        Column name -> text.
    """
    rows = []
    for r in doc["plants"]:
        e, i = r["effective"], r.get("identified") or {}
        c, ex = r.get("criteria") or {}, r.get("export") or {}
        row = {"plant": r["plant"], "status": r["status"],
               "V_gas mL true/id": f"{_f(e['gas_volume_ml'], '{:.1f}')}/"
                                   f"{_f(i.get('gas_volume_ml'), '{:.1f}')}",
               "tau s true/id": f"{_f(e['heat_transfer_time_s'], '{:.2f}')}/"
                                f"{_f(i.get('heat_transfer_time_s'), '{:.2f}')}",
               "in dead ms true/id": f"{_f(e['inlet']['dead_time_ms'], '{:.1f}')}/"
                                     f"{_f((i.get('inlet') or {}).get('dead_time_ms'), '{:.1f}')}",
               "BW40 Hz": _f(i.get("bandwidth_40hz_hz"), "{:.2f}")}
        valve = c.get("max_valve_reversals_per_s", {})
        for law in LAWS:
            row[f"{law} vrev/s"] = _f(valve.get(law), "{:.1f}")
        row["smc<=paper"] = f"{c['smc_at_or_below_paper']}/16" if c else "-"
        row["quiet"] = ("yes" if c.get("quiet_laws_ok") else "NO") if c else "-"
        row["export"] = ("OK" if ex.get("ok") else "MISMATCH") if ex else "-"
        row["error"] = f"stopped in {r.get('stage', '?')}: {r['error']}" if r.get("error") else ""
        rows.append(row)
    return rows


def format_zoo(doc: dict[str, Any]) -> str:
    """The zoo's table as terminal text, failures' messages below it.

    Parameters
    ----------
    doc : dict
        The zoo.json document.

    Returns
    -------
    str
    """
    rows = zoo_rows(doc)
    if not rows:
        return "no plants"
    cols = [k for k in rows[0] if k != "error"]
    width = {k: max(len(k), *(len(r[k]) for r in rows)) for k in cols}
    lines = [" | ".join(f"{k:>{width[k]}}" for k in cols)]
    lines.append("-+-".join("-" * width[k] for k in cols))
    lines += [" | ".join(f"{r[k]:>{width[k]}}" for k in cols) for r in rows]
    failed = [r for r in rows if r["error"]]
    if failed:
        lines.append("")
        lines += [f"{r['plant']}: {r['error']}" for r in failed]
    crit = doc["criteria"]
    lines.append("")
    lines.append(f"vrev/s: the largest valve reversals per second (true valve flow) over the 16 "
                 f"Table 1 cells; quiet: every tuned law ({', '.join(crit['tuned_laws'])}) <= "
                 f"{crit['valve_reversals_per_s_max']:g}/s in every cell; smc<=paper: cells where the "
                 f"tuned sliding mode's mean error is at or below the paper's law (target >= "
                 f"{crit['smc_at_or_below_paper_cells_min']}). {'Quick' if doc['quick'] else 'Full'} "
                 f"protocols, {doc['wall_s']:.0f} s.")
    return "\n".join(lines)


def write_zoo_page(doc: dict[str, Any], out: str | Path) -> Path:
    """Write ``zoo.html``: the table, each plant's description, provenance and effective truth.

    Parameters
    ----------
    doc : dict
        The zoo.json document.
    out : str or pathlib.Path
        The zoo's folder (each plant's own ``report``-less run folder sits there).

    Returns
    -------
    pathlib.Path
    """
    rows = zoo_rows(doc)
    cols = [k for k in rows[0] if k != "error"] if rows else []
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>"
             "<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>pneuhaptic zoo</title><style>{CSS}</style></head><body>",
             "<h1>The zoo: the whole chain on every plant</h1>",
             "<p>Each plant is a twin that differs from the default the way real benches do. "
             "On each: the paper's bench procedures, identification, tuning, Table 1 for every "
             "law and the C export's replay, as <code>pneuhaptic reproduce</code> runs them"
             + (" (<b>quick</b> protocols)" if doc["quick"] else "") + ".</p>",
             "<div class='wide'><table><tr>" + "".join(f"<th>{html.escape(k)}</th>" for k in cols)
             + "</tr>"]
    for r in rows:
        cls = {"NO": "bad", "yes": "ok", "failed": "bad", "MISMATCH": "bad", "OK": "ok"}
        parts.append("<tr>" + "".join(
            f"<td class='{cls.get(r[k], '')}'>{html.escape(r[k])}</td>" for k in cols) + "</tr>")
    parts.append("</table></div>")  # a wide table scrolls inside its box, not the page
    parts.append(f"<p class='prov'>{html.escape(format_zoo(doc).splitlines()[-1])}</p>")
    failed = [r for r in rows if r["error"]]
    if failed:
        parts.append("<h2>Where the chain stopped</h2><ul>" + "".join(
            f"<li><b>{html.escape(r['plant'])}</b>: {html.escape(r['error'])}</li>" for r in failed)
            + "</ul>")
    parts.append("<h2>The plants</h2>")
    for p in doc["plants"]:
        e = p["effective"]
        parts.append(f"<h3>{html.escape(p['plant'])}</h3><p>{html.escape(p['description'])}<br>"
                     f"<span class='prov'>provenance: {html.escape(p['provenance'])}</span></p>"
                     f"<p>Effective truth: gas volume {e['gas_volume_ml']:.1f} mL (bladder "
                     f"{e['bladder_volume_ml']:.1f} + tube {e['tube_volume_ml']:.1f}); heat-transfer "
                     f"time {e['heat_transfer_time_s']:g} s; inlet {e['inlet']['lohm']:.0f} Lohm with "
                     f"the supply's droop, dead time {e['inlet']['dead_time_ms']:.2f} ms; outlets "
                     f"{e['outlet']['lohm']:.0f} Lohm, {e['outlet']['dead_time_ms']:.2f} ms; supply "
                     f"{e['supply_psig']:g} psig. Sensors: {html.escape(e['sensors']['z'])}; "
                     f"{html.escape(e['sensors']['force'])}; {html.escape(e['sensors']['pressure'])}.</p>")
    parts.append("</body></html>")
    path = Path(out) / "zoo.html"
    write_text_atomic(path, "\n".join(parts))
    return path


__all__ = ["format_zoo", "write_zoo_page", "zoo_rows"]
