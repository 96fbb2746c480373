"""Bad inputs from issue 10: each is refused before any work starts with one line that names
the flag or file, exit code 2 and no traceback (``--debug`` shows it)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from pneuhaptic.cli import main
from pneuhaptic.errors import PneuhapticError

SAMPLE_FORCE = Path(__file__).resolve().parents[1] / "src/pneuhaptic/data/sample_rig/force.csv"


@pytest.fixture
def files(tmp_path):
    """Bad model, parameter and output files in a temporary folder."""
    def put(name, obj):
        p = tmp_path / name
        p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
        return p

    put("force_str.json", {"coefficients": {"z": "22.3"}})
    put("force_type.json", {"coefficients": [1.0, 2.0]})
    put("force_bound.json", {"coefficients": {"z": 22.3, "zP": 3.0}, "bound_fraction": -5})
    put("force_bound_str.json", {"coefficients": {"z": 22.3}, "bound_fraction": "0.05"})
    put("flow_str.json", {"valve": "in", "a": "1800", "b": 0.5, "c": 16})
    put("flow_type.json", {"valve": 3, "a": 1800, "b": 0.5, "c": 16})
    put("flow_wrong_valve.json", {"valve": "out", "a": 1800, "b": 0.5, "c": 12})
    put("volume_str.json", {"V0_mL": "70", "V_min_mL": 40, "V_max_mL": 70, "A_max_mm2": 900,
                            "z_mm": [0, 20], "volume_mL": [70, 40]})
    put("not_json.json", "{coefficients: ")
    put("list.json", [1, 2, 3])
    put("rate1.toml", "[sensors]\nsample_rate_hz = 1\n")
    put("a_file", "not a folder")
    put("unprotected.toml", "[environment]\nsupply_psig = 30.0\n[relief_valve]\nlohm = inf\n")
    return tmp_path


CASES = [
    # (arguments, what the one line must name)
    (["evaluate", "--rates", "1e-6", "--curves", "C1"], ["--rates", "GB of memory", "budget"]),
    (["evaluate", "--rates", "2", "--cycles", "2000"], ["--cycles"]),
    (["simulate", "--duration-s", "1e9"], ["--duration-s", "86400"]),
    (["simulate", "--duration-s", "80000"], ["--duration-s", "memory", "--out"]),
    (["simulate", "--duration-s", "10", "--max-memory-gb", "0.001"], ["--duration-s", "0.001 GB"]),
    (["identify", "force", SAMPLE_FORCE, "--resample-hz", "1e9"], ["--resample-hz", "20000"]),
    (["identify", "force", SAMPLE_FORCE, "--resample-hz", "20000", "--max-memory-gb", "0.01"],
     ["--resample-hz", "memory"]),
    (["simulate", "--profile", "hold", "--out", "{tmp}/a_file/run.csv"], ["--out", "a_file"]),
    (["evaluate", "--out", "{tmp}/a_file"], ["--out", "expected a folder"]),
    (["identify", "force", SAMPLE_FORCE, "--save", "{tmp}/a_file/f.json"], ["--save"]),
    (["identify", "force", SAMPLE_FORCE, "--plot", "{tmp}/a_file/f.png"], ["--plot"]),
    (["evaluate", "--force-model", "{tmp}/force_str.json"], ["--force-model", "force_str.json"]),
    (["evaluate", "--force-model", "{tmp}/force_type.json"], ["--force-model", "force_type.json"]),
    (["evaluate", "--force-model", "{tmp}/force_bound_str.json"],
     ["--force-model", "force_bound_str.json", "bound_fraction"]),
    (["evaluate", "--force-model", "{tmp}/not_json.json"], ["--force-model", "not_json.json", "JSON"]),
    (["evaluate", "--force-model", "{tmp}/list.json"], ["--force-model", "list.json"]),
    (["evaluate", "--force-model", "{tmp}/missing.json"], ["--force-model", "missing.json"]),
    (["evaluate", "--flow-in", "{tmp}/flow_str.json"], ["--flow-in", "flow_str.json", "'a'"]),
    (["evaluate", "--flow-in", "{tmp}/flow_type.json"], ["--flow-in", "flow_type.json", "valve"]),
    (["evaluate", "--flow-in", "{tmp}/flow_wrong_valve.json"], ["--flow-in", "flow_wrong_valve.json"]),
    (["evaluate", "--volume-model", "{tmp}/volume_str.json"], ["--volume-model", "volume_str.json"]),
    (["workspace", "--model", "{tmp}/force_bound.json"], ["--model", "force_bound.json",
                                                         "bound_fraction"]),
    (["identify", "volume", SAMPLE_FORCE, "--force-model", "{tmp}/force_bound.json"],
     ["--force-model", "force_bound.json"]),
    (["evaluate", "--supply-psi", "1000"], ["--supply-psi", "1000"]),
    (["evaluate", "--supply-psi", "0"], ["--supply-psi"]),
    (["simulate", "--initial-psi", "-100"], ["--initial-psi", "-100"]),
    (["simulate", "--initial-psi", "50"], ["--initial-psi", "supply"]),
    (["simulate", "--params", "{tmp}/rate1.toml"], ["rate1.toml", "sample_rate_hz"]),
    (["evaluate", "--params", "{tmp}/rate1.toml"], ["rate1.toml", "sample_rate_hz"]),
    (["simulate", "--profile", "afs", "--hold-s", "-1"], ["--hold-s", "-1"]),
    (["simulate", "--profile", "afs", "--hold-s", "nan"], ["--hold-s", "nan"]),
    (["evaluate", "--hold-s", "-1"], ["--hold-s"]),
    (["evaluate", "--hold-s", "nan"], ["--hold-s", "nan"]),
    (["evaluate", "--rates", "20", "--cycles", "1", "--fault", "leak@100"],
     ["--fault", "leak@100", "after the run ends"]),
    (["reproduce", "--quick", "--out", "{tmp}/r", "--fault", "leak@1000"], ["--fault"]),
    (["workspace", "--points", "100000000"], ["--points", "100000000"]),
    (["simulate", "--pwm-hz", "1e9"], ["--pwm-hz"]),
    (["evaluate", "--jobs", "-1"], ["--jobs"]),
    (["simulate", "--rate-mm-s", "0"], ["--rate-mm-s"]),
    (["simulate", "--duty-in", "150"], ["--duty-in"]),
    (["bench", "sweep", "--out", "{tmp}/s.csv", "--offset-psi", "0.5"], ["--offset-psi"]),
    (["bench", "force"], ["--out"]),
    (["identify", "flow", SAMPLE_FORCE, "--valve", "out", "--temperature-f", "-500"],
     ["--temperature-f"]),
    (["evaluate", "--curves", "C1,{tmp}/nope.csv"], ["--curves", "nope.csv"]),
    (["workspace", "--curve", "C9"], ["--curve", "C9"]),
    (["evaluate", "--params", "{tmp}/unprotected.toml"], ["unprotected.toml", "30 psig", "12 psig"]),
    (["reproduce", "--out", "{tmp}/r", "--params", "{tmp}/unprotected.toml"],
     ["unprotected.toml", "relief valve"]),
]


@pytest.mark.parametrize("args, names", CASES, ids=[" ".join(map(str, a[0]))[:60] for a in CASES])
def test_bad_input_is_one_line_naming_the_flag_or_file(capsys, files, args, names):
    argv = [str(a).replace("{tmp}", str(files)) for a in args]
    t0 = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - t0
    out, err = capsys.readouterr()
    assert code == 2, (argv, err)
    assert err.startswith("error: ") and err.count("\n") == 1, err  # one line
    assert "Traceback" not in err
    for name in names:
        assert name in err, (name, err)
    assert out == ""
    assert elapsed < 5.0  # refused before any work starts
    assert not (files / "r" / "logs").exists()


def test_debug_after_the_command_shows_the_traceback(files):
    with pytest.raises(PneuhapticError, match="--initial-psi"):
        main(["simulate", "--initial-psi", "-100", "--debug"])
    with pytest.raises(PneuhapticError, match="--initial-psi"):
        main(["--debug", "simulate", "--initial-psi", "-100"])


def test_memory_budget_flag_lets_a_larger_run_through(capsys):
    # the budget is a stated number: the same run passes the check with a larger budget
    assert main(["simulate", "--profile", "hold", "--duration-s", "10", "--max-memory-gb",
                 "0.001"]) == 2
    assert "0.001 GB budget" in capsys.readouterr().err
    assert main(["simulate", "--profile", "hold", "--duration-s", "10", "--max-memory-gb", "1",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["duration_s"] == pytest.approx(10.0)
