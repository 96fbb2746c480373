"""Figures of the paper drawn on a given matplotlib Axes (the python-control convention).

Each ``plot_*(ax, ...)`` draws on ``ax`` and returns it; nothing here creates a figure,
touches pyplot state or writes a file (see :mod:`pneuhaptic.report.figures` for that).
Units on the axes are the paper's: mm, N, psi gauge, Lohm, percent duty, Hz, L/min.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ..errors import PneuhapticError
from ..models.workspace import Workspace
from ..terrain.curves import TerrainCurve, get_curve
from .numbers import equation, fixed, sig

WORKSPACE_COLOR = "#b7e4b0"
MEASURED_COLOR = "#ff8c1a"
DESIRED_COLOR = "k"
FIT_COLOR = "#222222"
#: Time buckets of a Fig. 12 panel's measured trace (:func:`envelope_index`): at most twice
#: as many points are drawn, a few per pixel of the panel.
ENVELOPE_PANEL = 1500


def tracking_legend_handles() -> list[Line2D]:
    """Legend entries of the Fig. 12 panels (workspace band, desired curve, measured force).

    Returns
    -------
    list of matplotlib.lines.Line2D
        Proxy artists for ``Figure.legend(handles=...)``.
    """
    return [Line2D([], [], color=WORKSPACE_COLOR, lw=6, label="workspace of the force model"),
            Line2D([], [], color=DESIRED_COLOR, lw=1.0, label="desired F(z)"),
            Line2D([], [], color=MEASURED_COLOR, lw=1.2, label="measured F")]


def envelope_index(y: Any, buckets: int = 1500) -> np.ndarray:
    """Indices of at most ``2 * buckets`` samples that draw like all of ``y``: each bucket's
    minimum and maximum, in sample order (chatter and spikes stay visible, drawing gets
    fast). A series shorter than ``3 * buckets`` keeps every sample.

    Parameters
    ----------
    y : array_like, shape (n_samples,)
        The series (NaNs are skipped within a bucket).
    buckets : int
        Consecutive blocks of samples, each reduced to its extremes.

    Returns
    -------
    ndarray of int
        Increasing indices into ``y``.

    Examples
    --------
    >>> envelope_index(np.arange(5.0)).tolist()
    [0, 1, 2, 3, 4]
    """
    y = np.asarray(y, dtype=float)
    k = y.size // buckets
    if k < 3:
        return np.arange(y.size)
    n = k * buckets
    yb = y[:n].reshape(buckets, k)
    lo = np.argmin(np.where(np.isnan(yb), np.inf, yb), 1)
    hi = np.argmax(np.where(np.isnan(yb), -np.inf, yb), 1)
    base = np.arange(buckets) * k
    idx = np.column_stack([base + np.minimum(lo, hi), base + np.maximum(lo, hi)]).ravel()
    return np.concatenate([idx, np.arange(n, y.size)])


def _envelope(t: Any, y: Any, buckets: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` at :func:`envelope_index` of ``y``."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    idx = envelope_index(y, buckets)
    return t[idx], y[idx]


def plot_force(ax: Axes, frame: pd.DataFrame, model: Any, *,
               title: str = "Fig. 5: force model F(z, P)") -> Axes:
    """Fig. 5: measured force against compression at each pressure level (dots, one colour per
    level) and the fitted eq. 4 at each level (dark dashed lines).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    frame : pandas.DataFrame
        Force-test log with ``z_mm`` [mm], ``pressure_psi`` [psi gauge] and ``force_N`` [N].
    model : pneuhaptic.ident.force.PolynomialForceModel
        Fitted force model (``predict(z_mm, p_psi)`` [N] and ``r2_``).
    title : str, optional
        Axes title; the fit's R^2 is appended.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    levels = np.unique(np.round(frame["pressure_psi"].to_numpy()))
    cmap = matplotlib.colormaps["viridis"]
    z = np.linspace(0, float(frame["z_mm"].max()), 100)
    step = max(1, len(frame) // 20000)
    handles: list[Any] = []
    for k, lvl in enumerate(levels):
        sel = np.abs(frame["pressure_psi"].to_numpy() - lvl) < 0.5
        color = cmap(0.9 * k / max(1, len(levels) - 1))  # the top of viridis is too pale on white
        sub = frame.loc[sel].iloc[::step]
        (data,) = ax.plot(sub["z_mm"], sub["force_N"], "o", ms=1.0, mew=0, color=color, alpha=0.35,
                          rasterized=True, label=f"{fixed(lvl, 0)} psi")
        ax.plot(z, model.predict(z, np.full_like(z, lvl)), "--", color=FIT_COLOR, lw=1.1, zorder=3)
        handles.append(Line2D([], [], ls="", marker="o", ms=5, color=color, label=data.get_label()))
    handles.append(Line2D([], [], ls="--", color=FIT_COLOR, lw=1.1, label="eq. 4 fit"))
    ax.set_xlabel("compression z [mm]")
    ax.set_ylabel("force F [N]")
    ax.set_title(f"{title}  (R$^2$ = {model.r2_:.3f})")
    ax.legend(handles=handles, fontsize=7, ncol=2, title="measured at (dots)", title_fontsize=7)
    ax.grid(alpha=0.3)
    return ax


def plot_flow(ax: Axes, model: Any, *, paper_map: Any = None, title: str | None = None) -> Axes:
    """Figs. 6-7: duty against effective Lohm, data and fitted power law.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    model : pneuhaptic.ident.flow.PowerFlowModel
        Fitted flow map (``lohm_`` [Lohm] and ``duty_`` [%] data, ``a_``, ``b_``, ``c_``).
    paper_map : pneuhaptic.models.flow.FlowMap, optional
        The paper's map, drawn dashed for comparison.
    title : str, optional
        Axes title (default: "Fig. 6: outlet ..." or "Fig. 7: inlet ..." with the RMSE).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    step = max(1, model.duty_.size // 20000)
    ax.plot(model.lohm_[::step], model.duty_[::step], ".", ms=1.5, alpha=0.4, label="bench data",
            rasterized=True)
    lo = np.geomspace(model.lohm_.min(), model.lohm_.max(), 200)
    ax.plot(lo, model.predict(lo), "r-", lw=1.6,
            label="fit DC = " + equation([(model.a_, f"L^-{sig(model.b_, 3)}"), (model.c_, "")], 4))
    if paper_map is not None:
        ax.plot(lo, paper_map.duty_pct(lo), "k--", lw=1.2,
                label="paper DC = " + equation([(paper_map.a, f"L^-{sig(paper_map.b, 3)}"),
                                                (paper_map.c, "")], 4))
    ax.set_xscale("log")
    ax.set_xlabel("effective flow resistance L [Lohm]")
    ax.set_ylabel("duty cycle [%]")
    fig_no = "Fig. 6: outlet" if model.valve == "out" else "Fig. 7: inlet"
    ax.set_title(title or f"{fig_no} flow model (RMSE {model.rmse_pct_:.2f} %)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return ax


def plot_bandwidth(ax: Axes, fits: Mapping[str, Any], *,
                   title: str = "Fig. 8: closed-loop pressure response",
                   paper_fit: Mapping[str, float] | None = None) -> Axes:
    """Fig. 8: measured gain points and fitted eq. 8 per PWM frequency, bandwidth marked.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    fits : mapping of str to pneuhaptic.ident.sweep.SecondOrderFit
        Legend label -> fitted second-order model (``points_`` with ``freq_hz`` [Hz] and
        ``gain_db`` [dB], ``zeta_``, ``wn_rad_s_`` [rad/s], ``bandwidth_hz_`` [Hz]).
    title : str, optional
        Axes title.
    paper_fit : mapping of str to float, optional
        The paper's own eq. 8 (``zeta``, ``wn_rad_s`` [rad/s], ``bandwidth_hz`` [Hz]) drawn
        as a black dashed line for comparison.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    if paper_fit is not None:
        zeta, wn = paper_fit["zeta"], paper_fit["wn_rad_s"]
        ff = np.geomspace(0.3, 60.0, 300)
        s = 2j * np.pi * ff
        gain = 20 * np.log10(np.abs(wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)))
        ax.semilogx(ff, gain, "k--", lw=1.2,
                    label=f"paper, 40 Hz: zeta={zeta:.2f}, wn={wn:.1f} rad/s, "
                          f"BW={paper_fit['bandwidth_hz']:.1f} Hz")
    for k, (label, fit) in enumerate(fits.items()):
        color = f"C{k}"
        f = np.array([p.freq_hz for p in fit.points_])
        g = np.array([p.gain_db for p in fit.points_])
        ax.semilogx(f, g, "o", color=color, ms=4)
        ff = np.geomspace(f.min(), f.max() * 1.5, 200)
        ax.semilogx(ff, fit.predict(ff), "-", color=color,
                    label=f"{label}: zeta={fit.zeta_:.2f}, wn={fit.wn_rad_s_:.1f} rad/s, "
                          f"BW={fit.bandwidth_hz_:.1f} Hz")
        ax.axvline(fit.bandwidth_hz_, color=color, ls=":", lw=1)
    ax.axhline(-3, color="k", lw=0.8, ls="--")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("gain [dB]")
    ax.set_title(title)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return ax


