"""Command-line interface: ``pneuhaptic <command> ...`` (also ``python -m pneuhaptic``).

Units at this edge are the paper's: mm, mm/s, psi gauge (psia where named), standard L/min,
percent duty, Hz. With ``--json`` standard output carries only the JSON object; progress
and warnings go to standard error. User mistakes end with a one-line error and exit code 2
(``--debug`` shows the traceback).

Each command lives in its own module (``cli/<command>.py``: ``add_parser`` and ``run``),
parsing and printing only; the work is done by :mod:`pneuhaptic.experiments` and
:mod:`pneuhaptic.report`.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

from .. import __version__
from ..errors import PneuhapticError, PneuhapticWarning
from . import bench, evaluate, faults, identify, params, reproduce, simulate, workspace


def build_parser() -> argparse.ArgumentParser:
    """The ``pneuhaptic`` argument parser with every command.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="pneuhaptic",
        description="Identify, simulate and control soft pneumatic bladder actuators (the "
                    "Smart Shoe bench). Units: mm, psi gauge, standard L/min, %% duty.")
    parser.add_argument("--version", action="version", version=f"pneuhaptic {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    params.add_parser(sub)
    simulate.add_parser(sub)
    bench.add_parser(sub)
    models = identify.add_parser(sub)
    reproduce.add_parser(sub)
    faults.add_parser(sub)
    workspace.add_parser(sub)
    evaluate.add_parser(sub)
    identify.add_models(models)
    return parser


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
    parser = build_parser()
    args = parser.parse_args(None if argv is None else [str(a) for a in argv])
    if isinstance(getattr(args, "logs", None), list) and args.command == "identify":
        args.logs = [str(x) for x in args.logs]

    def show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                     file: Any = None, line: str | None = None) -> None:
        if issubclass(category, PneuhapticWarning):
            sys.stderr.write(f"warning: {message}\n")
        elif args.debug:
            sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))

    previous = warnings.showwarning
    warnings.showwarning = show_warning
    try:
        return int(args.func(args) or 0)
    except PneuhapticError as exc:
        if args.debug:
            raise
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    finally:
        warnings.showwarning = previous
