"""Atomic writes of every user-visible output.

Every file the package writes for a user (parameters, models, logs, figures, reports, the
exported C code, JSON) goes through :func:`atomic_write` (or its text, bytes and JSON
forms): written to a hidden temporary file in the same folder, flushed to disk (``fsync``),
then renamed over the final name. On any error the temporary file is removed and one
:class:`~pneuhaptic.errors.PneuhapticError` line names the path and the OS error (``No
space left on device``): the final name holds the old file or the complete new one, never
a partial or 0-byte file.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError
from .strict_json import to_json


def fsync_dir(folder: Path) -> None:
    """Flush a folder's entries to disk (after a rename into it), where the OS allows.

    Parameters
    ----------
    folder : Path
        The folder.
    """
    try:
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass  # not every file system syncs a folder


def _temp_name(path: Path) -> Path:
    # hidden, beside the final file, named after this process (remove_stale knows the form)
    return path.with_name(f".{path.name}.tmp{os.getpid()}{path.suffix.lower()}")


def write_error(path: Path, exc: OSError) -> PneuhapticError:
    """The one-line error of a failed write.

    Parameters
    ----------
    path : Path
        The file that could not be written.
    exc : OSError
        What the OS said (``No space left on device``).

    Returns
    -------
    PneuhapticError
        ``"<path>: cannot write (<reason>)"``.
    """
    return PneuhapticError(f"{path}: cannot write ({exc.strerror or exc})")


def _fsync_path(p: Path) -> None:
    fd = os.open(p, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: str | Path, write: Callable[[Path], Any], *,
                 allow_empty: bool = False) -> Path:
    """Write a file atomically: ``write(tmp)`` writes a hidden temporary file beside
    ``path``, which is flushed to disk and renamed to ``path``.

    Parameters
    ----------
    path : str or Path
        Destination (its folder is created).
    write : callable
        ``write(tmp_path)`` writes the whole file to ``tmp_path`` (whose suffix is
        ``path``'s, so writers that pick the format by suffix work).
    allow_empty : bool
        Accept a 0-byte result (else it is refused and nothing is left).

    Returns
    -------
    Path

    Raises
    ------
    PneuhapticError
        One line naming ``path`` and the OS error; the temporary file is removed and
        ``path`` is left as it was.
    """
    path = Path(path)
    tmp = _temp_name(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        if not allow_empty and tmp.stat().st_size == 0:
            raise PneuhapticError(f"{path}: nothing to write (0 bytes); the file was not written")
        _fsync_path(tmp)
        os.replace(tmp, path)
        fsync_dir(path.parent)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise write_error(path, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _write_all(tmp: Path, data: bytes) -> None:
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes_atomic(path: str | Path, data: bytes, *, allow_empty: bool = False) -> Path:
    """Write bytes atomically (:func:`atomic_write`).

    Parameters
    ----------
    path : str or Path
    data : bytes
    allow_empty : bool
        Accept empty ``data``.

    Returns
    -------
    Path
    """
    return atomic_write(path, lambda tmp: _write_all(tmp, data), allow_empty=allow_empty)


def write_text_atomic(path: str | Path, text: str, *, allow_empty: bool = False) -> Path:
    """Write UTF-8 text atomically (:func:`atomic_write`).

    Parameters
    ----------
    path : str or Path
    text : str
    allow_empty : bool
        Accept empty ``text``.

    Returns
    -------
    Path
    """
    return write_bytes_atomic(path, text.encode("utf-8"), allow_empty=allow_empty)


def save_figure(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig`` atomically (:func:`atomic_write`; the format from ``path``'s suffix).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
    **kwargs
        Passed to ``savefig`` (``dpi``).

    Returns
    -------
    Path
    """
    fmt = Path(path).suffix.lstrip(".").lower() or None
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, **kwargs))


def write_json_atomic(path: str | Path, data: dict[str, Any]) -> Path:
    """Write strict JSON (:func:`to_json`) atomically (:func:`atomic_write`).

    Parameters
    ----------
    path : str or Path
        Destination.
    data : dict
        JSON-serialisable (NumPy values and non-finite floats allowed: see :func:`to_json`).

    Returns
    -------
    Path
    """
    return write_text_atomic(path, to_json(data))
