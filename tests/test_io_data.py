"""Data as it comes: ControlDesk MAT v7.3 exports, --columns typos, unit suffixes in any
case, impossible ranges (unit mistakes), sensor tare, terrain curve tables."""

import json
import warnings

import h5py
import numpy as np
import pandas as pd
import pytest

from pneuhaptic.errors import LogFormatError, PneuhapticWarning
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.ident.tare import estimate_tare, rest_segment
from pneuhaptic.io.columns import canonical_name, check_ranges, unit_mistake
from pneuhaptic.io.readers import read_curve_table, read_log
from pneuhaptic.models.force import PAPER_EQ4
from pneuhaptic.units import PA_PER_PSI

MAT73_HEADER = (b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 "
                b"HDF5 schema 1.00 .").ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM"


def _char(group, name, text):
    d = group.create_dataset(name, data=np.array([[ord(c)] for c in text], dtype=np.uint16))
    d.attrs["MATLAB_class"] = np.bytes_("char")
    d.attrs["MATLAB_int_decode"] = np.int32(2)
    return d


def _double(group, name, values):
    d = group.create_dataset(name, data=np.asarray(values, float).reshape(-1, 1))
    d.attrs["MATLAB_class"] = np.bytes_("double")
    return d


def write_controldesk_v73(path, t, signals, nest=("exp", "run")):
    """A MAT v7.3 file laid out as ControlDesk writes it: a struct (nested in ``nest``) with
    ``X`` (time ``Data``) and ``Y``, a 1xK struct array stored as HDF5 object references
    to each signal's ``Name`` (char) and ``Data`` (double) in ``#refs#``."""
    with h5py.File(path, "w", userblock_size=512) as f:
        refs = f.create_group("#refs#")
        g = f
        for n in nest:
            g = g.create_group(n)
            g.attrs["MATLAB_class"] = np.bytes_("struct")
        x = g.create_group("X")
        x.attrs["MATLAB_class"] = np.bytes_("struct")
        _double(x, "Data", t)
        _char(x, "Name", "Time")
        y = g.create_group("Y")
        y.attrs["MATLAB_class"] = np.bytes_("struct")
        names = [_char(refs, f"n{i}", name).ref for i, name in enumerate(signals)]
        datas = [_double(refs, f"d{i}", v).ref for i, v in enumerate(signals.values())]
        ref_t = h5py.special_dtype(ref=h5py.Reference)
        y.create_dataset("Name", data=np.array(names, dtype=object).reshape(-1, 1), dtype=ref_t)
        y.create_dataset("Data", data=np.array(datas, dtype=object).reshape(-1, 1), dtype=ref_t)
    with open(path, "r+b") as fh:
        fh.write(MAT73_HEADER)


def test_controldesk_v73_struct_array_of_references_reads_as_named_signals(tmp_path):
    t = np.arange(0, 2, 1e-3)
    z = 10 * (1 - np.cos(np.pi * t))
    p_kpa = 20 + 10 * t
    write_controldesk_v73(tmp_path / "cd73.mat", t, {
        '"Model Root"/Plant/z_mm': z, '"Model Root"/Sensors/Pressure_kPa': p_kpa,
        "force_N": PAPER_EQ4.predict(z, p_kpa * 1e3 / PA_PER_PSI)})
    out = read_log(tmp_path / "cd73.mat", required=["time_s", "z_mm", "pressure_psi", "force_N"])
    assert set(out.columns) == {"time_s", "z_mm", "pressure_psi", "force_N", "source"}
    np.testing.assert_allclose(out["time_s"], t)
    np.testing.assert_allclose(out["pressure_psi"], p_kpa * 1e3 / PA_PER_PSI, rtol=1e-12)
    np.testing.assert_allclose(out["z_mm"], z)


def test_controldesk_at_deeper_nesting_and_flat_v5(tmp_path):
    import scipy.io

    t = np.arange(0, 1, 1e-3)
    write_controldesk_v73(tmp_path / "deep.mat", t, {"a/b/force_kN": 0.001 * t}, nest=("a", "b", "c"))
    out = read_log(tmp_path / "deep.mat", required=["force_N"])
    np.testing.assert_allclose(out["force_N"], t, atol=1e-12)
    scipy.io.savemat(tmp_path / "v5.mat", {"time_s": t[None, :], "Force_N": t[None, :]})
    assert "force_N" in read_log(tmp_path / "v5.mat").columns


def _log(tmp_path, cols, name="log.csv"):
    path = tmp_path / name
    pd.DataFrame(cols).to_csv(path, index=False)
    return path


def test_columns_source_that_matches_nothing_is_refused_with_the_columns_found(tmp_path):
    path = _log(tmp_path, {"time_s": [0, 1], "Pres": [1, 2]})
    with pytest.raises(LogFormatError, match=r"log.csv: --columns: 'Press' is not a column \(did you mean "
                       r"'Pres'\?\)\. Found columns \['time_s', 'Pres'\]"):
        read_log(path, columns={"Press": "pressure_psi"})
    assert "pressure_psi" in read_log(path, columns={"Pres": "pressure_psi"}).columns


@pytest.mark.parametrize("name, canon, scale", [("Pressure_kPa", "pressure_psi", 1e3 / PA_PER_PSI),
                                               ("PRESSURE_PSIA", "pressure_psi", 1.0),
                                               ("Force_KN", "force_N", 1e3), ("Z_M", "z_mm", 1e3),
                                               ("Time_MS", "time_s", 1e-3)])
