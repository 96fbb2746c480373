"""Writes are atomic: a full disk (a mocked ENOSPC) ends a command with one line naming the
path and the OS error, exit 2, and leaves neither a 0-byte nor a partial file; an empty
parameter file is refused, never read as the default twin."""

import errno
import os
from pathlib import Path

import pytest

from pneuhaptic.cli import main
from pneuhaptic.errors import ParameterError, PneuhapticError
from pneuhaptic.io.atomic import atomic_write, write_text_atomic
from pneuhaptic.sim.params import TwinParams

SAMPLE_FORCE = Path(__file__).resolve().parents[1] / "src/pneuhaptic/data/sample_rig/force.csv"


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _left(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if p.is_file())


def _one_line_enospc(capsys, code: int, path: Path) -> str:
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.count("\n") == 0 and "No space left on device" in err and str(path) in err, err
    return err


def test_helper_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "a.txt"
    write_text_atomic(target, "old\n")
    monkeypatch.setattr(os, "write", _enospc)
    with pytest.raises(PneuhapticError, match=r"a\.txt: cannot write \(No space left on device\)"):
        write_text_atomic(target, "new\n")
    monkeypatch.undo()
    assert target.read_text() == "old\n" and _left(tmp_path) == ["a.txt"]


def test_helper_refuses_an_empty_result(tmp_path):
    with pytest.raises(PneuhapticError, match="0 bytes"):
        atomic_write(tmp_path / "e.txt", lambda tmp: tmp.write_bytes(b""))
    assert _left(tmp_path) == []


def test_params_write_on_a_full_disk(tmp_path, monkeypatch, capsys):
    target = tmp_path / "twin.toml"
    monkeypatch.setattr(os, "write", _enospc)
    code = main(["params", "write", str(target)])
    monkeypatch.undo()
    _one_line_enospc(capsys, code, target)
    assert _left(tmp_path) == []


def test_identify_save_on_a_full_disk(tmp_path, monkeypatch, capsys):
    target = tmp_path / "f.json"
    monkeypatch.setattr(os, "write", _enospc)
    code = main(["identify", "force", str(SAMPLE_FORCE), "--save", str(target)])
    monkeypatch.undo()
    _one_line_enospc(capsys, code, target)
    assert _left(tmp_path) == []


def test_identify_plot_on_a_full_disk(tmp_path, monkeypatch, capsys):
    # matplotlib writes the figure itself; the disk fills when it is flushed
    target = tmp_path / "f.png"
    monkeypatch.setattr(os, "fsync", _enospc)
    code = main(["identify", "force", str(SAMPLE_FORCE), "--plot", str(target)])
    monkeypatch.undo()
    _one_line_enospc(capsys, code, target)
    assert _left(tmp_path) == []


def test_export_c_on_a_full_disk(tmp_path, monkeypatch, capsys):
    out = tmp_path / "lib"
    monkeypatch.setattr(os, "write", _enospc)
    code = main(["export", "c", "--curve", "C3", "--paper-gains-rate", "8", "--out", str(out)])
    monkeypatch.undo()
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and "No space left on device" in err, err
    assert str(out) in err
    assert not any(p.stat().st_size == 0 for p in tmp_path.rglob("*") if p.is_file())
    assert not [p for p in tmp_path.rglob(".*tmp*")]


@pytest.mark.parametrize("text", ["", "\n# only a comment\n"])
def test_an_empty_parameter_file_is_refused(tmp_path, capsys, text):
    f = tmp_path / "empty.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=r"empty\.toml: the parameter file is empty"):
        TwinParams.load(f)
    code = main(["simulate", "--profile", "hold", "--duration-s", "0.1", "--params", str(f)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and "is empty" in err
