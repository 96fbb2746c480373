"""Regenerate the sample rig's logs in src/pneuhaptic/data/sample_rig/.

Run: ``.venv/bin/python tools/make_sample_rig.py``. The paper's procedures (quick
protocols) on a twin whose parameters differ from the default twin, decimated to keep the
files small; the parameters are written beside the logs (``twin.toml``) and in README.txt.
``calibrate_*.parquet`` hold the same twin's quick protocols at the twin's 1 kHz with the
columns ``pneuhaptic calibrate`` replays (regulated levels, segments, duty commands).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.procedures import catalog as pr
from pneuhaptic.sim.params import TwinParams

OUT = Path(__file__).resolve().parents[1] / "src" / "pneuhaptic" / "data" / "sample_rig"
COLUMNS = {
    "force": (["time_s", "z_mm", "pressure_psi", "force_N"], 5),
    "volume": (["time_s", "z_mm", "pressure_psi", "force_N"], 5),
    "flow_out": (["time_s", "pressure_psi", "flow_lpm", "duty_out_pct", "supply_psi"], 10),
    "flow_in": (["time_s", "pressure_psi", "flow_lpm", "duty_in_pct", "supply_psi"], 10),
    "sweep": (["time_s", "pressure_des_psi", "pressure_psi"], 2),
}


#: The calibrate logs: experiment -> columns kept (at 1 kHz, not decimated).
CALIBRATE_COLUMNS = {
    "force": ["time_s", "z_mm", "pressure_psi", "force_N", "regulator_psi", "segment"],
    "volume": ["time_s", "z_mm", "pressure_psi", "force_N", "duty_in_pct", "duty_out_pct"],
    "flow_out": ["time_s", "pressure_psi", "flow_lpm", "duty_out_pct", "supply_psi", "regulator_psi",
                 "segment"],
    "flow_in": ["time_s", "pressure_psi", "flow_lpm", "duty_in_pct", "supply_psi", "segment"],
    "sweep": ["time_s", "pressure_des_psi", "pressure_psi", "duty_in_pct", "duty_out_pct"],
}


def calibrate_logs(params: TwinParams) -> None:
    """Write ``calibrate_*.parquet``: the quick protocols at 1 kHz for ``pneuhaptic calibrate``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        logs = {
            "force": pr.force_test(params, quick=True, seed=21),
            "volume": pr.volume_test(params, quick=True, seed=22),
            "flow_out": pr.outlet_flow_test(params, quick=True, seed=23, levels_psi=(10.0, 4.0)),
            "flow_in": pr.inlet_flow_test(params, quick=True, seed=24),
            "sweep": pr.sweep_test(params, quick=True, seed=25),
        }
    for name, log in logs.items():
        log.frame[CALIBRATE_COLUMNS[name]].to_parquet(OUT / f"calibrate_{name}.parquet", index=False,
                                                      compression="zstd")


def sample_params() -> TwinParams:
    """The sample rig: 78 mL bladder, valves 10 % more restrictive than the default twin."""
    base = TwinParams()
    bladder = dataclasses.replace(base.bladder, volume_uncompressed_m3=78e-6)
    inlet = dataclasses.replace(base.inlet, lohm=base.inlet.lohm * 1.1)
    outlets = tuple(dataclasses.replace(v, lohm=v.lohm * 1.1) for v in base.outlets)
    return base.replace(bladder=bladder, inlet=inlet, outlets=outlets)


def main() -> None:
    """Write the five logs, the parameters and a README."""
    params = sample_params()
    OUT.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        logs = {
            "force": pr.force_test(params, quick=True, seed=11),
            "volume": pr.volume_test(params, quick=True, seed=12),
            "flow_out": pr.outlet_flow_test(params, quick=True, seed=13),
            "flow_in": pr.inlet_flow_test(params, seed=14),  # the quick one leaves c unpinned
            "sweep": pr.sweep_test(params, quick=True, seed=15),
        }
    for name, log in logs.items():
        cols, every = COLUMNS[name]
        log.frame[cols].iloc[::every].to_csv(OUT / f"{name}.csv", index=False, float_format="%.6g")
    params.save(OUT / "twin.toml")
    calibrate_logs(params)
    (OUT / "README.txt").write_text(
        "Sample rig logs (CSV, gauge pressures in psi), made by tools/make_sample_rig.py:\n"
        "the paper's procedures (quick protocols, full inlet test) on a twin with a\n"
        "78 mL bladder and valves 10 % more restrictive than pneuhaptic's default twin\n"
        "(twin.toml), decimated\n"
        "(force and volume to 200 Hz, flow to 100 Hz, sweep to 500 Hz).\n"
        "calibrate_*.parquet: the same twin's quick protocols at 1 kHz with the columns\n"
        "pneuhaptic calibrate replays (regulated levels, segments, duty commands).\n")


if __name__ == "__main__":
    main()
