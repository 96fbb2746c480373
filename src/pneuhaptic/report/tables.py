"""Tables of the results: the identified values beside the paper's, Table 1 side by side."""

from __future__ import annotations

from typing import Any

from ..paper import heldout


def format_table1(ours: dict[str, Any], *, reference: dict[str, Any] | None = None) -> str:
    """Text table: twin mean (std) and, where known, the paper's value side by side.

    Parameters
    ----------
    ours : dict
        ``{curve: {rate: {"mean_N", "std_N", ...}}}`` as :func:`~pneuhaptic.experiments.evaluate.table1`.
    reference : dict, optional
        The same shape for the right-hand column (default: the paper's Table 1).

    Returns
    -------
    str
    """
    ref = heldout.table1_json() if reference is None else reference
    curves = list(ours)
    rates = sorted({r for c in curves for r in ours[c]}, key=float)
    lines = ["rate [mm/s] | " + " | ".join(f"{c:^23}" for c in curves)]
    lines.append("            | " + " | ".join(f"{'twin':^11} {'paper':^11}" for _ in curves))
    for r in rates:
        cells = []
        for c in curves:
            o = ours[c].get(r)
            p = ref.get(c, {}).get(r)
            ot = f"{o['mean_N']:4.1f} ({o['std_N']:4.1f})" if o else "    -      "
            pt = f"{p['mean_N']:4.1f} ({p['std_N']:4.1f})" if p else "    -      "
            cells.append(f"{ot} {pt}")
        lines.append(f"{r:>11} | " + " | ".join(cells))
    return "\n".join(lines)


def summary_rows(doc: dict[str, Any]) -> list[tuple[str, float, float | None, tuple[float, float] | None]]:
    """Rows of the side-by-side summary: identified eqs. 4, 6, 7 and 8 against the paper.

    Parameters
    ----------
    doc : dict
        The results.json document (:class:`~pneuhaptic.experiments.reproduce.ReproduceResult`).

    Returns
    -------
    list of (str, float, float or None, (float, float) or None)
        ``(quantity with its unit, twin value, paper value or None, 95 % interval or None)``;
        the interval is the estimator's block-bootstrap interval where it reports one.
    """
    rows: list[tuple[str, float, float | None, tuple[float, float] | None]] = []

    def ci(model: dict[str, Any], key: str) -> tuple[float, float] | None:
        v = (model.get("ci95") or {}).get(key)
        return (float(v[0]), float(v[1])) if isinstance(v, (list, tuple)) and len(v) == 2 else None

    fm, pf = doc["force_model"], doc["paper"]["force_model"]
    for k, v in fm["coefficients"].items():
        rows.append((f"eq. 4 coefficient {k}", v, pf["coefficients"].get(k), ci(fm, k)))
    rows.append(("eq. 4 R^2", fm["r2"], pf["r2"], None))
    for valve, eq in (("out", 6), ("in", 7)):
        m, p = doc["flow_models"][valve], doc["paper"]["flow_models"][valve]
        for k in ("a", "b", "c"):
            rows.append((f"eq. {eq} ({valve}let) {k}", m[k], p[k], ci(m, k)))
        rows.append((f"eq. {eq} duty RMSE [%]", m["rmse_pct"], None, None))
    for hz, b in doc["bandwidth"].items():
        p = doc["paper"]["bandwidth"].get(hz, {})
        rows.append((f"{hz} Hz PWM: zeta", b["zeta"], p.get("zeta"), ci(b, "zeta")))
        rows.append((f"{hz} Hz PWM: omega_n [rad/s]", b["wn_rad_s"], p.get("wn_rad_s"),
                     ci(b, "wn_rad_s")))
        rows.append((f"{hz} Hz PWM: bandwidth [Hz]", b["bandwidth_hz"], p.get("bandwidth_hz"),
                     ci(b, "bandwidth_hz")))
    return rows


def format_interval(ci: tuple[float, float] | None) -> str:
    """``[lo, hi]`` with four significant digits, or ``-``.

    Parameters
    ----------
    ci : (float, float) or None
        A 95 % interval.

    Returns
    -------
    str
    """
    return "-" if ci is None else f"[{ci[0]:.4g}, {ci[1]:.4g}]"


def format_summary(doc: dict[str, Any]) -> str:
    """The side-by-side summary and Table 1 as terminal text.

    Parameters
    ----------
    doc : dict
        The results.json document.

    Returns
    -------
    str
    """
    lines = [f"{'quantity':<34} {'twin':>10} {'paper':>10} {'diff':>8}  95 % interval (twin)"]
    for name, ours, paper, ci in summary_rows(doc):
        diff = f"{(ours - paper) / abs(paper) * 100:+.1f}%" if paper else ""
        ptxt = f"{paper:10.4g}" if paper is not None else f"{'-':>10}"
        lines.append(f"{name:<34} {ours:10.4g} {ptxt} {diff:>8}  {format_interval(ci)}")
    lines.append("")
    lines.append("Table 1, mean (std) tracking error [N], sliding-mode control:")
    lines.append(format_table1(doc["table1"]))
    return "\n".join(lines)


__all__ = ["format_interval", "format_summary", "format_table1", "summary_rows"]
