"""io/ split into columns, readers, writers, atomic and strict_json; io.logs re-exports them unchanged."""

import json

import numpy as np
import pandas as pd
import pytest

import pneuhaptic.io.logs as facade
from pneuhaptic.errors import LogFormatError, PneuhapticWarning
from pneuhaptic.io import atomic, columns, readers, strict_json, writers
from pneuhaptic.units import STANDARD_ATMOSPHERE_PSIA


def test_logs_facade_reexports_the_modules_names():
    for name in facade.__all__:
        obj = getattr(facade, name)
        modules = (columns, readers, writers, atomic, strict_json)
        owners = [m for m in modules if getattr(m, name, None) is obj]
        assert owners, name
    for name in ("read_log", "write_log", "StreamingLog", "json_default", "read_metadata",
                 "parse_column_map", "canonical_name", "UNIT_HINT"):
        assert name in facade.__all__
    assert facade.DEFAULT_ATMOSPHERE_PSIA == STANDARD_ATMOSPHERE_PSIA


def test_write_then_read_roundtrip_with_sidecar(tmp_path):
    f = pd.DataFrame({"time_s": np.arange(5) * 1e-3, "force_N": np.linspace(0, 4, 5)})
    for suffix in (".csv", ".parquet"):
        path = writers.write_log(f, tmp_path / f"a{suffix}", metadata={"seed": np.int64(3),
                                                                       "x": np.ones(2)})
        meta = readers.read_metadata(path)  # the writer may add its own keys (provenance)
        assert {k: meta[k] for k in ("seed", "x")} == {"seed": 3, "x": [1.0, 1.0]}
        out = readers.read_log(path, required=["force_N"])
        np.testing.assert_allclose(out["force_N"], f["force_N"])
    assert not list(tmp_path.glob(".*tmp*"))
    with pytest.raises(LogFormatError, match=r"a.txt: unknown log format '.txt'"):
        writers.write_log(f, tmp_path / "a.txt")


def test_streaming_log_is_readable_while_recording_and_flags_truncation(tmp_path):
    log = writers.StreamingLog(tmp_path / "run.csv", ["time_s", "force_N"], {"case": "C1"})
    log.append(np.array([[0.0, 1.0], [0.001, 2.0]]))
    with pytest.warns(PneuhapticWarning, match="truncated log"):
        out = readers.read_log(log.path, required=["force_N"])
    assert list(out["force_N"]) == [1.0, 2.0]
    log.close(complete=False)
    assert json.loads(log.path.with_name(log.path.name + ".json").read_text())["status"] == "interrupted"
    log.remove_partial()
    assert not log.path.exists()


def test_json_default_handles_numpy_and_falls_back_to_text():
    assert json.dumps({"a": np.float32(0.5), "b": np.arange(2), "c": {1, }},
                      default=strict_json.json_default) == '{"a": 0.5, "b": [0, 1], "c": "{1}"}'


def test_canonical_name_and_column_map():
    assert columns.canonical_name("force_kN") == ("force_N", 1e3, False)
    assert columns.canonical_name("_s") == ("_s", 1.0, False)
    assert columns.parse_column_map(" Fz = force_N ,t=time_s") == {"Fz": "force_N", "t": "time_s"}
    assert columns.parse_column_map(None) == {}
