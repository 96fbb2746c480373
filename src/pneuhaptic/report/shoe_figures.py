"""The shoe's figures: a frame strip of the foot over a step, attitude, zone forces, heel strike.

Each ``plot_*`` draws on axes it is given; :func:`shoe_figures` makes and saves them all.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from ..shoe.run import ShoeRun
from ..shoe.walk import WalkResult
from .figures import save_figure
from .numbers import fixed

STRIP_PHASES = (0.03, 0.15, 0.3, 0.5, 0.7, 0.9)
"""Stance phases of the frame strip [-]."""


def sole_outline(length_m: float) -> np.ndarray:
    """A right sole's outline (heel at x = 0, lateral +y), shape (n, 2) [m].

    Parameters
    ----------
    length_m : float
        Foot length [m].

    Returns
    -------
    ndarray
    """
    s = np.linspace(0.0, 1.0, 60)
    half_w = 0.026 + 0.010 * np.sin(np.pi * np.clip(s * 1.25, 0, 1)) ** 0.6 + 0.012 * s
    half_w[-8:] *= np.linspace(1.0, 0.3, 8)
    centre = 0.004 * np.sin(np.pi * s)
    x = s * length_m
    upper = np.column_stack([x, centre + half_w])
    lower = np.column_stack([x[::-1], (centre - half_w)[::-1]])
    return np.vstack([upper, lower])


def _stance_window(run: ShoeRun, index: int) -> tuple[int, int]:
    contacts = run.load.contacts_s
    c = contacts[min(index, len(contacts) - 1)]
    t = run.load.t_s
    stance = run.load.stance
    k0 = int(np.searchsorted(t, c))
    k1 = k0
    while k1 < t.size and stance[k1]:
        k1 += 1
    return k0, max(k1, k0 + 2)


def plot_frame(ax: Axes, result: WalkResult, run: ShoeRun, k: int, norm: Normalize) -> None:
    """One frame: the sole, its zones coloured by force, the centre of pressure.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : WalkResult
    run : ShoeRun
        The run to draw.
    k : int
        Tick.
    norm : matplotlib.colors.Normalize
        Force colour scale [N].
    """
    cfg = result.cfg
    cmap = colormaps["inferno"]
    ax.add_patch(Polygon(sole_outline(cfg.foot.length_m) * 1e3, closed=True, fc="0.93", ec="0.3"))
    for i, z in enumerate(cfg.zones):
        f = max(float(run.zone_f_n[k, i]), 0.0)
        ax.add_patch(Circle((z.x_m * 1e3, z.y_m * 1e3), 2.2 * np.sqrt(z.area_cm2),
                            fc=cmap(norm(f)), ec="k", lw=0.6))
        if z.name in result.terrain.stones:
            ax.plot(z.x_m * 1e3 - 9, z.y_m * 1e3 + 9, marker="*", ms=7, color="cyan", mec="k")
    if run.load.stance[k]:
        ax.plot(run.load.cop_x_m[k] * 1e3, run.load.cop_y_m[k] * 1e3, "o", color="lime", ms=4,
                mec="k")
    pitch = fixed(np.degrees(run.pitch_rad[k]), 1, sign=True)
    roll = fixed(np.degrees(run.roll_rad[k]), 1, sign=True)
    ax.set_title(f"t = {fixed(run.load.t_s[k], 2)} s\npitch {pitch}°, roll {roll}°", fontsize=8.5)
    ax.set_xlim(-10, cfg.foot.length_m * 1e3 + 10)
    ax.set_ylim(-48, 48)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def frame_strip(result: WalkResult, stance_index: int = 1, columns: int = 3) -> Figure:
    """The foot over one step, shoe above reference at each phase, force heat map.

    The phases fill ``columns`` per row; each row of phases is a pair of rows (shoe, then
    reference), so that the strip keeps legible text at a report's column width.

    Parameters
    ----------
    result : WalkResult
    stance_index : int
        Which stance to draw.
    columns : int
        Phases per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.cm import ScalarMappable

    shoe, ref = result.runs["shoe"], result.runs["reference"]
    k0, k1 = _stance_window(shoe, stance_index)
    ticks = [k0 + int(p * (k1 - k0 - 1)) for p in STRIP_PHASES]
    vmax = max(float(shoe.zone_f_n[k0:k1].max()), float(ref.zone_f_n[k0:k1].max()), 1.0)
    norm = Normalize(0.0, vmax)
    ncol = max(1, min(columns, len(ticks)))
    nrow = 2 * -(-len(ticks) // ncol)
    height = 1.3 * nrow + 0.75
    fig = Figure(figsize=(2.25 * ncol + 1.3, height))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for j, k in enumerate(ticks):
        r, col = divmod(j, ncol)
        plot_frame(axes[2 * r, col], result, shoe, k, norm)
        plot_frame(axes[2 * r + 1, col], result, ref, k, norm)
        if col == 0:
            axes[2 * r, col].set_ylabel("shoe\n(bladders)", fontsize=9)
            axes[2 * r + 1, col].set_ylabel("reference\nterrain", fontsize=9)
    for j in range(len(ticks), nrow // 2 * ncol):
        r, col = divmod(j, ncol)
        axes[2 * r, col].set_visible(False)
        axes[2 * r + 1, col].set_visible(False)
    fig.subplots_adjust(left=0.1, right=0.84, top=1 - 0.7 / height, bottom=0.02, wspace=0.06,
                        hspace=0.5)
    fig.colorbar(ScalarMappable(norm=norm, cmap=colormaps["inferno"]), ax=axes,
                 label="zone force [N]", shrink=0.8)
    fig.suptitle(f"One step on {result.terrain.spec}\n(heel at left, lateral up; star: stone; "
                 "green dot: centre of pressure)", fontsize=10)
    return fig


VARIANT_NAMES = {"reference": "reference terrain (no bladders)",
                 "shoe": "shoe (bladders, force from pressure)",
                 "load_cell": "shoe with load-cell feedback",
                 "no_pulse": "shoe without the heel-strike pulse"}
"""Legend names of the walk's variants."""


def _style_handles(no_pulse: bool = False) -> list[Line2D]:
    """Legend entries saying what each line style is (colour: the zone)."""
    out = [Line2D([], [], color="0.3", ls="-", label="solid: " + VARIANT_NAMES["shoe"]),
           Line2D([], [], color="0.3", ls="--", label="dashed: " + VARIANT_NAMES["reference"])]
    if no_pulse:
        out.append(Line2D([], [], color="0.3", ls=":", label="dotted: " + VARIANT_NAMES["no_pulse"]))
    return out


def plot_attitude(ax_pitch: Axes, ax_roll: Axes, result: WalkResult) -> None:
    """Pitch and roll of every variant over the walk [deg].

    Parameters
    ----------
    ax_pitch, ax_roll : matplotlib.axes.Axes
    result : WalkResult
    """
    styles = {"reference": ("k", "--"), "shoe": ("C0", "-"), "load_cell": ("C2", "-."),
              "no_pulse": ("C1", ":")}
    for name, run in result.runs.items():
        c, ls = styles.get(name, ("C3", "-"))
        label = VARIANT_NAMES.get(name, name)
        ax_pitch.plot(run.load.t_s, np.degrees(run.pitch_rad), color=c, ls=ls, lw=0.9, label=label)
        ax_roll.plot(run.load.t_s, np.degrees(run.roll_rad), color=c, ls=ls, lw=0.9, label=label)
    ax_pitch.set_ylabel("pitch (toe up) [deg]")
    ax_roll.set_ylabel("roll (lateral up) [deg]")
    ax_roll.set_xlabel("time [s]")
    ax_pitch.legend(fontsize=7, ncol=2)


def plot_zones(axes: Any, result: WalkResult, stance_index: int = 1) -> None:
    """Per zone over one stance: force and compression, shoe against reference.

    Parameters
    ----------
    axes : sequence of 2 matplotlib.axes.Axes
        Force [N], compression [mm].
    result : WalkResult
    stance_index : int
    """
    shoe, ref = result.runs["shoe"], result.runs["reference"]
    k0, k1 = _stance_window(shoe, stance_index)
    t = (shoe.load.t_s[k0:k1] - shoe.load.t_s[k0]) * 1e3
    for i, name in enumerate(result.cfg.names):
        axes[0].plot(t, shoe.zone_f_n[k0:k1, i], color=f"C{i}", lw=1.0, label=name.replace("_", " "))
        axes[0].plot(t, ref.zone_f_n[k0:k1, i], color=f"C{i}", lw=0.8, ls="--")
        # a zone out of contact has no compression (its gap is not drawn below 0 mm)
        axes[1].plot(t, np.clip(shoe.zone_z_m[k0:k1, i] * 1e3, 0.0, None), color=f"C{i}", lw=1.0)
        axes[1].plot(t, np.clip(ref.zone_z_m[k0:k1, i] * 1e3, 0.0, None), color=f"C{i}", lw=0.8,
                     ls="--")
    axes[0].set_ylabel("zone force [N]")
    axes[1].set_ylabel("compression [mm]")
    axes[1].set_ylim(bottom=0.0)
    axes[1].set_xlabel("time after contact [ms]")
    handles, _ = axes[0].get_legend_handles_labels()
    axes[0].legend(handles=[*handles, *_style_handles()], fontsize=7, ncol=3)


def plot_heel_strike(ax: Axes, result: WalkResult, stance_index: int = 1, window_s: float = 0.06) -> None:
    """The heel zones' force just after contact: shoe, without the pulse, reference.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : WalkResult
    stance_index : int
    window_s : float
        Time shown after contact [s].
    """
    styles = {"reference": "--", "shoe": "-", "no_pulse": ":"}
    k0, _ = _stance_window(result.runs["shoe"], stance_index)
    n = int(window_s / (result.runs["shoe"].load.t_s[1] - result.runs["shoe"].load.t_s[0]))
    for name, ls in styles.items():
        run = result.runs.get(name)
        if run is None:
            continue
        t = (run.load.t_s[k0:k0 + n] - run.load.t_s[k0]) * 1e3
        for j, zone in enumerate(result.cfg.pulse.zones):
            i = result.cfg.names.index(zone)
            ax.plot(t, run.zone_f_n[k0:k0 + n, i], color=f"C{j}", ls=ls, lw=1.0,
                    label=zone.replace("_", " ") if name == "shoe" else None)
    ax.set_xlabel("time after contact [ms]")
    ax.set_ylabel("zone force [N]")
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=[*handles, *_style_handles(no_pulse=True)], fontsize=7, ncol=2)


def shoe_figures(result: WalkResult, folder: str | Path) -> dict[str, Path]:
    """Draw and save every figure of the shoe report (PNG and SVG).

    Parameters
    ----------
    result : WalkResult
    folder : str or pathlib.Path
        Where the figures go (created).

    Returns
    -------
    dict
        Figure key -> PNG path.
    """
    folder = Path(folder)
    out = {"strip": save_figure(frame_strip(result), folder / "shoe_strip.png", layout=False)}
    fig = Figure(figsize=(7, 4.6))
    a, b = fig.subplots(2, 1, sharex=True)
    plot_attitude(a, b, result)
    out["attitude"] = save_figure(fig, folder / "shoe_attitude.png")
    fig = Figure(figsize=(7, 5.4))
    plot_zones(fig.subplots(2, 1, sharex=True), result)
    out["zones"] = save_figure(fig, folder / "shoe_zones.png")
    fig = Figure(figsize=(7, 3.8))
    plot_heel_strike(fig.add_subplot(), result)
    out["heel"] = save_figure(fig, folder / "shoe_heel_strike.png")
    return out


__all__ = ["STRIP_PHASES", "VARIANT_NAMES", "frame_strip", "plot_attitude", "plot_frame",
           "plot_heel_strike", "plot_zones", "shoe_figures", "sole_outline"]
