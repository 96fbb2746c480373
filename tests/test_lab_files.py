"""Logs as other labs save them (issue #25): delimiters and decimal commas, ``Name (unit)``
headers, headerless files, MAT matrices with names, gauge or absolute judged at rest, the
user's sensor ranges, 8-bit duty columns and the pressure-levels rule of the force fit.

Refusals are checked through the CLI (exit code 2, one line naming the file and the column
as it is in the file); accepted files by the values read.
"""

import numpy as np
import pandas as pd
import pytest
import scipy.io

from pneuhaptic.cli import main
from pneuhaptic.errors import IdentificationError, LogFormatError
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.io.columns import canonical_name
from pneuhaptic.io.readers import read_log, sniff_text
from pneuhaptic.io.readings import SENSOR_RANGE, parse_sensor_ranges
from pneuhaptic.models.force import PAPER_EQ4
from pneuhaptic.units import PA_PER_PSI

BAR_PSI = 1e5 / PA_PER_PSI
KPA_PSI = 1e3 / PA_PER_PSI


def refused(capsys, *args):
    """``pneuhaptic ARGS``: assert exit code 2 and one error line (warnings aside); return it."""
    code = main([str(a) for a in args])
    _, err = capsys.readouterr()
    assert code == 2, err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert "Traceback" not in err and len(errors) == 1, err
    return errors[0]


def force_frame(p_psi=(0.0, 2.0, 4.0), n=60):
    """Compressions at regulated pressures (eq. 4 forces), one cycle per level."""
    z1 = np.r_[np.zeros(10), np.linspace(0, 15, n), np.linspace(15, 0, n)]
    z = np.tile(z1, len(p_psi))
    p = np.repeat(np.asarray(p_psi, float), z1.size)
    return pd.DataFrame({"time_s": np.arange(z.size) * 0.01, "z_mm": z, "pressure_psi": p,
                         "force_N": PAPER_EQ4.predict(z, p)})


# ------------------------------------------------------------------ reading files as labs save them
@pytest.mark.parametrize("name, canon, scale", [
    ("Pressure (bar)", "pressure_psi", BAR_PSI), ("Force [N]", "force_N", 1.0),
    ("Time (s)", "time_s", 1.0), ("z (mm)", "z_mm", 1.0), ("Z [M]", "z_mm", 1e3),
    ("Duty in (%)", "duty_in_pct", 1.0), ("Flow (L/min)", "flow_lpm", 1.0),
    ("Pressure (kPa abs)", "pressure_psi", KPA_PSI), ("duty_in_u8", "duty_in_pct", 100 / 255),
    ("Temperature (degC)", "Temperature (degC)", 1.0),
])
def test_name_unit_headers_map_onto_the_suffix_convention(name, canon, scale):
    c, s, _ = canonical_name(name)
    assert c == canon and s == pytest.approx(scale)


def test_semicolon_and_decimal_comma_with_name_unit_headers(tmp_path):
    path = tmp_path / "eu.csv"
    path.write_text("Time (s);Pressure (bar);Force [N];z (mm)\n0;0,0;0,5;0\n0,01;0,25;1,5;0,1\n"
                    "0,02;0,5;2,5;0,2\n")
    assert sniff_text(path) == (";", ",", None)
    out = read_log(path, required=["time_s", "z_mm", "pressure_psi", "force_N"])
    np.testing.assert_allclose(out["time_s"], [0, 0.01, 0.02])
    np.testing.assert_allclose(out["pressure_psi"], np.array([0, 0.25, 0.5]) * BAR_PSI)
    np.testing.assert_allclose(out["force_N"], [0.5, 1.5, 2.5])
    np.testing.assert_allclose(out["z_mm"], [0, 0.1, 0.2])


