"""A design's closed-loop pressure bandwidth: its sweep prepared, run and fitted.

Step 3 of :mod:`pneuhaptic.studies.evaluate`: the stepped-sine pressure sweep of
:mod:`pneuhaptic.procedures.sweep` with its controller retuned from the design's identified
models, and the bandwidth from its log (eq. 8, or read off the measured points where eq. 8
does not describe the loop).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import IdentificationError
from ..ident.flow import PowerFlowModel
from ..ident.response import (
    MIN_FREQUENCIES,
    find_segments,
    measured_bandwidth_hz,
    stepped_sine_response,
)
from ..ident.sweep import SecondOrderFit
from ..procedures.sweep import SweepRun, finish_sweep, prepare_sweep
from ..sim.params import TwinParams
from ..sim.result import SimulationResult
from ..workflows.plant import PlantFits
from .batching import SWEEP_CHANNELS, run_together
from .identify import identified_models, identify_plant
from .protocol import Protocol


def sweep_run(params: TwinParams, flows: dict[str, PowerFlowModel], plant: PlantFits,
              protocol: Protocol, seed: int = 0) -> SweepRun:
    """A design's pressure sweep, prepared: the controller retuned from its identified models.

    The sweep's pressure controller allocates with the identified maps and is given the
    identified V0 and inlet dead time, as ``reproduce``'s sweeps are
    (:func:`~pneuhaptic.workflows.bench_stage.sweep_jobs`).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design (its bench settings only: atmosphere, exhaust, PWM, sample rate).
    flows : dict
        Identified flow maps (:func:`~pneuhaptic.studies.identify.identify_flows`).
    plant : pneuhaptic.workflows.plant.PlantFits
        Identified plant (:func:`~pneuhaptic.studies.identify.identify_plant`): V0 [m^3]
        and the inlet's dead time [s].
    protocol : pneuhaptic.studies.protocol.Protocol
        Sweep settings.
    seed : int
        Sensor noise seed.

    Returns
    -------
    pneuhaptic.procedures.sweep.SweepRun
    """
    alloc = identified_models(params, flows, plant).allocation()
    return prepare_sweep(params, allocation=alloc, volume_m3=plant.volume.v0_m3_,
                         valve_delay_s=plant.delays["in"].dead_time_s_, seed=seed,
                         quick=protocol.sweep_quick, f_start_hz=protocol.sweep_f_start_hz,
                         f_ratio=protocol.sweep_f_ratio)


def bandwidth_row(params: TwinParams, run: SweepRun, result: SimulationResult,
                  protocol: Protocol) -> dict[str, Any]:
    """A design's closed-loop pressure bandwidth from its sweep: eq. 8, or read off the data.

    The stepped-sine response points of the sweep (below half the PWM frequency) give the
    measured -3 dB frequency (:func:`~pneuhaptic.ident.response.measured_bandwidth_hz`);
    eq. 8 is fitted to the same points (:class:`~pneuhaptic.ident.sweep.SecondOrderFit`, as
    for Fig. 8). ``bandwidth_hz`` is eq. 8's where the estimator accepts its fit, as in
    the paper. Where it refuses it (an overdamped loop whose damping ratio ends on its bound,
    a delay-dominated loop whose natural frequency lies far above the sweep), the paper's
    model does not describe the loop but its bandwidth is still measured: ``bandwidth_hz``
    is then the measured one, ``bandwidth_source`` says so and ``fit_note`` keeps the
    estimator's reason. Neither measurable (the gain never falls 3 dB below half the PWM
    frequency and eq. 8 is refused) raises the estimator's error.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design (its PWM frequency, a bench setting).
    run : pneuhaptic.procedures.sweep.SweepRun
        The prepared sweep (:func:`sweep_run`).
    result : pneuhaptic.sim.result.SimulationResult
        Its run.
    protocol : pneuhaptic.studies.protocol.Protocol
        Bootstrap resamples of the fit.

    Returns
    -------
    dict
        ``bandwidth_hz`` [Hz], ``bandwidth_source`` (``"eq8"`` or ``"measured"``),
        ``bandwidth_eq8_hz`` and ``bandwidth_measured_hz`` [Hz, NaN where not available],
        ``zeta`` [-] and ``wn_rad_s`` [rad/s] of eq. 8 (NaN without it), ``fit_note``,
        ``crossover_rad_s`` [rad/s] of the retuned pressure loop, ``sweep_max_hz`` [Hz]
        (last frequency played).
    """
    log = finish_sweep(run, result)
    f = log.frame
    t, ref, out = (f[c].to_numpy(float) for c in ("time_s", "pressure_des_psi", "pressure_psi"))
    points = stepped_sine_response(t, ref, out, find_segments(t, ref))
    est = SecondOrderFit(pwm_hz=params.pwm_hz, n_resamples=protocol.n_resamples)
    # the points eq. 8 is fitted to: below half the PWM frequency, coherent
    usable = [p for p in points if p.freq_hz < params.pwm_hz / 2 and p.coherence >= est.min_coherence]
    measured = measured_bandwidth_hz(usable)
    row: dict[str, Any] = {"bandwidth_measured_hz": measured,
                           "crossover_rad_s": float(log.metadata["crossover_rad_s"]),
                           "sweep_max_hz": float(max(log.metadata["frequencies_hz"]))}
    try:
        fit = est.fit_points(points, source="design sweep")
    except IdentificationError as exc:
        # only a fit refused as degenerate (eq. 8's form, not the data, is at fault) falls
        # back; too few usable frequencies is the sweep's failure and stays one
        if not np.isfinite(measured) or len(usable) < MIN_FREQUENCIES:
            raise
        nan = float("nan")
        return {**row, "bandwidth_hz": measured, "bandwidth_source": "measured",
                "bandwidth_eq8_hz": nan, "zeta": nan, "wn_rad_s": nan,
                "fit_note": str(exc).splitlines()[0][:300]}
    m = fit.model_
    return {**row, "bandwidth_hz": float(fit.bandwidth_hz_), "bandwidth_source": "eq8",
            "bandwidth_eq8_hz": float(fit.bandwidth_hz_), "zeta": float(m.zeta),
            "wn_rad_s": float(m.wn_rad_s), "fit_note": ""}


def measure_bandwidth(params: TwinParams, flows: dict[str, PowerFlowModel], protocol: Protocol,
                      seed: int = 0, plant: PlantFits | None = None) -> dict[str, Any]:
    """The closed-loop pressure bandwidth of one design (eq. 8 fitted to its sweep, or the
    measured -3 dB frequency where eq. 8 is refused: :func:`bandwidth_row`).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design.
    flows : dict
        Identified flow maps (:func:`~pneuhaptic.studies.identify.identify_flows`).
    protocol : pneuhaptic.studies.protocol.Protocol
        Sweep settings (and the plant's identification protocol when ``plant`` is None).
    seed : int
        Sensor noise seed.
    plant : pneuhaptic.workflows.plant.PlantFits, optional
        Identified plant; default identified here from the design's sealed and step tests
        under ``protocol``.

    Returns
    -------
    dict
        As :func:`bandwidth_row`.
    """
    if plant is None:
        plant = identify_plant(params, protocol, seed)
    run = sweep_run(params, flows, plant, protocol, seed)
    result = run_together([(run.profile, run.controller, params, run.setup, None)],
                          SWEEP_CHANNELS, seed)[0]
    return bandwidth_row(params, run, result, protocol)


__all__ = ["bandwidth_row", "measure_bandwidth", "sweep_run"]
