"""Predicting a held-out log with an identified model (``pneuhaptic compare MODEL LOG``).

The model file says what it is (the keys of its JSON):

* a force model (eq. 4, ``coefficients``) on a force log: the force [N] from z and P on
  the samples in contact (z > 0), the samples ``identify force`` fits, so that its R^2 and
  this fit describe the same samples;
* a flow map (eqs. 6-7, ``valve``, ``a``, ``b``, ``c``) on a flow log: the valve's duty [%]
  from the effective resistance of the measured flow at the measured pressures (the
  samples the flow estimator would use), clipped to 0-100 %;
* a second-order model (eq. 8, ``zeta``, ``wn_rad_s``) on a sweep log: the output pressure
  [psi] from the reference, by ``control.forced_response`` of the fitted transfer function
  with the delay applied exactly, starting at rest at the log's initial output level (the
  mean of its first 10 ms; MATLAB's ``compare`` estimates the initial state).

The scores are MATLAB ``compare``'s ``fit_pct = 100 (1 - ||y - y_hat|| / ||y - mean(y)||)``
(100 is perfect, 0 no better than the mean, negative worse) and the RMSE in the channel's
unit. Whether the log is one the model was fitted on, and whether it lies within the
model's fitted ranges, is :mod:`pneuhaptic.ident.compare_checks`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from ..errors import IdentificationError, PneuhapticError
from ..io.models import load_json
from ..models.flow import FlowMap
from ..models.force import ForceModel
from ..models.second_order import SecondOrderModel
from ..units import STANDARD_ATMOSPHERE_PSIA
from .base import LogInput, as_frame
from .flow import PowerFlowModel

__all__ = ["Comparison", "ModelKind", "compare", "compare_flow", "compare_force", "compare_sweep",
           "contact_mask", "fit_percent", "load_model", "required_columns"]


ModelKind = Literal["force", "flow", "sweep"]
"""What a model file holds: eq. 4, a flow map (eqs. 6-7) or eq. 8."""

INITIAL_S = 0.01
"""Span at the start of a sweep log whose mean output is the initial rest level [s]."""


def fit_percent(y: Any, y_hat: Any) -> float:
    """MATLAB ``compare``'s normalised fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` [%].

    Parameters
    ----------
    y, y_hat : array_like, shape (n,)
        Measured and predicted values (one unit).

    Returns
    -------
    float
        NaN when ``y`` is constant.
    """
    y = np.asarray(y, float)
    e = np.linalg.norm(y - np.asarray(y_hat, float))
    d = np.linalg.norm(y - y.mean())
    return float(100.0 * (1.0 - e / d)) if d > 0 else float("nan")


@dataclass(frozen=True)
class Comparison:
    """A model's prediction of a log and its scores.

    Attributes
    ----------
    kind : {"force", "flow", "sweep"}
        The model.
    channel : str
        The predicted log column (``force_N``, ``duty_in_pct``, ``pressure_psi``).
    unit : str
        Its unit (``N``, ``%``, ``psi``).
    x : ndarray, shape (n,)
        Time [s] of the compared samples (sample number when the log has no time).
    measured, predicted : ndarray, shape (n,)
        The channel and its prediction, in ``unit``.
    fit_pct : float
        :func:`fit_percent` [%].
    rmse : float
        RMS prediction error, in ``unit``.
    """

    kind: ModelKind
    channel: str
    unit: str
    x: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    fit_pct: float
    rmse: float

    @classmethod
    def of(cls, kind: ModelKind, channel: str, unit: str, x: np.ndarray, y: np.ndarray,
           y_hat: np.ndarray) -> Comparison:
        """Score a prediction (the constructor computing ``fit_pct`` and ``rmse``).

        Parameters
        ----------
        kind : {"force", "flow", "sweep"}
            The model.
        channel, unit : str
            Predicted column and its unit.
        x, y, y_hat : ndarray, shape (n,)
            Time [s], measured and predicted values.

        Returns
        -------
        Comparison
        """
        if y.size < 2:
            raise IdentificationError(f"compare: only {y.size} comparable sample(s) of {channel}")
        return cls(kind, channel, unit, x, y, y_hat, fit_percent(y, y_hat),
                   float(np.sqrt(np.mean((y - y_hat) ** 2))))

    def to_json_dict(self) -> dict[str, Any]:
        """The ``compare --json`` object (scores, not the samples)."""
        return {"model": self.kind, "channel": self.channel, "unit": self.unit,
                "fit_pct": self.fit_pct, "rmse": self.rmse, "n_samples": int(self.measured.size)}


def _x(frame: pd.DataFrame, mask: np.ndarray | None = None) -> np.ndarray:
    x = frame["time_s"].to_numpy(float) if "time_s" in frame.columns else np.arange(len(frame), dtype=float)
    return x if mask is None else x[mask]


def load_model(path: str | Path) -> tuple[ModelKind, Any, dict[str, Any]]:
    """Read a saved model and say what it is.

    Parameters
    ----------
    path : str or Path
        A model JSON written by ``identify force|flow|bandwidth --save``.

    Returns
    -------
    kind : {"force", "flow", "sweep"}
    model : ForceModel, FlowMap or SecondOrderModel
    raw : dict
        The JSON object (the flow map's pressures and constants).
    """
    raw = load_json(path, ())
    if "coefficients" in raw:
        return "force", ForceModel.load(path), raw
    if {"valve", "a", "b", "c"} <= set(raw):
        return "flow", FlowMap.load(path), raw
    if {"zeta", "wn_rad_s"} <= set(raw):
        return "sweep", SecondOrderModel.load(path), raw
    raise PneuhapticError(f"{path}: not a force, flow or second-order model (found keys {sorted(raw)})")


def required_columns(kind: ModelKind, raw: dict[str, Any]) -> list[str]:
    """Log columns a comparison needs.

    Parameters
    ----------
    kind : {"force", "flow", "sweep"}
        The model.
    raw : dict
        Its JSON object.

    Returns
    -------
    list of str
    """
    if kind == "force":
        return ["z_mm", "pressure_psi", "force_N"]
    if kind == "flow":
        return ["pressure_psi", "flow_lpm", "duty_in_pct" if raw["valve"] == "in" else "duty_out_pct"]
    return ["time_s", "pressure_des_psi", "pressure_psi"]


def compare_force(model: ForceModel, frame: pd.DataFrame) -> Comparison:
    """Force [N] of a force log predicted from its z and P (finite rows in contact, z > 0).

    Parameters
    ----------
    model : ForceModel
        Eq. 4.
    frame : DataFrame, shape (n, ...)
        Log with ``z_mm``, ``pressure_psi``, ``force_N``.

    Returns
    -------
    Comparison
    """
    z, p, f = (frame[c].to_numpy(float) for c in ("z_mm", "pressure_psi", "force_N"))
    ok = contact_mask(frame)
    return Comparison.of("force", "force_N", "N", _x(frame, ok), f[ok], model.predict(z[ok], p[ok]))


def contact_mask(frame: pd.DataFrame) -> np.ndarray:
    """The samples a force model is fitted on and compared with: finite and in contact (z > 0).

    Parameters
    ----------
    frame : DataFrame, shape (n, ...)
        Log with ``z_mm``, ``pressure_psi``, ``force_N``.

    Returns
    -------
    ndarray of bool, shape (n,)
        As :meth:`pneuhaptic.ident.force.PolynomialForceModel.fit` selects them.
    """
    z, p, f = (frame[c].to_numpy(float) for c in ("z_mm", "pressure_psi", "force_N"))
    return np.isfinite(z) & np.isfinite(p) & np.isfinite(f) & (z > 0)


def compare_flow(fmap: FlowMap, frame: pd.DataFrame, *, valve: Literal["in", "out"],
                 atmosphere_psia: float, supply_psig: float, lee_k: float = 271.0,
                 f_t: float = 1.0) -> Comparison:
    """Duty [%] of a flow log predicted from its flow and pressures.

    Parameters
    ----------
    fmap : FlowMap
        Eq. 6 or 7.
    frame : DataFrame, shape (n, ...)
        Flow log in canonical columns.
    valve : {"in", "out"}
        The valve of the map and the log.
    atmosphere_psia : float
        Local atmosphere [psia].
    supply_psig : float
        Supply [psi gauge] when the log has no ``supply_psi`` column.
    lee_k : float
        Lee gas constant [-].
    f_t : float
        Lee temperature factor [-] (1 at 70 degF).

    Returns
    -------
    Comparison
    """
    temp_f = 530.0 / f_t**2 - 460.0  # inverse of f_T = sqrt(530 / (460 + T))
    est = PowerFlowModel(valve, atmosphere_psia=atmosphere_psia, supply_psig=supply_psig, lee_k=lee_k,
                         temperature_f=temp_f)
    duty, lohm, _, mask = est.lohm_samples(frame, with_mask=True)
    ok = np.isfinite(lohm) & (lohm > 0)
    pred = np.clip(fmap.duty_pct(lohm[ok]), 0.0, 100.0)
    return Comparison.of("flow", est.duty_column, "%", _x(frame, mask)[ok], duty[ok], pred)


def compare_sweep(model: SecondOrderModel, frame: pd.DataFrame) -> Comparison:
    """Output pressure [psi] of a sweep log simulated from its reference.

    Parameters
    ----------
    model : SecondOrderModel
        Eq. 8 (with its gain and delay).
    frame : DataFrame, shape (n, ...)
        Sweep log with ``time_s``, ``pressure_des_psi``, ``pressure_psi``, uniformly sampled.

    Returns
    -------
    Comparison
    """
    t, r, y = (frame[c].to_numpy(float) for c in ("time_s", "pressure_des_psi", "pressure_psi"))
    dt = np.diff(t)
    if t.size < 10 or np.ptp(dt) > 1e-6 * max(float(np.median(dt)), 1e-12) + 1e-9:
        raise IdentificationError("compare: a sweep log must be uniformly sampled (use --resample-hz)")
    first = t <= t[0] + INITIAL_S
    y_hat = model.simulate(t, r, initial_output=float(np.mean(y[first])))
    return Comparison.of("sweep", "pressure_psi", "psi", t, y, y_hat)


def compare(kind: ModelKind, model: Any, raw: dict[str, Any], frame: LogInput, *,
            atmosphere_psia: float | None = None) -> Comparison:
    """Dispatch to :func:`compare_force`, :func:`compare_flow` or :func:`compare_sweep`.

    Parameters
    ----------
    kind : {"force", "flow", "sweep"}
        From :func:`load_model`.
    model : ForceModel, FlowMap or SecondOrderModel
        From :func:`load_model`.
    raw : dict
        The model's JSON object (the flow map's atmosphere, supply, K and f_T).
    frame : DataFrame, BenchLog or path
        The log in canonical columns (read by :func:`pneuhaptic.ident.base.as_frame`).
    atmosphere_psia : float, optional
        Overrides the flow map's recorded atmosphere [psia].

    Returns
    -------
    Comparison
    """
    frame, _ = as_frame(frame, required_columns(kind, raw))
    if kind == "force":
        return compare_force(model, frame)
    if kind == "flow":
        atm = atmosphere_psia or raw.get("p_atm_psia") or STANDARD_ATMOSPHERE_PSIA
        return compare_flow(model, frame, valve=raw["valve"], atmosphere_psia=float(atm),
                            supply_psig=float(raw.get("supply_psi") or 10.0),
                            lee_k=float(raw.get("K") or 271.0), f_t=float(raw.get("f_T") or 1.0))
    return compare_sweep(model, frame)

