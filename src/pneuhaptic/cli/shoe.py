"""``pneuhaptic shoe``: the whole Smart Shoe under a walking foot (docs/shoe.md).

Runs :func:`pneuhaptic.shoe.walk.walk` (shoe, shoe without the heel pulse, load-cell shoe,
reference foot), writes one log per bladder and the foot's log into ``--out/logs``, the
report (:func:`pneuhaptic.report.shoe.write_shoe_report`) into ``--out``, and prints the
metrics (``--json``: as JSON).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..units import PA_PER_PSI
from .checks import check_memory, check_out
from .common import emit_json, info, load_params, number
from .options import add_json_arg, add_params_arg, add_seed_arg

if TYPE_CHECKING:
    import pandas as pd


def add_parser(sub: Any) -> None:
    """Add the ``shoe`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser(
        "shoe", help="the Smart Shoe (five bladders) under a walking foot, against the real terrain",
        description="Walk a shoe of bladder twins (force estimated from pressure and compression, "
                    "shared supply, heel-strike pulse) over a terrain, and the same foot on the "
                    "real terrain; write a log per bladder, a report and the metrics.")
    p.add_argument("--terrain", default="concrete", metavar="SPEC",
                   help="ground (concrete, sand, grass) and features: stone@ZONE[:MM], slope:DEG, "
                        "roll:DEG, comma separated (e.g. stone@heel_lateral)")
    p.add_argument("--steps", type=number(lo=1, hi=1000, integer=True), default=10,
                   help="steps of the walker (the shoe lands every second one)")
    add_params_arg(p, "every bladder's twin (pneuhaptic params write)")
    p.add_argument("--shoe", metavar="TOML", help="zones, foot, gait and pulse (default: shipped)")
    p.add_argument("--body-weight", type=number(unit="N", lo=20.0, hi=2000.0), metavar="N",
                   help="body weight [N] (default: the shoe file's)")
    p.add_argument("--cadence", type=number(unit="steps/min", lo=40.0, hi=160.0), metavar="SPM",
                   help="cadence [steps/min] (default: the shoe file's)")
    add_seed_arg(p)
    p.add_argument("--out", metavar="DIR", help="write logs/, figures/ and report.html here")
    add_json_arg(p, "print the metrics as JSON on stdout")
    p.set_defaults(func=run)


def _foot_frame(result: Any) -> pd.DataFrame:
    import numpy as np
    import pandas as pd

    shoe, ref = result.runs["shoe"], result.runs["reference"]
    cols: dict[str, np.ndarray] = {
        "time_s": shoe.load.t_s, "load_N": shoe.load.force_n,
        "cop_x_mm": shoe.load.cop_x_m * 1e3, "cop_y_mm": shoe.load.cop_y_m * 1e3,
        "pitch_deg": np.degrees(shoe.pitch_rad), "roll_deg": np.degrees(shoe.roll_rad),
        "pitch_ref_deg": np.degrees(ref.pitch_rad), "roll_ref_deg": np.degrees(ref.roll_rad),
        "supply_psia": shoe.supply_pa / PA_PER_PSI}
    for i, name in enumerate(shoe.names):
        cols[f"{name}_z_mm"] = shoe.zone_z_m[:, i] * 1e3
        cols[f"{name}_force_N"] = shoe.zone_f_n[:, i]
        cols[f"{name}_ref_z_mm"] = ref.zone_z_m[:, i] * 1e3
        cols[f"{name}_ref_force_N"] = ref.zone_f_n[:, i]
    return pd.DataFrame(cols)


def write_logs(result: Any, folder: Path) -> list[Path]:
    """One log per bladder of the shoe, and the foot's log.

    Parameters
    ----------
    result : pneuhaptic.shoe.walk.WalkResult
    folder : pathlib.Path
        ``logs`` folder (created).

    Returns
    -------
    list of pathlib.Path
    """
    from ..io.writers import write_log

    meta = {"experiment": "shoe", "terrain": result.terrain.spec,
            "units": "SI in names; pressure psi gauge; forces N"}
    paths = []
    for name, frame in result.runs["shoe"].logs.items():
        zone = next(z for z in result.cfg.zones if z.name == name)
        paths.append(write_log(frame, folder / f"shoe_{name}.csv",
                               metadata={**meta, "zone": name, "bladders_in_zone": zone.bladders}))
    paths.append(write_log(_foot_frame(result), folder / "shoe_foot.csv", metadata=meta))
    return paths


def run(args: argparse.Namespace) -> int:
    """Walk the shoe and report.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``terrain``, ``steps``, ``params``, ``shoe``, ``body_weight``,
        ``cadence``, ``seed``, ``out``, ``json``).

    Returns
    -------
    int
        Exit code.
    """
    from ..shoe.config_file import load_config
    from ..shoe.terrain import parse_terrain
    from ..shoe.walk import walk

    out = check_out("--out", args.out, folder=True)
    params = load_params(args.params)
    cfg = load_config(args.shoe)
    kw = {}
    if args.body_weight is not None:
        kw["body_weight_n"] = args.body_weight
    if args.cadence is not None:
        kw["cadence_steps_per_min"] = args.cadence
    if kw:
        cfg = cfg.replace_gait(**kw)
    parse_terrain(args.terrain, cfg)  # a bad spec fails before the identification runs
    from ..shoe.gait import LEAD_S, footfalls

    ticks = (LEAD_S + 2 * cfg.gait.step_period_s * footfalls(int(args.steps))) * params.sensors.sample_rate_hz
    nb = len(cfg.zones)
    # four variants, each: a twin log row per bladder, zone z and F, the foot log; a
    # DataFrame copy of the logs doubles that
    from ..shoe.lockstep import FOOT_LOG
    from ..sim.layouts import LOG

    check_memory(args, "--steps", 4 * ticks * 8.0 * (2 * nb * LOG.size + 2 * nb + FOOT_LOG.size),
                 f"--steps {int(args.steps)} records {ticks:.3g} ticks of {nb} bladders in 4 variants",
                 "walk fewer steps")
    result = walk(args.terrain, n_steps=int(args.steps), params=params, cfg=cfg, seed=int(args.seed))
    m = result.metrics
    m["sim_seconds"] = result.seconds
    if out is not None:
        from ..report.shoe import write_shoe_report

        write_logs(result, out / "logs")
        page = write_shoe_report(result, out)
        m["report"] = str(page)
    if args.json:
        emit_json(m)
        return 0
    print(f"shoe on {args.terrain}: {m['stances']} stances, body weight {m['body_weight_N']:.0f} N, "
          f"step {m['step_period_s']:.3f} s, impulse/step {m['impulse_per_step_Ns']:.1f} N s")
    for z, s in m["bladders"].items():
        print(f"  {z:18s} |F-F_des| mean {s['mean_N']:6.1f} N  std {s['std_N']:6.1f} N  max "
              f"{s['max_N']:6.1f} N  peak {m['peak_pressure_psig'][z]:5.2f} psig"
              + ("  RELIEF" if m["relief_acted"][z] else ""))
    print(f"  pitch error mean {m['pitch_err_deg']['mean']:.2f} deg max {m['pitch_err_deg']['max']:.2f};"
          f" roll error mean {m['roll_err_deg']['mean']:.2f} deg max {m['roll_err_deg']['max']:.2f}")
    for z, d in m["stone_depth_mm"].items():
        from ..report.numbers import fixed

        print(f"  stone at {z}: depth {fixed(d, 2)} mm (reference {fixed(m['stone_depth_ref_mm'][z], 2)} mm) "
              f"-> {'rendered' if m['stone_rendered'] else 'NOT rendered'}")
    print(f"  vGRF power below {m['bandwidth_hz']:g} Hz: {m['spectrum_below_bw_pct']:.2f} %; "
          f"air {m['air_std_l_per_step']:.3f} std L/step")
    if out is not None:
        info(f"wrote {out / 'logs'} and {m['report']}")
    return 0
