"""HTML of Table 1 by controller: the paper's law, the sound sliding mode, PD and the cascade
side by side with their chatter and cost (issue #13), and the design that set their gains."""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

from .numbers import fixed, sig
from .page import table

CONTROLLER_NAMES = {"smc-paper": "paper's SMC (as printed)", "smc": "sound SMC",
                    "pd": "PD (same design)", "cascade": "cascade"}
"""Display names of the evaluated controllers."""


def _cell(v: Mapping[str, Any] | None, p: Mapping[str, Any] | None) -> str:
    """One controller's cell: mean (std), then chatter and cost on a second line."""
    if not v:
        return "<td>-</td>"
    cls, tip = "", ""
    if p is not None and p.get("mean_N"):
        better = v["mean_N"] <= p["mean_N"]
        cls = " class='better'" if better else " class='worse'"
        tip = ("at or below the paper's mean" if better else "above the paper's mean")
    clip = v.get("rho_clipped_fraction", 0.0)
    if clip:
        tip += f"; rho clipped in {fixed(100 * clip, 1)} % of the samples"
    title = f" title='{html.escape(tip.lstrip('; '))}'" if tip else ""
    cost = (f"{fixed(v.get('reversals_per_s'), 1)} rev/s, {sig(v.get('air_std_l'), 2)} L, "
            f"{fixed(v.get('peak_psi'), 1)} psi")
    return (f"<td{cls}{title}>{fixed(v['mean_N'], 1)} ({fixed(v['std_N'], 1)})"
            f"<br><small class='cost'>{html.escape(cost)}</small></td>")


def controllers_html(doc: Mapping[str, Any]) -> str:
    """Table 1 for every controller with reversals/s, air per cycle and peak pressure.

    Parameters
    ----------
    doc : mapping
        The results document (``controllers``: name -> Table 1; ``paper["table1"]``;
        optional ``controller_config``).

    Returns
    -------
    str
        Empty when the document has no ``controllers``.
    """
    tabs = doc.get("controllers") or {}
    if not tabs:
        return ""
    paper = doc["paper"]["table1"]
    names = list(tabs)
    first = tabs[names[0]]
    parts = ["<h2>Table 1 by controller: tracking, chatter and cost</h2>",
             "<p class='legend'>Each controller cell: mean (std) of |F - F_des| [N], below it "
             "<b>rev/s</b>: sign changes of the commanded flow outside the dead zone per second; "
             "supply air per compression cycle [standard <b>L</b>]; <b>peak</b>: largest true "
             "pressure [<b>psi</b> gauge]. <span class='swatch better'>green</span>: at or below "
             "the paper's mean for the cell (the twin tracks at least as closely); "
             "<span class='swatch worse'>amber</span>: above it. Hover a cell for the share of "
             "samples where the sound SMC's rho was clipped at the valve capacity. Gains: "
             "<code>ctrl.toml</code> from <code>pneuhaptic tune</code> on the identified models "
             "(docs/control.md).</p>",
             "<table class='t1'><tr><th>curve, rate [mm/s]</th><th>paper mean (std) [N]</th>"]
    parts += [f"<th>{html.escape(CONTROLLER_NAMES.get(n, n))}</th>" for n in names]
    parts.append("</tr>")
    for c in first:
        for r in sorted(first[c], key=float):
            p = paper.get(c, {}).get(r)
            row = [f"<td>{html.escape(c)}, {html.escape(r)}</td>",
                   f"<td>{fixed(p['mean_N'], 1)} ({fixed(p['std_N'], 1)})</td>" if p else "<td>-</td>"]
            row += [_cell(tabs[n].get(c, {}).get(r), p) for n in names]
            parts.append("<tr>" + "".join(row) + "</tr>")
    parts.append("</table>")
    parts.append(design_html(doc.get("controller_config") or {}))
    return "".join(parts)


_DESIGN_COLUMNS = (("dead time [ms]", lambda de, pr: fixed(de["dead_time_s"] * 1e3, 1)),
                   ("onset gain [rad/s]", lambda de, pr: fixed(de["onset_force_rad_s"], 0)),
                   ("SMC loop gain [rad/s]", lambda de, pr: fixed(pr["loop_gain_rad_s"], 1)),
                   ("cascade loop gain [rad/s]",
                    lambda de, pr: fixed(pr["cascade_loop_gain_rad_s"], 1)),
                   ("boundary layer [N]", lambda de, pr: f"{fixed(pr['boundary_layer_n'][0], 1)}-"
                                                         f"{fixed(pr['boundary_layer_n'][1], 1)}"),
                   ("rho max [L/min]", lambda de, pr: fixed(pr["rho_max_lpm"], 2)),
                   ("rho clipped at z [mm]",
                    lambda de, pr: ", ".join(_span(a, b) for a, b in pr["clipped_mm"]) or "-"))


def _span(a: float, b: float) -> str:
    lo, hi = sig(a, 3), sig(b, 3)
    return lo if lo == hi else f"{lo}-{hi}"


def design_html(cfg: Mapping[str, Any]) -> str:
    """The tuned design: values shared by every curve and rate said once, the rest tabled.

    Parameters
    ----------
    cfg : mapping
        ``doc["controller_config"]`` (``curves``: curve -> ``design`` and ``predicted``
        per rate); empty gives "".

    Returns
    -------
    str
    """
    rows = [(f"{c}, {r}", [f(d["design"], pr) for _, f in _DESIGN_COLUMNS])
            for c, d in (cfg.get("curves") or {}).items() for r, pr in d.get("predicted", {}).items()]
    if not rows:
        return ""
    same = [k for k in range(len(_DESIGN_COLUMNS)) if len({v[k] for _, v in rows}) == 1]
    varies = [k for k in range(len(_DESIGN_COLUMNS)) if k not in same]
    text = "; ".join(f"{_DESIGN_COLUMNS[k][0]}: {rows[0][1][k]}" for k in same)
    out = ["<h3>The design (pneuhaptic tune)</h3>"]
    if text:
        out.append(f"<p>The same for every curve and rate: {html.escape(text)}.</p>")
    if varies:
        out.append(table(["curve, rate [mm/s]", *(_DESIGN_COLUMNS[k][0] for k in varies)],
                         [[name, *(v[k] for k in varies)] for name, v in rows]))
    return "".join(out)


__all__ = ["CONTROLLER_NAMES", "controllers_html", "design_html"]
