"""The controller exported to C: generation, strict compilation, replay of recorded logs
against the Python kernel (double bit for bit, float32 within its derived bound), the C
controller in the loop, and the CLI."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pneuhaptic.control.force_step import FORCE_STATE
from pneuhaptic.control.force_step import P as FP
from pneuhaptic.control.signals import ST_RHO_CLIPPED
from pneuhaptic.control.smc import ForceController
from pneuhaptic.errors import PneuhapticError
from pneuhaptic.export.bounds import float32_bound
from pneuhaptic.export.build import check_compiles, load
from pneuhaptic.export.codegen import export_controller, layouts, load_export
from pneuhaptic.export.verify import python_replay, read_replay_log, verify
from pneuhaptic.terrain.curves import get_curve

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

RATE = 20.0  # mm/s: the shortest Table 1 run (13 s)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """One evaluation log (C3 at 20 mm/s, one cycle, a stale-readings fault so the safe
    state and its recovery are replayed too) and the exports of its controller."""
    from pneuhaptic.models.controller import ControllerModels
    from pneuhaptic.sim.faults import Fault
    from pneuhaptic.sim.params import TwinParams
    from pneuhaptic.workflows.cases import EvaluationCase, run_case

    tmp = tmp_path_factory.mktemp("export")
    params, models = TwinParams(), ControllerModels()
    log = tmp / "evaluate_C3_20mms.parquet"
    case = EvaluationCase(get_curve("C3"), RATE, cycles=1,
                          faults=(Fault.parse("stale@1.6:0.05"), Fault.parse("force_dropout@2.2:0.01")))
    run_case(case, params, models, log_path=log)
    from pneuhaptic.export.inloop import case_controller, evaluate_kwargs

    built = case_controller("C3", RATE, params, models).build(params.sensors.sample_rate_hz)
    ex64 = export_controller(built, 1000.0, tmp / "f64")
    ex32 = export_controller(built, 1000.0, tmp / "f32", float32=True)
    # the PD baseline with the hold safe state: the other branches of the kernel
    pd_log = tmp / "evaluate_pd_C3_20mms.parquet"
    run_case(EvaluationCase(get_curve("C3"), RATE, law="pd", cycles=1), params, models,
             gains={"safe_state": "hold"}, log_path=pd_log)
    pd_kw = evaluate_kwargs("pd", "C3", RATE, models, params.pwm_hz,
                            params.sensors.sample_rate_hz)
    pd = ForceController(get_curve("C3"), models=models, **{**pd_kw, "safe_state": "hold"})
    ex_pd = export_controller(pd.build(1000.0), 1000.0, tmp / "pd")
    # the paper's law (eqs. 11-12 with its gains): the other gain bound of the kernel
    paper_log = tmp / "evaluate_smc-paper_C3_20mms.parquet"
    run_case(EvaluationCase(get_curve("C3"), RATE, law="smc-paper", cycles=1), params, models,
             log_path=paper_log)
    paper = case_controller("C3", RATE, params, models, law="smc-paper")
    ex_paper = export_controller(paper.build(1000.0), 1000.0, tmp / "paper")
    return {"log": log, "ex64": ex64, "ex32": ex32, "tmp": tmp, "pd_log": pd_log, "ex_pd": ex_pd,
            "paper_log": paper_log, "ex_paper": ex_paper, "built": built}


def test_generated_offsets_are_the_python_layouts(recorded: dict) -> None:
    src = recorded["ex64"].source.read_text()
    lay = layouts(int(recorded["ex64"].params[FP.CURVE]))
    for prefix, layout in lay.items():
        for f in layout.fields:
            assert f"#define PH_{prefix}_{f.upper()} {layout.offset(f)}\n" in src
    assert f"#define PNEUHAPTIC_STATE_SIZE {FORCE_STATE.size}" in recorded["ex64"].header.read_text()
    # the double build holds the Python parameters exactly (hexadecimal literals)
    assert f"R({float(recorded['ex64'].params[FP.BETA0_M3_S]).hex()})" in src


def test_library_is_self_contained(recorded: dict) -> None:
    src = recorded["ex64"].source.read_text()
    includes = sorted({line.split()[1] for line in src.splitlines() if line.startswith("#include")})
    assert includes == ['"pneuhaptic_ctrl.h"', "<math.h>"]
    assert "malloc" not in src and "static const ph_real PH_PARAMS" in src
    hdr = recorded["ex64"].header.read_text()
    assert [line.split()[1] for line in hdr.splitlines() if line.startswith("#include")] == ["<stdint.h>"]


@pytest.mark.parametrize("which", ["ex64", "ex32"])
def test_strict_c99_compiles(recorded: dict, which: str) -> None:
    obj = check_compiles(recorded[which], recorded["tmp"] / f"obj_{which}")
    assert obj.stat().st_size > 1000


def test_log_carries_what_the_kernel_saw(recorded: dict) -> None:
    frame = read_replay_log(recorded["log"])
    # the stale fault shows as a growing age (1 ms per sample) for 50 ms
    age = frame["age_s"].to_numpy()
    assert age.max() == pytest.approx(0.05, abs=2e-3) and (age > 0).sum() >= 45
    # the commanded duties are the controller's, not the actuator's: the Python kernel
    # replayed from the log reproduces them (to rounding of the mm/psi columns)
    ex = recorded["ex64"]
    now = frame["time_s"].to_numpy()
    res, _ = python_replay(ex.params, now, now - age, frame["z_mm"].to_numpy(),
                           frame["force_N"].to_numpy(), frame["pressure_psi"].to_numpy())
    logged = frame[["cmd_duty_in_pct", "cmd_duty_out_pct"]].to_numpy()
    close = np.isclose(res[:, :2], logged, rtol=0, atol=1e-6)
    assert close.mean() > 0.999  # ulp-level input rounding can flip a rare branch


def test_verify_double_is_bit_identical(recorded: dict) -> None:
    res = verify(recorded["ex64"], [recorded["log"]], recorded["tmp"] / "v64")
    assert res["n_steps"] == 5000  # 1 s hold, 1 s down, 1 s hold, 1 s up, 1 s hold
    assert res["max_abs_duty_diff_pct"] == 0.0  # bit for bit outside branch ties
    assert res["status_mismatches"] == 0
    assert res["n_branch_ties"] <= res["n_steps"] // 1000  # ties are rare
    assert res["ok"] and res["ns_per_step"] > 0


def test_verify_pd_hold_is_bit_identical(recorded: dict) -> None:
    res = verify(recorded["ex_pd"], [recorded["pd_log"]], recorded["tmp"] / "vpd")
    assert res["log_replay_max_diff_pct"] < 1e-9  # the export is the logged controller
    assert res["max_abs_duty_diff_pct"] == 0.0 and res["status_mismatches"] == 0


def test_verify_paper_law_is_bit_identical(recorded: dict) -> None:
    res = verify(recorded["ex_paper"], [recorded["paper_log"]], recorded["tmp"] / "vpaper")
    assert res["log_replay_max_diff_pct"] < 1e-9  # the export is the logged controller
    assert res["max_abs_duty_diff_pct"] == 0.0 and res["status_mismatches"] == 0
    assert res["n_branch_ties"] <= res["n_steps"] // 1000


def test_sound_law_exercises_its_new_terms(recorded: dict) -> None:
    # the default smc is the tuned sound form: capacity clip, allocation error, local volume
    # bounds and the balance-condition layer are all on, so the replay above covers them
    p = recorded["ex64"].params
    assert p[FP.CLIP_CAPACITY] == 1.0 and p[FP.ALLOC_ERROR] >= 0.0
    assert p[FP.BANDWIDTH_RAD_S] > 0.0 and p[FP.RHO_FORM] == 0.0


def test_cascade_is_refused(recorded: dict) -> None:
    built = recorded["built"]
    params = np.array(built.params, dtype=float)
    params[FP.LAW] = 2.0  # LAW_CASCADE
    with pytest.raises(PneuhapticError, match="cascade controller has no C export"):
        export_controller(dataclasses.replace(built, params=params), 1000.0,
                          recorded["tmp"] / "cascade")


def test_verify_float32_within_derived_bound(recorded: dict) -> None:
    res = verify(recorded["ex32"], [recorded["log"]], recorded["tmp"] / "v32")
    assert res["n_over_bound"] == 0  # every step outside ties within float32_bound
    assert 0 < res["max_abs_duty_diff_pct"] <= res["max_bound_pct"] < 5.0  # really float32
    assert res["status_mismatches"] == 0
    assert res["n_branch_ties"] <= res["n_steps"] // 20


def test_float32_bound_is_zero_where_the_duty_is_pinned(recorded: dict) -> None:
    frame = read_replay_log(recorded["log"])
    now = frame["time_s"].to_numpy()
    z, f, p = (frame[c].to_numpy() for c in ("z_mm", "force_N", "pressure_psi"))
    res, states = python_replay(recorded["ex32"].params, now, now - frame["age_s"].to_numpy(),
                                z, f, p)
    bound = float32_bound(recorded["ex32"].params, z, p, f, res, states)
    # at the valve-capacity clip the flow is the valve's 100 % flow: the duty sits on the
    # map's saturation by construction, a rounding moves it below, so it has a bound
    clipped = ((res[:, 2].astype(int) & ST_RHO_CLIPPED) != 0)[:, None]
    pinned = ((res[:, :2] == 0.0) | (res[:, :2] == 100.0)) & ~(clipped & (res[:, :2] == 100.0))
    assert pinned.any() and np.all(bound[pinned] == 0.0)  # shut, vent: exactly alike
    assert np.all(bound[~pinned] > 0.0)


def test_safe_state_in_c_on_invalid_and_stale_readings(recorded: dict) -> None:
    cc = load(recorded["ex64"], recorded["tmp"] / "direct")
    cc.reset()
    d_in, d_out, st = cc.step(0, 0.0, 0.0, 5.0, float("nan"), 1.0)
    assert (d_in, d_out) == (0.0, 100.0) and st & 2 and st & 64  # invalid -> vent
    d_in, d_out, st = cc.step(1, 0.0, 0.05, 5.0, 50.0, 1.0)  # 50 ms old readings
    assert (d_in, d_out) == (0.0, 100.0) and st & 16
    d_in, d_out, st = cc.step(2, 0.051, 0.051, 5.0, 50.0, 13.0)  # above the 12 psi limit
    assert d_in == 0.0 and d_out == 100.0 and st & 4


def test_in_loop_c_controller_matches_python_spread(tmp_path: Path) -> None:
    from pneuhaptic.export.inloop import compare_cells

    rows = compare_cells([("C3", RATE)], tmp_path, seeds=(0, 1, 2, 3, 4), cycles=1)
    row = rows[0]
    # C's mean over the seeds within the kernel's min-max, and at each seed the C differs
    # from the kernel's run by less than that spread (for the mean and the std)
    assert row["within"], row
    # the double C repeats the kernel's runs: the readings pass through mm and psi (an ulp
    # apart), which moves the statistics by less than 1e-6 N, far inside the noise
    for k in ("mean_N", "std_N"):
        assert row["c_double"][k]["max_same_seed_diff"] < 1e-6
        assert row["c_float32"][k]["max_same_seed_diff"] < 0.05  # float32, a few mN


@pytest.mark.slow
def test_in_loop_full_table1(tmp_path: Path) -> None:
    from pneuhaptic.export.inloop import compare_cells

    cells = [(c, r) for c in ("C1", "C2", "C3", "C4") for r in (2.0, 4.0, 8.0, 20.0)]
    rows = compare_cells(cells, tmp_path)
    assert all(r["within"] for r in rows), [r for r in rows if not r["within"]]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pneuhaptic", *args], capture_output=True,
                          text=True, check=False)


def test_cli_export_and_verify(recorded: dict, tmp_path: Path) -> None:
    out = tmp_path / "lib"
    r = _cli("export", "c", "--curve", "C3", "--paper-gains-rate", str(RATE), "--out", str(out),
             "--json")
    assert r.returncode == 0, r.stderr
    assert {Path(f).name for f in json.loads(r.stdout)["files"]} == {
        "pneuhaptic_ctrl.h", "pneuhaptic_ctrl.c", "pneuhaptic_ctrl.json",
        "pneuhaptic_device.c", "pneuhaptic_device.h"}  # the device side next to it
    np.testing.assert_array_equal(load_export(out).params, recorded["ex64"].params)
    r = _cli("export", "verify", str(out), str(recorded["log"]), "--json")
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["max_abs_duty_diff_pct"] == 0.0 and res["status_mismatches"] == 0


def test_cli_errors_are_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "ctrl.toml"
    bad.write_text("beta0 = 1e-5\n")
    r = _cli("export", "c", "--controller-config", str(bad), "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "unknown setting(s) ['beta0']" in r.stderr
    r = _cli("export", "c", "--controller", "cascade", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "cascade controller has no C export" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "x").exists()
    assert "Traceback" not in r.stderr
    r = _cli("export", "verify", str(tmp_path), str(tmp_path / "none.parquet"))
    assert r.returncode == 2 and "pneuhaptic_ctrl.json" in r.stderr


def test_only_the_force_controller_exports(tmp_path: Path) -> None:
    from pneuhaptic.control.base import CompiledController

    built = ForceController(get_curve("C1")).build(1000.0)
    other = CompiledController(lambda *a: None, built.params, built.state0, "openloop")
    with pytest.raises(PneuhapticError, match="no C export"):
        export_controller(other, 1000.0, tmp_path)


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="needs arm-none-eabi-gcc")
def test_m4f_build_has_no_mutable_globals(recorded: dict) -> None:
    from pneuhaptic.export.cost import arm_size

    size = arm_size(recorded["ex32"], recorded["tmp"] / "m4")
    # all state lives in the caller's pneuhaptic_state: nothing in .data or .bss, so one
    # firmware can run several controllers (one per bladder)
    assert size["object"]["data"] == 0 and size["object"]["bss"] == 0
    assert 1000 < size["object"]["text"] < 32 * 1024  # fits a small M4F's flash with room
    assert size["state_bytes"] == FORCE_STATE.size * 4 + 4
