"""``--controller-config`` and ``--gain NAME=VALUE``, shared by ``evaluate`` and ``reproduce``."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..errors import PneuhapticError

#: Gain names ``--gain NAME=VALUE`` accepts, with unit and meaning
#: (``control.design.GAIN_NAMES``, spelled out here so that parsing the command line does
#: not import the controllers; a test keeps the two equal).
GAIN_NAMES: dict[str, str] = {
    "beta0_m3_s": "sliding-mode gain beta0 [m^3/s]",
    "mu_n": "smallest sliding-mode boundary layer [N]",
    "boundary_bandwidth_rad_s": "balance-condition loop gain lambda [rad/s] (0: mu fixed)",
    "alloc_error_frac": "relative flow error bound of the allocation [-]",
    "dfdz_bound_frac": "relative bound of dF/dz [-]",
    "dfdp_bound_frac": "relative bound of dF/dP and the contact area [-]",
    "volume_bound_frac": "relative bound of V(z) about the force model's [-]",
    "kp_m3_s_per_n": "PD proportional gain [m^3/s per N]",
    "kd_m3_per_n": "PD derivative gain [m^3 per N]",
    "deadzone_n": "force dead zone half-width [N]",
    "pressure_gain_rad_s": "cascade pressure-loop gain [rad/s]",
    "force_integral_rad_s": "cascade force-integral gain [rad/s]",
    "force_integral_max_n": "cascade force-integral clamp [N]",
    "lead_s": "cascade curve look-ahead [s]",
    "pressure_deadzone_n": "cascade pressure dead zone, as force [N]",
    "flow_deadband_m3_s": "cascade: smallest flow command sent [m^3/s]",
}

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
    path = args.controller_config
    doc = read_config(path)
    for cname, c in doc["curves"].items():  # the gains' values, before any run uses them
        gains = c.get("gains") if isinstance(c, dict) else None
        if not isinstance(gains, dict) or not gains:
            raise PneuhapticError(f"--controller-config {path}: curves.{cname}: expected a "
                                  "[curves.<name>.gains.<law>] table (written by pneuhaptic tune "
                                  "--out)")
        for law, table in gains.items():
            for name, v in (table.items() if isinstance(table, dict) else [("", table)]):
                if isinstance(v, bool) or not isinstance(v, (int, float, str)) or (
                        not isinstance(v, str) and not math.isfinite(v)):
                    raise PneuhapticError(f"--controller-config {path}: curves.{cname}.gains."
                                          f"{law}{'.' + name if name else ''} = {v!r}: expected a "
                                          "finite number")
    return doc
