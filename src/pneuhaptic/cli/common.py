"""Helpers shared by the command modules: the parser class (defaults in every ``--help``,
global options anywhere, one-line usage errors), argument types that range-check, ``--jobs``,
parameter files and JSON output. Flag blocks that several commands share (logs, model files,
``--params``, ``--seed``, ``--json``, ...) are in :mod:`.options`."""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NoReturn

from ..errors import PneuhapticError

if TYPE_CHECKING:
    from ..sim.params import TwinParams

#: Values of the global options when they are not given (``--debug``, ``--max-memory-gb``).
GLOBAL_DEFAULTS: dict[str, Any] = {"debug": False, "max_memory_gb": 4.0}


class UsageError(PneuhapticError):
    """A flag is missing, unknown or out of range (argparse's errors, as one line)."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with ``(default: X)`` after every option that has a default.

    Options without a default (None), switches (False) and empty lists show none, nor does
    a help that states its default itself (``(default: ...)`` in the text), so that each
    default is shown once.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (default is None or default is False or default == [] or default is argparse.SUPPRESS
                or "%(default)" in text or "(default" in text
                or not (action.option_strings or action.nargs == "?")):
            return text
        return text + " (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and whose help shows defaults.

    Every parser (the top level and each command) accepts the global options
    ``--debug`` and ``--max-memory-gb``, so they work before or after the command.

    Parameters
    ----------
    *args, **kwargs
        As :class:`argparse.ArgumentParser`; ``formatter_class`` defaults to
        :class:`HelpFormatter`.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        global_options(self)

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` (printed as one line by :func:`~pneuhaptic.cli.main`).

        Parameters
        ----------
        message : str
            argparse's message (names the flag).
        """
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def global_options(p: argparse.ArgumentParser, *, top: bool = False) -> None:
    """Add ``--debug`` and ``--max-memory-gb`` (only where given do they override the default).

    Parameters
    ----------
    p : argparse.ArgumentParser
        A parser (the top level or a command).
    top : bool
        Only record the defaults (the options are added by :class:`Parser` itself).
    """
    if top:
        p.set_defaults(**GLOBAL_DEFAULTS)
        return
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors (anywhere on the command line)")
    p.add_argument("--max-memory-gb", type=number(unit="GB", lo=0.0, lo_open=True), metavar="GB",
                   default=argparse.SUPPRESS,
                   help="memory budget of a run [GB]; larger runs are refused before they "
                        f"start (default: {GLOBAL_DEFAULTS['max_memory_gb']:g})")


def number(*, unit: str = "", lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, integer: bool = False) -> Callable[[str], float]:
    """An argparse type accepting a finite number in a range.

    Parameters
    ----------
    unit : str
        Unit named in the error message (e.g. ``"s"``, ``"psi"``).
    lo, hi : float, optional
        Inclusive bounds (``lo`` exclusive with ``lo_open``).
    lo_open : bool
        Require a value strictly above ``lo``.
    integer : bool
        Accept integers only (the value is returned as ``int``).

    Returns
    -------
    callable
        ``parse(text) -> float`` raising :class:`argparse.ArgumentTypeError` with
        ``expected ..., found ...``.
    """
    u = f" {unit}" if unit else ""
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}{u}")
    if hi is not None:
        parts.append(f"<= {hi:g}{u}")
    kind = "an integer" if integer else "a finite number"
    want = f"{kind} {' and '.join(parts)}".strip()

    def parse(text: str) -> float:
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {want}, found {text!r}") from None
        if not math.isfinite(v) or (lo is not None and (v <= lo if lo_open else v < lo)) or (
                hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"expected {want}, found {text!r}")
        return v
    parse.__name__ = "integer" if integer else "number"
    return parse


def positive(name: str = "", *, unit: str = "", hi: float | None = None) -> Callable[[str], float]:
    """An argparse type accepting a finite number > 0 (at most ``hi``).

    Parameters
    ----------
    name : str
        Flag (kept for compatibility; argparse names it in the message).
    unit : str
        Unit named in the message.
    hi : float, optional
        Upper bound.

    Returns
    -------
    callable
    """
    return number(unit=unit, lo=0.0, lo_open=True, hi=hi)


def percent(name: str = "") -> Callable[[str], float]:
    """An argparse type accepting a duty of 0-100 [%].

    Parameters
    ----------
    name : str
        Flag (kept for compatibility; argparse names it in the message).

    Returns
    -------
    callable
    """
    return number(unit="%", lo=0.0, hi=100.0)


def add_jobs_arg(p: argparse.ArgumentParser) -> None:
    """Add ``--jobs`` with the one default of every command: all cores (0).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--jobs", type=number(lo=0, hi=1024, integer=True), default=0, metavar="N",
                   help="parallel processes; 0: one per core")


def jobs(args: argparse.Namespace) -> int:
    """``--jobs`` resolved: 0 means one process per core.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``jobs``.

    Returns
    -------
    int
        At least 1.
    """
    return int(args.jobs) or (os.cpu_count() or 1)


def load_params(path: str | None, pwm_hz: float | None = None) -> TwinParams:
    """Twin parameters from ``--params`` (default: the calibrated bench), ``--pwm-hz`` applied.

    Parameters
    ----------
    path : str, optional
        TOML file (``pneuhaptic params write``).
    pwm_hz : float, optional
        PWM frequency overriding the file's [Hz].

    Returns
    -------
    pneuhaptic.sim.params.TwinParams
    """
    from ..errors import ParameterError
    from ..sim.params import TwinParams
    from .checks import check_plausible, check_sample_rate

    params = TwinParams() if path is None else TwinParams.load(path)
    check_sample_rate(str(path or "the default parameters"), params.sensors.sample_rate_hz)
    check_plausible(str(path or "the default parameters"), params)
    if pwm_hz is None:
        return params
    try:
        return params.replace(pwm_hz=pwm_hz)
    except ParameterError as exc:
        raise ParameterError(f"--pwm-hz {pwm_hz:g}: {exc}") from None


def emit_json(obj: Any) -> None:
    """Print ``obj`` as indented strict JSON on standard output (never ``NaN``/``Infinity``:
    :func:`pneuhaptic.io.writers.to_json`).

    Parameters
    ----------
    obj : Any
        JSON-serialisable object (numpy values and paths allowed).
    """
    from ..io.strict_json import to_json  # strict: non-finite floats as null with a "<key>_note"

    sys.stdout.write(to_json(obj) + "\n")


def info(msg: str) -> None:
    """Print a line on standard error (standard output stays clean for JSON).

    Parameters
    ----------
    msg : str
        The line.
    """
    sys.stderr.write(msg + "\n")


def outside_text(ranges: list[dict]) -> str:
    """Ranges where a curve leaves the workspace as ``"a-b mm below, ..."``.

    Parameters
    ----------
    ranges : list of dict
        ``{"from_mm", "to_mm", "side"}`` as ``Workspace.outside_ranges`` returns.

    Returns
    -------
    str
    """
    return ", ".join(f"{r['from_mm']:.2f}-{r['to_mm']:.2f} mm {r['side']}" for r in ranges)

