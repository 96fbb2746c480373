"""Regenerate the zoo of plants in src/pneuhaptic/data/zoo/ (issue #26).

Run: ``.venv/bin/python tools/make_zoo.py``. Each plant is the default twin with the
changes below (the provenance says where each value comes from); its TOML is what
``pneuhaptic params write`` writes, with a comment header, and ``plants.toml`` lists the
plants with their one-line description and provenance. A relief valve too small for a
plant's worst case at 20 mm/s (the protection gate, ``sim/protection.py``) is sized here:
its Lohm is lowered until it passes 1.25x the required flow at the 12 psig hard limit.
Nothing here looks at Table 1 (held out).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import tomli_w

from pneuhaptic.physics.supply import SupplyParams, kg_s_per_slpm
from pneuhaptic.sim.mechanisms import LineParams, LoadCellParams, RobotParams, ValveSpreadParams
from pneuhaptic.sim.params import BladderParams, TwinParams, ValveParams
from pneuhaptic.sim.protection import assess
from pneuhaptic.units import PA_PER_PSI

OUT = Path(__file__).resolve().parents[1] / "src" / "pneuhaptic" / "data" / "zoo"
RELIEF_MARGIN = 1.25
"""Relief flow over the gate's required flow that a resized relief valve gets [-]."""
TAU_PROVENANCE = ("tau = m c_v / (h A_w) (Carneiro & de Almeida 2006) scaled from the default "
                  "0.6 s (70 mL, h = 10 W/(m^2 K)) as V^(1/3) / h")


def _tau(volume_ml: float, h: float) -> float:
    """Heat-transfer time of a bladder of ``volume_ml`` with film coefficient ``h`` [s]."""
    return round(0.6 * (volume_ml / 70.0) ** (1.0 / 3.0) * 10.0 / h, 2)


def _valve(v: ValveParams, *, lohm_scale: float = 1.0, dead_time_s: float | None = None,
           opening_s: float | None = None) -> ValveParams:
    """A valve with its Lohm scaled and its pull-in delay set (the coil rise time)."""
    rise = v.coil_rise_time_s
    if dead_time_s is not None:
        rise = dead_time_s / math.log(1.0 / (1.0 - v.pull_in_current_frac))
    return dataclasses.replace(v, lohm=round(v.lohm * lohm_scale, 1), coil_rise_time_s=rise,
                               opening_time_s=v.opening_time_s if opening_s is None else opening_s)


def _bladder(base: TwinParams, *, volume_ml: float, force_scale: float = 1.0, h: float = 10.0,
             **kw: float) -> BladderParams:
    b = base.bladder
    poly = tuple(round(c * force_scale, 6) for c in b.force_poly_mm_psi)
    return dataclasses.replace(b, volume_uncompressed_m3=volume_ml * 1e-6, force_poly_mm_psi=poly,
                               force_z3p_n_per_mm3_psi=b.force_z3p_n_per_mm3_psi * force_scale,
                               heat_transfer_time_s=_tau(volume_ml, h), **kw)


def _supply(psig: float, droop_psi_at_20slpm: float, hose_psi_at_20slpm: float = 0.0) -> dict:
    mdot = 20.0 * kg_s_per_slpm()
    return {"environment": dataclasses.replace(TwinParams().environment, supply_psig=psig),
            "supply": SupplyParams(regulator_droop_pa_s_per_kg=droop_psi_at_20slpm * PA_PER_PSI / mdot,
                                   line_quadratic_pa_s2_per_kg2=hose_psi_at_20slpm * PA_PER_PSI / mdot**2)}


