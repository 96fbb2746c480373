"""``pneuhaptic workspace``: the force band at 0 psi .. supply (Fig. 11)."""

from __future__ import annotations

import argparse
from typing import Any

from .checks import check_curves, check_out, load_model
from .common import emit_json, number, outside_text
from .curves import add_curve_columns, curve_columns
from .options import add_json_arg, split_names

#: Most grid points ``--points`` accepts (the band's arrays then take a few MB).
MAX_POINTS = 100_000


def add_parser(sub: Any) -> None:
    """Add the ``workspace`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level subparsers.
    """
    p = sub.add_parser("workspace", help="haptic workspace: force band at 0 psi .. supply (Fig. 11)",
                       description="The force band a force model reaches between 0 psi and the "
                                   "supply over 0-20 mm, and where terrain curves leave it.")
    p.add_argument("--model", metavar="FORCE.json", help="force model (default: the paper's eq. 4)")
    p.add_argument("--supply-psi", type=number(unit="psi", lo=0.0, lo_open=True, hi=60.0),
                   default=10.0, metavar="PSI", help="supply gauge pressure [psi]")
    p.add_argument("--points", type=number(lo=41, hi=MAX_POINTS, integer=True), default=41,
                   help="grid points over 0-20 mm")
    p.add_argument("--curve", metavar="C1,C3,...", help="report where these curves leave the band")
    add_curve_columns(p)
    p.add_argument("--plot", metavar="PNG", help="write Fig. 11")
    add_json_arg(p)
    p.set_defaults(func=run, check=check)


def check(args: argparse.Namespace) -> None:
    """Check the model file and the outputs before the band is computed.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    """
    from ..models.force import ForceModel

    load_model("--model", args.model, ForceModel.load)
    if args.curve:
        check_curves("--curve", split_names(args.curve), curve_columns(args))
    check_out("--plot", args.plot)


def run(args: argparse.Namespace) -> int:
    """Print the workspace band and where the curves leave it.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.
    """
    from ..models.force import ForceModel
    from ..models.workspace import Workspace
    from ..terrain.curves import get_curve

    model = load_model("--model", args.model, ForceModel.load)
    ws = Workspace.from_model(model, supply_psi=args.supply_psi, n_points=args.points)
    out = ws.to_json_dict()
    if args.curve:
        out["outside"] = {c: ws.outside_ranges(get_curve(c, columns=curve_columns(args)))
                          for c in args.curve.split(",")}
    if args.plot:
        from ..report.figures import workspace_figure

        names = args.curve.split(",") if args.curve else ["C1", "C2", "C3", "C4"]
        workspace_figure(ws, {n: get_curve(n, columns=curve_columns(args)) for n in names},
                         args.plot)
    if args.json:
        emit_json(out)
    else:
        print(f"workspace of {'the paper eq. 4' if model is None else args.model} at 0-"
              f"{args.supply_psi:g} psi")
        step = max(1, len(ws.z_mm) // 10)
        rows = zip(ws.z_mm[::step], ws.force_min_n[::step], ws.force_max_n[::step], strict=True)
        for z, lo, hi in rows:
            print(f"  z = {z:5.1f} mm: {lo:6.1f} .. {hi:6.1f} N")
        for c, ranges in out.get("outside", {}).items():
            print(f"  {c} outside: {outside_text(ranges) or 'none'}")
    return 0
