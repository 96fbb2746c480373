"""The calibration report: each log overlaid with the calibrated twin's run of it.

:func:`plot_replay` draws one log segment and the twin's replay of it on an axis;
:func:`write_report` writes one PNG per experiment (its segments in a grid) and an
``index.html`` in the shared report style with the residuals (with their units), each fitted
value once with its standard deviation (values on a search bound flagged), the parameters
the logs did not determine (with what each is confounded with, and the combinations the
logs do determine), and ``calibration.json`` linked.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..io.atomic import write_text_atomic
from ..workflows.calibrate import Calibration
from ..workflows.calibrate_replay import Replay
from ..workflows.calibrate_sim import quiet, run_replay
from ..workflows.calibrate_space import Knob
from ..workflows.calibrate_stages import STAGES
from .figures import save_figure
from .numbers import fixed, sig
from .page import figure, json_link, page, table

UNITS = {"force_N": "force [N]", "pressure_psi": "pressure [psi gauge]", "flow_lpm": "flow [L/min]"}
MAX_PANELS = 6
"""Segments drawn per experiment (evenly spread) [-]."""


def plot_replay(ax: Axes, replay: Replay, twin_y: np.ndarray, *, title: str | None = None) -> Axes:
    """One log segment (grey) and the calibrated twin's replay of it (blue).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axis.
    replay : Replay
        The log segment.
    twin_y : ndarray, shape (replay.n,)
        The twin's channel [unit of ``replay.channel``].
    title : str, optional
        Axis title (default: the segment's label).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax.plot(replay.time_s, np.where(replay.mask, replay.target, np.nan), color="0.6", lw=0.8,
            label="log", rasterized=True)
    ax.plot(replay.time_s, twin_y, color="C0", lw=1.0, label="calibrated twin")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(UNITS.get(replay.channel, replay.channel))
    ax.set_title(title or replay.label, fontsize=9)
    return ax


