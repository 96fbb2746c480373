"""Text tables of the results (Table 1 side by side with the paper's)."""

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
