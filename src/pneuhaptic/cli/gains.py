"""``--controller-config`` and ``--gain NAME=VALUE``, shared by ``evaluate`` and ``reproduce``."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..control.design import GAIN_NAMES
from ..errors import PneuhapticError

GAIN_HELP = "; ".join(f"{k}: {v}" for k, v in GAIN_NAMES.items())


def add_gain_args(p: argparse.ArgumentParser) -> None:
    """Add ``--controller-config`` and the repeatable ``--gain``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--controller-config", metavar="CTRL.toml",
                   help="gains from pneuhaptic tune (default: designed from the models given)")
    p.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE",
                   help="override one gain, SI units as the name says (repeatable). Names: "
                        + GAIN_HELP)


def parse_gains(items: list[str]) -> dict[str, float]:
    """``--gain`` values as a dict, names checked.

    Parameters
    ----------
    items : list of str
        ``NAME=VALUE`` strings.

    Returns
    -------
    dict
        Name -> value (SI).

    Raises
    ------
    PneuhapticError
        Malformed item, unknown name (the message lists the valid names) or a value that
        is not a finite number.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise PneuhapticError(f"--gain {item!r}: expected NAME=VALUE, e.g. "
                                  "--gain pressure_gain_rad_s=20")
        if name not in GAIN_NAMES:
            raise PneuhapticError(f"--gain {name}: unknown gain; valid names: "
                                  + ", ".join(GAIN_NAMES))
        try:
            value = float(text)
        except ValueError:
            raise PneuhapticError(f"--gain {name}={text!r}: expected a number "
                                  f"({GAIN_NAMES[name]})") from None
        if not math.isfinite(value):
            raise PneuhapticError(f"--gain {name}={text!r}: expected a finite number")
        out[name] = value
    return out


def load_config(args: argparse.Namespace) -> dict[str, Any] | None:
    """The ``--controller-config`` file, read and checked (None without the flag).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    dict or None
    """
    from ..workflows.controllers import read_config

    if not getattr(args, "controller_config", None):
        return None
    return read_config(args.controller_config)