def _figure(replays: list[Replay], cal: Calibration, path: Path) -> Path:
    idx = np.unique(np.round(np.linspace(0, len(replays) - 1, min(MAX_PANELS, len(replays))))
                    .astype(int))
    cols = min(3, idx.size)
    rows = math.ceil(idx.size / cols)
    fig = Figure(figsize=(4.2 * cols, 2.8 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    twin = quiet(cal.params)
    for ax, i in zip(axes.flat, idx, strict=False):
        plot_replay(ax, replays[i], run_replay(replays[i], [twin])[0])
    for ax in list(axes.flat)[idx.size:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    return save_figure(fig, path, svg=False)


_UNIT = {"force_N": "N", "pressure_psi": "psi (gauge)", "flow_lpm": "L/min"}
_SUFFIX_UNIT = {"_m3": "m^3", "_m": "m", "_s": "s", "_n": "N", "_n_s_per_m": "N s/m", "_lohm": "Lohm",
                "lohm": "Lohm", "_mL": "mL", "_ms": "ms", "_1_s": "1/s", "_psi": "psi",
                "_n_per_mm3_psi": "N/(mm^3 psi)"}
BOUND_REL = 1e-6
"""A fitted value this close to a bound (relative to the knob's scale, or in log space) is
flagged as lying on it [-]."""


def _unit(name: str) -> str:
    """The unit in a knob's name (``bladder.volume_uncompressed_m3`` -> ``m^3``)."""
    if "force_poly" in name:
        return "N, mm, psi (eq. 4)"
    for suffix in sorted(_SUFFIX_UNIT, key=len, reverse=True):
        if name.endswith(suffix):
            return _SUFFIX_UNIT[suffix]
    return "-"


def _bounds(cal: Calibration) -> dict[tuple[str, str], Knob]:
    """(stage, knob) -> the knob's definition (its bounds) in the stages that ran."""
    by_name = {st.name: st for st in STAGES}
    out = {}
    for s in cal.stages:
        st = by_name.get(s.name)
        if st is None:
            continue
        for k in st.knobs(cal.params, set(cal.replays)):
            out[(s.name, k.name)] = k
    return out


def on_bound(value: float, knob: Knob | None) -> str:
    """``"lower"`` or ``"upper"`` when ``value`` sits on the knob's bound, else ``""``.

    Parameters
    ----------
    value : float
        Fitted value [the knob's unit].
    knob : Knob or None
        The knob (its ``lo``, ``hi``, ``log`` and ``scale``).

    Returns
    -------
    str
    """
    if knob is None or not math.isfinite(value):
        return ""
    for side, b in (("lower", knob.lo), ("upper", knob.hi)):
        if not math.isfinite(b):
            continue
        if knob.log and b > 0 and value > 0:
            near = abs(math.log(value / b)) < 1e-4
        else:
            near = abs(value - b) <= BOUND_REL * max(abs(knob.scale), abs(b))
        if near:
            return side
    return ""


def parameter_rows(cal: Calibration) -> list[list[str]]:
    """One row per fitted knob (the last stage that fitted it sets the twin's value).

    Parameters
    ----------
    cal : Calibration
        The calibration.

    Returns
    -------
    list of list of str
        parameter, unit, value, std, start, stage, identified, note.
    """
    knobs = _bounds(cal)
    last: dict[str, tuple[Any, float]] = {}
    earlier: dict[str, list[str]] = {}
    for s in cal.stages:
        for k, v in s.values.items():
            if k in last:
                prev_stage, prev_v = last[k]
                earlier.setdefault(k, []).append(f"{prev_stage.name} stage gave {sig(prev_v)}")
            last[k] = (s, v)
    unid = set(cal.unidentified)
    rows = []
    for k, (s, v) in last.items():
        notes = []
        side = on_bound(v, knobs.get((s.name, k)))
        if side:
            b = knobs[(s.name, k)].lo if side == "lower" else knobs[(s.name, k)].hi
            notes.append(f"ON ITS {side.upper()} BOUND ({sig(b)}): not determined by the logs")
        if s.confounded.get(k):
            notes.append(f"confounded with {', '.join(s.confounded[k])}")
        notes += earlier.get(k, [])
        rows.append([k, _unit(k), sig(v, 5), sig(s.std.get(k)), sig(s.start.get(k), 5), s.name,
                     "no" if k in unid else "yes", "; ".join(notes) or "-"])
    return rows


def write_report(cal: Calibration, folder: str | Path) -> Path:
    """Write the overlay figures, ``calibration.json`` and ``index.html``.

    Parameters
    ----------
    cal : Calibration
        The calibration (its replays and calibrated twin).
    folder : str or Path
        Output folder (created).

    Returns
    -------
    Path
        The HTML page.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figs = [(name, _figure(reps, cal, folder / f"{name}.png"))
            for name, reps in cal.replays.items() if reps]
    channel = {name: reps[0].channel for name, reps in cal.replays.items() if reps}
    res = [[k, channel.get(k, "-"), sig(v), _UNIT.get(channel.get(k, ""), "-")]
           for k, v in cal.residuals.items()]
    combos = [[k, _unit(k), sig(c["value"], 5), sig(c["std"]), " + ".join(c["parts"]),
               "yes" if c["identified"] else "no"] for k, c in cal.combinations.items()]
    parts = [f"<p>{len(cal.stages)} stage(s) in {fixed(cal.elapsed_s, 1)} s. Each log is replayed "
             "on the calibrated twin through the same bench plumbing; fitted to these logs, so "
             "the residuals are a consistency check, not a prediction.</p>",
             "<h2>Residuals</h2>",
             table(["log", "channel", "RMS of twin minus log", "unit"], res, left=2),
             "<h2>Fitted parameters</h2>",
             "<p class='legend'><b>std</b>: one standard deviation of the estimate (a lower "
             "bound, from the fit's covariance), <i>not</i> the 95 % interval that "
             "<code>pneuhaptic identify</code> reports. Each parameter is listed once, with the "
             "value of the last stage that fitted it (the calibrated twin's); a value on a "
             "search bound is flagged: the logs did not pull it inside.</p>",
             table(["parameter", "unit", "fitted", "std (1 sigma, lower bound)", "start", "stage",
                    "identified", "note"], parameter_rows(cal), left=2)]
    if combos:
        parts += ["<h2>Identified combinations</h2><p>Confounded parameters: the logs determine "
                  "these sums, not the split.</p>",
                  table(["combination", "unit", "value", "std (1 sigma, lower bound)", "sum of",
                         "identified"], combos, left=2)]
    if cal.not_calibrated:
        parts += ["<h2>Not calibrated (log missing)</h2>",
                  table(["parameter", "the log that would calibrate it"],
                        [list(r) for r in sorted(cal.not_calibrated.items())], left=2)]
    if cal.holdout:
        parts.append(f"<h2>Held-out tracking log</h2><p>fit {fixed(cal.holdout['fit_pct'], 1)} %, "
                     f"RMS error {sig(cal.holdout['rmse_N'], 3)} N (not fitted).</p>")
    for name, path in figs:
        parts += [f"<h2>{html.escape(name)}: log and calibrated twin</h2>",
                  figure(path, folder, f"{name}: the log (grey) and the calibrated twin's replay "
                         f"of it (blue), {UNITS.get(channel[name], channel[name])} against time; "
                         f"up to {MAX_PANELS} segments, evenly spread.", alt=f"{name} overlay")]
    parts.append(json_link(cal.to_json(), folder / "calibration.json", folder,
                           "The calibration as JSON (the --json object)"))
    path = folder / "index.html"
    write_text_atomic(path, page("Calibrated twin", parts))
    return path


__all__ = ["on_bound", "parameter_rows", "plot_replay", "write_report"]
