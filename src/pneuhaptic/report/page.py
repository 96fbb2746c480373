"""The one page style every report shares (the reproduction report's): the HTML shell,
tables that scroll inside their own box, figures sized to the column, links to data files.

:func:`page` wraps the body of a report in the shared style sheet
(:data:`~pneuhaptic.report.sections.CSS`) and puts every table in a box that scrolls
sideways by itself (never the page); :func:`table` writes a table from header and rows of
text; :func:`figure` shows a figure file beside the page; :func:`json_link` writes a
document as a JSON file and links it (a page shows no JSON itself).
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..io.atomic import write_text_atomic
from ..io.strict_json import to_json
from .sections import CSS


def page(title: str, parts: Iterable[str]) -> str:
    """A whole page: the shared style, ``<h1>`` ``title`` and the parts, tables boxed.

    Parameters
    ----------
    title : str
        Page title and heading (escaped here).
    parts : iterable of str
        HTML fragments of the body (empty ones are skipped).

    Returns
    -------
    str
        The HTML document.
    """
    body = "\n".join(p for p in parts if p)
    body = body.replace("<table", "<div class='wide'><table").replace("</table>", "</table></div>")
    t = html.escape(title)
    return ("<!doctype html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{t}</title><style>{CSS}</style></head><body>\n<h1>{t}</h1>\n{body}\n"
            "</body></html>")


def table(head: Sequence[str], rows: Iterable[Sequence[str]], *, left: int = 1,
          cls: str = "", raw: bool = False) -> str:
    """A table of text cells: the first ``left`` columns left-aligned, the rest right.

    Parameters
    ----------
    head : sequence of str
        Column headings (with their units).
    rows : iterable of sequence of str
        Cells, already formatted (:mod:`pneuhaptic.report.numbers`).
    left : int
        Leading columns aligned left (names, words).
    cls : str
        CSS class of the table.
    raw : bool
        The cells are HTML already (else they are escaped).

    Returns
    -------
    str
    """
    def cell(tag: str, k: int, text: str) -> str:
        align = " class='l'" if k < left else ""
        return f"<{tag}{align}>{text if raw else html.escape(text)}</{tag}>"

    out = [f"<table{f' class={chr(39)}{cls}{chr(39)}' if cls else ''}><tr>"
           + "".join(cell("th", k, h) for k, h in enumerate(head)) + "</tr>"]
    out += ["<tr>" + "".join(cell("td", k, c) for k, c in enumerate(r)) + "</tr>" for r in rows]
    return "".join(out) + "</table>"


def figure(path: Path, base: Path, caption: str, *, alt: str) -> str:
    """A figure file shown at the column's width with its caption (linked to its SVG, if any).

    Parameters
    ----------
    path : pathlib.Path
        The PNG.
    base : pathlib.Path
        The page's folder (the link is relative to it).
    caption : str
        Caption (escaped here).
    alt : str
        Alternative text.

    Returns
    -------
    str
    """
    rel = path.relative_to(base).as_posix()
    img = f"<img src='{html.escape(rel)}' alt='{html.escape(alt)}'>"
    svg = path.with_suffix(".svg")
    links = f"<a href='{html.escape(rel)}'>PNG</a>"
    if svg.exists():
        srel = html.escape(svg.relative_to(base).as_posix())
        img = f"<a href='{srel}' title='open the scalable SVG'>{img}</a>"
        links += f", <a href='{srel}'>SVG</a>"
    return f"<figure>{img}<figcaption>{html.escape(caption)} ({links})</figcaption></figure>"


def json_link(doc: Any, path: Path, base: Path, what: str) -> str:
    """Write ``doc`` as JSON to ``path`` and return a paragraph linking it.

    Parameters
    ----------
    doc : object
        A JSON-able document (NumPy scalars allowed; NaN and infinity become ``null`` with a
        note, :func:`pneuhaptic.io.strict_json.to_json`).
    path : pathlib.Path
        The file to write.
    base : pathlib.Path
        The page's folder (the link is relative to it).
    what : str
        What the file holds, in words (escaped here).

    Returns
    -------
    str
    """
    write_text_atomic(path, to_json(doc, indent=1))
    rel = html.escape(path.relative_to(base).as_posix())
    return (f"<p class='prov'>{html.escape(what)}, every number at full precision: "
            f"<a href='{rel}'><code>{rel}</code></a>.</p>")


__all__ = ["figure", "json_link", "page", "table"]