def plants() -> dict[str, tuple[TwinParams, str, str]]:
    """Name -> (parameters, one-line description, provenance)."""
    d = TwinParams()
    ins, outs = d.inlet, d.outlets
    z: dict[str, tuple[TwinParams, str, str]] = {}
    z["default"] = (d, "the default twin: the paper's bench as calibrated (70 mL, 10 psig ideal supply)",
                    "docs/validation.md provenance table")
    z["small-30ml"] = (
        d.replace(bladder=_bladder(d, volume_ml=30.0, force_scale=0.5, h=12.0)),
        "a small bladder: 30 mL, force law eq. 4 scaled by 0.5 (a 42 mm bladder), tau 0.38 s",
        "force scaled with the contact area (42 mm vs 60 mm: 0.5); V0 above the 21.4 mL the area "
        "sweeps over 20 mm; " + TAU_PROVENANCE + ", h = 12")
    z["large-150ml-slow-inlet"] = (
        d.replace(bladder=_bladder(d, volume_ml=150.0, force_scale=1.2, h=2.6),
                  inlet=_valve(ins, lohm_scale=1.5, dead_time_s=12e-3, opening_s=8e-3)),
        "a large bladder (150 mL, force x1.2, tau 3 s) with a slow, restrictive inlet (668 Lohm, 12 ms)",
        "issue #26 case 1 (larger bladder, slower more restrictive inlet); Lee valves of 1.5x the "
        "rating; 12 ms pull-in, the slow end of small 2-way solenoid valves; " + TAU_PROVENANCE
        + ", h = 2.6 (still air, insulated wall)")
    z["fast-valves"] = (
        d.replace(bladder=_bladder(d, volume_ml=70.0, h=30.0),
                  inlet=_valve(ins, lohm_scale=0.5, dead_time_s=2e-3, opening_s=1.5e-3),
                  outlets=tuple(_valve(v, lohm_scale=0.5, dead_time_s=2e-3, opening_s=1.5e-3)
                                for v in outs)),
        "fast, open valves: 2 ms pull-in, 1.5 ms lift, Lohm -50 % (222.5 in, 2 x 285 out), tau 0.2 s",
        "fast miniature solenoid valves (2 ms response class); armature travel 1.5 ms as sim/params.py's "
        "typical; " + TAU_PROVENANCE + ", h = 30 (forced convection)")
    z["slow-valves"] = (
        d.replace(inlet=_valve(ins, lohm_scale=1.5, dead_time_s=12e-3, opening_s=8e-3),
                  outlets=tuple(_valve(v, lohm_scale=1.5, dead_time_s=12e-3, opening_s=8e-3)
                                for v in outs)),
        "slow, restrictive valves: 12 ms pull-in, 8 ms lift, Lohm +50 % (668 in, 2 x 855 out)",
        "the slow end of small 2-way solenoid valves (10-15 ms response)")
    z["tube-1m-compliant"] = (
        d.replace(bladder=_bladder(d, volume_ml=50.0, force_scale=0.8, h=10.0),
                  line=LineParams(length_m=1.0, inner_diameter_m=3e-3),
                  robot=RobotParams(stiffness_n_per_m=1e5, damping_n_s_per_m=200.0),
                  load_cell=LoadCellParams(natural_frequency_hz=150.0, damping_ratio=0.2)),
        "issue #26 case 2: 50 mL bladder, 1 m x 3 mm tube, robot 100 N/mm, load cell 150 Hz zeta 0.2",
        "a shoe-like rig with the valves off the foot (1 m tube: 7.1 mL, 2.9 ms L/c); a lighter "
        "robot than the sensitivity table's 200 N/mm; a load cell under a heavier plate")
    z["supply-5psig"] = (
        d.replace(**_supply(5.0, 0.3)),
        "a low 5 psig supply with a small regulator droop (0.3 psi at 20 SLPM)",
        "the low end of issue #26's 5-30 psig range; a miniature regulator's flow curve slope")
    z["supply-20psig-droop"] = (
        d.replace(**_supply(20.0, 1.5, 0.3)),
        "issue #26 case 3: 20 psig supply, drooping regulator (1.5 psi at 20 SLPM) and hose (0.3 psi)",
        "a general-purpose regulator's droop (3x the sensitivity table's) and a 2 m 4 mm hose")
    z["supply-30psig-droop"] = (
        d.replace(**_supply(30.0, 1.0, 0.2)),
        "a 30 psig supply with droop (1.0 psi at 20 SLPM) and hose (0.2 psi); relief valve resized",
        "the high end of issue #26's 5-30 psig range; relief sized by the protection gate")
    z["valve-spread-10pct"] = (
        d.replace(valve_spread=ValveSpreadParams(lohm_frac=0.1, timing_frac=0.1, seed=3)),
        "the default twin with 10 % log-normal spread of each valve's Lohm and timing (seed 3)",
        "part-to-part spread of small solenoid valves; the sensitivity table's 10 % at another seed")
    z["force-z3p-viscoelastic"] = (
        d.replace(bladder=dataclasses.replace(d.bladder, force_z3p_n_per_mm3_psi=5e-4,
                                              viscoelastic_stiffness_n_per_m=1500.0,
                                              viscoelastic_time_s=0.1)),
        "a force law outside eq. 4's basis: z^3 P term 10x the default (5e-4 N/(mm^3 psi)) and a "
        "Maxwell wall (1,500 N/m, 0.1 s)",
        "a bladder whose area keeps growing with z (stiffer fabric); the sensitivity table's "
        "Maxwell branch. A pure-pressure term or preload at z = 0 is not in the twin's force law")
    return {k: (_size_relief(p), desc, prov) for k, (p, desc, prov) in z.items()}


def _size_relief(p: TwinParams) -> TwinParams:
    a = assess(p, hard_limit_psig=12.0, rate_mm_s=20.0)
    if a.available_slpm >= RELIEF_MARGIN * a.required_slpm:
        return p
    lohm = p.relief_valve.lohm * a.available_slpm / (RELIEF_MARGIN * a.required_slpm)
    return p.replace(relief_valve=dataclasses.replace(p.relief_valve, lohm=math.floor(lohm)))


def main() -> None:
    """Write one TOML per plant and ``plants.toml``."""
    OUT.mkdir(parents=True, exist_ok=True)
    catalog = {}
    for name, (params, desc, prov) in plants().items():
        head = (f"# zoo plant {name}: {desc}\n# provenance: {prov}\n"
                "# written by tools/make_zoo.py (the format of `pneuhaptic params write`)\n")
        (OUT / f"{name}.toml").write_text(head + params.to_toml())
        catalog[name] = {"file": f"{name}.toml", "description": desc, "provenance": prov}
    (OUT / "plants.toml").write_text("# the zoo's plants (tools/make_zoo.py)\n"
                                     + tomli_w.dumps({"plant": catalog}))
    print(f"wrote {len(catalog)} plants to {OUT}")


if __name__ == "__main__":
    main()
