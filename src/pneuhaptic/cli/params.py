"""``pneuhaptic params show|write``: the twin's parameters as TOML."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import PneuhapticError
from .checks import check_out
from .common import info, load_params
from .options import add_params_arg


def add_parser(sub: Any) -> None:
    """Add the ``params`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("params", help="print or write the twin's default parameters (TOML)",
                       description="show prints the parameters as TOML; write saves them to FILE "
                                   "to edit and pass as --params anywhere.")
    p.add_argument("action", choices=["show", "write"], help="show (print) or write (to FILE)")
    p.add_argument("file", nargs="?", help="TOML file to write (params write)")
    add_params_arg(p, "start from these parameters")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the parameters as TOML (show) or write them to FILE (write).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    params = load_params(args.params)
    if args.action == "show":
        sys.stdout.write(params.to_toml())
    else:
        if args.file is None:
            raise PneuhapticError("params write: give the FILE to write")
        check_out("FILE", args.file)
        params.save(args.file)
        info(f"wrote {args.file}")
    return 0
