"""Fig. 8 as a Bode plot: the measured gain and phase of the closed pressure loop, the fitted
eq. 8 (with its DC gain, delay and PWM hold when the fit is complex) and its 95 % band.

The band is the envelope of the fitted response over the corners of the 95 % intervals
of its parameters (zeta, omega_n and, for the complex fit, K and tau): a picture of how far
the fit may move, not a joint confidence region. The axes follow the measured points and
the fits; a band wider than that is cut at the axes' edges. Phases are unwrapped along the fit; each
measured phase is drawn at the turn (a multiple of 360 degrees) nearest the fit's.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from ..ident.frf_fit import model_response


def _response(m: Any, ff: np.ndarray, **over: float) -> np.ndarray:
    """Complex response of the fitted model ``m`` (a SecondOrderModel), parameters overridden."""
    p = {"gain": m.gain, "zeta": m.zeta, "wn_rad_s": m.wn_rad_s, "delay_s": m.delay_s, **over}
    if m.fit != "complex":  # the paper's magnitude fit: K = 1, no delay, no hold
        p["gain"], p["delay_s"] = 1.0, 0.0
    return model_response(ff, p["gain"], p["zeta"], p["wn_rad_s"], p["delay_s"],
                          m.hold_hz if m.fit == "complex" and m.hold_hz else None)


def fit_curves(m: Any, ff: np.ndarray) -> dict[str, np.ndarray]:
    """Gain [dB] and unwrapped phase [deg] of a fitted eq. 8 and of its 95 % band.

    Parameters
    ----------
    m : pneuhaptic.models.second_order.SecondOrderModel
        The fitted model (``ci95`` gives the band; without it the band is the fit).
    ff : ndarray, shape (n,)
        Frequencies [Hz], increasing.

    Returns
    -------
    dict of str to ndarray, shape (n,)
        ``gain_db``, ``phase_deg``, ``gain_lo_db``, ``gain_hi_db``, ``phase_lo_deg``,
        ``phase_hi_deg``.
    """
    h = _response(m, ff)
    gain = 20 * np.log10(np.abs(h))
    phase = np.degrees(np.unwrap(np.angle(h)))
    keys = [k for k in ("zeta", "wn_rad_s", "gain", "delay_s") if k in (m.ci95 or {})]
    gains, phases = [gain], [phase]
    for corner in itertools.product(*[m.ci95[k] for k in keys]):
        hc = _response(m, ff, **dict(zip(keys, map(float, corner), strict=True)))
        gains.append(20 * np.log10(np.abs(hc)))
        phases.append(np.degrees(np.unwrap(np.angle(hc))))
    g, ph = np.array(gains), np.array(phases)
    return {"gain_db": gain, "phase_deg": phase, "gain_lo_db": g.min(0), "gain_hi_db": g.max(0),
            "phase_lo_deg": ph.min(0), "phase_hi_deg": ph.max(0)}


def plot_bode(ax_mag: Axes, ax_phase: Axes, fits: Mapping[str, Any], *,
              title: str = "Fig. 8: closed-loop pressure response",
              paper_fit: Mapping[str, float] | None = None) -> tuple[Axes, Axes]:
    """Fig. 8: measured gain and phase per PWM frequency, the fitted eq. 8 and its band.

    Parameters
    ----------
    ax_mag, ax_phase : matplotlib.axes.Axes
        Gain [dB] and phase [degrees] against frequency [Hz].
    fits : mapping of str to pneuhaptic.ident.sweep.SecondOrderFit
        Legend label -> fitted second-order model (an estimator, its ``model_`` with the
        points, or a :class:`~pneuhaptic.models.second_order.SecondOrderModel`).
    title : str, optional
        Title of the gain axes.
    paper_fit : mapping of str to float, optional
        The paper's own eq. 8 (``zeta``, ``wn_rad_s`` [rad/s], ``bandwidth_hz`` [Hz]), black
        dashed (K = 1, no delay: the paper fitted the magnitude only).

    Returns
    -------
    (matplotlib.axes.Axes, matplotlib.axes.Axes)
    """
    if paper_fit is not None:
        ff = np.geomspace(0.3, 60.0, 300)
        h = model_response(ff, 1.0, paper_fit["zeta"], paper_fit["wn_rad_s"], 0.0)
        label = (f"paper, 40 Hz: zeta = {paper_fit['zeta']:.2f}, omega_n = "
                 f"{paper_fit['wn_rad_s']:.1f} rad/s, bandwidth {paper_fit['bandwidth_hz']:.1f} Hz")
        ax_mag.semilogx(ff, 20 * np.log10(np.abs(h)), "k--", lw=1.1, label=label)
        ax_phase.semilogx(ff, np.degrees(np.unwrap(np.angle(h))), "k--", lw=1.1)
    seen_g: list[np.ndarray] = []
    seen_p: list[np.ndarray] = []
    for k, (label, fit) in enumerate(fits.items()):
        color, m = f"C{k}", getattr(fit, "model_", fit)
        f = np.array([p.freq_hz for p in m.points])
        g = np.array([p.gain_db for p in m.points])
        ph = np.array([p.phase_deg for p in m.points])
        ff = np.geomspace(f.min(), f.max() * 1.5, 200)
        c = fit_curves(m, ff)
        near = np.interp(f, ff, c["phase_deg"])
        ph = ph - 360.0 * np.round((ph - near) / 360.0)
        ax_mag.fill_between(ff, c["gain_lo_db"], c["gain_hi_db"], color=color, alpha=0.18, lw=0)
        ax_phase.fill_between(ff, c["phase_lo_deg"], c["phase_hi_deg"], color=color, alpha=0.18,
                              lw=0)
        extra = f", delay {1e3 * m.delay_s:.1f} ms" if m.fit == "complex" else ""
        ax_mag.semilogx(ff, c["gain_db"], "-", color=color,
                        label=f"{label}: zeta = {m.zeta:.2f}, omega_n = {m.wn_rad_s:.1f} rad/s"
                              f"{extra}, bandwidth {m.bandwidth_hz:.1f} Hz")
        ax_phase.semilogx(ff, c["phase_deg"], "-", color=color)
        seen_g += [g, c["gain_db"]]
        seen_p += [ph, c["phase_deg"]]
        ax_mag.semilogx(f, g, "o", color=color, ms=4)
        ax_phase.semilogx(f, ph, "o", color=color, ms=4)
        for ax in (ax_mag, ax_phase):
            ax.axvline(m.bandwidth_hz, color=color, ls=":", lw=1)
    if seen_g:  # the axes follow the data and fits; a wide band is cut at their edges
        g_all, p_all = np.concatenate(seen_g), np.concatenate(seen_p)
        ax_mag.set_ylim(min(float(np.nanmin(g_all)), -3.0) - 6.0, float(np.nanmax(g_all)) + 3.0)
        ax_phase.set_ylim(float(np.nanmin(p_all)) - 20.0, float(np.nanmax(p_all)) + 20.0)
    ax_mag.axhline(-3, color="k", lw=0.8, ls="--")
    ax_mag.set_ylabel("gain [dB]")
    ax_phase.set_ylabel("phase [degrees]")
    ax_phase.set_xlabel("frequency [Hz]")
    ax_mag.set_title(title)
    ax_mag.legend(fontsize=6.5)
    for ax in (ax_mag, ax_phase):
        ax.grid(alpha=0.3, which="both")
    return ax_mag, ax_phase


__all__ = ["fit_curves", "plot_bode"]
