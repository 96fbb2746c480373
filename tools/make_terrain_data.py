"""Regenerate the terrain library tables in src/pneuhaptic/terrain/data/ (z_mm, force_N).

Run: ``.venv/bin/python tools/make_terrain_data.py``. Each curve is the force one bladder
should display against its compression; formulas and sources are in
``pneuhaptic.terrain.curves`` (module docstring). The tables were fixed before any
tracking result was looked at.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pneuhaptic.terrain.curves import (
    bekker_sand_n,
    grass_on_soil_n,
    linear_offset_n,
)

OUT = Path(__file__).resolve().parents[1] / "src" / "pneuhaptic" / "terrain" / "data"
Z = np.round(np.arange(0.0, 20.0001, 0.25), 4)

TABLES = {
    "concrete_foam_sole": ("soft foam shoe sole on concrete: 28.1 N/mm from contact (paper C1)",
                           linear_offset_n(Z, 28.1, 0.0)),
    "stone": ("stone under this bladder: sole on the stone, contact at once (paper Fig. 9)",
              linear_offset_n(Z, 28.1, 0.0)),
    "beside_stone": ("bladder beside a 5 mm stone: no force until the sole reaches the ground "
                     "(paper C2)", linear_offset_n(Z, 28.1, 5.0)),
    "stiff_offset": ("double sole stiffness after a 9 mm offset (paper C4)",
                     linear_offset_n(Z, 56.2, 9.0)),
    "dry_sand": ("shoe pressed into dry sand: Bekker pressure-sinkage, n = 1.1 (paper C3 "
                 "substitute)", bekker_sand_n(Z)),
    "grass_on_soil": ("turf layer over firm loam: soft 6 mm turf, then soil (Bekker n = 0.8)",
                      grass_on_soil_n(Z)),
}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, (desc, force) in TABLES.items():
        lines = [f"# {desc}", "z_mm,force_N"]
        lines += [f"{z:.4f},{f:.4f}" for z, f in zip(Z, force, strict=True)]
        (OUT / f"{name}.csv").write_text("\n".join(lines) + "\n")
        print(f"wrote {name}.csv ({len(Z)} points, max {force.max():.1f} N)")


if __name__ == "__main__":
    main()