@pytest.mark.parametrize("name, text, sep", [
    ("tab.tsv", "time_s\tpressure_kPa\tforce_N\n0\t1.5\t2\n1\t2.5\t3\n", "\t"),
    ("tab_comma.txt", "time_s\tpressure_kPa\tforce_N\n0\t1,5\t2\n1\t2,5\t3\n", "\t"),
    ("spaces.txt", "Time (s)   Pressure (kPa)  Force [N]\n0  1.5  2\n1  2.5  3\n", r"\s+"),
    ("comma.csv", "Time (s),Pressure (kPa),Force [N]\n0,1.5,2\n1,2.5,3\n", ","),
])
def test_delimiters_are_sniffed(tmp_path, name, text, sep):
    path = tmp_path / name
    path.write_text(text)
    assert sniff_text(path)[0] == sep
    out = read_log(path, required=["time_s", "pressure_psi", "force_N"])
    np.testing.assert_allclose(out["pressure_psi"], np.array([1.5, 2.5]) * KPA_PSI)
    np.testing.assert_allclose(out["force_N"], [2, 3])


def test_a_headerless_file_is_refused_with_the_fix_or_read_by_position(tmp_path, capsys):
    path = tmp_path / "raw.csv"
    path.write_text("0,0.5,1.0\n0.01,1.0,2.0\n0.02,1.5,3.0\n")
    err = refused(capsys, "identify", "force", path)
    assert "raw.csv: the first row ('0,0.5,1.0') is all numbers (no header row?)" in err
    assert "add a header row with unit suffixes" in err and "--columns 1=time_s" in err
    out = read_log(path, columns={"1": "time_s", "2": "z_mm", "3": "force_N"})
    np.testing.assert_allclose(out["force_N"], [1, 2, 3])


def test_found_columns_are_listed_as_they_are_in_the_file(tmp_path, capsys):
    path = tmp_path / "lab.csv"
    path.write_text("Time (s),Pressure (bar),Fz\n0,0,1\n1,0.1,2\n")
    err = refused(capsys, "identify", "force", path)
    assert "lab.csv: missing column(s) ['z_mm', 'force_N']" in err
    assert "Found columns ['Time (s)', 'Pressure (bar)', 'Fz']" in err
    err = refused(capsys, "identify", "force", path, "--columns", "Fzx=force_N")
    assert ("'Fzx' is not a column (did you mean 'Fz'?). Found columns ['Time (s)', 'Pressure (bar)', "
            "'Fz']") in err


def test_mat_data_matrix_with_a_names_cell_array(tmp_path, capsys):
    f = force_frame()
    names = np.array(["Time (s)", "z_mm", "Pressure (kPa)", "force_N"], dtype=object)
    data = np.column_stack([f.time_s, f.z_mm, f.pressure_psi / KPA_PSI, f.force_N])
    scipy.io.savemat(tmp_path / "lab.mat", {"data": data, "names": names})
    out = read_log(tmp_path / "lab.mat", required=["time_s", "z_mm", "pressure_psi", "force_N"])
    np.testing.assert_allclose(out["pressure_psi"], f.pressure_psi, atol=1e-12)
    np.testing.assert_allclose(out["force_N"], f.force_N)
    scipy.io.savemat(tmp_path / "nonames.mat", {"data": data})
    err = refused(capsys, "identify", "force", tmp_path / "nonames.mat")
    assert "nonames.mat: matrix variable(s) 'data' (390x4) without column names" in err


