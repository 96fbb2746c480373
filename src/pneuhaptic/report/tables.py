"""Tables of the results: the identified values beside the paper's, Table 1 side by side."""

from __future__ import annotations

from typing import Any

from ..paper import heldout
from ..workflows.comparisons import kind_of
from .numbers import fixed, interval, sig


def _ms(cell: dict[str, Any], width: int) -> str:
    """``mean (std)`` of a Table 1 cell, one decimal, right-aligned in ``width``."""
    return f"{fixed(cell['mean_N'], 1):>{width}} ({fixed(cell['std_N'], 1):>{width}})"


def format_table1(ours: dict[str, Any], *, reference: dict[str, Any] | None = None) -> str:
    """Text table: twin mean (std) and, where known, the paper's value side by side.

    Parameters
    ----------
    ours : dict
        ``{curve: {rate: {"mean_N", "std_N", ...}}}`` as :func:`~pneuhaptic.workflows.evaluate.table1`.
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
            ot = _ms(o, 4) if o else "    -      "
            pt = _ms(p, 4) if p else "    -      "
            cells.append(f"{ot} {pt}")
        lines.append(f"{r:>11} | " + " | ".join(cells))
    return "\n".join(lines)


def format_metrics(ours: dict[str, Any]) -> str:
    """Text table of the chatter and cost per cell: reversals/s, air per cycle, peak pressure.

    Parameters
    ----------
    ours : dict
        ``{curve: {rate: {"reversals_per_s", "air_std_l", "peak_psi", ...}}}``.

    Returns
    -------
    str
        Empty when the cells carry no such figures.
    """
    cells = [(c, r, v) for c, row in ours.items() for r, v in row.items() if "reversals_per_s" in v]
    if not cells:
        return ""
    lines = ["curve rate [mm/s] | reversals [1/s] | air [std L/cycle] | peak [psig] | rho clipped"]
    for c, r, v in cells:
        lines.append(f"{c:>5} {r:>10} | {fixed(v['reversals_per_s'], 1):>15} | "
                     f"{fixed(v['air_std_l'], 3):>17} | {fixed(v['peak_psi'], 2):>11} | "
                     f"{fixed(100 * v.get('rho_clipped_fraction', 0.0), 1):>10} %")
    return "\n".join(lines)


def format_controllers(tables: dict[str, dict[str, Any]]) -> str:
    """Table 1 of several controllers side by side with the paper, one line per cell.

    Parameters
    ----------
    tables : dict
        Controller name -> :func:`~pneuhaptic.workflows.evaluate.table1`.

    Returns
    -------
    str
        ``curve rate | paper | <controller> mean (std) rev/s ...``.
    """
    ref = heldout.table1_json()
    names = list(tables)
    if not names:
        return ""
    head = "curve rate | paper      | " + " | ".join(f"{n:^24}" for n in names)
    lines = [head, "           | mean (std) | " + " | ".join(f"{'mean (std)  rev/s':^24}"
                                                          for _ in names)]
    first = tables[names[0]]
    for c in first:
        for r in sorted(first[c], key=float):
            p = ref.get(c, {}).get(r)
            pt = _ms(p, 4) if p else "    -      "
            cells = []
            for n in names:
                v = tables[n].get(c, {}).get(r)
                cells.append(f"{_ms(v, 5)} {fixed(v.get('reversals_per_s', 0), 1):>6}"
                             if v else f"{'-':^24}")
            lines.append(f"{c:>5} {r:>4} | {pt} | " + " | ".join(f"{x:^24}" for x in cells))
    return "\n".join(lines)


def summary_rows(doc: dict[str, Any]) -> list[tuple[str, float, float | None, tuple[float, float] | None]]:
    """Rows of the side-by-side summary: identified eqs. 4, 6, 7 and 8 against the paper.

    Parameters
    ----------
    doc : dict
        The results.json document (:class:`~pneuhaptic.workflows.reproduce.ReproduceResult`).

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
    return interval(ci, 4)


def describe_protocol(doc: dict[str, Any]) -> str:
    """What the reproduction ran, in one sentence (``doc["protocol"]``).

    Parameters
    ----------
    doc : dict
        The results.json document.

    Returns
    -------
    str
        Empty when the document does not record its protocol.
    """
    proto = doc.get("protocol") or {}
    ev = proto.get("evaluation")
    if not ev:
        return ""
    cycles = ev["cycles"]
    lengths = ", ".join(f"{sig(v)} s at {k}" for k, v in ev["duration_s"].items())
    return (f"Ran: the {proto.get('bench', 'full')} bench protocols; {ev['runs']} evaluation runs "
            f"({len(ev['controllers'])} controllers x {len(ev['curves'])} curves x "
            f"{len(ev['rates_mm_s'])} rates), each {cycles} compression cycle{'s' if cycles != 1 else ''}"
            f" of {sig(ev['depth_mm'])} mm with {sig(ev['hold_s'])} s holds ({lengths} mm/s).")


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
    lines = [f"{'quantity':<34} {'twin':>10} {'paper':>10} {'diff':>8}  {'95 % interval (twin)':<22}"
             " kind (calibration target: agrees by construction)"]
    for name, ours, paper, ci in summary_rows(doc):
        diff = fixed((ours - paper) / abs(paper) * 100, 1, sign=True) + "%" if paper else ""
        ptxt = f"{sig(paper):>10}" if paper is not None else f"{'-':>10}"
        kind = kind_of(name) if paper is not None else "-"
        lines.append(f"{name:<34} {sig(ours):>10} {ptxt} {diff:>8}  {format_interval(ci):<22} {kind}")
    lines.append("")
    ran = describe_protocol(doc)
    if ran:
        lines.append(ran)
        lines.append("")
    lines.append("Table 1 (validation: held out), mean (std) tracking error [N], sliding-mode control:")
    lines.append(format_table1(doc["table1"]))
    if doc.get("controllers"):
        lines.append("")
        lines.append("Table 1 by controller, mean (std) [N] and valve reversals per second:")
        lines.append(format_controllers(doc["controllers"]))
    return "\n".join(lines)


__all__ = ["describe_protocol", "format_controllers", "format_interval", "format_metrics",
           "format_summary", "format_table1", "summary_rows"]
