"""``--curve-columns``: terrain curve files with other column names."""

from __future__ import annotations

import argparse


def add_curve_columns(p: argparse.ArgumentParser) -> None:
    """Add ``--curve-columns OLD=NEW,...`` (renames for terrain curve files).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--curve-columns", metavar="OLD=NEW,...",
                   help="rename the columns of curve files to z_mm and force_N (or another unit "
                        "suffix, e.g. depth=z_m,load=force_kN)")


def curve_columns(args: argparse.Namespace) -> dict[str, str] | None:
    """The parsed ``--curve-columns`` renames, or None.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_curve_columns`.

    Returns
    -------
    dict of str to str or None
    """
    from ..io.logs import parse_column_map

    return parse_column_map(args.curve_columns) if args.curve_columns else None
