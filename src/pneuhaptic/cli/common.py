"""Helpers shared by the command modules: parameter files, argument types, JSON output."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.logs import json_default

if TYPE_CHECKING:
    import pandas as pd

    from ..sim.params import TwinParams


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
    from ..sim.params import TwinParams

    params = TwinParams() if path is None else TwinParams.load(path)
    return params if pwm_hz is None else params.replace(pwm_hz=pwm_hz)


def emit_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON on standard output.

    Parameters
    ----------
    obj : Any
        JSON-serialisable object (numpy values and paths allowed).
    """
    sys.stdout.write(json.dumps(obj, indent=2, default=json_default) + "\n")


def info(msg: str) -> None:
    """Print a line on standard error (standard output stays clean for JSON).

    Parameters
    ----------
    msg : str
        The line.
    """
    sys.stderr.write(msg + "\n")


def positive(name: str) -> Callable[[str], float]:
    """An argparse type accepting a finite number > 0.

    Parameters
    ----------
    name : str
        Flag named in the error message.

    Returns
    -------
    callable
    """
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, found {text!r}") from None
        if not (np.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{name}: expected a number > 0, found {text!r}")
        return v
    return parse


def percent(name: str) -> Callable[[str], float]:
    """An argparse type accepting a duty of 0-100 [%].

    Parameters
    ----------
    name : str
        Flag named in the error message.

    Returns
    -------
    callable
    """
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a duty in %, found {text!r}") from None
        if not 0 <= v <= 100:
            raise argparse.ArgumentTypeError(f"{name}: expected 0-100 %, found {text!r}")
        return v
    return parse


def add_log_args(p: argparse.ArgumentParser, *, many: bool = True) -> None:
    """Add the log-reading arguments (LOG..., --columns, --resample-hz, --p-atm-psia, --json).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    many : bool
        Accept several logs (pooled) rather than one.
    """
    p.add_argument("logs", nargs="+" if many else 1, metavar="LOG",
                   help="CSV, Parquet or MAT log(s); columns with unit suffixes (time_s, z_mm, "
                        "pressure_psi gauge, force_N, flow_lpm, duty_in_pct, ...)")
    p.add_argument("--columns", metavar="OLD=NEW,...", help="rename columns before reading units")
    p.add_argument("--resample-hz", type=positive("--resample-hz"), metavar="HZ",
                   help="align channels recorded at different rates onto one clock [Hz]")
    p.add_argument("--p-atm-psia", type=positive("--p-atm-psia"), default=14.696,
                   metavar="PSIA", help="local atmospheric pressure [psia] (default 14.696)")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def read_logs(args: argparse.Namespace, required: list[str]) -> pd.DataFrame:
    """Read the command's logs with its column map, resampling and atmosphere.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_log_args`.
    required : list of str
        Columns that must be present (log convention, e.g. ``"z_mm"``).

    Returns
    -------
    pandas.DataFrame
    """
    from ..io.logs import parse_column_map, read_log

    return read_log(args.logs, required=required, columns=parse_column_map(args.columns),
                    resample_hz=args.resample_hz, atmosphere_psia=args.p_atm_psia)


def source(args: argparse.Namespace) -> str:
    """The logs' names, recorded as a fitted model's source.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_log_args`.

    Returns
    -------
    str
    """
    return ", ".join(map(str, args.logs))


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
