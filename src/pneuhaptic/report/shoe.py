"""The shoe report: ``report.html`` with the frame strip, the stone verdict and the metrics."""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from ..io.atomic import write_text_atomic
from ..io.strict_json import json_default
from ..shoe.walk import WalkResult
from .shoe_figures import shoe_figures

CSS = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
       "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;"
       "font-size:13px;text-align:right}th{background:#eee}img{max-width:100%}"
       ".ok{background:#d9f2d9;padding:.6em;font-size:1.2em}"
       ".bad{background:#f7d4d4;padding:.6em;font-size:1.2em}")


def stone_verdict(metrics: dict[str, Any]) -> tuple[str, str]:
    """The at-a-glance line on the stone and its CSS class.

    Parameters
    ----------
    metrics : dict
        :func:`pneuhaptic.shoe.metrics.shoe_metrics`.

    Returns
    -------
    text, css_class : str
    """
    stone = metrics.get("stone_depth_mm") or {}
    if not stone:
        return "No stone on this terrain.", "ok"
    ref = metrics["stone_depth_ref_mm"]
    parts = [f"{z}: the foot sinks {d:.2f} mm further beside the stone than on it "
             f"(reference terrain: {ref[z]:.2f} mm)" for z, d in stone.items()]
    if metrics["stone_rendered"]:
        return "Stone RENDERED. " + "; ".join(parts) + ".", "ok"
    return "Stone NOT rendered. " + "; ".join(parts) + ".", "bad"


def _zone_table(metrics: dict[str, Any]) -> str:
    rows = ["<table><tr><th>zone</th><th>mean |F-F_des| [N]</th><th>std [N]</th><th>max [N]</th>"
            "<th>load cell: mean [N]</th><th>peak pressure [psig]</th><th>without pulse [psig]</th>"
            "<th>relief acted</th><th>safe-state samples</th></tr>"]
    lc = metrics.get("load_cell", {}).get("bladders", {})
    nop = metrics.get("no_pulse_peak_pressure_psig", {})
    for z, s in metrics["bladders"].items():
        rows.append(f"<tr><td>{html.escape(z)}</td><td>{s['mean_N']:.1f}</td><td>{s['std_N']:.1f}</td>"
                    f"<td>{s['max_N']:.1f}</td><td>{lc.get(z, {}).get('mean_N', float('nan')):.1f}</td>"
                    f"<td>{metrics['peak_pressure_psig'][z]:.2f}</td>"
                    f"<td>{nop.get(z, float('nan')):.2f}</td>"
                    f"<td>{'yes' if metrics['relief_acted'][z] else 'no'}</td>"
                    f"<td>{metrics.get('safe_state_samples', {}).get(z, 0)}</td></tr>")
    rows.append("</table>")
    return "".join(rows)


def write_shoe_report(result: WalkResult, out: str | Path) -> Path:
    """Write the figures and ``report.html`` into ``out``.

    Parameters
    ----------
    result : WalkResult
        A walk (:func:`pneuhaptic.shoe.walk.walk`).
    out : str or pathlib.Path
        Output folder (created).

    Returns
    -------
    pathlib.Path
        The page.
    """
    out = Path(out)
    figs = shoe_figures(result, out / "figures")
    m = result.metrics
    text, cls = stone_verdict(m)
    hs = m["heel_strike_peak_N"]
    heel = "".join(
        f"<tr><td>{html.escape(z)}</td><td>{hs['reference'][z]:.0f}</td><td>{hs['shoe'][z]:.0f}</td>"
        f"<td>{hs.get('no_pulse', {}).get(z, float('nan')):.0f}</td></tr>" for z in hs["shoe"])
    lc = m.get("load_cell", {})

    def img(key: str, alt: str) -> str:
        return f"<p><img src='{figs[key].relative_to(out).as_posix()}' alt='{alt}'></p>"

    page = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>pneuhaptic shoe</title><style>{CSS}</style></head><body>",
        f"<h1>Smart Shoe on {html.escape(result.terrain.spec)}: {m['steps']} steps</h1>",
        f"<p class='{cls}'>{html.escape(text)}</p>",
        "<p>Each zone's bladders are full twins with their own valves and sensors; the "
        "controllers estimate the force from pressure and compression through eq. 4 identified "
        "from a bench force test (no load cell). The reference is the same foot on the real "
        "terrain (ground plus shoe sole, no bladders).</p>",
        img("strip", "frame strip of the foot over a step"),
        "<h2>Foot attitude against the reference</h2>",
        f"<p>Pitch error mean {m['pitch_err_deg']['mean']:.2f}°, max {m['pitch_err_deg']['max']:.2f}°; "
        f"roll error mean {m['roll_err_deg']['mean']:.2f}°, max {m['roll_err_deg']['max']:.2f}° "
        + (f"(load-cell shoe: pitch {lc['pitch_err_deg']['mean']:.2f}°, roll "
           f"{lc['roll_err_deg']['mean']:.2f}°)" if lc else "") + ".</p>",
        img("attitude", "pitch and roll"),
        "<h2>Zones: tracking during stance (one bladder of each zone)</h2>", _zone_table(m),
        img("zones", "zone force and compression over a stance"),
        "<h2>Heel strike: open-loop pulse</h2>",
        "<table><tr><th>zone</th><th>reference [N]</th><th>shoe with pulse [N]</th>"
        f"<th>without pulse [N]</th></tr>{heel}</table>",
        "<p>Largest zone force in the first 30 ms after contact, mean over the stances.</p>",
        img("heel", "heel strike"),
        "<h2>Gait and supply</h2>",
        f"<p>Body weight {m['body_weight_N']:.0f} N, step period {m['step_period_s']:.3f} s, "
        f"impulse per step {m['impulse_per_step_Ns']:.1f} N s (body weight x step period "
        f"{m['body_weight_N'] * m['step_period_s']:.1f} N s); {m['spectrum_below_bw_pct']:.2f} % "
        f"of the vGRF power (mean removed) lies below the {m['bandwidth_hz']:g} Hz closed-loop "
        f"bandwidth; air {m['air_std_l_per_step']:.3f} standard L per step; supply minimum "
        f"{m['supply_min_psig']:.2f} psig.</p>",
        "<h2>All metrics</h2><pre>" + html.escape(json.dumps(m, indent=1, default=json_default))
        + "</pre></body></html>"]
    path = out / "report.html"
    write_text_atomic(path, "\n".join(page))
    return path


__all__ = ["CSS", "stone_verdict", "write_shoe_report"]
