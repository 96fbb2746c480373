"""The shoe report: ``report.html`` in the shared report style with the frame strip, the stone
verdict and the metrics (all of them linked as ``metrics.json``)."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from ..io.atomic import write_text_atomic
from ..shoe.walk import WalkResult
from .numbers import fixed, sig
from .page import figure, json_link, page, table
from .shoe_figures import shoe_figures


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
    parts = [f"{z}: the foot sinks {fixed(d, 2)} mm further beside the stone than on it "
             f"(reference terrain: {fixed(ref[z], 2)} mm)" for z, d in stone.items()]
    if metrics["stone_rendered"]:
        return "Stone RENDERED. " + "; ".join(parts) + ".", "ok"
    return "Stone NOT rendered. " + "; ".join(parts) + ".", "bad"


def _zone_table(metrics: dict[str, Any]) -> str:
    lc = metrics.get("load_cell", {}).get("bladders", {})
    nop = metrics.get("no_pulse_peak_pressure_psig", {})
    rows = [[z, fixed(s["mean_N"], 1), fixed(s["std_N"], 1), fixed(s["max_N"], 1),
             fixed(lc.get(z, {}).get("mean_N"), 1), fixed(metrics["peak_pressure_psig"][z], 2),
             fixed(nop.get(z), 2), "yes" if metrics["relief_acted"][z] else "no",
             str(metrics.get("safe_state_samples", {}).get(z, 0))]
            for z, s in metrics["bladders"].items()]
    return table(["zone", "mean |F - F_des| [N]", "std [N]", "max [N]", "load-cell shoe: mean [N]",
                  "peak pressure [psi gauge]", "without the pulse: peak [psi gauge]",
                  "relief valve acted", "safe-state samples"], rows)


def write_shoe_report(result: WalkResult, out: str | Path) -> Path:
    """Write the figures, ``metrics.json`` and ``report.html`` into ``out``.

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
    heel = [[z, fixed(hs["reference"][z], 0), fixed(hs["shoe"][z], 0),
             fixed(hs.get("no_pulse", {}).get(z), 0)] for z in hs["shoe"]]
    lc = m.get("load_cell", {})
    pe, re_ = m["pitch_err_deg"], m["roll_err_deg"]

    def img(key: str, caption: str) -> str:
        return figure(figs[key], out, caption, alt=caption.split(":")[0])

    parts = [
        f"<p class='verdict {cls}'>{html.escape(text)}</p>",
        "<p>Each zone's bladders are full twins with their own valves and sensors; the "
        "controllers estimate the force from pressure and compression through eq. 4 identified "
        "from a bench force test (no load cell). The <b>reference</b> is the same foot on the "
        "real terrain (ground plus shoe sole, no bladders): in every figure, <b>solid</b> lines "
        "are the shoe and <b>dashed</b> lines the reference.</p>",
        img("strip", "Frame strip: the sole over one stance, shoe (upper row of each pair) above "
            "the reference terrain (lower row), zones coloured by their force"),
        "<h2>Foot attitude against the reference</h2>",
        f"<p>Pitch error mean {fixed(pe['mean'], 2)}°, max {fixed(pe['max'], 2)}°; roll error "
        f"mean {fixed(re_['mean'], 2)}°, max {fixed(re_['max'], 2)}°"
        + (f" (load-cell shoe: pitch {fixed(lc['pitch_err_deg']['mean'], 2)}°, roll "
           f"{fixed(lc['roll_err_deg']['mean'], 2)}°)" if lc else "") + ".</p>",
        img("attitude", "Pitch and roll: foot attitude over the walk, each variant (dashed black: "
            "the reference terrain)"),
        "<h2>Zones: tracking during stance (one bladder of each zone)</h2>", _zone_table(m),
        img("zones", "Zone force and compression over one stance: solid the shoe, dashed the "
            "reference, one colour per zone; compression is 0 mm while a zone is out of contact"),
        "<h2>Heel strike: open-loop pulse</h2>",
        table(["zone", "reference [N]", "shoe with pulse [N]", "without pulse [N]"], heel),
        "<p>Largest zone force in the first 30 ms after contact, mean over the stances.</p>",
        img("heel", "Heel strike: the heel zones' force after contact; solid the shoe with the "
            "pulse, dotted without it, dashed the reference"),
        "<h2>Gait and supply</h2>",
        f"<p>Body weight {fixed(m['body_weight_N'], 0)} N, step period "
        f"{fixed(m['step_period_s'], 3)} s, impulse per step {fixed(m['impulse_per_step_Ns'], 1)} "
        f"N s (body weight x step period {fixed(m['body_weight_N'] * m['step_period_s'], 1)} N s); "
        f"{fixed(m['spectrum_below_bw_pct'], 2)} % of the vGRF power (mean removed) lies below "
        f"the {sig(m['bandwidth_hz'])} Hz closed-loop bandwidth; air "
        f"{fixed(m['air_std_l_per_step'], 3)} standard L per step; supply minimum "
        f"{fixed(m['supply_min_psig'], 2)} psi gauge.</p>",
        json_link(m, out / "metrics.json", out, "All metrics (the --json object)")]
    path = out / "report.html"
    write_text_atomic(path, page(f"Smart Shoe on {result.terrain.spec}: {m['steps']} steps", parts))
    return path


__all__ = ["stone_verdict", "write_shoe_report"]
