"""Numbers as people read them, for every page, legend and console table pneuhaptic writes.

One place for the rules: a value is shown with a few significant digits (:func:`sig`) or a
fixed number of decimals (:func:`fixed`), never as ``-0`` and never with the 16 digits of
a float's ``repr`` (``5.8500000000000005``); a sum of terms folds its signs (:func:`equation`:
``21.5 z - 2.25 z2``, not ``+ -2.25*z2``); an interval is ``[lo, hi]`` (:func:`interval`).
The computed numbers are untouched: only their text is made here.

>>> sig(5.8500000000000005), sig(-0.00001, 2), fixed(-0.04, 1), equation([(21.52, "z"), (-2.245, "z2")])
('5.85', '-1e-05', '0.0', '21.52 z - 2.245 z2')
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

DIGITS = 4
"""Significant digits shown by default [-]."""
MAX_DIGITS = 6
"""No number on a page or in a console table carries more significant digits than this [-]."""

_NEG_ZERO = re.compile(r"(?<![\w.])-(?=0(?:\.0*)?(?![\d.]|e[+-]?\d*[1-9]))")


def _finite(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _special(x: Any, missing: str) -> str:
    if x is None:
        return missing
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return missing
    return "inf" if v > 0 else "-inf"


def no_negative_zero(text: str) -> str:
    """Drop the sign of a zero written as ``-0``, ``-0.0`` or ``-0.00`` anywhere in ``text``.

    Parameters
    ----------
    text : str
        Formatted text.

    Returns
    -------
    str
        ``text`` with every negative zero written as a zero.

    Examples
    --------
    >>> no_negative_zero("-0 psi, -0.00 N, -0.5 mm, x-0")
    '0 psi, 0.00 N, -0.5 mm, x-0'
    """
    return _NEG_ZERO.sub("", text)


def sig(x: Any, digits: int = DIGITS, *, missing: str = "-") -> str:
    """``x`` with ``digits`` significant digits (``%g``), no ``-0``.

    Parameters
    ----------
    x : float or None
        The value.
    digits : int
        Significant digits, at most :data:`MAX_DIGITS`.
    missing : str
        Text for ``None`` or NaN.

    Returns
    -------
    str
    """
    v = _finite(x)
    if v is None:
        return _special(x, missing)
    return no_negative_zero(f"{v:.{min(max(digits, 1), MAX_DIGITS)}g}")


def fixed(x: Any, decimals: int = 2, *, missing: str = "-", sign: bool = False) -> str:
    """``x`` with ``decimals`` decimals, no ``-0`` (``-0.04`` at one decimal is ``0.0``).

    Parameters
    ----------
    x : float or None
        The value.
    decimals : int
        Decimals after the point.
    missing : str
        Text for ``None`` or NaN.
    sign : bool
        Always write the sign (``+1.5``; a zero has none).

    Returns
    -------
    str
    """
    v = _finite(x)
    if v is None:
        return _special(x, missing)
    text = no_negative_zero(f"{v:.{max(decimals, 0)}f}")
    if sign and not text.startswith("-") and float(text) != 0.0:
        text = "+" + text
    return text


def interval(ci: Any, digits: int = DIGITS, *, words: bool = False) -> str:
    """``[lo, hi]`` (or, for a page, ``lo to hi``) with ``digits`` significant digits, or ``-``.

    Parameters
    ----------
    ci : (float, float) or None
        An interval.
    digits : int
        Significant digits.
    words : bool
        ``lo to hi`` (a page's cell is text, never something that parses as JSON).

    Returns
    -------
    str
    """
    if ci is None:
        return "-"
    lo, hi = ci
    if words:
        return f"{sig(lo, digits)} to {sig(hi, digits)}"
    return f"[{sig(lo, digits)}, {sig(hi, digits)}]"


def equation(terms: Iterable[tuple[float, str]], digits: int = DIGITS, *, times: str = " ") -> str:
    """A sum of coefficient-symbol terms with the signs folded in: ``21.52 z - 2.245 z2``.

    Parameters
    ----------
    terms : iterable of (float, str)
        ``(coefficient, symbol)``; an empty symbol is a constant.
    digits : int
        Significant digits of each coefficient.
    times : str
        Between a coefficient and its symbol (``" "`` or ``"*"``).

    Returns
    -------
    str
        ``"0"`` for no terms.

    Examples
    --------
    >>> equation([(-1.5, "z"), (0.25, "zP"), (-3.0, "")], times="*")
    '-1.5*z + 0.25*zP - 3'
    """
    out = ""
    for coef, symbol in terms:
        text = sig(abs(coef), digits)
        body = f"{text}{times}{symbol}" if symbol else text
        negative = coef < 0 and text != "0"
        out += (("-" if negative else "") + body if not out
                else (" - " if negative else " + ") + body)
    return out or "0"


def plain(value: Any, digits: int = DIGITS) -> str:
    """Any value as short text: numbers through :func:`sig`, booleans as yes/no, lists joined.

    Parameters
    ----------
    value : object
        A number, bool, string, None, or a list/tuple of them.
    digits : int
        Significant digits of numbers.

    Returns
    -------
    str
    """
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)) or value is None:
        return sig(value, digits)
    if isinstance(value, (list, tuple)):
        return ", ".join(plain(v, digits) for v in value)
    return str(value)


_FLOAT = re.compile(r"(?<![\w.])-?\d+\.\d+(?:e[+-]?\d+)?|(?<![\w.])-?\d+e[+-]?\d+")


def too_precise(text: str, max_digits: int = MAX_DIGITS) -> list[str]:
    """Numbers in ``text`` written with more than ``max_digits`` significant digits.

    Parameters
    ----------
    text : str
        A page or console table.
    max_digits : int
        Largest acceptable count of significant digits.

    Returns
    -------
    list of str
        The offending numbers, as written.

    Examples
    --------
    >>> too_precise("to_mm: 5.8500000000000005, 1.25 mm, 12345.6")
    ['5.8500000000000005']
    """
    bad = []
    for m in _FLOAT.finditer(text):
        mant = m.group().lstrip("-").split("e")[0].replace(".", "").lstrip("0")
        if len(mant) > max_digits:
            bad.append(m.group())
    return bad


__all__ = ["DIGITS", "MAX_DIGITS", "equation", "fixed", "interval", "no_negative_zero", "plain",
           "sig", "too_precise"]
