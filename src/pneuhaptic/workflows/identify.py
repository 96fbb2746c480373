"""``identify-all``: the paper's bench procedures on the twin, then every identification.

1. bench (:mod:`pneuhaptic.workflows.bench_stage`) -> ``logs/bench_*.csv``: force;
   sealed compressions at two rates; inlet and outlet duty steps; outlet and inlet flow at
   the parameters' PWM; held-out logs; then V0 and the inlet's dead time are identified
   from those logs and the pressure sweeps at 10, 25 and 40 Hz PWM run with a controller
   built from them. A log is reused when its sidecar records the same input
   hash (twin parameters, protocol settings, identified inputs, software version) unless
   ``force=True``.
2. identify: the estimators on those CSV files, read back from disk (the same path a
   user's logs take): eqs. 4, 6, 7, 8, the sealed-chamber fit (V0, the heat-transfer time,
   V(z)) and the valves' dead times.

Identification reads nothing of the twin's parameters: only the logs and the bench's
settings (:class:`~pneuhaptic.procedures.settings.BenchSettings`: atmosphere, PWM frequency,
sample rate, exhaust); the supply set point comes from the flow logs' ``supply_psi``
column. The twin's parameters reach the logs only through the bench procedures.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from ..errors import PneuhapticWarning
from ..ident.flow import PowerFlowModel
from ..ident.force import PolynomialForceModel
from ..ident.sealed import SealedChamberModel
from ..ident.sweep import SecondOrderFit
from ..ident.valve_delay import ValveDelayModel
from ..io.logs import read_log
from ..models.controller import ControllerModels
from ..models.flow import AllocationParams
from ..procedures.settings import BenchSettings, bench_settings
from ..sim.params import TwinParams
from .bench_stage import (
    HOLDOUT_JOBS,
    HOLDOUT_SEED,
    SWEEP_PWM_HZ,
    bench_and_plant,
    bench_jobs,
    run_bench,
    sweep_jobs,
)
from .plant import PlantFits, fit_plant, supply_from_log

#: Saved model files: (file stem in the output folder, attribute path in IdentifiedModels).
MODEL_FILES = (("force_model", "force"), ("volume_model", "volume"), ("flow_out", "flows.out"),
               ("flow_in", "flows.in"), ("valve_delay_in", "delays.in"),
               ("valve_delay_out", "delays.out"))


@dataclass
class IdentifiedModels:
    """The fitted estimators of a reproduction.

    Attributes
    ----------
    force : pneuhaptic.ident.force.PolynomialForceModel
        Eq. 4 fitted to the force test.
    volume : pneuhaptic.ident.sealed.SealedChamberModel
        V0, the heat-transfer time, V(z) and the contact-area bound from the sealed
        compressions.
    flows : dict
        ``{"out": PowerFlowModel, "in": PowerFlowModel}``, eqs. 6 and 7.
    sweeps : dict
        PWM frequency key (``"10"``, ``"25"``, ``"40"`` [Hz]) -> SecondOrderFit (eq. 8).
    paths : dict
        Bench procedure name -> the log the fits were read from.
    delays : dict
        ``{"in": ValveDelayModel, "out": ValveDelayModel}``: the valves' dead times.
    settings : pneuhaptic.procedures.settings.BenchSettings
        The bench settings identification used.
    supply_psig : float
        Supply set point read from the inlet flow log [psi gauge].
    """

    force: PolynomialForceModel
    volume: SealedChamberModel
    flows: dict[str, PowerFlowModel]
    sweeps: dict[str, SecondOrderFit]
    paths: dict[str, Path]
    delays: dict[str, ValveDelayModel]
    settings: BenchSettings
    supply_psig: float

    def allocation(self) -> AllocationParams:
        """The identified flow maps as the controllers allocate with them (the bench settings'
        atmosphere and exhaust, the supply from the flow log).

        Returns
        -------
        pneuhaptic.models.flow.AllocationParams
        """
        return AllocationParams(inlet=self.flows["in"].map_, outlet=self.flows["out"].map_,
                                atmosphere_psia=self.settings.atmosphere_psia,
                                supply_psig=self.supply_psig,
                                exhaust_psig=self.settings.exhaust_psig)

    def controller_models(self) -> ControllerModels:
        """The sliding-mode controller's models built from these fits (and the bench
        settings: atmosphere, exhaust; the supply from the flow log).

        Returns
        -------
        pneuhaptic.models.controller.ControllerModels
        """
        alloc = self.allocation()
        vol = self.volume.model_
        return ControllerModels.from_identified(self.force.model_, vol, alloc,
                                                polytropic_exponent=vol.polytropic_exponent)

    def save(self, out: str | Path) -> dict[str, Path]:
        """Save the force, volume, flow and dead-time models as ``out/<name>.json``
        (:data:`MODEL_FILES`).

        Parameters
        ----------
        out : str or pathlib.Path
            Output folder (created).

        Returns
        -------
        dict
            File stem -> path written.
        """
        written = {}
        Path(out).mkdir(parents=True, exist_ok=True)
        for stem, attr in MODEL_FILES:
            model: Any = self
            for part in attr.split("."):
                model = model[part] if isinstance(model, dict) else getattr(model, part)
            path = Path(out) / f"{stem}.json"
            model.save(path)
            written[stem] = path
        return written


def identify_logs(paths: dict[str, Path], settings: BenchSettings, *,
                  plant: PlantFits | None = None) -> IdentifiedModels:
    """Stage 2: identification on the written logs.

    Parameters
    ----------
    paths : dict
        Procedure name -> log, as :func:`run_bench` returns.
    settings : pneuhaptic.procedures.settings.BenchSettings
        The bench's settings (atmosphere [psia], exhaust [psi gauge]); the supply comes
        from the flow logs, the sweeps' PWM frequencies from their names.
    plant : pneuhaptic.workflows.plant.PlantFits, optional
        :func:`fit_plant` of these ``paths`` and ``settings`` when already made (the bench
        stage fits it for the sweeps, :func:`bench_and_plant`); default: fitted here.

    Returns
    -------
    IdentifiedModels
    """
    atm = settings.atmosphere_psia
    plant = fit_plant(paths, settings) if plant is None else plant
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        flows, supply = {}, float("nan")
        for valve in ("in", "out"):  # the inlet first: its log gives the supply
            m = PowerFlowModel(valve, atmosphere_psia=atm, supply_psig=supply, pwm_hz=settings.pwm_hz)
            path = paths[f"flow_{valve}"]
            frame = read_log(path, required=m.required_columns(), atmosphere_psia=atm,
                             experiment="flow")
            if valve == "in":
                supply = supply_from_log(path, frame)
                m.supply_psig = supply
            flows[valve] = m.fit(frame)
        sweeps = {}
        for hz in SWEEP_PWM_HZ:
            s = read_log(paths[f"sweep_{hz:g}hz"], required=["time_s", "pressure_des_psi", "pressure_psi"],
                         experiment="sweep", supply_psi=supply)
            sweeps[f"{hz:g}"] = SecondOrderFit(pwm_hz=hz).fit(
                s["time_s"], s["pressure_des_psi"], s["pressure_psi"], source=str(paths[f"sweep_{hz:g}hz"]))
    return IdentifiedModels(plant.force, plant.volume, flows, sweeps, dict(paths), plant.delays,
                            settings, supply)


def run(out: str | Path = "results", *, quick: bool = False, params: TwinParams | None = None,
        jobs: int = 1, force: bool = False, show: bool = True) -> IdentifiedModels:
    """Bench and identify: write the bench logs, fit every model, save the models.

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder (``logs/`` and the model files of :data:`MODEL_FILES`).
    quick : bool
        Shortened protocols.
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    jobs : int
        Parallel processes for the bench stage.
    force : bool
        Rerun every procedure even if its log is current.
    show : bool
        Draw a progress bar on stderr.

    Returns
    -------
    IdentifiedModels
    """
    params = TwinParams() if params is None else params
    Path(out).mkdir(parents=True, exist_ok=True)
    paths, plant = bench_and_plant(out, params, quick=quick, jobs=jobs, force=force, show=show)
    ident = identify_logs(paths, bench_settings(params), plant=plant)
    ident.save(out)
    return ident


_HoldoutComparison = tuple[Any, str, bool]
"""One model predicting one log: (the :class:`pneuhaptic.ident.compare.Comparison`, the log's
file name, whether the log was left out of the fit)."""


def holdout_series(ident: IdentifiedModels) -> dict[str, _HoldoutComparison]:
    """Each identified model predicting a log, with the measured and predicted series.

    The force model and both flow maps predict the held-out logs (:data:`HOLDOUT_JOBS`:
    the same procedures with another noise seed, so a check of noise, not of another
    procedure); the 40 Hz eq. 8 model is compared with its own sweep, which is a
    consistency check, not a validation, and is labelled so.

    Parameters
    ----------
    ident : IdentifiedModels
        The fitted models, their log paths (including the held-out logs), the bench
        settings (atmosphere [psia]) and the supply read from the flow log [psi gauge].

    Returns
    -------
    dict
        Model name -> (comparison, log file name, held out).
    """
    from ..ident.compare import compare_flow, compare_force, compare_sweep

    atm = ident.settings.atmosphere_psia
    out: dict[str, _HoldoutComparison] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        path = ident.paths["holdout_force"]
        frame = read_log(path, required=["z_mm", "pressure_psi", "force_N"], atmosphere_psia=atm)
        out["eq. 4 force model"] = (compare_force(ident.force.model_, frame), path.name, True)
        valves: tuple[tuple[Literal["in", "out"], int], ...] = (("out", 6), ("in", 7))
        for valve, eq in valves:
            path = ident.paths[f"holdout_flow_{valve}"]
            m = ident.flows[valve]
            frame = read_log(path, required=m.required_columns(), atmosphere_psia=atm)
            c = compare_flow(m.model_, frame, valve=valve, atmosphere_psia=atm,
                             supply_psig=ident.supply_psig)
            out[f"eq. {eq} {valve}let map"] = (c, path.name, True)
        key = f"{SWEEP_PWM_HZ[-1]:g}"
        path = ident.paths[f"sweep_{key}hz"]
        frame = read_log(path, required=["time_s", "pressure_des_psi", "pressure_psi"])
        out[f"eq. 8 at {key} Hz PWM"] = (compare_sweep(ident.sweeps[key].model_, frame),
                                         path.name, False)
    return out


def holdout_comparisons(ident: IdentifiedModels) -> dict[str, dict[str, Any]]:
    """The scores of :func:`holdout_series` (MATLAB ``compare``'s fit), as results.json has them.

    Parameters
    ----------
    ident : IdentifiedModels
        As for :func:`holdout_series`.

    Returns
    -------
    dict
        Model name -> ``{"model", "channel", "unit", "fit_pct", "rmse", "n_samples",
        "log", "held_out"}``.
    """
    return {name: {**c.to_json_dict(), "log": log, "held_out": held}
            for name, (c, log, held) in holdout_series(ident).items()}


__all__ = ["HOLDOUT_JOBS", "HOLDOUT_SEED", "IdentifiedModels", "MODEL_FILES", "PlantFits",
           "SWEEP_PWM_HZ", "bench_and_plant", "bench_jobs", "fit_plant",
           "holdout_comparisons", "holdout_series",
           "identify_logs", "run", "run_bench", "supply_from_log", "sweep_jobs"]
