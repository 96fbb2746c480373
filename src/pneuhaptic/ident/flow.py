"""Duty-cycle flow maps of the PWM valves (paper eqs. 6-7) from bench flow logs.

For each sample, the Lohm value that delivers the measured flow at the measured pressures
is found from the Lee law (:func:`~pneuhaptic.physics.lee.lohm_from_flow`; absolute
pressures, K = 271 for air, ``f_T`` at the gas temperature):

* outlet (``--valve out``): bladder -> atmosphere,
* inlet (``--valve in``): supply (``supply_psi`` column or flag) -> bladder.

The power model ``DC = a L^(-b) + c`` [%] is then fitted to the duty by bounded nonlinear
least squares (:func:`~pneuhaptic.ident.flow_support.fit_power`; RMSE in duty points, as
the paper reports it). Uncertainty: a block bootstrap over the log's segments or duty
steps (:func:`~pneuhaptic.ident.flow_support.flow_intervals`) gives ``ci95_`` of a, b, c
and of three duty-map values. Guards (:func:`~pneuhaptic.ident.flow_support.flow_guards`):
a parameter on its bound (a dead band c of 0 % is the quick inlet protocol's symptom), a
rank-deficient Jacobian or duties outside 0-100 % refuse the fit unless ``allow_degenerate``.

Only samples where the flow is measurable are used: duty > 0, the reading above the meter's
floor and below its full scale (saturated readings are counted), a pressure drop of at
least ``min_drop_psi`` and at least ``settle_s`` after a step of the duty.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from ..errors import IdentificationError, NotFittedError, PneuhapticWarning
from ..models.flow import FlowMap, FlowSelection
from ..physics.lee import K_AIR, lohm_from_flow, temperature_factor
from ..units import STANDARD_ATMOSPHERE_PSIA
from .base import DEFAULT_SOURCE, Estimator, LogInput, as_frame
from .bootstrap import DEFAULT_RESAMPLES
from .flow_support import duty_band, fit_power, flow_blocks, flow_guards, flow_intervals, settling_mask
from .force_support import check_range
from .guards import resolve

__all__ = ["FlowSelection", "PowerFlowModel"]


class PowerFlowModel(Estimator[FlowMap]):
    """Estimator of ``DC = a L^(-b) + c`` (paper eqs. 6-7): ``fit(frame)`` returns self; then
    ``model_`` (a :class:`~pneuhaptic.models.flow.FlowMap`), ``predict``, ``score``.

    Parameters
    ----------
    valve : {"in", "out"}
        The valve the log exercises: the outlet (bladder -> atmosphere) or the inlet
        (supply -> bladder).
    atmosphere_psia : float
        Local atmosphere [psia].
    supply_psig : float
        Supply pressure for the inlet when the log has no ``supply_psi`` column [psi].
    lee_k : float
        Lee gas constant (271 for air).
    temperature_f : float
        Gas temperature for f_T [degF] (70 gives f_T = 1).
    flow_floor_lpm, flow_full_scale_lpm : float
        Meter noise floor and full scale [SLPM].
    min_drop_psi : float
        Smallest pressure drop across the valve for a usable sample [psi].
    settle_s : float
        Samples closer than this to a duty step (> 5 points) are excluded [s].
    pwm_hz : float, optional
        PWM frequency of the test [Hz]; recorded in the saved model only.
    n_resamples : int
        Bootstrap resamples for ``ci95_`` (0: no intervals).
    allow_degenerate : bool
        Keep a degenerate fit with a warning instead of refusing it.
    seed : int
        Seed of the bootstrap.

    Attributes
    ----------
    model_ : FlowMap
        The fitted value (dead band clipped to 0-99 %); ``map_`` is the same.
    a_ : float
        Scale [% Lohm^b].
    b_ : float
        Exponent [-].
    c_ : float
        Dead band [%] (unclipped).
    rmse_pct_ : float
        RMS duty residual [% duty].
    n_samples_ : int
        Samples used.
    selection_ : FlowSelection
        Counts of used and excluded samples.
    duty_, lohm_ : ndarray, shape (n,)
        Duty [%] and effective resistance [Lohm] of the samples used.
    ci95_ : dict of str to (float, float)
        95 % intervals of a, b, c and of the duty at three measured Lohm values.
    param_samples_ : ndarray, shape (r, 3)
        Bootstrap replicas of (a, b, c).
    degenerate_ : tuple of str
        Why the fit is degenerate (empty when it is not).
    """

    model_type = FlowMap

    def __init__(self, valve: Literal["in", "out"], *, atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA,
                 supply_psig: float = 10.0, lee_k: float = K_AIR, temperature_f: float = 70.0,
                 flow_floor_lpm: float = 0.4, flow_full_scale_lpm: float = 20.0,
                 min_drop_psi: float = 0.5, settle_s: float = 0.15,
                 pwm_hz: float | None = None, n_resamples: int = DEFAULT_RESAMPLES,
                 allow_degenerate: bool = False, seed: int = 0) -> None:
        if valve not in ("in", "out"):
            raise IdentificationError(f"valve={valve!r}: expected 'in' or 'out'")
        self.valve: Literal["in", "out"]
        self.valve = valve
        self.atmosphere_psia = atmosphere_psia
        self.supply_psig = supply_psig
        self.lee_k = lee_k
        self.temperature_f = temperature_f
        self.flow_floor_lpm = flow_floor_lpm
        self.flow_full_scale_lpm = flow_full_scale_lpm
        self.min_drop_psi = min_drop_psi
        self.settle_s = settle_s
        self.pwm_hz = pwm_hz
        self.n_resamples = n_resamples
        self.allow_degenerate = allow_degenerate
        self.seed = seed

    def __repr__(self) -> str:
        state = (f"{self.model_!r}, RMSE {self.rmse_pct_:.3g} % on {self.n_samples_} samples"
                 if hasattr(self, "a_") else "not fitted")
        return (f"PowerFlowModel(valve={self.valve!r}, atmosphere_psia={self.atmosphere_psia:g}, "
                f"supply_psig={self.supply_psig:g}, flow_floor_lpm={self.flow_floor_lpm:g}, "
                f"flow_full_scale_lpm={self.flow_full_scale_lpm:g}): {state}")

    @property
    def duty_column(self) -> str:
        """The log column with this valve's duty."""
        return "duty_in_pct" if self.valve == "in" else "duty_out_pct"

    def required_columns(self) -> list[str]:
        """Columns a log must have."""
        return ["pressure_psi", "flow_lpm", self.duty_column]

    def lohm_samples(self, frame: pd.DataFrame, *, source: str = "log", with_blocks: bool = False,
                     with_mask: bool = False) -> Any:
        """Duty and effective resistance of the usable samples, and the selection counts.

        Parameters
        ----------
        frame : DataFrame, shape (n, ...)
            Flow log in canonical columns (``pressure_psi``, ``flow_lpm``, the valve's duty;
            ``supply_psi`` and ``time_s`` when present).
        source : str
            Name of the data in warnings.
        with_blocks, with_mask : bool
            Also return the bootstrap blocks, the usable rows (see Returns).

        Returns
        -------
        duty : ndarray, shape (m,)
            Duty of the usable samples [%].
        lohm : ndarray, shape (m,)
            Their effective resistance [Lohm].
        selection : FlowSelection
            Counts of used and excluded samples.
        blocks, mask : ndarray, shape (m,) and (n,)
            With ``with_blocks``: the block of each usable sample; with ``with_mask``: the
            usable rows of ``frame`` (last).
        """
        p = frame["pressure_psi"].to_numpy(float) + self.atmosphere_psia
        q = frame["flow_lpm"].to_numpy(float)
        duty = frame[self.duty_column].to_numpy(float)
        if self.valve == "out":
            up, down = p, np.full_like(p, self.atmosphere_psia)
        else:
            sup = (frame["supply_psi"].to_numpy(float) if "supply_psi" in frame.columns
                   else np.full_like(p, self.supply_psig))
            up, down = sup + self.atmosphere_psia, p
        closed = ~(duty > 0)
        saturated = ~closed & (q >= 0.98 * self.flow_full_scale_lpm)
        floor = ~closed & ~saturated & (q <= self.flow_floor_lpm)
        small = ~closed & ~saturated & ~floor & ((up - down) < self.min_drop_psi)
        settling = ~(closed | saturated | floor | small) & settling_mask(frame, duty, self.settle_s)
        use = ~(closed | saturated | floor | small | settling)
        sel = FlowSelection(len(frame), int(use.sum()), int(saturated.sum()), int(floor.sum()),
                            int(closed.sum()), int(small.sum()), int(settling.sum()))
        if sel.n_saturated:
            warnings.warn(f"{source}: excluded {sel.n_saturated} sample(s) with the flow meter "
                          f"saturated (>= {0.98 * self.flow_full_scale_lpm:.3g} L/min)",
                          PneuhapticWarning, stacklevel=3)
        f_t = temperature_factor(self.temperature_f)
        lohm = lohm_from_flow(up[use], down[use], q[use], self.lee_k, f_t)
        out: tuple[Any, ...] = (duty[use], lohm, sel)
        if with_blocks:
            out += (flow_blocks(frame, duty)[use],)
        if with_mask:
            out += (use,)
        return out

    def fit(self, frame: LogInput, *, source: str = DEFAULT_SOURCE) -> PowerFlowModel:
        """Fit the power model to a bench flow log.

        Parameters
        ----------
        frame : DataFrame, shape (n, ...), BenchLog or path
            Flow log in canonical columns (:meth:`required_columns`).
        source : str
            Name of the data in error messages.

        Returns
        -------
        PowerFlowModel
            self, fitted.
        """
        frame, source = as_frame(frame, source=source)
        check_range(source, "pressure_psi", frame["pressure_psi"].to_numpy(float), 500.0, "psi")
        check_range(source, "flow_lpm", frame["flow_lpm"].to_numpy(float), 1e4, "L/min")
        duty, lohm, sel, blocks = self.lohm_samples(frame, source=source, with_blocks=True)
        ok = np.isfinite(lohm) & (lohm > 0)
        duty, lohm, blocks = duty[ok], lohm[ok], blocks[ok]
        if duty.size < 10:
            raise IdentificationError(
                f"{source}: only {duty.size} sample(s) with measurable flow through the "
                f"{self.valve}let valve ({sel.n_below_floor} below the meter floor of "
                f"{self.flow_floor_lpm} L/min, {sel.n_saturated} saturated, {sel.n_closed} with "
                f"the valve closed). Record flow_lpm with the valve open and flow between "
                f"{self.flow_floor_lpm} and {self.flow_full_scale_lpm} L/min")
        try:
            res = fit_power(duty, lohm)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise IdentificationError(f"{source}: the power-law fit failed ({exc})") from None
        self.a_, self.b_, self.c_ = float(np.exp(res.x[0])), float(res.x[1]), float(res.x[2])
        eq = "eq. 7 inlet" if self.valve == "in" else "eq. 6 outlet"
        self.degenerate_ = resolve(flow_guards(res, lohm, duty), source=source,
                                   what=f"{eq} flow map", allow_degenerate=self.allow_degenerate)
        self.ci95_, self.param_samples_ = flow_intervals(
            duty, lohm, blocks, res.x, n_resamples=self.n_resamples, seed=self.seed)
        resid = self.a_ * lohm ** (-self.b_) + self.c_ - duty
        self.rmse_pct_ = float(np.sqrt(np.mean(resid**2)))
        self.n_samples_ = int(duty.size)
        self.selection_ = sel
        self.duty_ = duty
        self.lohm_ = lohm
        return self

    def _check(self) -> None:
        if not hasattr(self, "a_"):
            raise NotFittedError("this PowerFlowModel is not fitted yet; call fit first")

    @property
    def model_(self) -> FlowMap:
        """The fitted value (what the allocation consumes): the same as :attr:`map_`."""
        return self.map_

    @property
    def map_(self) -> FlowMap:
        """The fitted map as a :class:`FlowMap`."""
        self._check()
        return FlowMap(self.a_, self.b_, min(max(self.c_, 0.0), 99.0))

    def duty_band(self, lohm: Any) -> tuple[np.ndarray, np.ndarray]:
        """95 % bootstrap band of the fitted duty [%] at ``lohm`` (NaN without replicas).

        Parameters
        ----------
        lohm : array_like
            Effective resistance [Lohm].

        Returns
        -------
        lo, hi : ndarray
            Same shape as ``lohm``.
        """
        self._check()
        return duty_band(self.param_samples_, lohm)

    def predict(self, lohm: Any) -> np.ndarray:
        """Duty of the fitted (unclipped) power law.

        Parameters
        ----------
        lohm : array_like
            Effective resistance [Lohm].

        Returns
        -------
        ndarray
            Duty [%], same shape as ``lohm``.
        """
        self._check()
        return self.a_ * np.asarray(lohm, float) ** (-self.b_) + self.c_

    def score(self, frame: pd.DataFrame) -> float:
        """Duty RMSE on another log.

        Parameters
        ----------
        frame : DataFrame, shape (n, ...)
            Flow log in canonical columns.

        Returns
        -------
        float
            RMS duty error [% duty].
        """
        self._check()
        duty, lohm, _ = self.lohm_samples(frame)
        ok = np.isfinite(lohm)
        return float(np.sqrt(np.mean((self.predict(lohm[ok]) - duty[ok]) ** 2)))

    def to_json_dict(self) -> dict[str, Any]:
        """The ``identify flow --json`` object."""
        self._check()
        sel = self.selection_
        return {"valve": self.valve, "a": self.a_, "b": self.b_, "c": self.c_, "K": self.lee_k,
                "f_T": temperature_factor(self.temperature_f),
                "p_atm_psia": self.atmosphere_psia, "supply_psi": self.supply_psig,
                "pwm_hz": self.pwm_hz, "rmse_pct": self.rmse_pct_,
                "n_samples": self.n_samples_,
                "ci95": {k: list(v) for k, v in self.ci95_.items()},
                "degenerate": list(self.degenerate_),
                "excluded": {"saturated": sel.n_saturated, "below_floor": sel.n_below_floor,
                             "settling": sel.n_settling,
                             "valve_closed": sel.n_closed, "small_drop": sel.n_small_drop}}

    @classmethod
    def load(cls, path: str | Path, *, valve: Literal["in", "out"] | None = None) -> FlowMap:
        """Read a model written by :meth:`save`: the fitted value, a :class:`FlowMap`.

        Parameters
        ----------
        path : str or Path
            Model JSON file.
        valve : {"in", "out"}, optional
            The valve the caller expects; a file for the other valve is refused.

        Returns
        -------
        FlowMap
            As :attr:`model_` was (:meth:`FlowMap.load`).
        """
        return FlowMap.load(path, valve=valve)
