# PYTHON_ARGCOMPLETE_OK
"""Command-line interface: ``pneuhaptic <command> ...`` (also ``python -m pneuhaptic``).

Units at this edge are the paper's: mm, mm/s, psi gauge (psia where named), standard L/min,
percent duty, Hz. With ``--json`` standard output carries only the JSON object; progress
and warnings go to standard error. User mistakes, in flags or files, are found before any
work starts and end with a one-line error naming the flag or file and exit code 2
(``--debug``, accepted before or after the command, shows the traceback).

Each command lives in its own module (``cli/<command>.py``: ``add_parser`` and ``run``),
parsing and printing only; the work is done by :mod:`pneuhaptic.workflows` and
:mod:`pneuhaptic.report`. Building the parsers imports no numba, kernel or scientific
library (``--help`` answers at once; ``tests/test_cli_startup.py`` keeps it so): the
library is imported inside ``check`` and ``run``, after the cheap checks, and the values
a parser lists (procedures, gain names, ...) are literals kept equal to the library's by
a test. Every ``--help`` shows the defaults. Shell completion works
when the optional ``argcomplete`` package is installed:
``eval "$(register-python-argcomplete pneuhaptic)"``.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .. import __version__
from ..errors import PneuhapticError, PneuhapticWarning
from . import (
    bench,
    calibrate,
    compare,
    design,
    emulate,
    evaluate,
    export,
    faults,
    identify,
    params,
    reproduce,
    run,
    shoe,
    simulate,
    tune,
    workspace,
    zoo,
)
from .common import GLOBAL_DEFAULTS, Parser, global_options

EPILOG = ("--debug and --max-memory-gb are accepted before or after the command. Shell "
          "completion (with the argcomplete package): eval \"$(register-python-argcomplete "
          "pneuhaptic)\"")


def build_parser() -> argparse.ArgumentParser:
    """The ``pneuhaptic`` argument parser with every command.

    Returns
    -------
    argparse.ArgumentParser
        Every (sub)parser shows defaults in ``--help`` and accepts the global options
        (``--debug``, ``--max-memory-gb``) wherever they appear.
    """
    parser = Parser(
        prog="pneuhaptic", epilog=EPILOG,
        description="Identify, simulate and control soft pneumatic bladder actuators (the "
                    "Smart Shoe bench). Units: mm, psi gauge, standard L/min, % duty.")
    parser.add_argument("--version", action="version", version=f"pneuhaptic {__version__}")
    global_options(parser, top=True)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    params.add_parser(sub)
    simulate.add_parser(sub)
    bench.add_parser(sub)
    models = identify.add_parser(sub)
    reproduce.add_parser(sub)
    faults.add_parser(sub)
    workspace.add_parser(sub)
    evaluate.add_parser(sub)
    tune.add_parser(sub)
    compare.add_parser(sub)
    calibrate.add_parser(sub)
    emulate.add_parser(sub)
    run.add_parser(sub)
    export.add_parser(sub)
    shoe.add_parser(sub)
    design.add_parser(sub)
    zoo.add_parser(sub)
    identify.add_models(models)
    return parser


def _enable_completion(parser: argparse.ArgumentParser) -> None:
    if "_ARGCOMPLETE" not in os.environ:  # not a completion request: argcomplete would return
        return
    try:
        import argcomplete
    except ImportError:  # optional: completion only where it is installed
        return
    argcomplete.autocomplete(parser)


@contextmanager
def _warnings_to_stderr(debug: bool) -> Iterator[None]:
    def show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                     file: Any = None, line: str | None = None) -> None:
        if issubclass(category, PneuhapticWarning):
            sys.stderr.write(f"warning: {message}\n")
        elif debug:
            sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))

    previous = warnings.showwarning
    warnings.showwarning = show_warning
    try:
        yield
    finally:
        warnings.showwarning = previous


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pneuhaptic`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code: 0 on success, 2 on a user mistake (one line on stderr), 130 when
        interrupted.
    """
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    debug = "--debug" in argv
    parser = build_parser()
    _enable_completion(parser)
    try:
        args = parser.parse_args(argv)
        for key, value in GLOBAL_DEFAULTS.items():
            if not hasattr(args, key):
                setattr(args, key, value)
        debug = bool(args.debug)
        with _warnings_to_stderr(debug):
            check = getattr(args, "check", None)
            if check is not None:
                check(args)  # every flag and file checked before work starts
            return int(args.func(args) or 0)
    except PneuhapticError as exc:
        if debug:
            raise
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
