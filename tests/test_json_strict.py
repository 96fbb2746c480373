"""JSON on stdout (``--json``) and in files is strict: never ``NaN`` or ``Infinity``; a value
that is not finite is ``null`` with a sibling ``"<key>_note"`` saying why.

The CLI tests' ``run_json`` (``tests/test_cli.py``) parses every command's ``--json`` with
the same strict parser; these tests cover the encoder and a few commands end to end.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pneuhaptic.cli import main
from pneuhaptic.io.atomic import write_json_atomic
from pneuhaptic.io.strict_json import to_json

SRC = Path(__file__).resolve().parents[1] / "src/pneuhaptic"


def _refuse(name: str):
    raise ValueError(f"non-strict JSON constant {name}")


def strict_loads(text: str):
    """``json.loads`` that raises on ``NaN``, ``Infinity`` and ``-Infinity``."""
    return json.loads(text, parse_constant=_refuse)


def test_strict_parser_refuses_what_python_would_write():
    with pytest.raises(ValueError, match="NaN"):
        strict_loads(json.dumps({"x": math.nan}))


def test_non_finite_values_become_null_with_a_note():
    obj = {"bw_hz": math.nan, "gain": np.float64(np.inf), "neg": -math.inf, "ok": 1.5,
           "trace": np.array([1.0, np.nan, 3.0]), "rows": [{"r2": np.nan}], "n": np.int64(4)}
    d = strict_loads(to_json(obj))
    assert d["bw_hz"] is None and d["bw_hz_note"] == "NaN"
    assert d["gain"] is None and d["gain_note"] == "Infinity"
    assert d["neg"] is None and d["neg_note"] == "-Infinity"
    assert d["ok"] == 1.5 and "ok_note" not in d and d["n"] == 4
    assert d["trace"] == [1.0, None, 3.0] and "[1]" in d["trace_note"]
    assert d["rows"] == [{"r2": None, "r2_note": "NaN"}]


def test_an_existing_note_is_kept():
    d = strict_loads(to_json({"x": math.nan, "x_note": "no coherent points"}))
    assert d == {"x": None, "x_note": "no coherent points"}


def test_json_files_are_strict(tmp_path):
    p = write_json_atomic(tmp_path / "m.json", {"rmse": float("nan"), "v": [np.inf]})
    d = strict_loads(p.read_text())
    assert d["rmse"] is None and d["v"] == [None]


def test_no_command_prints_json_itself():
    # every --json goes through cli.common.emit_json (io.strict_json.to_json)
    for f in (SRC / "cli").glob("*.py"):
        text = f.read_text()
        assert "json.dumps" not in text and "json.dump(" not in text, f.name


@pytest.mark.parametrize("args", [
    ["simulate", "--profile", "hold", "--duration-s", "0.2", "--json"],
    ["simulate", "--profile", "afs", "--rate-mm-s", "20", "--cycles", "1", "--duty-in", "0",
     "--json"],
    ["workspace", "--curve", "C3", "--json"],
])
def test_commands_print_strict_json(capsys, args):
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 0, err
    strict_loads(out)
