"""Checks of flag and file values that need more than one flag: memory and disk estimates,
writable outputs (logs: .csv or .parquet), model files, faults within the run, pressures
against the sensors and the supply. Each raises :class:`~pneuhaptic.errors.PneuhapticError`
with one line naming the flag or file, what was expected and what was found, before any work
starts."""

from __future__ import annotations

import argparse
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from ..errors import ParameterError, PneuhapticError
from .common import GLOBAL_DEFAULTS

T = TypeVar("T")

#: Longest simulated run a command accepts [s] (one day; a one-hour run streams in bounded memory).
MAX_RUN_S = 86400.0
#: Bytes of one in-memory log sample: 16 float64 channels, the log and its DataFrame view,
#: the figures' copies.
BYTES_PER_SAMPLE_IN_MEMORY = 16 * 8 * 3
#: Bytes of one CSV log row on disk (16 channels in ``%.9g``).
BYTES_PER_CSV_ROW = 16 * 12
#: Readings the controller's plausibility check accepts [psi gauge] (control.safeguards).
PRESSURE_RANGE_PSIG = (-14.0, 60.0)
#: Lowest controller sample rate [Hz]: the stale-reading timeout is 10 ms.
MIN_SAMPLE_RATE_HZ = 100.0
#: Largest bladder volume a parameter file may give [m^3] (10 L, 140x the paper's 70 mL).
MAX_VOLUME_M3 = 1e-2
#: Largest supply a parameter file may give [psi gauge] (compressed shop air).
MAX_SUPPLY_PSIG = 150.0
#: Figure formats ``--plot`` writes (matplotlib's, by suffix).
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff",
                  "webp", "gif")


def budget_bytes(args: argparse.Namespace) -> float:
    """The memory budget of ``--max-memory-gb`` [bytes].

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    float
    """
    return float(getattr(args, "max_memory_gb", GLOBAL_DEFAULTS["max_memory_gb"])) * 1e9


def check_memory(args: argparse.Namespace, flag: str, need_bytes: float, what: str,
                 hint: str = "") -> None:
    """Refuse a run whose estimated memory exceeds the budget (``--max-memory-gb``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (the budget).
    flag : str
        The flag that makes the run large.
    need_bytes : float
        Estimated peak memory [bytes].
    what : str
        What makes it large, e.g. ``"--rates 1e-06 makes a run of 4e+07 s"``.
    hint : str
        What else the user can do (appended after ``--max-memory-gb``).
    """
    budget = budget_bytes(args)
    if need_bytes > budget:
        raise PneuhapticError(
            f"{flag}: {what}, an estimated {need_bytes / 1e9:.3g} GB of memory; expected at most "
            f"the {budget / 1e9:g} GB budget (--max-memory-gb{'; ' + hint if hint else ''})")


def check_duration(flag: str, seconds: float, what: str = "the run lasts") -> None:
    """Refuse a simulated run longer than :data:`MAX_RUN_S`.

    Parameters
    ----------
    flag : str
        Flag(s) that set the duration.
    seconds : float
        Simulated time [s].
    what : str
        Start of the message.
    """
    if not seconds <= MAX_RUN_S:
        raise PneuhapticError(f"{flag}: {what} {seconds:.4g} s simulated; expected at most "
                              f"{MAX_RUN_S:g} s (one day)")


def check_disk(flag: str, path: str | Path, need_bytes: float) -> None:
    """Refuse a log larger than the free space where it goes.

    Parameters
    ----------
    flag : str
        The output flag.
    path : str or Path
        The log's path (its folder exists).
    need_bytes : float
        Estimated size [bytes].
    """
    free = shutil.disk_usage(Path(path).parent).free
    if need_bytes > free:
        raise PneuhapticError(f"{flag} {path}: the log needs about {need_bytes / 1e9:.3g} GB; "
                              f"expected at most the {free / 1e9:.3g} GB free there")


def check_out(flag: str, path: str | Path | None, *, folder: bool = False) -> Path | None:
    """Make sure an output can be written: its folder exists (or is created) and is writable.

    Parameters
    ----------
    flag : str
        The output flag (``--out``, ``--save``, ``--plot``).
    path : str or Path, optional
        The file (or, with ``folder``, the folder) to write; None: nothing to check.
    folder : bool
        ``path`` is a folder.

    Returns
    -------
    Path or None
    """
    if path is None:
        return None
    p = Path(path)
    if flag == "--plot" and p.suffix.lower().lstrip(".") not in FIGURE_FORMATS:
        raise PneuhapticError(f"--plot {p}: unknown figure format {p.suffix or '(none)'!r}; "
                              f"expected one of {', '.join('.' + f for f in FIGURE_FORMATS)}")
    where = p if folder else p.parent
    if p.exists() and (p.is_dir() != folder):
        raise PneuhapticError(f"{flag} {p}: expected a {'folder' if folder else 'file'}, found a "
                              f"{'file' if folder else 'folder'}")
    try:
        where.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PneuhapticError(f"{flag} {p}: cannot create the folder {where} "
                              f"({exc.strerror or exc})") from None
    if not os.access(where, os.W_OK | os.X_OK) or (p.exists() and not folder
                                                   and not os.access(p, os.W_OK)):
        raise PneuhapticError(f"{flag} {p}: {where if folder else p} is not writable; expected "
                              "a writable location")
    return p


def check_log_out(flag: str, path: str | Path | None) -> Path | None:
    """Make sure a log output is a ``.csv`` or ``.parquet`` file that can be written.

    Parameters
    ----------
    flag : str
        The output flag (``--out``).
    path : str or Path, optional
        The log to write; None: nothing to check.

    Returns
    -------
    Path or None
    """
    if path is not None and not str(path).endswith((".csv", ".parquet")):
        raise PneuhapticError(f"{flag} {path}: expected a .csv or .parquet file")
    return check_out(flag, path)


