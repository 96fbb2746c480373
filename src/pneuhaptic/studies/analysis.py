"""What a sweep's table says: the starting design, the Pareto front, the designs reaching
10 Hz, and which levers matter.

* **Pareto front**: the designs no other design beats on all three of bandwidth (higher),
  air per compression (lower) and PWM frequency (lower; power, heat and noise).
* **Reaching the goal**: designs with a bandwidth of at least ``goal_hz`` (the paper's
  10 Hz), a mean tracking error no worse than the starting design's and a tracking run that
  never entered the controller's safe state, cheapest first: fewest levers changed, then
  least air.
* **Partial dependence**: the mean bandwidth over the designs at each value of a lever
  (a grid's values, or a Latin hypercube's quantile bins), all other levers averaged out;
  a lever's effect is the spread of that curve (max - min) [Hz].
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .levers import LEVERS

GOAL_HZ = 10.0
"""The paper's bandwidth goal [Hz]."""
#: Columns reported for a design in the JSON summary.
SUMMARY_COLUMNS = ("design_id", "n_changes", "bandwidth_hz", "bandwidth_source", "track_mean_N",
                   "track_std_N",
                   "air_ml_per_compression", "switching_hz", "peak_pressure_psi", "safe_frac")


def ok_rows(table: pd.DataFrame) -> pd.DataFrame:
    """The designs evaluated without failure (``status == "ok"``, a finite bandwidth).

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.
    """
    return table[(table["status"] == "ok") & np.isfinite(table["bandwidth_hz"])]


def swept_levers(table: pd.DataFrame) -> list[str]:
    """Levers that take more than one value in the table.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.
    """
    return [k for k in LEVERS if table[k].nunique() > 1]


def baseline(table: pd.DataFrame) -> pd.Series:
    """The starting design's row (``n_changes == 0``).

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.

    Raises
    ------
    KeyError
        The table has no starting design.
    """
    rows = table[table["n_changes"] == 0]
    if rows.empty:
        raise KeyError("the table has no starting design (n_changes == 0)")
    return rows.iloc[0]


def pareto(table: pd.DataFrame) -> pd.DataFrame:
    """Non-dominated designs: max bandwidth, min air per compression, min PWM frequency.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.

    Returns
    -------
    pandas.DataFrame
        The front, highest bandwidth first.
    """
    ok = ok_rows(table).dropna(subset=["air_ml_per_compression"])
    cost = np.column_stack([-ok["bandwidth_hz"], ok["air_ml_per_compression"], ok["pwm_hz"]])
    keep = np.ones(len(ok), dtype=bool)
    for i in range(len(ok)):
        worse_eq = np.all(cost <= cost[i], axis=1) & np.any(cost < cost[i], axis=1)
        keep[i] = not worse_eq.any()
    return ok[keep].sort_values("bandwidth_hz", ascending=False)


def reach_goal(table: pd.DataFrame, goal_hz: float = GOAL_HZ) -> pd.DataFrame:
    """Designs at or above ``goal_hz`` tracking no worse than the start, cheapest first.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table (with its starting design).
    goal_hz : float
        Bandwidth goal [Hz].

    Returns
    -------
    pandas.DataFrame
        Sorted by levers changed, then air per compression.
    """
    base = baseline(table)
    ok = ok_rows(table)
    hit = ok[(ok["bandwidth_hz"] >= goal_hz) & (ok["track_mean_N"] <= base["track_mean_N"])
             & ~(ok["safe_frac"] > 0)]  # a run whose controller went to its safe state is out
    return hit.sort_values(["n_changes", "air_ml_per_compression"])


def partial_dependence(table: pd.DataFrame, lever: str, bins: int = 5) -> pd.DataFrame:
    """Mean bandwidth at each value (or quantile bin) of one lever.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.
    lever : str
        Lever name.
    bins : int
        Quantile bins when the lever takes more than ``bins`` values.

    Returns
    -------
    pandas.DataFrame
        ``value`` (the bin's mean lever value), ``bandwidth_hz`` (mean) and
        ``bandwidth_sd_hz``, ``n``.
    """
    ok = ok_rows(table)
    x = ok[lever]
    key = x if x.nunique() <= bins else pd.qcut(x, bins, duplicates="drop")
    g = ok.groupby(key, observed=True)
    return pd.DataFrame({"value": g[lever].mean(), "bandwidth_hz": g["bandwidth_hz"].mean(),
                         "bandwidth_sd_hz": g["bandwidth_hz"].std(),
                         "n": g["bandwidth_hz"].size()}).reset_index(drop=True)


def lever_effects(table: pd.DataFrame) -> dict[str, float]:
    """Spread of each swept lever's partial-dependence curve [Hz], largest first.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.
    """
    eff = {}
    for lv in swept_levers(ok_rows(table)):
        pdp = partial_dependence(table, lv)
        eff[lv] = float(pdp["bandwidth_hz"].max() - pdp["bandwidth_hz"].min())
    return dict(sorted(eff.items(), key=lambda kv: -kv[1]))


def _record(row: pd.Series, levers: list[str]) -> dict[str, Any]:
    out = {k: (row[k].item() if hasattr(row[k], "item") else row[k]) for k in SUMMARY_COLUMNS}
    # above the sweep's last frequency the bandwidth is the fitted model's, not measured
    out["bandwidth_extrapolated"] = bool(row["bandwidth_hz"] > row["sweep_max_hz"])
    out["levers"] = {k: float(row[k]) for k in levers}
    return out


def summary(table: pd.DataFrame, goal_hz: float = GOAL_HZ, limit: int = 20) -> dict[str, Any]:
    """The ``design sweep --json`` object.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep table.
    goal_hz : float
        Bandwidth goal [Hz].
    limit : int
        Most designs listed in ``pareto`` and ``reach_10hz``.

    Returns
    -------
    dict
        ``n_designs``, ``n_ok``, ``baseline`` (a design record), ``pareto`` and
        ``reach_10hz`` (lists of records: id, levers changed, bandwidth [Hz], where it comes
        from (``bandwidth_source``: ``"eq8"`` fitted, ``"measured"`` read off the sweep where
        eq. 8 was refused) and whether it lies above the sweep's last frequency
        (``bandwidth_extrapolated``), tracking
        mean/std [N], air [standard mL per compression], switching [1/s], peak [psi
        gauge]), ``n_bandwidth_measured`` (designs whose bandwidth is read off the sweep),
        ``lever_effects_hz`` and ``max_bandwidth_hz``.
    """
    levers = swept_levers(table)
    ok = ok_rows(table)
    reach = reach_goal(table, goal_hz)
    return {"n_designs": int(len(table)), "n_ok": int(len(ok)), "goal_hz": goal_hz,
            "baseline": _record(baseline(table), levers),
            "pareto": [_record(r, levers) for _, r in pareto(table).head(limit).iterrows()],
            "reach_10hz": [_record(r, levers) for _, r in reach.head(limit).iterrows()],
            "n_reach_10hz": int(len(reach)),
            "n_bandwidth_measured": int((ok["bandwidth_source"] == "measured").sum()),
            "max_bandwidth_hz": float(ok["bandwidth_hz"].max()) if len(ok) else float("nan"),
            "lever_effects_hz": lever_effects(table)}


__all__ = ["GOAL_HZ", "baseline", "lever_effects", "ok_rows", "pareto", "partial_dependence",
           "reach_goal", "summary", "swept_levers"]
