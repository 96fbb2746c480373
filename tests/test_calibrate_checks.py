"""``calibrate`` checks every log before fitting (seconds, the file named), offers only the
flags it has, and the sample rig ships the logs it needs (issue 25 item 6)."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.cli.app import main
from pneuhaptic.data import CALIBRATE_FILES, sample_rig_dir
from pneuhaptic.models.force import PAPER_EQ4


def _force_csv(path, top_psi):
    """Compressions at regulated levels up to ``top_psi``, 1 kHz, no supply column."""
    rng = np.random.default_rng(0)
    parts = []
    for k, level in enumerate(np.linspace(0.0, top_psi, 5)):
        z = np.r_[np.zeros(50), np.linspace(0.0, 20.0, 400), np.linspace(20.0, 0.0, 400)]
        p = level + rng.normal(0, 0.02, z.size)
        parts.append(pd.DataFrame({"z_mm": z, "pressure_psi": p, "segment": k,
                                   "force_N": PAPER_EQ4.predict(z, p) + rng.normal(0, 1.0, z.size)}))
    frame = pd.concat(parts, ignore_index=True)
    frame.insert(0, "time_s", np.arange(len(frame)) * 1e-3)
    frame.to_csv(path, index=False)
    return path


def test_a_force_log_above_the_supply_is_refused_in_seconds_naming_the_file(tmp_path, capsys):
    log = _force_csv(tmp_path / "f44.csv", 44.0)
    t0 = time.perf_counter()
    code = main(["calibrate", "--force", str(log), "--out", str(tmp_path / "t.toml")])
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "f44.csv" in err and "supply is 10 psi" in err
    assert took < 30.0  # refused while reading, before the fit (minutes) starts
    # the same log against the supply it was recorded at passes the reading checks
    code = main(["calibrate", "--force", str(log), "--supply-psi", "45", "--tare", "--out",
                 str(tmp_path / "t.toml"), "--columns", "nothing=z_mm"])
    err = capsys.readouterr().err
    assert code == 2 and "'nothing' is not a column" in err  # --columns is calibrate's own flag


def test_a_poor_force_polynomial_is_refused_before_the_fit(tmp_path, capsys):
    log = _force_csv(tmp_path / "f.csv", 10.0)
    frame = pd.read_csv(log)
    frame["force_N"] = np.random.default_rng(1).permutation(frame["force_N"].to_numpy())  # no relation
    frame.to_csv(log, index=False)
    code = main(["calibrate", "--force", str(log), "--out", str(tmp_path / "t.toml")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "f.csv (--force)" in err and "R^2" in err


def test_every_flag_calibrate_suggests_is_one_it_has(capsys):
    import argparse

    from pneuhaptic.cli import calibrate

    sub = argparse.ArgumentParser().add_subparsers()
    calibrate.add_parser(sub)
    flags = set(sub.choices["calibrate"]._option_string_actions)
    # the readers suggest --columns and --sensor-range, the sample-rate check --resample-hz
    assert {"--columns", "--resample-hz", "--sensor-range", "--tare"} <= flags


def test_the_sample_rig_ships_the_logs_calibrate_needs():
    from pneuhaptic.cli.calibrate import LOG_FLAGS
    from pneuhaptic.io.logs import read_log

    need = {flag: cols for flag, cols, _ in LOG_FLAGS.values()}
    for flag, name in CALIBRATE_FILES.items():
        frame = read_log(sample_rig_dir() / name, required=need[flag])
        dt = np.median(np.diff(frame["time_s"]))
        assert dt == pytest.approx(1e-3, rel=1e-6), name  # the twin's 1 kHz


@pytest.mark.slow
def test_calibrate_on_the_sample_rig_runs_to_the_end_and_finds_its_twin(tmp_path, capsys):
    from pneuhaptic.sim.params import TwinParams

    rig = sample_rig_dir()
    argv = ["calibrate", "--out", str(tmp_path / "twin.toml"), "--json"]
    for flag, name in CALIBRATE_FILES.items():
        argv += [flag, str(rig / name)]
    assert main(argv) == 0, capsys.readouterr().err
    got, truth = TwinParams.load(tmp_path / "twin.toml"), TwinParams.load(rig / "twin.toml")
    # quick protocols with the sample rig's sensor noise: V0 and the Lohm ratings within 2 %
    assert got.bladder.volume_uncompressed_m3 == pytest.approx(truth.bladder.volume_uncompressed_m3,
                                                                rel=0.02)
    assert got.inlet.lohm == pytest.approx(truth.inlet.lohm, rel=0.02)
    assert got.outlets[0].lohm == pytest.approx(truth.outlets[0].lohm, rel=0.02)
