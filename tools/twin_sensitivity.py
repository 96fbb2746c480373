"""What each bench mechanism does to Table 1 and to the Fig. 8 bandwidth, one at a time.

Run: ``.venv/bin/python tools/twin_sensitivity.py [--jobs 2] [--json out.json]``. For the
default twin and for each mechanism switched on alone (at the representative value of the
provenance table in ``docs/validation.md`` where its default is off; the adiabatic walls
row switches the default heat transfer off), it runs

* Table 1's 16 cases (C1-C4 at 2, 4, 8, 20 mm/s, 3 cycles, 1 s holds, seed 0) with the
  sliding-mode controller built from the paper's published models (eq. 4, eqs. 6-7, the
  paper's gains): the same controller in every row, so the differences are the plant's;
* the Fig. 8 pressure sweep at 40 Hz PWM through the bench procedure
  (:func:`pneuhaptic.procedures.sweep.sweep_test`, which identifies the flow maps, V0 and the
  inlet dead time on that twin first, as on a bench) and the eq. 8 fit's bandwidth;
* the gas temperature's peak excursion from ambient over each rate's four runs.

and prints a markdown table of the changes relative to the default twin (Table 1 cells in
N of mean |F - F_des|, the bandwidth in Hz). Nothing is tuned here: the mechanisms' values
were fixed (and committed) before this was first run, and the paper's Table 1 is not read here.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pneuhaptic.ident.sweep import SecondOrderFit
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.physics.supply import SupplyParams
from pneuhaptic.procedures.sweep import sweep_test
from pneuhaptic.sim.components import BladderParams
from pneuhaptic.sim.mechanisms import LineParams, LoadCellParams, RobotParams, ValveSpreadParams
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.units import fahrenheit_to_kelvin
from pneuhaptic.workflows.cases import evaluate, table1

CURVES = ("C1", "C2", "C3", "C4")
RATES = (2.0, 4.0, 8.0, 20.0)


NOISE_ROW = "noise_seed"
"""The default twin with another sensor-noise seed: the spread the other rows compare with."""


def configurations() -> dict[str, tuple[TwinParams, str]]:
    """The default twin and each mechanism on alone: name -> (parameters, what is on)."""
    base = TwinParams()
    b = base.bladder
    return {
        "default": (base, "default twin (heat transfer 0.6 s, every mechanism off)"),
        NOISE_ROW: (base, "no change, sensor-noise seed 1 instead of 0 (run-to-run spread)"),
        "adiabatic": (base.replace(bladder=_bladder(b, heat_transfer_time_s=math.inf)),
                      "adiabatic walls (heat_transfer_time_s = inf, the old default)"),
        "viscoelastic": (base.replace(bladder=_bladder(b, viscoelastic_stiffness_n_per_m=1500.0,
                                                       viscoelastic_time_s=0.1)),
                         "wall Maxwell branch 1,500 N/m, 0.1 s"),
        "robot": (base.replace(robot=RobotParams(stiffness_n_per_m=2e5)),
                  "AFS compliance 2e5 N/m"),
        "load_cell": (base.replace(load_cell=LoadCellParams(natural_frequency_hz=200.0,
                                                            damping_ratio=0.2)),
                      "load cell 200 Hz, zeta 0.2"),
        "line": (base.replace(line=LineParams(length_m=0.3, inner_diameter_m=3e-3)),
                 "line 0.3 m x 3 mm (2.1 mL, 0.87 ms)"),
        "supply": (base.replace(supply=SupplyParams(regulator_droop_pa_s_per_kg=8.6e6,
                                                    line_quadratic_pa_s2_per_kg2=8.6e9)),
                   "regulator droop 0.5 psi + hose 0.2 psi at 20 SLPM"),
        "valve_spread": (base.replace(valve_spread=ValveSpreadParams(lohm_frac=0.1,
                                                                     timing_frac=0.1, seed=1)),
                         "valve spread 10 % Lohm, 10 % timing, seed 1"),
    }


def _bladder(b: BladderParams, **changes: Any) -> BladderParams:
    import dataclasses

    return dataclasses.replace(b, **changes)


def run_one(params: TwinParams, jobs: int, seed: int = 0) -> dict[str, Any]:
    """Table 1 cells, temperature excursions and the 40 Hz bandwidth of one twin."""
    t0 = time.perf_counter()
    results = evaluate(CURVES, RATES, params=params, models=ControllerModels(), jobs=jobs,
                       seed=seed)
    cells = table1(results)
    t_amb = fahrenheit_to_kelvin(params.environment.temperature_f)
    excursion: dict[str, dict[str, float]] = {}
    for r in results:
        temp = r.frame["temperature_K"].to_numpy()
        e = excursion.setdefault(f"{r.rate_mm_s:g}", {"hot_K": 0.0, "cold_K": 0.0})
        e["hot_K"] = max(e["hot_K"], float(temp.max() - t_amb))
        e["cold_K"] = max(e["cold_K"], float(t_amb - temp.min()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = sweep_test(params.replace(pwm_hz=40.0), seed=seed)
        fit = SecondOrderFit(pwm_hz=40.0).fit(log.frame["time_s"], log.frame["pressure_des_psi"],
                                              log.frame["pressure_psi"])
    return {"table1": cells, "temperature_excursion": excursion,
            "bandwidth_hz": float(fit.bandwidth_hz_), "wall_s": time.perf_counter() - t0}


def markdown(out: dict[str, Any], labels: dict[str, str]) -> str:
    """The sensitivity table: each cell's change from the default twin."""
    base = out["default"]
    head = ["mechanism (value)"] + [f"{c} {r:g}" for c in CURVES for r in RATES] + ["BW 40 Hz"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    row = ["default twin: mean error [N] / bandwidth [Hz]"]
    row += [f"{base['table1'][c][f'{r:g}']['mean_N']:.1f}" for c in CURVES for r in RATES]
    row += [f"{base['bandwidth_hz']:.2f}"]
    lines.append("| " + " | ".join(row) + " |")
    for name, res in out.items():
        if name == "default":
            continue
        row = [labels[name]]
        for c in CURVES:
            for r in RATES:
                d = res["table1"][c][f"{r:g}"]["mean_N"] - base["table1"][c][f"{r:g}"]["mean_N"]
                row.append(f"{d:+.1f}")
        row.append(f"{res['bandwidth_hz'] - base['bandwidth_hz']:+.2f}")
        lines.append("| " + " | ".join(row) + " |")
    temp = ["", "| rate [mm/s] | peak above ambient [K] | peak below ambient [K] | "
            "adiabatic walls: above / below [K] |", "| --- | --- | --- | --- |"]
    for r in RATES:
        e = base["temperature_excursion"][f"{r:g}"]
        a = out.get("adiabatic", base)["temperature_excursion"][f"{r:g}"]
        temp.append(f"| {r:g} | {e['hot_K']:.1f} | {e['cold_K']:.1f} | "
                    f"{a['hot_K']:.1f} / {a['cold_K']:.1f} |")
    return "\n".join(lines + temp)


def main() -> int:
    """Run every configuration and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=1, help="parallel processes for Table 1")
    ap.add_argument("--json", type=Path, default=None, help="write the raw numbers here")
    ap.add_argument("--only", nargs="*", default=None, help="configurations to run")
    args = ap.parse_args()
    configs = configurations()
    names = list(configs) if not args.only else ["default", *[n for n in args.only
                                                               if n != "default"]]
    out: dict[str, Any] = {}
    for name in names:
        params, label = configs[name]
        out[name] = run_one(params, args.jobs, seed=1 if name == NOISE_ROW else 0)
        print(f"{name}: {label}: bandwidth {out[name]['bandwidth_hz']:.2f} Hz, "
              f"{out[name]['wall_s']:.0f} s", flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))
    print(markdown(out, {n: configs[n][1] for n in out}))
    means = [out[n]["table1"][c][f"{r:g}"]["mean_N"] for n in out for c in CURVES for r in RATES]
    return 0 if np.all(np.isfinite(means)) else 1


if __name__ == "__main__":
    raise SystemExit(main())