def test_unit_suffixes_are_matched_case_insensitively(name, canon, scale):
    c, s, _ = canonical_name(name)
    assert c == canon and s == pytest.approx(scale)


def test_kpa_mapped_as_psi_is_refused_for_a_regulated_force_test(tmp_path):
    # 0-69 kPa (0-10 psi) mapped as psi: within the 60 psi sensor range up to 60, but above
    # the 10 psi supply of a regulated force test
    p_kpa = np.linspace(0, 55, 50)
    path = _log(tmp_path, {"time_s": np.arange(50) * 1e-3, "P": p_kpa, "z_mm": np.linspace(0, 20, 50),
                           "force_N": np.linspace(0, 300, 50), "supply_psi": 10.0})
    with pytest.raises(LogFormatError, match=r"column pressure_psi \(from 'P'\) reaches 55 psi in a "
                       r"regulated force test whose supply is 10 psi; it looks like kPa read as psi.*"
                       r"pressure_kPa"):
        read_log(path, columns={"P": "pressure_psi"}, experiment="force")
    # a sealed compression may exceed the supply
    read_log(path, columns={"P": "pressure_psi"}, experiment="volume")
    # mapped with its unit it is fine
    out = read_log(path, columns={"P": "pressure_kPa"}, experiment="force")
    assert out["pressure_psi"].max() == pytest.approx(55e3 / PA_PER_PSI)


def test_readings_beyond_a_sensors_range_name_the_unit_mistake(tmp_path):
    path = _log(tmp_path, {"pressure_psi": [0.0, 68.9]})
    with pytest.raises(LogFormatError, match=r"reads 68.9 psi gauge, beyond the sensor's range .* kPa read "
                       "as psi"):
        read_log(path)
    with pytest.raises(LogFormatError, match="um read as mm"):
        read_log(_log(tmp_path, {"z_mm": [0.0, 20000.0]}, "z.csv"))
    with pytest.raises(LogFormatError, match="experiment='sealed'"):
        check_ranges(pd.DataFrame({"z_mm": [1.0]}), "x", experiment="sealed")
    assert "check the column's unit" in unit_mistake("time_s", 1e9, 1.0)


def test_force_tare_is_estimated_from_the_rest_segment_and_reported(tmp_path):
    rng = np.random.default_rng(0)
    z1 = np.r_[np.zeros(200), np.linspace(0, 20, 300), np.linspace(20, 0, 300)]
    z = np.tile(z1, 6)
    p = np.repeat(np.arange(0.0, 12.0, 2.0), z1.size)
    f = PAPER_EQ4.predict(z, p) + 4.0 + rng.normal(0, 0.5, z.size)  # load cell reads +4 N at rest
    m = PolynomialForceModel(n_resamples=0).fit(z, p, f)
    assert m.tare_.offset == pytest.approx(4.0, abs=0.1)
    d = json.loads(json.dumps(m.to_json_dict()))
    assert d["tare"]["force_N"]["offset"] == pytest.approx(4.0, abs=0.1)
    # 200 rest samples per cycle and the ramps' two end points at z = 0
    assert d["tare"]["force_N"]["n_samples"] == 6 * 202 and d["tare"]["force_N"]["subtracted"] is False
    m2 = PolynomialForceModel(n_resamples=0, subtract_tare=True).fit(z, p, f)
    assert m2.rmse_n_ < m.rmse_n_  # the offset no longer bends the polynomial
    assert m2.coef_["zP"] == pytest.approx(PAPER_EQ4.coefficients["zP"], rel=0.01)
    frame = pd.DataFrame({"z_mm": z, "duty_in_pct": 0.0})
    rest = rest_segment(frame)
    # up to the first sample above the 0.1 mm contact tolerance (the ramp climbs 0.067 mm a sample)
    assert rest[:200].all() and rest.sum() == 202 and not rest[202:].any()
    assert np.isnan(estimate_tare(f[:5], np.ones(5, bool), channel="force_N").offset)


def test_terrain_curve_tables_follow_the_suffix_convention(tmp_path):
    path = _log(tmp_path, {"z_m": [0.0, 0.01, 0.02], "Force_kN": [0.0, 0.1, 0.3]}, "curve.csv")
    z, f = read_curve_table(path)
    np.testing.assert_allclose(z, [0, 10, 20])
    np.testing.assert_allclose(f, [0, 100, 300])
    path = _log(tmp_path, {"depth": [0.0, 5.0], "load": [0.0, 50.0]}, "other.csv")
    z, f = read_curve_table(path, columns={"depth": "z_mm", "load": "force_N"})
    assert z.tolist() == [0.0, 5.0] and f.tolist() == [0.0, 50.0]
    with pytest.raises(LogFormatError, match="missing column"):
        read_curve_table(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PneuhapticWarning)
        read_curve_table(path, columns={"depth": "z_mm", "load": "force_N"})
    # the terrain library's files: a '#' description line, then the table
    (tmp_path / "lib.csv").write_text("# dry sand\nz_mm,force_N\n0,0\n10,100\n")
    assert read_curve_table(tmp_path / "lib.csv")[1].tolist() == [0.0, 100.0]
    (tmp_path / "bad.csv").write_text("z_mm,force_N\n0,0\n10,abc\n")
    with pytest.raises(LogFormatError, match="line 3: z and force must be numbers"):
        read_curve_table(tmp_path / "bad.csv")
