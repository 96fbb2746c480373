"""Log reading: formats, unit suffixes, bad input with clear errors and counted warnings."""

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.io

from pneuhaptic.errors import LogFormatError, PneuhapticWarning
from pneuhaptic.io.logs import canonical_name, parse_column_map, read_log


def _frame(n=50):
    t = np.arange(n) * 1e-3
    return pd.DataFrame({"time_s": t, "z_mm": np.linspace(0, 5, n),
                         "pressure_psi": np.linspace(0, 2, n), "force_N": np.linspace(0, 90, n)})


@pytest.mark.parametrize("name, expected", [
    ("z_m", ("z_mm", 1e3, False)), ("pressure_kPa", ("pressure_psi", 1e3 / 6894.757293168, False)),
    ("pressure_psia", ("pressure_psi", 1.0, True)),
    ("supply_kPa_abs", ("supply_psi", 1 / 6.894757293168, True)),
    ("time_ms", ("time_s", 1e-3, False)), ("flow_slpm", ("flow_lpm", 1.0, False)),
    ("temperature_K", ("temperature_K", 1.0, False)),
])
def test_unit_suffixes(name, expected):
    canon, scale, absolute = canonical_name(name)
    assert (canon, absolute) == (expected[0], expected[2])
    assert scale == pytest.approx(expected[1])


def test_csv_units_are_converted_to_canonical(tmp_path):
    f = _frame()
    g = pd.DataFrame({"time_ms": f.time_s * 1e3, "z_m": f.z_mm / 1e3,
                      "pressure_psia": f.pressure_psi + 12.6, "force_N": f.force_N})
    g.to_csv(tmp_path / "a.csv", index=False)
    out = read_log(tmp_path / "a.csv", required=["time_s", "z_mm", "pressure_psi", "force_N"],
                   atmosphere_psia=12.6)
    for c in ("time_s", "z_mm", "pressure_psi", "force_N"):
        np.testing.assert_allclose(out[c], f[c], atol=1e-12)


def test_parquet_and_mat_v5_and_v73(tmp_path):
    f = _frame()
    f.to_parquet(tmp_path / "a.parquet")
    scipy.io.savemat(tmp_path / "flat.mat", {c: f[c].to_numpy()[None, :] for c in f.columns})
    # ControlDesk-style struct: X holds the time base, Y the named signals
    y = np.array([(c, f[c].to_numpy()) for c in ("z_mm", "pressure_psi", "force_N")],
                 dtype=[("Name", object), ("Data", object)])
    scipy.io.savemat(tmp_path / "cd.mat", {"run1": {"X": {"Data": f.time_s.to_numpy()}, "Y": y}})
    with h5py.File(tmp_path / "v73.mat", "w") as h:
        for c in f.columns:
            h[c] = f[c].to_numpy()[:, None]
    for name in ("a.parquet", "flat.mat", "cd.mat", "v73.mat"):
        out = read_log(tmp_path / name, required=["time_s", "z_mm", "pressure_psi", "force_N"])
        np.testing.assert_allclose(out["force_N"], f["force_N"], err_msg=name)


def test_several_files_are_pooled_and_columns_renamed(tmp_path):
    f = _frame()
    f.rename(columns={"force_N": "Fz"}).to_csv(tmp_path / "a.csv", index=False)
    f.rename(columns={"force_N": "Fz"}).to_csv(tmp_path / "b.csv", index=False)
    out = read_log([tmp_path / "a.csv", tmp_path / "b.csv"], required=["force_N"],
                   columns=parse_column_map("Fz=force_N"))
    assert len(out) == 2 * len(f) and set(out["source"]) == {0, 1}


def test_errors_name_file_and_what_to_record(tmp_path):
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(LogFormatError, match="empty"):
        read_log(tmp_path / "empty.csv")
    (tmp_path / "header.csv").write_text("time_s,z_mm\n")
    with pytest.raises(LogFormatError, match="no samples"):
        read_log(tmp_path / "header.csv")
    _frame().drop(columns="force_N").to_csv(tmp_path / "nof.csv", index=False)
    with pytest.raises(LogFormatError, match=r"nof.csv: missing column\(s\) \['force_N'\].*force \[N\]"):
        read_log(tmp_path / "nof.csv", required=["force_N"])
    with pytest.raises(LogFormatError, match="no such file"):
        read_log(tmp_path / "missing.csv")
    with pytest.raises(LogFormatError, match="expected old=new"):
        parse_column_map("a=b,c")


def test_nan_rows_and_backwards_time_are_excluded_with_counts(tmp_path):
    f = _frame()
    f.loc[3, "force_N"] = np.nan
    f.loc[10, "time_s"] = f.loc[5, "time_s"]
    f.to_csv(tmp_path / "a.csv", index=False)
    with pytest.warns(PneuhapticWarning) as rec:
        out = read_log(tmp_path / "a.csv", required=["time_s", "force_N"])
    msgs = " ".join(str(w.message) for w in rec)
    assert "excluded 1 of 50 sample(s) with NaN" in msgs
    assert "1 sample(s) with duplicate or backwards timestamps" in msgs
    assert len(out) == 48


def test_resampling_aligns_channels_recorded_at_different_rates(tmp_path):
    t = np.arange(0, 1, 1e-3)
    f = pd.DataFrame({"time_s": t, "force_N": 10 * t, "pressure_psi": np.nan})
    f.loc[::10, "pressure_psi"] = 2 * t[::10]  # pressure logged at 100 Hz
    f.to_csv(tmp_path / "a.csv", index=False)
    out = read_log(tmp_path / "a.csv", resample_hz=500.0, required=["force_N", "pressure_psi"])
    assert out["time_s"].diff().iloc[1:].round(6).eq(0.002).all()
    inner = out["time_s"] <= 0.99  # the last 100 Hz sample; beyond it the value is held
    np.testing.assert_allclose(out["pressure_psi"][inner], 2 * out["time_s"][inner], atol=1e-9)
