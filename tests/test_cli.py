"""Command-line tests: the commands a researcher types, their JSON and errors.

They call ``pneuhaptic.cli.main`` in-process (capsys captures the output); two tests run
the installed module as a subprocess, end to end.
"""

import json
import os
import re
import subprocess
import sys
import tomllib

import pandas as pd
import pytest

from pneuhaptic.cli import main
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.workflows.identify import HOLDOUT_JOBS


def run(capsys, *args, ok=True):
    """``pneuhaptic ARGS`` in-process: (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    if ok:
        assert code == 0, err
    return code, out, err


def _non_strict(name):
    raise ValueError(f"--json printed the non-strict constant {name}")


def run_json(capsys, *args):
    """``--json`` output, parsed strictly (NaN and Infinity are refused)."""
    return json.loads(run(capsys, *args)[1], parse_constant=_non_strict)


def subprocess_run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pneuhaptic", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})


def test_help_gives_units_end_to_end():
    # true subprocess: the console entry point, python -m pneuhaptic, argparse's exit code
    proc = subprocess_run("--help")
    assert proc.returncode == 0, proc.stderr
    for cmd in ("simulate", "bench", "identify", "workspace", "evaluate", "reproduce"):
        assert cmd in proc.stdout


@pytest.mark.parametrize("command, unit", [("simulate", "mm/s"), ("bench", "psi")])
def test_command_help_gives_units(capsys, command, unit):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert unit in capsys.readouterr().out


def test_simulate_writes_a_log(capsys, tmp_path):
    run(capsys, "simulate", "--profile", "ramp", "--rate-mm-s", "20", "--duty-in", "60", "--out",
        tmp_path / "run.csv")
    frame = pd.read_csv(tmp_path / "run.csv")
    assert {"time_s", "z_mm", "pressure_psi", "force_N", "duty_in_pct", "flow_in_lpm"} <= set(frame)
    assert frame["z_mm"].iloc[-1] == pytest.approx(20.0, abs=0.05)
    assert json.loads((tmp_path / "run.csv.json").read_text())["controller"]["kind"] == "open-loop"


def test_params_show_and_write(capsys, tmp_path):
    _, shown, _ = run(capsys, "params", "show")
    assert "[bladder]" in shown
    assert TwinParams.from_dict(tomllib.loads(shown)) == TwinParams()
    # write from an edited file: the written TOML carries the edit and round-trips
    edited = tmp_path / "edited.toml"
    edited.write_text("pwm_hz = 25.0\n[environment]\natmosphere_psia = 12.6\n")
    _, _, err = run(capsys, "params", "write", tmp_path / "p.toml", "--params", edited)
    assert "wrote" in err
    written = (tmp_path / "p.toml").read_text()
    assert tomllib.loads(written)["pwm_hz"] == 25.0
    loaded = TwinParams.load(tmp_path / "p.toml")
    assert loaded == TwinParams.load(edited)
    assert loaded.pwm_hz == 25.0 and loaded.environment.atmosphere_psia == 12.6
    assert loaded.bladder == TwinParams().bladder
    assert loaded.to_toml() == written
    run(capsys, "simulate", "--params", tmp_path / "p.toml", "--duration-s", "0.2", "--profile", "hold")


def test_params_write_needs_a_file(capsys):
    code, _, err = run(capsys, "params", "write", ok=False)
    assert code == 2 and "give the FILE" in err


def test_identify_commands_print_the_documented_json(capsys, bench_dir, tmp_path):
    force = run_json(capsys, "identify", "force", bench_dir / "force.csv", "--json",
                     "--save", tmp_path / "f.json", "--plot", tmp_path / "f.png")
    assert force["basis"] == ["z", "z2", "zP", "z3", "z2P"]
    assert set(force["coefficients"]) == {"z", "z2", "zP", "z3", "z2P"}
    assert 0.97 < force["r2"] < 0.999 and force["rmse_N"] > 0 and force["n_samples"] > 1000
    assert (tmp_path / "f.png").stat().st_size > 10_000 and (tmp_path / "f.svg").exists()
    flow = run_json(capsys, "identify", "flow", bench_dir / "flow_out.csv", "--valve", "out",
                    "--json", "--save", tmp_path / "out.json")
    assert flow["valve"] == "out" and flow["K"] == 271 and flow["f_T"] == pytest.approx(1.0)
    assert {"a", "b", "c", "p_atm_psia", "rmse_pct", "n_samples"} <= set(flow)
    assert flow["excluded"]["saturated"] > 0
    vol = run_json(capsys, "identify", "volume", bench_dir / "sealed.csv", "--json",
                   "--force-model", tmp_path / "f.json", "--save", tmp_path / "v.json")
    # the twin's 70 mL and 0.6 s; 2 % and 10 %: the fitted eq. 4 area's error and the quick holds
    assert vol["V0_mL"] == pytest.approx(70.0, rel=0.02) and vol["V_min_mL"] < vol["V_max_mL"]
    assert vol["heat_transfer_time_s"] == pytest.approx(0.6, rel=0.10)
    # the polytropic shortcut stays available as an explicit assumption
    shortcut = run_json(capsys, "identify", "volume", bench_dir / "volume.csv", "--json",
                        "--force-model", tmp_path / "f.json", "--polytropic-exponent", "1.0")
    assert 55 < shortcut["V0_mL"] < 85
    # the saved files feed the controller of evaluate
    ev = run_json(capsys, "evaluate", "--curves", "C1", "--rates", "20", "--cycles", "1", "--json",
                  "--force-model", tmp_path / "f.json", "--flow-out", tmp_path / "out.json",
                  "--volume-model", tmp_path / "v.json")
    assert ev["table1"]["C1"]["20"]["n_samples"] > 100


def test_bandwidth_from_a_bench_sweep(capsys, tmp_path):
    run(capsys, "bench", "sweep", "--quick", "--out", tmp_path / "sweep.csv")
    bw = run_json(capsys, "identify", "bandwidth", tmp_path / "sweep.csv", "--json")
    assert {"zeta", "wn_rad_s", "bandwidth_hz", "points"} <= set(bw)
    assert set(bw["points"][0]) == {"freq_hz", "gain_db", "phase_deg", "coherence"}
    assert 4.0 < bw["bandwidth_hz"] < 11.0


def test_workspace_and_evaluate_json(capsys, tmp_path):
    ws = run_json(capsys, "workspace", "--json", "--curve", "C3")
    assert len(ws["z_mm"]) >= 41 and len(ws["force_min_N"]) == len(ws["z_mm"])
    assert ws["outside"]["C3"][0]["side"] == "below"
    _, out, err = run(capsys, "evaluate", "--curves", "C1,C3", "--rates", "20", "--cycles", "1",
                      "--json", "--out", tmp_path / "ev")
    assert "curve C3 leaves the workspace" in err
    cell = json.loads(out)["table1"]["C3"]["20"]
    assert cell["n_samples"] > 100 and 0 < cell["mean_N"] < 50 and cell["std_N"] > 0
    figs = tmp_path / "ev" / "figures"
    assert (figs / "fig12_tracking.png").exists() and (figs / "fig14_c3_20mms.png").exists()
    assert not (figs / "fig13_c3_2mms.png").exists()  # C3 at 2 mm/s was not evaluated
    assert json.loads((tmp_path / "ev" / "table1.json").read_text())["table1"]["C3"]["20"] == cell
    assert sorted(p.name for p in (tmp_path / "ev" / "logs").glob("*.parquet")) == [
        "evaluate_C1_20mms.parquet", "evaluate_C3_20mms.parquet"]


@pytest.mark.parametrize("args, message", [
    (("identify", "force", "nope.csv"), "nope.csv: no such file"),
    (("evaluate", "--rates", "fast"), "--rates"),
    (("evaluate", "--rates", "0,500"), "expected rates in 0-200 mm/s"),
    (("evaluate", "--curves", "C9"), "unknown curve 'C9'"),
    (("simulate", "--params", "missing.toml"), "cannot read parameter file"),
    (("evaluate", "--fault", "leak at 3"), "KIND@START"),
])
def test_user_mistakes_get_one_line_errors(capsys, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *args, ok=False)
    assert code == 2
    assert message in err and "Traceback" not in err and err.count("error:") == 1


def test_user_mistake_end_to_end(tmp_path):
    # true subprocess: exit code 2 and one line on stderr from the installed module
    proc = subprocess_run("identify", "force", "nope.csv", cwd=tmp_path)
    assert proc.returncode == 2
    assert "nope.csv: no such file" in proc.stderr and "Traceback" not in proc.stderr


def test_missing_column_names_the_column_and_unit(capsys, tmp_path):
    pd.DataFrame({"time_s": [0, 1, 2], "z_mm": [0, 1, 2]}).to_csv(tmp_path / "a.csv", index=False)
    code, _, err = run(capsys, "identify", "force", tmp_path / "a.csv", ok=False)
    assert code == 2 and "force_N" in err and "pressure_psi" in err
    assert "Traceback" not in err


def test_reproduce_quick_end_to_end(reproduced):
    out, doc, _ = reproduced
    assert set(doc) >= {"force_model", "flow_models", "bandwidth", "workspace", "table1",
                        "paper", "timing_s"}
    assert set(doc["flow_models"]) == {"in", "out"} and set(doc["bandwidth"]) == {"10", "25", "40"}
    for c in ("C1", "C2", "C3", "C4"):
        for r in ("2", "4", "8", "20"):
            cell = doc["table1"][c][r]
            assert cell["n_samples"] > 0 and 0 < cell["mean_N"] < 100
            assert doc["paper"]["table1"][c][r]["mean_N"] > 0
            assert doc["table1_pd"][c][r]["n_samples"] > 0
    fm = doc["force_model"]["coefficients"]
    assert fm["zP"] == pytest.approx(3.028, rel=0.1)
    assert doc["bandwidth"]["10"]["bandwidth_hz"] < doc["bandwidth"]["40"]["bandwidth_hz"]
    assert set(doc["timing_s"]) == {"bench", "identify", "evaluate", "report", "total"}
    assert json.loads((out / "results.json").read_text()) == doc
    html = (out / "report.html").read_text()
    for fig in ("5", "6", "7", "8", "11", "12", "13", "14"):
        assert f"alt='Fig. {fig}'" in html and f"Fig. {fig}:" in html
    assert "data:image/png;base64," in html and "http" not in html.split("<body>")[1][:2000]
    for name in ("fig05_force", "fig12_tracking", "fig13_c3_2mms", "fig14_c3_20mms"):
        assert (out / "figures" / f"{name}.png").exists() and (out / "figures" / f"{name}.svg").exists()
    assert {p.name for p in out.glob("*.json")} >= {"results.json", "force_model.json",
                                                    "volume_model.json", "flow_in.json", "flow_out.json"}
    assert len(list((out / "logs").glob("bench_*.csv"))) == 9 + len(HOLDOUT_JOBS)  # + held-out logs
    assert len(list((out / "logs").glob("evaluate_smc_*.parquet"))) == 16


def test_bench_command_offers_every_procedure():
    # cli.bench spells the procedures out (parsing does not import the twin): keep them equal
    from pneuhaptic.cli.bench import PROCEDURES as CLI_PROCEDURES
    from pneuhaptic.procedures.catalog import PROCEDURES
    assert CLI_PROCEDURES == PROCEDURES


def test_reproduce_reuses_current_bench_logs(reproduced):
    # the bench stage alone, on the reproduction's folder: same inputs, no log rewritten
    from pneuhaptic.sim.params import TwinParams
    from pneuhaptic.workflows.identify import run_bench

    out = reproduced[0]
    stamps = {p: p.stat().st_mtime_ns for p in (out / "logs").glob("bench_*.csv")}
    paths = run_bench(out, TwinParams(), quick=True, jobs=1, show=False)
    assert set(paths.values()) == set(stamps)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def _help(capsys, *args):
    with pytest.raises(SystemExit) as info:
        main([*args, "--help"])
    assert info.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # wrapping undone


def _all_commands():
    from pneuhaptic.cli import build_parser

    def walk(parser, path):
        yield path
        for action in parser._actions:
            if action.__class__.__name__ == "_SubParsersAction":
                for name, sub in action.choices.items():
                    yield from walk(sub, [*path, name])
    return list(walk(build_parser(), []))


def test_every_help_shows_defaults_and_no_literal_percent(capsys):
    commands = _all_commands()
    assert ["identify", "bandwidth"] in commands and ["faults"] in commands
    for cmd in commands:
        text = _help(capsys, *cmd)
        assert "%%" not in text and "%(" not in text, cmd
        assert "--debug" in text, cmd  # accepted after every command
    ev = _help(capsys, "evaluate")
    assert "(default: C1,C2,C3,C4)" in ev and "(default: 2,4,8,20)" in ev
    assert "(default: smc)" in ev and "sliding-mode" in ev  # --controller has help text
    assert "(default: 3)" in ev and "(default: 1.0)" in ev
    assert "% duty" in _help(capsys)
    assert "(default: out)" in _help(capsys, "bench") and "outlet" in _help(capsys, "bench")
    assert "eq. 7" in _help(capsys, "identify", "flow")  # --valve has help text
    assert "(default: 20.0)" in _help(capsys, "simulate")


def _parsers():
    from pneuhaptic.cli import build_parser

    def walk(parser, path):
        yield path, parser
        for action in parser._actions:
            if action.__class__.__name__ == "_SubParsersAction":
                for name, sub in action.choices.items():
                    yield from walk(sub, [*path, name])
    return list(walk(build_parser(), []))


def test_every_help_shows_each_default_once(capsys):
    # #29: a help that states its default got a second one appended, "(default: 4) (default: 4.0)"
    doubled = []
    for cmd, parser in _parsers():
        formatter = parser._get_formatter()
        for action in parser._actions:
            if action.help and action.help != "==SUPPRESS==":
                text = formatter._expand_help(action)  # as --help prints it, unwrapped
                if text.count("(default") > 1:
                    doubled.append(f"pneuhaptic {' '.join(cmd)} {'/'.join(action.option_strings)}: {text}")
        screen = _help(capsys, *cmd)
        assert not re.search(r"\(default[^()]*\) \(default", screen), cmd
    assert not doubled, "\n".join(doubled)
    assert "start (default: 4) --" in _help(capsys)  # the top level states --max-memory-gb's
    assert "(auto: detect) (default: auto)" in _help(capsys, "identify", "bandwidth")


def test_faults_help_and_bandwidth_help_say_what_they_take(capsys):
    text = _help(capsys, "faults")
    assert "KIND@START[:DURATION][=VALUE]" in text and "pneuhaptic evaluate --fault" in text
    bw = _help(capsys, "identify", "bandwidth")
    assert "one CSV, Parquet or MAT log" in bw and "log(s)" not in bw
    assert "logs, pooled" in _help(capsys, "identify", "force")


def test_one_jobs_default_across_commands(capsys):
    from pneuhaptic.cli import build_parser

    parser = build_parser()
    defaults = {cmd: parser.parse_args([cmd] if cmd != "evaluate" else [cmd]).jobs
                for cmd in ("evaluate", "reproduce")}
    assert set(defaults.values()) == {0}  # 0: one process per core
    assert "0: one per core (default: 0)" in _help(capsys, "reproduce")


def test_debug_is_accepted_after_the_subcommand(capsys):
    from pneuhaptic.data import sample_rig  # noqa: F401  (the shipped sample logs)

    log = os.path.join(os.path.dirname(__import__("pneuhaptic").__file__), "data", "sample_rig",
                       "force.csv")
    code, out, _ = run(capsys, "identify", "force", log, "--debug", "--json")
    assert code == 0 and json.loads(out)["n_samples"] > 1000
    code, out, _ = run(capsys, "--debug", "identify", "force", log, "--json")
    assert json.loads(out)["n_samples"] > 1000


def test_usage_errors_are_one_line(capsys):
    code, _, err = run(capsys, "bench", "force", ok=False)
    assert code == 2 and err.count("\n") == 1 and "--out" in err and "usage:" not in err
    code, _, err = run(capsys, "simulate", "--no-such-flag", ok=False)
    assert code == 2 and "--no-such-flag" in err and err.count("\n") == 1


def test_main_turns_on_argcomplete_when_installed(monkeypatch):
    import types

    calls = []
    fake = types.ModuleType("argcomplete")
    fake.autocomplete = lambda parser, **kw: calls.append(parser)  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "argcomplete", fake)
    monkeypatch.delenv("_ARGCOMPLETE", raising=False)
    assert main(["params", "show"]) == 0
    assert not calls  # not a completion request: argcomplete is left alone
    monkeypatch.setenv("_ARGCOMPLETE", "1")  # the shell's completion hook sets it
    assert main(["params", "show"]) == 0
    assert len(calls) == 1 and calls[0].prog == "pneuhaptic"
    monkeypatch.setitem(sys.modules, "argcomplete", None)  # not installed: still works
    assert main(["params", "show"]) == 0


def test_shell_completion_completes_commands_and_flags(tmp_path):
    pytest.importorskip("argcomplete")

    def complete(line):
        out = tmp_path / "completions.txt"
        env = {**os.environ, "_ARGCOMPLETE": "1", "COMP_LINE": line, "COMP_POINT": str(len(line)),
               "_ARGCOMPLETE_IFS": "\n", "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
        proc = subprocess.run([sys.executable, "-m", "pneuhaptic"], env=env, capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        return out.read_text().split()

    assert "evaluate" in complete("pneuhaptic eva")
    assert "--rates" in complete("pneuhaptic evaluate --ra")


def test_curve_files_with_other_column_names(tmp_path, capsys):
    """--curve-columns maps a curve file's names onto z_mm/force_N (with unit suffixes)."""
    curve = tmp_path / "gravel.csv"
    curve.write_text("depth_m,load_kN\n0,0\n0.003,0.024\n0.02,0.262\n")
    assert main(["workspace", "--curve", str(curve), "--curve-columns", "depth_m=z_m,load_kN=force_kN",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert str(curve) in out["outside"]
    assert main(["workspace", "--curve", str(curve), "--json"]) == 2
    assert "depth_m" in capsys.readouterr().err
