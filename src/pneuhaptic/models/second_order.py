"""The fitted closed-loop pressure response (paper eq. 8): a frozen value that the sweep
estimator (:class:`~pneuhaptic.ident.sweep.SecondOrderFit`) produces and reports consume.

Eq. 8 is ``G(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)``; the bandwidth is the -3 dB
frequency of that transfer function (``control.bandwidth``). The measured response points
the fit used travel with it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..errors import ParameterError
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
    """

    zeta: float
    wn_rad_s: float
    bandwidth_hz: float
    points: tuple[ResponsePoint, ...] = ()
    method: str = "points"
    rmse_db: float = math.nan

    def __post_init__(self) -> None:
        for name in ("zeta", "wn_rad_s", "bandwidth_hz"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ParameterError(f"SecondOrderModel.{name}={v!r}: expected a finite number > 0")
        object.__setattr__(self, "points", tuple(self.points))

    def __repr__(self) -> str:
        return (f"SecondOrderModel(zeta={self.zeta:.3g}, wn={self.wn_rad_s:.4g} rad/s, "
                f"bandwidth={self.bandwidth_hz:.3g} Hz; {len(self.points)} points, "
                f"{self.method}, RMSE {self.rmse_db:.3g} dB)")

    def transfer_function(self) -> control.TransferFunction:
        """The fitted eq. 8 as a python-control transfer function."""
        return second_order(self.zeta, self.wn_rad_s)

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
        return gain_db(self.zeta, self.wn_rad_s, 2 * np.pi * np.asarray(freq_hz, float))

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify bandwidth --json`` object."""
        return {"zeta": self.zeta, "wn_rad_s": self.wn_rad_s,
                "bandwidth_hz": self.bandwidth_hz, "method": self.method,
                "rmse_db": self.rmse_db,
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
        Path(path).write_text(json.dumps(self.to_json_dict(), indent=2))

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
        try:
            return cls(_number(path, d, "zeta"), _number(path, d, "wn_rad_s"),
                       _number(path, d, "bandwidth_hz"), points, str(method),
                       _number(path, d, "rmse_db", math.nan) if d.get("rmse_db") is not None
                       else math.nan)
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None
