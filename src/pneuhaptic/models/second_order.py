"""The fitted closed-loop pressure response (paper eq. 8): a frozen value that the sweep
estimator (:class:`~pneuhaptic.ident.sweep.SecondOrderFit`) produces and reports consume.

Eq. 8 is ``G(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)``; the complex fit adds a DC gain
``K`` and a pure delay ``tau``: ``K G(s) exp(-s tau)``. The delay is kept separate from the
rational transfer function (:meth:`SecondOrderModel.transfer_function` gives ``K G(s)``, or
``K G(s)`` times a Pade approximant of the delay with ``pade_order``), so
``control.bandwidth`` works on it; the delay does not change the magnitude, so the
bandwidth (the -3 dB frequency relative to the DC gain) is that of ``G``. The measured
response points the fit used travel with it (:meth:`SecondOrderModel.to_frd`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..errors import ParameterError
from ..io.atomic import write_json_atomic
from ..io.models import load_json


@dataclass(frozen=True)
class ResponsePoint:
    """One measured point of the frequency response.

    Attributes
    ----------
    freq_hz : float
        Frequency [Hz].
    gain_db : float
        Gain of the output over the reference [dB].
    phase_deg : float
        Phase of the output relative to the reference [deg].
    coherence : float
        Share of the output's variance the response explains, 0-1 [-].
    """

    freq_hz: float
    gain_db: float
    phase_deg: float
    coherence: float


def second_order(zeta: float, wn_rad_s: float) -> control.TransferFunction:
    """Eq. 8 as a python-control transfer function.

    Parameters
    ----------
    zeta : float
        Damping ratio [-].
    wn_rad_s : float
        Natural frequency [rad/s].

    Returns
    -------
    control.TransferFunction
        ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``.
    """
    return control.tf([wn_rad_s**2], [1.0, 2 * zeta * wn_rad_s, wn_rad_s**2])


def gain_db(zeta: float, wn_rad_s: float, w_rad_s: Any) -> np.ndarray:
    """Gain of eq. 8 [dB] at angular frequencies ``w_rad_s``.

    Parameters
    ----------
    zeta : float
        Damping ratio [-].
    wn_rad_s : float
        Natural frequency [rad/s].
    w_rad_s : array_like
        Angular frequencies [rad/s].

    Returns
    -------
    ndarray
        Same shape as ``w_rad_s``.
    """
    s = 1j * np.asarray(w_rad_s, float)
    return np.asarray(20 * np.log10(np.abs(wn_rad_s**2 / (s**2 + 2 * zeta * wn_rad_s * s
                                                             + wn_rad_s**2))))


def _number(path: str | Path, d: dict[str, Any], key: str, default: float | None = None) -> float:
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParameterError(f"{path}: {key!r}={v!r}: expected a number")
    return float(v)


@dataclass(frozen=True)
class SecondOrderModel:
    """A fitted eq. 8 with the response points it was fitted to.

    Attributes
    ----------
    zeta : float
        Damping ratio [-] (> 0).
    wn_rad_s : float
        Natural frequency [rad/s] (> 0).
    bandwidth_hz : float
        -3 dB frequency of the fitted transfer function [Hz].
    points : tuple of ResponsePoint
        Measured response points the fit used (may be empty).
    method : str
        How the points were estimated: ``"stepped-sine"``, ``"chirp"`` or ``"points"``
        (given directly).
    rmse_db : float
        RMS gain error of the fit at the points [dB] (NaN if unknown).
    gain : float
        DC gain K [-] (1 for the paper's magnitude fit).
    delay_s : float
        Pure delay tau [s] (0 for the magnitude fit), kept out of the transfer function.
    fit : str
        ``"complex"`` (gain and delay fitted to the complex response) or ``"magnitude"``
        (the paper's dB fit with K = 1).
    hold_hz : float
        Rate of the PWM sample-and-hold modelled in the fit [Hz] (0: none).
    ci95 : dict of str to (float, float)
        95 % bootstrap interval of ``zeta``, ``wn_rad_s``, ``bandwidth_hz`` (and ``gain``,
        ``delay_s`` for the complex fit); empty if unknown.
    degenerate : tuple of str
        Why the fit is degenerate (kept with ``allow_degenerate``); empty when it is not.
    """

    zeta: float
    wn_rad_s: float
    bandwidth_hz: float
    points: tuple[ResponsePoint, ...] = ()
    method: str = "points"
    rmse_db: float = math.nan
    gain: float = 1.0
    delay_s: float = 0.0
    fit: str = "magnitude"
    hold_hz: float = 0.0
    ci95: dict[str, tuple[float, float]] = field(default_factory=dict)
    degenerate: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("zeta", "wn_rad_s", "bandwidth_hz"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ParameterError(f"SecondOrderModel.{name}={v!r}: expected a finite number > 0")
        if not (math.isfinite(self.gain) and self.gain > 0 and math.isfinite(self.delay_s)):
            raise ParameterError(f"SecondOrderModel: gain={self.gain!r}, delay_s={self.delay_s!r}: "
                                 "expected a finite gain > 0 and a finite delay")
        object.__setattr__(self, "points", tuple(self.points))
        object.__setattr__(self, "degenerate", tuple(self.degenerate))

    def __repr__(self) -> str:
        extra = (f", K={self.gain:.3g}, delay={1e3 * self.delay_s:.3g} ms" if self.fit == "complex"
                 else "")
        flag = ", DEGENERATE" if self.degenerate else ""
        return (f"SecondOrderModel(zeta={self.zeta:.3g}, wn={self.wn_rad_s:.4g} rad/s, "
                f"bandwidth={self.bandwidth_hz:.3g} Hz{extra}; {len(self.points)} points, "
                f"{self.method}, {self.fit} fit, RMSE {self.rmse_db:.3g} dB{flag})")

    def transfer_function(self, pade_order: int | None = None) -> control.TransferFunction:
        """The fitted ``K G(s)`` as a python-control transfer function.

        Parameters
        ----------
        pade_order : int, optional
            When given, the delay ``exp(-s tau)`` is included as a Pade approximant of
            this order (``control.pade``); by default it is left out (see ``delay_s``).

        Returns
        -------
        control.TransferFunction
        """
        tf = self.gain * second_order(self.zeta, self.wn_rad_s)
        if pade_order is not None and self.delay_s > 0:
            num, den = control.pade(self.delay_s, int(pade_order))
            tf = tf * control.tf(num, den)
        return tf

    def frequency_response(self, freq_hz: Any) -> np.ndarray:
        """Complex response ``K G(j w) exp(-j w tau)`` at ``freq_hz`` (no PWM hold).

        Parameters
        ----------
        freq_hz : array_like
            Frequencies [Hz].

        Returns
        -------
        ndarray of complex
            Same shape as ``freq_hz``.
        """
        s = 2j * np.pi * np.asarray(freq_hz, float)
        w2 = self.wn_rad_s**2
        return np.asarray(self.gain * w2 / (s**2 + 2 * self.zeta * self.wn_rad_s * s + w2)
                          * np.exp(-s * self.delay_s))

    def to_frd(self) -> control.FrequencyResponseData:
        """The measured points as a python-control ``FrequencyResponseData`` (rad/s)."""
        if not self.points:
            raise ParameterError("SecondOrderModel.to_frd: the model carries no measured points")
        pts = sorted(self.points, key=lambda p: p.freq_hz)
        h = np.array([10 ** (p.gain_db / 20) * np.exp(1j * np.radians(p.phase_deg)) for p in pts])
        return control.FrequencyResponseData(h, 2 * np.pi * np.array([p.freq_hz for p in pts]))

    def simulate(self, t_s: Any, ref: Any, *, initial_output: float | None = None) -> np.ndarray:
        """Output of the fitted model to a reference (``control.forced_response``).

        The model starts at rest: at steady state with the output at ``initial_output``
        (default: ``K`` times the reference's first value), the input before the record
        at the matching level. When the fit modelled the PWM sample-and-hold
        (``hold_hz``), the reference is sampled and held at that rate (from the record's
        start). The delay is applied exactly, by evaluating the reference at ``t - tau``
        (the rest level before the record starts); ``K G(s)`` is simulated on the deviation
        from that level.

        Parameters
        ----------
        t_s : array_like, shape (n,)
            Time [s], uniformly spaced.
        ref : array_like, shape (n,)
            Reference (any unit).
        initial_output : float, optional
            Output at rest before the record, in the reference's unit.

        Returns
        -------
        ndarray, shape (n,)
            Predicted output, in the reference's unit.
        """
        t = np.asarray(t_s, float)
        r = np.asarray(ref, float)
        u0 = float(r[0]) if initial_output is None else float(initial_output) / self.gain
        if self.hold_hz > 0:
            held = t[0] + np.floor((t - t[0]) * self.hold_hz) / self.hold_hz
            r = np.interp(held, t, r)
        shifted = np.interp(t - self.delay_s, t, r, left=u0) - u0
        resp = control.forced_response(self.transfer_function(), t - t[0], shifted)
        return np.asarray(resp.outputs, float).ravel() + self.gain * u0

    def predict(self, freq_hz: Any) -> np.ndarray:
        """Gain of the fit [dB] at ``freq_hz``.

        Parameters
        ----------
        freq_hz : array_like
            Frequencies [Hz].

        Returns
        -------
        ndarray
            Same shape as ``freq_hz``.
        """
        return gain_db(self.zeta, self.wn_rad_s, 2 * np.pi * np.asarray(freq_hz, float)) \
            + 20 * np.log10(self.gain)

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify bandwidth --json`` object."""
        return {"zeta": self.zeta, "wn_rad_s": self.wn_rad_s,
                "bandwidth_hz": self.bandwidth_hz, "method": self.method,
                "rmse_db": self.rmse_db, "gain": self.gain, "delay_s": self.delay_s,
                "fit": self.fit, "hold_hz": self.hold_hz,
                "ci95": {k: list(v) for k, v in self.ci95.items()},
                "degenerate": list(self.degenerate),
                "points": [{"freq_hz": p.freq_hz, "gain_db": p.gain_db,
                            "phase_deg": p.phase_deg, "coherence": p.coherence}
                           for p in self.points]}

    def save(self, path: str | Path) -> None:
        """Write the model as JSON (:meth:`load` reads it back).

        Parameters
        ----------
        path : str or Path
            File to write.
        """
        write_json_atomic(path, self.to_json_dict())

    @classmethod
    def load(cls, path: str | Path) -> SecondOrderModel:
        """Read a model written by :meth:`save`; errors name the file and the key.

        Parameters
        ----------
        path : str or Path
            Model JSON file.

        Returns
        -------
        SecondOrderModel
        """
        d = load_json(path, ("zeta", "wn_rad_s", "bandwidth_hz"))
        raw = d.get("points", [])
        if not isinstance(raw, list):
            raise ParameterError(f"{path}: 'points': expected a list of response points")
        try:
            points = tuple(ResponsePoint(*(_number(path, p, k) for k in
                                           ("freq_hz", "gain_db", "phase_deg", "coherence")))
                           for p in raw)
        except (TypeError, AttributeError):
            raise ParameterError(f"{path}: 'points': expected objects with freq_hz, gain_db, "
                                 "phase_deg and coherence") from None
        method = d.get("method", "points")
        ci = d.get("ci95", {})
        if not isinstance(ci, dict) or not all(
                isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) for x in v)
                for v in ci.values()):
            raise ParameterError(f"{path}: 'ci95': expected a mapping of names to [lo, hi]")
        degenerate = d.get("degenerate", [])
        if not isinstance(degenerate, list):
            raise ParameterError(f"{path}: 'degenerate': expected a list of reasons")
        try:
            return cls(_number(path, d, "zeta"), _number(path, d, "wn_rad_s"),
                       _number(path, d, "bandwidth_hz"), points, str(method),
                       _number(path, d, "rmse_db", math.nan) if d.get("rmse_db") is not None
                       else math.nan, gain=_number(path, d, "gain", 1.0),
                       delay_s=_number(path, d, "delay_s", 0.0), fit=str(d.get("fit", "magnitude")),
                       hold_hz=_number(path, d, "hold_hz", 0.0),
                       ci95={str(k): (float(v[0]), float(v[1])) for k, v in ci.items()},
                       degenerate=tuple(map(str, degenerate)))
        except ParameterError as exc:
            raise ParameterError(str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}") from None
