"""``pneuhaptic compare MODEL LOG``: predict a held-out log with an identified model.

Prints MATLAB ``compare``'s fit (``fit_pct``, 100 is perfect) and the RMSE in the
channel's unit; the work is :mod:`pneuhaptic.ident.compare`, the figure
:func:`pneuhaptic.report.compare.plot_compare`.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import emit_json
from .options import add_log_args, read_logs


def add_parser(sub: Any) -> None:
    """Add the ``compare`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("compare", help="predict a held-out log with an identified model (fit percent, RMSE)")
    p.add_argument("model", metavar="MODEL",
                   help="model JSON from identify force|flow|bandwidth --save")
    add_log_args(p, many=False)
    p.add_argument("--plot", metavar="FILE", help="write the measured and predicted channel (PNG/SVG)")
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Read the model file before the comparison's libraries load (a bad one is refused fast).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..io.models import load_json

    load_json(args.model, ())  # what ident.compare.load_model reads first


def run(args: argparse.Namespace) -> int:
    """Compare a model's prediction with a log.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``model``, ``logs``, ``--columns``, ``--p-atm-psia``, ``--json``,
        ``--plot``).

    Returns
    -------
    int
        Exit code.
    """
    from ..ident.compare import compare, load_model, required_columns

    kind, model, raw = load_model(args.model)
    frame = read_logs(args, required_columns(kind, raw))
    result = compare(kind, model, raw, frame, atmosphere_psia=args.p_atm_psia)
    if args.plot:
        from matplotlib.figure import Figure

        from ..report.compare import plot_compare
        from ..report.figures import save_figure

        fig = Figure(figsize=(8, 4))
        plot_compare(fig.add_subplot(), result)
        save_figure(fig, args.plot)
    if args.json:
        emit_json({**result.to_json_dict(), "model_file": str(args.model), "log": str(args.logs[0])})
    else:
        print(f"{args.model} on {args.logs[0]}: {result.channel} fit = {result.fit_pct:.1f} %, "
              f"RMSE = {result.rmse:.4g} {result.unit} ({result.measured.size} samples)")
    return 0