# ------------------------------------------------------------------ gauge or absolute, judged at rest
def test_an_absolute_sensor_under_a_gauge_name_is_refused_at_rest(tmp_path, capsys):
    f = force_frame()
    f["pressure_psi"] += 14.7  # an absolute sensor's reading
    f.to_csv(tmp_path / "abs.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "abs.csv")
    assert ("abs.csv: column 'pressure_psi' reads 14.7 psi gauge at rest (median of the first 20 samples; "
            "the log has no duty column), one atmosphere") in err
    assert "name the column pressure_psia" in err
    f.assign(pressure_psi=f.pressure_psi / KPA_PSI).rename(columns={"pressure_psi": "Pressure (kPa)"}).to_csv(
        tmp_path / "abs_kpa.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "abs_kpa.csv")
    assert "column 'Pressure (kPa)' reads 101.4 kPa gauge at rest" in err
    assert "name the column Pressure_kPa_abs" in err
    # named absolute, it reads as gauge
    f.rename(columns={"pressure_psi": "pressure_psia"}).to_csv(tmp_path / "ok.csv", index=False)
    out = read_log(tmp_path / "ok.csv", atmosphere_psia=14.7)
    np.testing.assert_allclose(out["pressure_psi"], force_frame()["pressure_psi"], atol=1e-12)


def test_a_gauge_sensor_under_an_absolute_name_is_refused_at_rest(tmp_path, capsys):
    f = force_frame().rename(columns={"pressure_psi": "pressure_kPa_abs"})
    f.to_csv(tmp_path / "g.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "g.csv")
    assert "g.csv: column 'pressure_kPa_abs' reads 0 kPa abs at rest" in err
    assert "an absolute sensor reads about one atmosphere (14.7 psia) there" in err
    assert "name the column pressure_kPa" in err


def test_a_working_reading_of_one_atmosphere_gauge_is_not_judged(tmp_path):
    n = 400
    t = np.arange(n) * 0.01
    # inlet fill at a 25 psig supply: shut for 40 samples at 0 psig, then up to 14.7 psig
    duty = np.where(np.arange(n) < 40, 0.0, 60.0)
    p = np.where(np.arange(n) < 40, 0.0, 14.7 * (1 - np.exp(-(t - 0.4).clip(0) / 0.5)))
    pd.DataFrame({"time_s": t, "pressure_psi": p, "flow_lpm": 1.0, "duty_in_pct": duty,
                  "supply_psi": 25.0}).to_csv(tmp_path / "fill.csv", index=False)
    assert read_log(tmp_path / "fill.csv", experiment="flow")["pressure_psi"].max() > 14
    # the same fill read by an absolute sensor under a gauge name: its rest is the 40 shut samples
    pd.DataFrame({"time_s": t, "pressure_psi": p + 14.7, "flow_lpm": 1.0, "duty_in_pct": duty,
                  "supply_psi": 25.0}).to_csv(tmp_path / "fill_abs.csv", index=False)
    with pytest.raises(LogFormatError, match=r"fill_abs.csv: column 'pressure_psi' reads 14.7 psi gauge at "
                       r"rest \(median of the 40 samples before the first command in duty_in_pct\)"):
        read_log(tmp_path / "fill_abs.csv", experiment="flow")
    # outlet test held at 14.7 psig by a regulator: its zero outlet duty is not rest
    pd.DataFrame({"time_s": t, "pressure_psi": 14.7, "flow_lpm": 1.0, "duty_out_pct": duty,
                  "supply_psi": 25.0}).to_csv(tmp_path / "vent.csv", index=False)
    read_log(tmp_path / "vent.csv", experiment="flow")
    # a pressure loop at 14.7 psig from the first sample
    pd.DataFrame({"time_s": t, "pressure_des_psi": 14.7, "pressure_psi": 14.7}).to_csv(
        tmp_path / "sweep.csv", index=False)
    read_log(tmp_path / "sweep.csv", experiment="sweep")
    # a log that starts pressurised and later vents below its start was not at rest
    f = force_frame((14.0, 10.0, 2.0))
    f.to_csv(tmp_path / "down.csv", index=False)
    read_log(tmp_path / "down.csv")
    # an explicitly gauge name is never judged
    force_frame((14.0, 16.0)).rename(columns={"pressure_psi": "pressure_psig"}).to_csv(
        tmp_path / "psig.csv", index=False)
    read_log(tmp_path / "psig.csv")


# ------------------------------------------------------------------ sensor ranges from the user
def test_a_bar_column_beyond_the_default_range_names_itself_and_the_setting(tmp_path, capsys):
    f = force_frame((0.0, 2.5 * BAR_PSI, 5.0 * BAR_PSI))  # 0, 2.5 and 5 bar
    f.assign(pressure_psi=f.pressure_psi / BAR_PSI).rename(columns={"pressure_psi": "pressure_bar"}).to_csv(
        tmp_path / "bar.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "bar.csv")
    assert "bar.csv: column 'pressure_bar' reads 5 bar gauge (72.52 psi gauge), beyond the sensor's range " \
           "-1.034..4.137 bar gauge (default: -15..60 psi gauge)" in err
    assert "check the column's unit (expected bar); or, if the sensor reads that far" in err
    assert "--sensor-range pressure_bar=LO:HI" in err and "/6.895" not in err
    assert "pressure_psi" not in err
    out = read_log(tmp_path / "bar.csv", sensor_ranges={"pressure_bar": (-1.0, 10.0)})
    assert out["pressure_psi"].max() == pytest.approx(5 * BAR_PSI)
    err = refused(capsys, "identify", "force", tmp_path / "bar.csv", "--sensor-range", "pressure_bar=-1:4")
    assert "beyond the sensor's range -1..4 bar gauge (set: -14.5..58.02 psi gauge)" in err


def test_sensor_range_flag_is_checked_and_shared_by_the_log_commands(tmp_path, capsys):
    force_frame().to_csv(tmp_path / "f.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "f.csv", "--sensor-range", "pressure_bar=10")
    assert "--sensor-range: cannot use 'pressure_bar=10'; expected NAME=LO:HI" in err
    err = refused(capsys, "identify", "force", tmp_path / "f.csv", "--sensor-range", "temp_K=0:400")
    assert "--sensor-range temp_K=0:400: 'temp_K' is not a range-checked column" in err
    assert parse_sensor_ranges(["pressure_bar=0:10,force_kN=-0.1:2"]) == {
        "pressure_bar": (0.0, 10.0), "force_kN": (-0.1, 2.0)}
    for cmd in (["identify", "force"], ["compare"], ["calibrate"]):
        with pytest.raises(SystemExit):
            main([*cmd, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "--sensor-range NAME=LO:HI" in text, cmd
        # the help's defaults are SENSOR_RANGE's (written out to keep --help free of numpy)
        for lo, hi, _ in SENSOR_RANGE.values():
            assert f"{lo:g}..{hi:g}" in text, (cmd, lo, hi)


def test_an_8_bit_duty_column(tmp_path, capsys):
    n = 300
    duty = np.r_[np.zeros(30), np.full(n - 30, 255.0)]
    log = pd.DataFrame({"time_s": np.arange(n) * 0.01, "pressure_psi": np.linspace(0, 5, n),
                        "flow_lpm": 1.0, "duty_in_pct": duty, "supply_psi": 10.0})
    log.to_csv(tmp_path / "pwm.csv", index=False)
    err = refused(capsys, "identify", "flow", tmp_path / "pwm.csv", "--valve", "in")
    assert "pwm.csv: column 'duty_in_pct' reads 255 %, beyond the sensor's range -0.5..100.5 %" in err
    assert "an 8-bit PWM command (0-255) read as %; name the column duty_in_u8" in err
    assert "/10" not in err and "per mille" not in err
    log.rename(columns={"duty_in_pct": "duty_in_u8"}).to_csv(tmp_path / "u8.csv", index=False)
    out = read_log(tmp_path / "u8.csv", experiment="flow")
    assert out["duty_in_pct"].max() == pytest.approx(100.0)


# ------------------------------------------------------------------ the force fit's pressure levels
def test_small_actuators_fit_and_regulator_ripple_alone_is_refused(tmp_path, capsys):
    rng = np.random.default_rng(0)
    f = force_frame((0.0, 0.2, 0.4, 0.6, 0.8))
    p = f.pressure_psi + rng.normal(0, 0.01, len(f))
    m = PolynomialForceModel(n_resamples=0).fit(f.z_mm.to_numpy(), p.to_numpy(), f.force_N.to_numpy())
    assert m.coef_["zP"] == pytest.approx(PAPER_EQ4.coefficients["zP"], rel=0.05)
    # one regulated level with +-0.6 psi of ripple: spans 1.2 psi, holds one level
    g = force_frame((5.0, 5.0, 5.0))
    g["pressure_psi"] += 0.6 * np.sin(2 * np.pi * g.time_s / 0.7)
    g.to_csv(tmp_path / "ripple.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "ripple.csv")
    assert "ripple.csv: the pressures span only" in err and "between cycles" in err
    assert "not more than 3 x their ripple within a cycle (0.343 psi)" in err
    assert "Record compressions at several regulated" in err
    with pytest.raises(IdentificationError, match="span only"):
        PolynomialForceModel(n_resamples=0).fit(g.z_mm.to_numpy(), g.pressure_psi.to_numpy(),
                                                g.force_N.to_numpy())


def test_headerless_semicolon_file_with_decimal_commas_and_a_bom(tmp_path):
    (tmp_path / "a.csv").write_bytes(b"\xef\xbb\xbf0;1,5\n1;2,5\n")
    assert sniff_text(tmp_path / "a.csv") == (";", ",", None)
    with pytest.raises(LogFormatError, match=r"a.csv: the first row \('0;1,5'\) is all numbers \(no header"):
        read_log(tmp_path / "a.csv")
    out = read_log(tmp_path / "a.csv", columns={"1": "time_s", "2": "force_N"})
    np.testing.assert_allclose(out["force_N"], [1.5, 2.5])


# ------------------------------------------------------------------ fit-quality gates of the force fit
def test_a_fit_explaining_little_of_its_data_is_refused_with_its_r2_and_tare(tmp_path, capsys):
    rng = np.random.default_rng(1)
    f = force_frame((0.0, 4.0, 8.0))
    f["force_N"] += 2.5 + rng.normal(0, 80.0, len(f))  # a loose fixture: noise swamps the force
    f.to_csv(tmp_path / "loose.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "loose.csv")
    assert "loose.csv: poor eq. 4 force model: R^2 = 0." in err and "at least 80 % expected" in err
    assert "Likely cause: the force does not follow z and P alone" in err
    assert "the load cell reads" in err and "N at rest" in err and "--allow-poor-fit" in err
    # kept, it still cannot give the controller's bounds (residuals beyond the forces)
    err = refused(capsys, "identify", "force", tmp_path / "loose.csv", "--allow-poor-fit")
    assert "loose.csv: the fitted model is not usable" in err


def test_a_fit_leaving_the_data_range_within_its_domain_is_refused(tmp_path, capsys):
    # 0 psi over the full compression, 10 psi only up to 3 mm: the fit's corner (15 mm, 10 psi)
    # predicts far beyond any force recorded
    low = force_frame((0.0,))
    high = force_frame((10.0,))
    high["z_mm"] = high["z_mm"].clip(upper=3.0)
    f = pd.concat([low, high], ignore_index=True)
    f["time_s"] = np.arange(len(f)) * 0.01
    f["force_N"] = PAPER_EQ4.predict(f.z_mm.to_numpy(), f.pressure_psi.to_numpy())
    f.to_csv(tmp_path / "corner.csv", index=False)
    err = refused(capsys, "identify", "force", tmp_path / "corner.csv")
    assert "corner.csv: poor eq. 4 force model: it predicts F = " in err
    assert "within the fitted domain, beyond the data's range" in err and "by more than 20 % of it" in err
    assert "the data do not cover the fitted domain" in err
    code = main(["identify", "force", str(tmp_path / "corner.csv"), "--allow-poor-fit"])
    out = capsys.readouterr().out
    assert code == 0 and "poor fit (kept with --allow-poor-fit): it predicts F = " in out
    assert "tare: the load cell reads 0 N at rest" in out
    m = PolynomialForceModel(n_resamples=0, allow_poor_fit=True)
    with pytest.warns(UserWarning, match="poor eq. 4 force model kept"):
        m.fit(f.z_mm.to_numpy(), f.pressure_psi.to_numpy(), f.force_N.to_numpy())
    assert m.poor_fit_ and m.to_json_dict()["poor_fit"] == list(m.poor_fit_)
