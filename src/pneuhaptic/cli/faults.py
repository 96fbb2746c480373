"""``pneuhaptic faults``: the faults the twin can inject."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any) -> None:
    """Add the ``faults`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser(
        "faults", help="list the faults the twin can inject (for evaluate --fault)",
        description="Print every fault kind the twin can inject, its unit and default value, and "
                    "what the controller is expected to do about it. Inject one with "
                    "`pneuhaptic evaluate --fault KIND@START[:DURATION][=VALUE]` (times in s; "
                    "without a duration the fault lasts to the end of the run), e.g. "
                    "--fault force_stuck@2:1 or --fault leak@3=2000; the start must lie within "
                    "the run.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the fault kinds, their syntax and what they promise.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (none used).

    Returns
    -------
    int
        Exit code.
    """
    from ..sim.faults import describe

    print(describe())
    return 0
