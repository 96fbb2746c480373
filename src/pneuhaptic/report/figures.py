"""Figures of the paper regenerated from logs and fitted models (matplotlib, no display)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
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
        ax.plot(sub["z_mm"], sub["force_N"], ".", ms=1.2, color=color, alpha=0.5)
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
    ax.plot(model.lohm_[::step], model.duty_[::step], ".", ms=1.5, alpha=0.4, label="bench data")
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
