"""One design through the paper's procedures on the twin: bandwidth and tracking.

For a design (twin parameters), the procedures of ``reproduce``
(:mod:`pneuhaptic.studies.identify`):

1. **flow maps** (eqs. 6-7): the outlet and inlet flow tests at the design's PWM,
   fitted by :class:`~pneuhaptic.ident.flow.PowerFlowModel`;
2. **plant**: eq. 4 from the force test, V0 and the heat-transfer time from the sealed
   compressions at two rates (:class:`~pneuhaptic.ident.sealed.SealedChamberModel`), the
   valves' dead times from the duty steps (:class:`~pneuhaptic.ident.valve_delay.ValveDelayModel`);
3. **bandwidth** (eq. 8, Fig. 8): the closed-loop stepped-sine pressure sweep
   (:func:`~pneuhaptic.procedures.sweep.sweep_test`), its pressure controller given the maps of
   step 1 and the identified V0 and inlet dead time of step 2 and retuned by the sweep's
   own rule (:func:`~pneuhaptic.control.pressure.tune_crossover`), fitted by
   :class:`~pneuhaptic.ident.sweep.SecondOrderFit`;
4. **tracking**: the chosen Table 1 cases (:func:`~pneuhaptic.workflows.cases.run_case`)
   with the force controller (default the sound ``smc``) tuned for the design from its
   identified models by issue #13's procedure (:func:`pneuhaptic.workflows.controllers.tune`).

Nothing here reads the twin's true parameters into an estimator or controller: every model
comes from a log. The protocol (:class:`~pneuhaptic.studies.protocol.Protocol`) sets how long
each procedure runs.

**Batched.** :func:`evaluate_designs` takes a group of designs (a sweep's task). Steps 1-2
run design by design (their procedures differ in setup and length from design to
design); the sweeps of step 3 share one profile and one reference length (one sample rate,
one protocol) and the tracking runs of step 4 share a curve, a rate and the controller's
kernel, so each of them runs for the whole group at once in the (serial) batch loop
(:func:`~pneuhaptic.sim.simulate.simulate_batch`, bladder ``i`` being the single run of
design ``i`` sample for sample). A design refused at any step gets its ``failed`` row and
leaves the others running.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.signals import ST_SAFE
from ..errors import PneuhapticError, PneuhapticWarning
from ..sim.params import TwinParams
from ..workflows.cases import EvaluationCase, as_curve, case_result, prepare_case
from ..workflows.plant import PlantFits
from .bandwidth import bandwidth_row, measure_bandwidth, sweep_run
from .batching import CASE_CHANNELS, SWEEP_CHANNELS, run_together
from .identify import identify_flows, identify_plant, tuned_controller
from .protocol import PROTOCOLS, Protocol, Tracking


def plant_row(plant: PlantFits) -> dict[str, float]:
    """The identified plant values a design's row records.

    Parameters
    ----------
    plant : pneuhaptic.workflows.plant.PlantFits
        Identified plant.

    Returns
    -------
    dict
        ``v0_ml`` [mL, identified V0], ``heat_tau_s`` [s, the wall's heat-transfer time],
        ``dead_in_ms`` and ``dead_out_ms`` [ms, the valves' identified dead times].
    """
    return {"v0_ml": float(plant.volume.v0_m3_) * 1e6,
            "heat_tau_s": float(plant.volume.heat_transfer_time_s_),
            "dead_in_ms": float(plant.delays["in"].dead_time_s_) * 1e3,
            "dead_out_ms": float(plant.delays["out"].dead_time_s_) * 1e3}


def run_metrics(frame: Any, pwm_hz: float, cycles: int) -> dict[str, float]:
    """Air, valve switching and peak pressure of one tracking run.

    Parameters
    ----------
    frame : pandas.DataFrame
        Run log (``time_s``, ``flow_in_lpm`` [SLPM, the twin's inlet flow],
        ``duty_in_pct``, ``duty_out_pct`` [%], ``pressure_true_psi`` [psi gauge]).
    pwm_hz : float
        PWM frequency [Hz].
    cycles : int
        Compressions in the run.

    Returns
    -------
    dict
        ``air_ml_per_compression`` [standard mL drawn from the supply per compression],
        ``switching_hz`` [coil on/off edges per second, inlet plus outlet drivers: two per
        PWM period with a duty strictly between 0 and 100 %], ``peak_pressure_psi`` [psi
        gauge, true bladder pressure], ``safe_frac`` [-, the share of samples with the
        controller in its safe state: a run that ends in a vent tracks nothing].
    """
    t = frame["time_s"].to_numpy()
    q = np.clip(frame["flow_in_lpm"].to_numpy(), 0.0, None)
    air_l = float(np.trapezoid(q, t)) / 60.0
    partial = 0.0
    for col in ("duty_in_pct", "duty_out_pct"):
        d = frame[col].to_numpy()
        partial += float(np.mean((d > 0.0) & (d < 100.0)))
    status = frame["status"].to_numpy().astype(np.int64)
    return {"air_ml_per_compression": air_l * 1e3 / max(cycles, 1),
            "safe_frac": float(np.mean((status & ST_SAFE) != 0)),
            "switching_hz": 2.0 * pwm_hz * partial,
            "peak_pressure_psi": float(frame["pressure_true_psi"].max())}


def _failed(exc: PneuhapticError) -> dict[str, Any]:
    return {"status": "failed", "error": str(exc).splitlines()[0][:300]}


def evaluate_designs(designs: Sequence[TwinParams], protocol: Protocol, tracking: Tracking,
                     seed: int = 0) -> list[dict[str, Any]]:
    """Bandwidth and tracking of a group of designs, the sweeps and tracking runs batched.

    A design the procedures refuse (a :class:`~pneuhaptic.errors.PneuhapticError`: a supply
    below the sweep's reference, a fit with too few points) gets ``status = "failed"`` and
    the message in ``error``; its metrics are NaN by that status, never silently. The
    other designs of the group go on: a batch that refuses one of its runs is rerun one
    design at a time.

    Parameters
    ----------
    designs : sequence of pneuhaptic.sim.params.TwinParams
        The designs (one sample rate).
    protocol : pneuhaptic.studies.protocol.Protocol
        Procedure lengths.
    tracking : pneuhaptic.studies.protocol.Tracking
        Table 1 subset.
    seed : int
        Sensor noise seed (every design's).

    Returns
    -------
    list of dict
        One row per design: ``status``, ``error``, the :func:`bandwidth_row` values,
        ``track_mean_N`` and ``track_std_N`` [N] (mean over the cases of the Table 1
        statistics), ``track_n`` (samples counted), the :func:`run_metrics` values (mean
        over the cases; peak pressure and safe share: the largest), ``eval_s`` [s of wall
        time] and ``cpu_s`` [s of this process's CPU time]: the design's own identification,
        tuning and scoring, an equal share of each batched run it took part in, and an equal
        share of what is left.
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    rows: list[dict[str, Any]] = [{"status": "ok", "error": ""} for _ in designs]
    own = np.zeros((len(designs), 2))  # wall, cpu of each design's own work and batch share
    work: dict[int, dict[str, Any]] = {}

    def timed(i: int, fn: Any) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            fn()
        except PneuhapticError as exc:
            rows[i] = _failed(exc)
            work.pop(i, None)
        own[i] += (time.perf_counter() - t0, time.process_time() - c0)

    def batched(runs: dict[int, tuple], channels: tuple[str, ...], run_seed: int,
                then: Any) -> None:
        """Run the designs' runs together and hand each its result; if the batch refuses
        one of them, run them one by one, so only the design at fault fails."""
        t0, c0 = time.perf_counter(), time.process_time()
        ids = list(runs)
        try:
            results = dict(zip(ids, run_together(list(runs.values()), channels, run_seed),
                               strict=True))
        except PneuhapticError:
            results = {}
        share = np.array([time.perf_counter() - t0, time.process_time() - c0]) / max(len(ids), 1)
        for i in ids:
            own[i] += share
            if i in results:
                timed(i, lambda i=i: then(i, results[i]))
            else:
                timed(i, lambda i=i: then(i, run_together([runs[i]], channels, run_seed)[0]))

    def identify(i: int, p: TwinParams) -> None:
        flows = identify_flows(p, protocol, seed)
        rows[i]["flow_degenerate"] = "; ".join(
            f"{k}: {r}" for k, m in flows.items() for r in m.degenerate_)[:300]
        plant = identify_plant(p, protocol, seed)
        rows[i].update(plant_row(plant))
        sweep = sweep_run(p, flows, plant, protocol, seed)
        work[i] = {"flows": flows, "plant": plant, "sweep": sweep, "results": []}

    def fit_and_tune(i: int, sweep: Any) -> None:
        rows[i].update(bandwidth_row(designs[i], work[i]["sweep"], sweep, protocol))
        w = work[i]
        w["models"], w["config"] = tuned_controller(designs[i], w["flows"], w["plant"],
                                                    tracking.curves, tracking.rates_mm_s)
        w["cases"] = [prepare_case(case, designs[i], w["models"], config=w["config"])
                      for case in cases]

    cases = [EvaluationCase(as_curve(c), float(r), law=tracking.law, cycles=tracking.cycles,
                            hold_s=tracking.hold_s, seed=seed)
             for c in tracking.curves for r in tracking.rates_mm_s]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        for i, p in enumerate(designs):
            timed(i, lambda i=i, p=p: identify(i, p))
        sweeps = {i: (w["sweep"].profile, w["sweep"].controller, designs[i], w["sweep"].setup,
                      None) for i, w in sorted(work.items())}
        batched(sweeps, SWEEP_CHANNELS, seed, fit_and_tune)
        for k, case in enumerate(cases):
            runs = {i: (w["cases"][k].profile, w["cases"][k].controller, designs[i],
                        w["cases"][k].setup, w["cases"][k].actuator)
                    for i, w in sorted(work.items())}
            batched(runs, CASE_CHANNELS, case.seed,
                    lambda i, res, case=case: work[i]["results"].append(
                        case_result(case, work[i]["models"], res)))
        for i in sorted(work):
            timed(i, lambda i=i: rows[i].update(
                _tracking_row(work[i]["results"], designs[i].pwm_hz, tracking.cycles)))
    # what no design's own work or batch share covers (the group's bookkeeping), split evenly
    rest = np.array([time.perf_counter() - t_start, time.process_time() - c_start]) - own.sum(0)
    for i, row in enumerate(rows):
        row["eval_s"], row["cpu_s"] = (own[i] + rest / max(len(designs), 1)).tolist()
    return rows


def _tracking_row(results: list[Any], pwm_hz: float, cycles: int) -> dict[str, Any]:
    row: dict[str, Any] = {"track_mean_N": float(np.mean([r.mean_n for r in results])),
                           "track_std_N": float(np.mean([r.std_n for r in results])),
                           "track_n": int(sum(r.n_samples for r in results))}
    metrics = [run_metrics(r.frame, pwm_hz, cycles) for r in results]
    for key in metrics[0]:
        agg = np.max if key in ("peak_pressure_psi", "safe_frac") else np.mean
        row[key] = float(agg([m[key] for m in metrics]))
    return row


def evaluate_design(params: TwinParams, protocol: Protocol, tracking: Tracking,
                    seed: int = 0) -> dict[str, Any]:
    """Bandwidth and tracking of one design (:func:`evaluate_designs` of a group of one).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        The design.
    protocol : pneuhaptic.studies.protocol.Protocol
        Procedure lengths.
    tracking : pneuhaptic.studies.protocol.Tracking
        Table 1 subset.
    seed : int
        Sensor noise seed.

    Returns
    -------
    dict
        As one row of :func:`evaluate_designs`.
    """
    return evaluate_designs([params], protocol, tracking, seed)[0]


__all__ = ["PROTOCOLS", "Protocol", "Tracking", "bandwidth_row", "evaluate_design",
           "evaluate_designs", "identify_flows", "identify_plant", "measure_bandwidth",
           "plant_row", "run_metrics", "run_together", "sweep_run", "tuned_controller"]
