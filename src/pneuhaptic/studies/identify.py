"""One design's identification on the twin, from its bench logs only.

The same procedures and estimators as ``reproduce`` (:mod:`pneuhaptic.workflows.plant`,
:mod:`pneuhaptic.workflows.identify`), run in memory for one design:

* the flow maps (eqs. 6-7) from the outlet and inlet flow tests at the design's PWM;
* the plant (:func:`identify_plant`): eq. 4 from the force test, the sealed-chamber model
  (V0, the heat-transfer time, V(z)) from the sealed compressions at two rates, and the
  valves' dead times from the duty steps;
* the force controller's models and its config tuned by
  :func:`pneuhaptic.workflows.controllers.tune` from those fits (:func:`tuned_controller`),
  as :func:`~pneuhaptic.workflows.controllers.tune_identified` does for ``reproduce``.

Only the bench's settings (:func:`~pneuhaptic.procedures.settings.bench_settings`: atmosphere,
PWM, sample rate, exhaust) and the supply recorded in the inlet flow log reach the
estimators; never the twin's parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..ident.flow import PowerFlowModel
from ..ident.force import PolynomialForceModel
from ..ident.sealed import SealedChamberModel
from ..ident.valve_delay import ValveDelayModel
from ..models.controller import ControllerModels
from ..procedures import catalog as pr
from ..procedures.flow import inlet_flow_test, outlet_flow_test
from ..procedures.settings import bench_settings
from ..sim.params import TwinParams
from ..workflows.cases import as_curve
from ..workflows.controllers import design_inputs, tune
from ..workflows.identify import IdentifiedModels
from ..workflows.plant import PlantFits, supply_from_log


def identify_flows(params: TwinParams, protocol: Any, seed: int = 0) -> dict[str, PowerFlowModel]:
    """Eqs. 6 and 7 identified from the twin's flow tests at its PWM frequency.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design (it reaches the fits only through the flow tests' logs).
    protocol : pneuhaptic.studies.evaluate.Protocol
        Flow test lengths and bootstrap resamples.
    seed : int
        Sensor noise seed.

    Returns
    -------
    dict
        ``{"out": PowerFlowModel, "in": PowerFlowModel}``, fitted; the supply set point
        [psi gauge] is the one the inlet log recorded.
    """
    s = bench_settings(params)
    inl_frame = inlet_flow_test(params, seed=seed, quick=protocol.inlet_quick).frame
    supply = supply_from_log(Path("design inlet flow test"), inl_frame)
    # a map whose dead band sits on its bound (a fast valve at a low PWM, a meter saturated
    # by a large valve) is kept and flagged in the row, not refused: the design is still run
    kw: dict[str, Any] = {"atmosphere_psia": s.atmosphere_psia, "supply_psig": supply,
                          "pwm_hz": s.pwm_hz, "allow_degenerate": True,
                          "n_resamples": protocol.n_resamples}
    levels = tuple(float(x) for x in range(10, 0, -1))[::protocol.outlet_level_step]
    out = PowerFlowModel("out", **kw).fit(
        outlet_flow_test(params, ramp_s=protocol.outlet_ramp_s, levels_psi=levels, seed=seed).frame)
    inl = PowerFlowModel("in", **kw).fit(inl_frame)
    return {"out": out, "in": inl}


def identify_plant(params: TwinParams, protocol: Any, seed: int = 0) -> PlantFits:
    """Eq. 4, the sealed-chamber model (V0, heat-transfer time) and the valves' dead times.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design (it reaches the fits only through the force, sealed and step logs).
    protocol : pneuhaptic.studies.evaluate.Protocol
        ``quick_identification`` selects the force and sealed tests' quick protocols,
        ``quick_steps`` the step tests'.
    seed : int
        Sensor noise seed.

    Returns
    -------
    pneuhaptic.workflows.plant.PlantFits
    """
    atm = bench_settings(params).atmosphere_psia
    quick = protocol.quick_identification
    f = pr.force_test(params, seed=seed, quick=quick).frame
    force = PolynomialForceModel(n_resamples=protocol.n_resamples).fit(
        f["z_mm"], f["pressure_psi"], f["force_N"])
    sealed = pr.sealed_test(params, seed=seed, quick=quick).frame
    volume = SealedChamberModel(atmosphere_psia=atm, force_model=force.model_).fit(
        sealed, source="design sealed test")
    delays = {}
    for v in ("in", "out"):
        step = pr.step_test(params, valve=v, seed=seed, quick=protocol.quick_steps).frame
        delays[v] = ValveDelayModel(v).fit(step, source=f"design step test ({v}let)")
    return PlantFits(force, volume, delays)


def identified_models(params: TwinParams, flows: dict[str, PowerFlowModel],
                      plant: PlantFits) -> IdentifiedModels:
    """A design's fits gathered as ``reproduce`` gathers its own (no sweeps, no chirps).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design; only its bench settings are read.
    flows : dict
        Identified flow maps (:func:`identify_flows`).
    plant : pneuhaptic.workflows.plant.PlantFits
        Identified plant (:func:`identify_plant`).

    Returns
    -------
    pneuhaptic.workflows.identify.IdentifiedModels
    """
    return IdentifiedModels(plant.force, plant.volume, flows, {}, {}, plant.delays,
                            bench_settings(params), flows["in"].supply_psig)


def tuned_controller(params: TwinParams, flows: dict[str, PowerFlowModel], plant: PlantFits,
                     curves: Sequence[str], rates_mm_s: Sequence[float]
                     ) -> tuple[ControllerModels, dict[str, Any]]:
    """The force controller's models and config tuned for one design (issue #13's procedure).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design; only its bench settings are read (PWM [Hz], sample rate [Hz]).
    flows : dict
        Identified flow maps (:func:`identify_flows`).
    plant : pneuhaptic.workflows.plant.PlantFits
        Identified plant (:func:`identify_plant`).
    curves : sequence of str
        Curves to tune for (C1-C4 or library names).
    rates_mm_s : sequence of float
        Compression rates the designs predict [mm/s].

    Returns
    -------
    (ControllerModels, dict)
        The models and the controller config (:func:`pneuhaptic.workflows.controllers.tune`).
    """
    s = bench_settings(params)
    models = identified_models(params, flows, plant).controller_models()
    fi, fo = flows["in"], flows["out"]
    # the larger identified dead time is the valve delay, as tune_identified takes it
    delay = max(d.dead_time_s_ for d in plant.delays.values())
    inp = design_inputs(models, pwm_hz=s.pwm_hz, duty_rmse_pct=(fi.rmse_pct_, fo.rmse_pct_),
                        map_pwm_hz=fi.pwm_hz or fo.pwm_hz, volume=plant.volume.model_,
                        sample_rate_hz=s.sample_rate_hz, valve_delay_s=delay)
    unique = list(dict.fromkeys(curves))
    return models, tune(inp, [as_curve(c) for c in unique], tuple(float(r) for r in rates_mm_s))


__all__ = ["identified_models", "identify_flows", "identify_plant", "tuned_controller"]
