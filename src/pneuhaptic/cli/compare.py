"""``pneuhaptic compare MODEL LOG``: predict a log with an identified model.

Prints MATLAB ``compare``'s fit (``fit_pct``, 100 is perfect), the RMSE in the channel's
unit and what the log is to the model: one it was fitted on (a consistency check) or a
held-out one (a validation), from the ``fitted_logs`` the model file records. The log is
read with the options ``identify`` reads it with and compared on the samples it fits
(force: z > 0), so the same file gives a fit consistent with identify's R^2. Samples
beyond the model's fitted ranges are warned about, and refused with ``--strict``. The
work is :mod:`pneuhaptic.ident.compare`, the figure :func:`pneuhaptic.report.compare.compare_figure`.
"""

from __future__ import annotations

import argparse
import warnings
from typing import Any

from ..errors import PneuhapticError, PneuhapticWarning
from .common import emit_json
from .options import add_log_args, read_logs, subtract_tare


def add_parser(sub: Any) -> None:
    """Add the ``compare`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("compare", help="predict a log with an identified model (fit percent, RMSE)")
    p.add_argument("model", metavar="MODEL",
                   help="model JSON from identify force|flow|bandwidth --save")
    add_log_args(p, many=False)
    p.add_argument("--strict", action="store_true",
                   help="refuse (exit 2) a log reaching beyond the model's fitted z and pressure "
                        "ranges instead of warning")
    p.add_argument("--plot", metavar="FILE",
                   help="write the measured and predicted channel with the residual (PNG/SVG)")
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Read the model file before the comparison's libraries load (a bad one is refused fast).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..io.models import load_json
    from .checks import check_out

    load_json(args.model, ())  # what ident.compare.load_model reads first
    check_out("--plot", args.plot)


def run(args: argparse.Namespace) -> int:
    """Compare a model's prediction with a log.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``model``, ``logs``, the reading options, ``--strict``,
        ``--json``, ``--plot``).

    Returns
    -------
    int
        Exit code.
    """
    from ..ident.compare import compare, load_model, required_columns
    from ..ident.compare_checks import ROLE_WORDS, outside_fitted_range, provenance

    kind, model, raw = load_model(args.model)
    log = args.logs[0]
    frame = subtract_tare(args, read_logs(args, required_columns(kind, raw)), str(log))
    outside = outside_fitted_range(raw, frame, kind)
    if outside and args.strict:
        raise PneuhapticError(f"{log}: beyond the fitted ranges of {args.model}: {'; '.join(outside)} "
                              "(--strict); compare within them or refit on data covering them")
    for what in outside:
        warnings.warn(f"{log}: beyond the fitted ranges of {args.model}: {what}; the prediction there "
                      "is an extrapolation (--strict refuses it)",
                      PneuhapticWarning, stacklevel=1)
    result = compare(kind, model, raw, frame, atmosphere_psia=args.p_atm_psia)
    role = provenance(raw, log)
    if args.plot:
        from ..report.compare import compare_figure

        compare_figure(result, args.plot, role=role)
    if args.json:
        emit_json({**result.to_json_dict(), "model_file": str(args.model), "log": str(log),
                   "log_role": role, "outside_fitted_range": outside})
    else:
        print(f"{args.model} on {log}, the {ROLE_WORDS[role]}: {result.channel} fit = "
              f"{result.fit_pct:.1f} %, RMSE = {result.rmse:.4g} {result.unit} "
              f"({result.measured.size} samples)")
    return 0
