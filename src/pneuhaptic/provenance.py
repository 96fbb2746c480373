"""Where a result came from: package version, git commit (when run from a checkout), date,
command line and Python/NumPy versions, for reports and ``results.json``."""

from __future__ import annotations

import datetime as _dt
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from . import __version__


def git_commit(path: str | Path | None = None) -> str | None:
    """The commit of the checkout the package runs from, or None outside a git checkout.

    Parameters
    ----------
    path : str or Path, optional
        A folder inside the checkout (default: this package's folder).

    Returns
    -------
    str or None
        The full commit hash, with ``+dirty`` when tracked files are modified.
    """
    where = Path(__file__).resolve().parent if path is None else Path(path)
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                              text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=where, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = head.stdout.strip()
    return commit + ("+dirty" if dirty.stdout.strip() else "")


def collect(argv: list[str] | None = None) -> dict[str, Any]:
    """Provenance of a run.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default: ``sys.argv``).

    Returns
    -------
    dict
        ``software``, ``version``, ``commit`` (or None), ``date_utc`` (ISO 8601),
        ``command``, ``python``, ``numpy``, ``platform``.
    """
    import numpy

    args = sys.argv if argv is None else argv
    return {
        "software": "pneuhaptic",
        "version": __version__,
        "commit": git_commit(),
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": " ".join(Path(args[0]).name if i == 0 else a for i, a in enumerate(args)) if args else "",
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "platform": platform.platform(terse=True),
    }