def plot_workspace(ax: Axes, workspace: Workspace, curves: Mapping[str, TerrainCurve], *,
                   title: str = "Fig. 11: haptic workspace and the desired curves") -> Axes:
    """Fig. 11: the workspace band (light green) and the desired curves.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    workspace : pneuhaptic.models.workspace.Workspace
        Force band [N] over compression [mm] at 0 psi .. supply.
    curves : mapping of str to pneuhaptic.terrain.curves.TerrainCurve
        Legend label -> desired force-compression curve.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    ax.fill_between(workspace.z_mm, workspace.force_min_n, workspace.force_max_n,
                    color=WORKSPACE_COLOR, label=f"workspace (0-{workspace.supply_psi:g} psi)")
    z = workspace.z_mm
    for k, (name, c) in enumerate(curves.items()):
        ax.plot(z, c.force_at(z), color=f"C{k}", lw=1.6, label=name)
    ax.set_ylim(0, max(320.0, float(workspace.force_max_n.max()) * 1.1))
    ax.set_xlabel("compression z [mm]")
    ax.set_ylabel("force [N]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_tracking(ax: Axes, workspace: Workspace, result: Any = None, *, curve: str = "",
                  rate_mm_s: float = 0.0, xlabel: bool = True, ylabel: bool = True,
                  title_size: float = 8.0) -> Axes:
    """One panel of Fig. 12: workspace band, desired curve and measured force of one run.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    workspace : pneuhaptic.models.workspace.Workspace
        Force band [N] over compression [mm] of the controller's force model.
    result : pneuhaptic.workflows.evaluate.CaseResult, optional
        The run (its ``frame`` has ``z_mm`` [mm], ``force_N`` and ``force_des_N`` [N]);
        ``None`` draws the band only.
    curve : str, optional
        Curve name (the title; the desired curve is looked up by it, else taken from the log).
    rate_mm_s : float, optional
        Compression rate of the run [mm/s] (the title).
    xlabel, ylabel : bool, optional
        Whether to label the x and y axes (bottom row and left column of the grid).
    title_size : float, optional
        Font size of the panel title (curve, rate, mean error) [pt].

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    ax.fill_between(workspace.z_mm, workspace.force_min_n, workspace.force_max_n,
                    color=WORKSPACE_COLOR)
    if result is not None:
        f = result.frame
        zz = np.linspace(0, 20, 200)
        force = f["force_N"].to_numpy()
        idx = envelope_index(force, ENVELOPE_PANEL)  # a panel is ~290 px wide
        ax.plot(f["z_mm"].to_numpy()[idx], force[idx], color=MEASURED_COLOR, lw=0.6,
                rasterized=True)
        try:
            ax.plot(zz, get_curve(curve).force_at(zz), "-", color=DESIRED_COLOR, lw=1.0)
        except PneuhapticError:  # a user's curve known only by its log
            ax.plot(f["z_mm"], f["force_des_N"], ".", color=DESIRED_COLOR, ms=0.5)
        ax.set_title(f"{curve}, {rate_mm_s:g} mm/s: {result.mean_n:.1f} N", fontsize=title_size)
    ax.set_ylim(0, 320)
    ax.grid(alpha=0.3)
    if xlabel:
        ax.set_xlabel("compression z [mm]", fontsize=8)
    if ylabel:
        ax.set_ylabel("force F [N]", fontsize=8)
    ax.tick_params(labelsize=7)
    return ax


