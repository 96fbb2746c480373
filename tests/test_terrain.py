"""Terrain curves, the library, user curve files and the workspace."""

import numpy as np
import pytest

from pneuhaptic.errors import PneuhapticError
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.terrain.curves import (
    TerrainCurve,
    bekker_sand_n,
    get_curve,
    grass_on_soil_n,
    library,
    linear_offset_n,
)


def test_paper_curves():
    assert get_curve("C1").force_at(10.0) == pytest.approx(281.0)
    assert get_curve("C2").force_at([4.9, 10.0]).tolist() == pytest.approx([0.0, 140.5])
    assert get_curve("C4").force_at([9.0, 10.0]).tolist() == pytest.approx([0.0, 56.2])
    c3 = get_curve("C3")
    assert c3.force_at(20.0) == pytest.approx(250.0)
    assert np.all(np.diff(c3.force_at(np.linspace(0, 20, 50))) > 0)


def test_library_has_the_required_terrains():
    lib = library()
    for name in ("concrete_foam_sole", "dry_sand", "grass_on_soil", "stone", "beside_stone"):
        assert name in lib


def test_user_curve_files(tmp_path):
    good = tmp_path / "mud.csv"
    good.write_text("# soft mud\nz_mm,force_N\n0,0\n10,50\n20,120\n")
    c = get_curve(str(good))
    assert c.name == "mud" and c.description == "soft mud" and c.force_at(15) == pytest.approx(85)
    bad = tmp_path / "bad.csv"
    bad.write_text("z,F\n0,0\n")
    with pytest.raises(PneuhapticError, match=r"missing column\(s\) \['z_mm', 'force_N'\]"):
        TerrainCurve.from_csv(bad)
    bad.write_text("z_mm,force_N\n0,0\n5,abc\n")
    with pytest.raises(PneuhapticError, match="line 3"):
        TerrainCurve.from_csv(bad)
    bad.write_text("z_mm,force_N\n0,0\n5,10\n4,20\n")
    with pytest.raises(PneuhapticError, match="must increase"):
        TerrainCurve.from_csv(bad)
    with pytest.raises(PneuhapticError, match="unknown curve"):
        get_curve("C9")


def test_workspace_band_and_where_curves_leave_it():
    ws = Workspace.from_model()
    d = ws.to_json_dict()
    assert len(d["z_mm"]) >= 41 and d["z_mm"][0] == 0 and d["z_mm"][-1] == 20
    # eq. 4 at 20 mm: 144.2 N at 0 psi, 283.8 N at 10 psi
    assert d["force_min_N"][-1] == pytest.approx(144.2, abs=0.1)
    assert d["force_max_N"][-1] == pytest.approx(283.8, abs=0.1)
    c1 = ws.outside_ranges(get_curve("C1"))
    assert c1[0]["side"] == "above" and c1[0]["from_mm"] == pytest.approx(8.65, abs=0.1)
    c3 = ws.outside_ranges(get_curve("C3"))
    assert c3[0]["side"] == "below" and c3[0]["to_mm"] < 7.0  # the start of C3 is outside


def test_curve_generators_have_their_physical_anchors():
    # C4: 56.2 N/mm from a 9 mm offset; dry sand: 250 N at 20 mm with Bekker n = 1.1;
    # grass: the 6 mm turf at 4 N/mm (24 N), 220 N at 20 mm
    assert linear_offset_n([8.0, 10.0], 56.2, 9.0).tolist() == pytest.approx([0.0, 56.2])
    assert bekker_sand_n(20.0) == pytest.approx(250.0)
    assert bekker_sand_n(10.0) == pytest.approx(250.0 * 0.5 ** 1.1)
    assert bekker_sand_n(-1.0) == 0.0
    assert grass_on_soil_n([6.0, 20.0]).tolist() == pytest.approx([24.0, 220.0])


def test_extended_table_keeps_the_last_slope():
    c1 = get_curve("C1")
    ext = c1.extended(30.0)
    assert ext.z_mm[-1] == 30.0 and ext.force_at(30.0) == pytest.approx(28.1 * 30.0)
    assert ext.extended(25.0) is ext


@pytest.mark.parametrize("z, f, match", [
    ([0.0, 10.0], [0.0, -1.0], "must be >= 0"),
    ([2.0, 10.0], [0.0, 1.0], "start at 0 mm"),
    ([0.0, 200.0], [0.0, 1.0], "um or m"),
    ([0.0], [0.0], "at least 2 points"),
])
def test_bad_tables_are_refused_with_the_reason(z, f, match):
    with pytest.raises(PneuhapticError, match=match):
        TerrainCurve("bad", np.array(z), np.array(f))


def test_curve_files_follow_the_unit_convention(tmp_path):
    """A curve in metres and kilonewtons, or under other names mapped with columns=."""
    si = tmp_path / "si.csv"
    si.write_text("z_m,force_kN\n0,0\n0.01,0.05\n0.02,0.12\n")
    c = TerrainCurve.from_csv(si)
    assert c.z_mm[-1] == pytest.approx(20.0) and c.force_n[-1] == pytest.approx(120.0)
    other = tmp_path / "other.csv"
    other.write_text("depth_mm,load_N\n0,0\n10,50\n20,120\n")
    c = get_curve(str(other), columns={"depth_mm": "z_mm", "load_N": "force_N"})
    assert c.force_at(15) == pytest.approx(85)
    with pytest.raises(PneuhapticError, match="depth_mm"):
        TerrainCurve.from_csv(other)