def load_model(flag: str, path: str | Path | None, loader: Callable[[str | Path], T]) -> T | None:
    """Load a model file given by ``flag``; every problem names the flag and the file.

    Parameters
    ----------
    flag : str
        The flag (``--force-model``, ``--flow-in``, ...).
    path : str or Path, optional
        The model JSON file; None returns None.
    loader : callable
        The model's ``load``.

    Returns
    -------
    The model, or None.
    """
    if path is None:
        return None
    try:
        return loader(path)
    except PneuhapticError as exc:
        text = str(exc)
        raise ParameterError(f"{flag} {text if text.startswith(str(path)) else f'{path}: {text}'}"
                             ) from None
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError) as exc:
        raise ParameterError(f"{flag} {path}: not a valid model file ({type(exc).__name__}: "
                             f"{exc})") from None


def check_curves(flag: str, names: Sequence[str], columns: dict[str, str] | None = None) -> None:
    """Make sure every curve name or CSV file can be read.

    Parameters
    ----------
    flag : str
        ``--curves`` or ``--curve``.
    names : sequence of str
        Curve names or files.
    columns : dict of str to str, optional
        Column renames for curve files (``--curve-columns``).
    """
    from ..terrain.curves import get_curve

    for name in names:
        try:
            get_curve(name, columns=columns)
        except PneuhapticError as exc:
            raise PneuhapticError(f"{flag} {exc}") from None


def check_pressure(flag: str, value: float, *, lo: float, hi: float, why: str) -> None:
    """Refuse a pressure outside ``lo..hi`` [psi gauge].

    Parameters
    ----------
    flag : str
        The flag.
    value : float
        Its value [psi gauge].
    lo, hi : float
        Accepted range [psi gauge].
    why : str
        What the range is (``"the pressure sensor's range"``).
    """
    if not lo <= value <= hi:
        raise PneuhapticError(f"{flag} {value:g}: expected {lo:g} to {hi:g} psi gauge ({why}), "
                              f"found {value:g}")


def check_faults(flag: str, faults: Sequence[Any], run_s: float) -> None:
    """Refuse faults that start at or after the end of the run (they would never act).

    Parameters
    ----------
    flag : str
        ``--fault``.
    faults : sequence of pneuhaptic.sim.faults.Fault
        Parsed faults.
    run_s : float
        The shortest run's duration [s].
    """
    for f in faults:
        if f.start_s >= run_s:
            raise PneuhapticError(f"{flag} {f.kind}@{f.start_s:g}: starts after the run ends "
                                  f"({run_s:g} s); expected a start time below {run_s:g} s")


def check_relief(source: str, params: Any, *, rate_mm_s: float = 20.0) -> None:
    """Refuse a controller run the twin cannot protect at its fastest compression rate (the
    protection gate, :func:`pneuhaptic.sim.protection.check_protection`, at 12 psig).

    Parameters
    ----------
    source : str
        Where the parameters come from (``--params FILE``).
    params : pneuhaptic.sim.params.TwinParams
        The twin.
    rate_mm_s : float
        The run's fastest compression rate [mm/s] (the paper's 20 mm/s unless given).
    """
    from ..sim.protection import check_protection

    try:
        check_protection(params, hard_limit_psig=12.0, rate_mm_s=rate_mm_s)
    except PneuhapticError as exc:
        raise PneuhapticError(f"{source}: {exc}") from None


def check_plausible(source: str, params: Any) -> None:
    """Refuse twin parameters outside any bladder a person wears (unit mistakes, e.g. a
    volume in mL written as m^3, or a supply in Pa written as psig).

    Parameters
    ----------
    source : str
        Where the parameters come from (the parameter file).
    params : pneuhaptic.sim.params.TwinParams
        The twin.
    """
    v = params.bladder.volume_uncompressed_m3
    if not MAX_VOLUME_M3 >= v:
        raise PneuhapticError(
            f"{source}: [bladder] volume_uncompressed_m3 = {v:g}: expected at most "
            f"{MAX_VOLUME_M3:g} m^3 (10 L; the paper's bladder holds 70 mL = 7e-05 m^3)")
    sup = params.environment.supply_psig
    if not MAX_SUPPLY_PSIG >= sup:
        raise PneuhapticError(
            f"{source}: [environment] supply_psig = {sup:g}: expected at most "
            f"{MAX_SUPPLY_PSIG:g} psig (a shop-air supply; the paper's is 10 psig)")


def check_sample_rate(source: str, rate_hz: float) -> None:
    """Refuse a controller sample rate below :data:`MIN_SAMPLE_RATE_HZ`.

    Parameters
    ----------
    source : str
        Where the rate comes from (the parameter file).
    rate_hz : float
        ``[sensors] sample_rate_hz`` [Hz].
    """
    if rate_hz < MIN_SAMPLE_RATE_HZ:
        raise PneuhapticError(
            f"{source}: [sensors] sample_rate_hz = {rate_hz:g}: expected at least "
            f"{MIN_SAMPLE_RATE_HZ:g} Hz (the controller's stale-reading timeout is 10 ms)")


def afs_duration_s(rate_mm_s: float, cycles: int, hold_s: float, depth_mm: float = 20.0) -> float:
    """Duration of the AFS protocol [s]: a hold, then per cycle compress, hold, release, hold.

    Parameters
    ----------
    rate_mm_s : float
        Compression rate [mm/s].
    cycles : int
        Cycles.
    hold_s : float
        Holds [s].
    depth_mm : float
        Depth [mm].

    Returns
    -------
    float
    """
    return hold_s + cycles * (2.0 * depth_mm / rate_mm_s + 2.0 * hold_s)