def plot_time_response(ax_flow: Axes, ax_force: Axes, result: Any, *, title: str) -> tuple[Axes, Axes]:
    """Figs. 13-14: desired flow, desired and measured force against time.

    Long logs are drawn through their per-bucket minimum and maximum (about 3,000 points a
    line), which looks the same at figure resolution.

    Parameters
    ----------
    ax_flow : matplotlib.axes.Axes
        Upper axes: ``q_des_lpm`` [L/min] against time [s].
    ax_force : matplotlib.axes.Axes
        Lower axes: ``force_des_N`` and ``force_N`` [N] against time [s].
    result : pneuhaptic.workflows.evaluate.CaseResult
        The run whose ``frame`` is plotted.
    title : str
        Title of the upper axes.

    Returns
    -------
    tuple of matplotlib.axes.Axes
        ``(ax_flow, ax_force)``.
    """
    f = result.frame
    t = f["time_s"].to_numpy()
    ax_flow.plot(*_envelope(t, f["q_des_lpm"]), color="C0", lw=0.8, rasterized=True)
    ax_flow.set_ylabel("desired flow [L/min]")
    ax_flow.grid(alpha=0.3)
    ax_force.plot(*_envelope(t, f["force_des_N"]), "-", color=DESIRED_COLOR, lw=1.0, label="F_des")
    ax_force.plot(*_envelope(t, f["force_N"]), color=MEASURED_COLOR, lw=0.7, label="F measured",
                  rasterized=True)
    ax_force.set_ylabel("force [N]")
    ax_force.set_xlabel("time [s]")
    ax_force.legend(fontsize=8)
    ax_force.grid(alpha=0.3)
    ax_flow.set_title(title)
    return ax_flow, ax_force


__all__ = ["ENVELOPE_PANEL", "envelope_index", "plot_bandwidth", "plot_flow", "plot_force",
           "plot_time_response", "plot_tracking", "plot_workspace", "tracking_legend_handles"]
