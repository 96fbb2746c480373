"""Figures of the paper regenerated from logs and fitted models (matplotlib, no display)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..errors import PneuhapticError  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    """Write the figure as PNG and, beside it, SVG (dense data layers rasterised in it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    if path.suffix.lower() == ".png":
        fig.savefig(path.with_suffix(".svg"), dpi=110)
    plt.close(fig)
    return path


def force_figure(frame, model, path, *, title: str = "Fig. 5: force model F(z, P)") -> Path:
    """Fig. 5: measured force against compression at each pressure level, and the fit."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    levels = np.unique(np.round(frame["pressure_psi"].to_numpy()))
    cmap = plt.get_cmap("viridis")
    z = np.linspace(0, float(frame["z_mm"].max()), 100)
    step = max(1, len(frame) // 20000)
    for k, lvl in enumerate(levels):
        sel = np.abs(frame["pressure_psi"].to_numpy() - lvl) < 0.5
        color = cmap(k / max(1, len(levels) - 1))
        sub = frame.loc[sel].iloc[::step]
        ax.plot(sub["z_mm"], sub["force_N"], ".", ms=1.2, color=color, alpha=0.5, rasterized=True)
        ax.plot(z, model.predict(z, np.full_like(z, lvl)), "-", color=color, lw=1.4,
                label=f"{lvl:.0f} psi")
    ax.set_xlabel("compression z [mm]")
    ax.set_ylabel("force F [N]")
    ax.set_title(f"{title}  (R$^2$ = {model.r2_:.3f})")
    ax.legend(fontsize=7, ncol=2, title="pressure", title_fontsize=7)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def flow_figure(model, path, *, paper_map=None, title: str | None = None) -> Path:
    """Figs. 6-7: duty against effective Lohm, data and fitted power law."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    step = max(1, model.duty_.size // 20000)
    ax.plot(model.lohm_[::step], model.duty_[::step], ".", ms=1.5, alpha=0.4, label="bench data",
            rasterized=True)
    lo = np.geomspace(model.lohm_.min(), model.lohm_.max(), 200)
    ax.plot(lo, model.predict(lo), "r-", lw=1.6,
            label=f"fit DC = {model.a_:.0f} L^-{model.b_:.3f} + {model.c_:.1f}")
    if paper_map is not None:
        ax.plot(lo, paper_map.duty_pct(lo), "k--", lw=1.2,
                label=f"paper DC = {paper_map.a:.0f} L^-{paper_map.b} + {paper_map.c}")
    ax.set_xscale("log")
    ax.set_xlabel("effective flow resistance L [Lohm]")
    ax.set_ylabel("duty cycle [%]")
    fig_no = "Fig. 6: outlet" if model.valve == "out" else "Fig. 7: inlet"
    ax.set_title(title or f"{fig_no} flow model (RMSE {model.rmse_pct_:.2f} %)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, path)


def bandwidth_figure(fits: dict[str, object], path, *, title: str = "Fig. 8: closed-loop "
                     "pressure response") -> Path:
    """Fig. 8: measured gain points and fitted eq. 8 per PWM frequency, bandwidth marked."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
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
    return _save(fig, path)


def workspace_figure(workspace, curves, path, *, title: str = "Fig. 11: haptic workspace and "
                     "the desired curves") -> Path:
    """Fig. 11: the workspace band (light green) and the desired curves."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.fill_between(workspace.z_mm, workspace.force_min_n, workspace.force_max_n,
                    color="#b7e4b0", label=f"workspace (0-{workspace.supply_psi:g} psi)")
    z = workspace.z_mm
    for k, (name, c) in enumerate(curves.items()):
        ax.plot(z, c.force_at(z), color=f"C{k}", lw=1.6, label=name)
    ax.set_ylim(0, max(320.0, float(workspace.force_max_n.max()) * 1.1))
    ax.set_xlabel("compression z [mm]")
    ax.set_ylabel("force [N]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def tracking_grid_figure(workspace, results, path, *, title: str = "Fig. 12: force tracking "
                         "on the four curves") -> Path:
    """Fig. 12: for each curve (rows) and rate (columns), workspace, F_des and measured F."""
    curves = sorted({r.curve for r in results})
    rates = sorted({r.rate_mm_s for r in results})
    fig, axes = plt.subplots(len(curves), len(rates), figsize=(2.6 * len(rates), 2.2 * len(curves)),
                             squeeze=False, sharex=True, sharey=True)
    by = {(r.curve, r.rate_mm_s): r for r in results}
    for i, c in enumerate(curves):
        for j, rate in enumerate(rates):
            ax = axes[i][j]
            ax.fill_between(workspace.z_mm, workspace.force_min_n, workspace.force_max_n,
                            color="#b7e4b0")
            r = by.get((c, rate))
            if r is not None:
                from ..terrain.curves import get_curve

                f = r.frame
                zz = np.linspace(0, 20, 200)
                ax.plot(f["z_mm"], f["force_N"], color="#ff8c1a", lw=0.6, rasterized=True)
                try:
                    ax.plot(zz, get_curve(c).force_at(zz), "k-", lw=1.0)
                except PneuhapticError:  # a user's curve known only by its log
                    ax.plot(f["z_mm"], f["force_des_N"], "k.", ms=0.5)
                ax.set_title(f"{c}, {rate:g} mm/s: {r.mean_n:.1f} N", fontsize=8)
            ax.set_ylim(0, 320)
            ax.grid(alpha=0.3)
            if i == len(curves) - 1:
                ax.set_xlabel("z [mm]", fontsize=8)
            if j == 0:
                ax.set_ylabel("F [N]", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(title + " (green: workspace, black: desired, orange: measured)", fontsize=9)
    return _save(fig, path)


def time_response_figure(result, path, *, title: str) -> Path:
    """Figs. 13-14: Q_des, F_des and F against time."""
    f = result.frame
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 4.6), sharex=True)
    a1.plot(f["time_s"], f["q_des_lpm"], color="C0", lw=0.8, rasterized=True)
    a1.set_ylabel("Q_des [L/min]")
    a1.grid(alpha=0.3)
    a2.plot(f["time_s"], f["force_des_N"], "k-", lw=1.0, label="F_des")
    a2.plot(f["time_s"], f["force_N"], color="#ff8c1a", lw=0.7, label="F measured", rasterized=True)
    a2.set_ylabel("force [N]")
    a2.set_xlabel("time [s]")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    a1.set_title(title)
    return _save(fig, path)
