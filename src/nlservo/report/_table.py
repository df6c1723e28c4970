"""One table renderer for the book: a list of dicts as a styled, captioned HTML table."""

from __future__ import annotations

import html
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import NamedTuple

__all__ = ["Code", "Link", "html_table"]


class Code(NamedTuple):
    """A table cell shown as code (monospace, not typeset): an OCR formula, an identifier."""

    text: str


class Link(NamedTuple):
    """A table cell that links to a page of the book: ``Link("III.C", "hopkins3#claim-4")``.

    ``target`` is a document name with an optional ``#anchor``; it is rendered as a relative
    link to ``<docname>.html#anchor``.
    """

    text: str
    target: str

    def html(self) -> str:
        doc, _, anchor = self.target.partition("#")
        href = f"{doc}.html" + (f"#{anchor}" if anchor else "")
        return f'<a href="{html.escape(href)}">{html.escape(self.text)}</a>'


def _is_numeric(value: object) -> bool:
    """Whether a cell holds a number (shown right-aligned), including numeric strings."""
    if isinstance(value, bool):
        return False
    if isinstance(value, numbers.Number):
        return True
    if isinstance(value, str):
        s = value.strip().replace("\u2212", "-").rstrip("%")
        if not s:
            return False
        try:
            float(s)
        except ValueError:
            return False
        return True
    return False


def _cell(value: object) -> str:
    """The escaped HTML of one cell."""
    if isinstance(value, Link):
        return value.html()
    if isinstance(value, Code):
        return f"<code>{html.escape(value.text)}</code>"
    if isinstance(value, float) and math.isnan(value):
        return ""
    return html.escape(str(value))


def html_table(
    rows: Sequence[Mapping[str, object]],
    columns: Sequence[str] | None = None,
    caption: str = "",
    *,
    headers: Mapping[str, str] | None = None,
    wrap: Sequence[str] = (),
) -> str:
    """An HTML table of ``rows`` (one dict per row), every cell escaped.

    The markup carries the classes of the book's stylesheet (``book/_static/nlservo.css``):
    ``nls-table`` on the table, ``num`` on numeric cells and on a header whose column is all
    numeric (right-aligned), ``wrap`` on the columns named in ``wrap`` (long text that wraps in a
    narrow column). The table sits in a ``div.nls-table-wrap`` that scrolls sideways on its own,
    so a wide table never makes the page scroll.

    Parameters
    ----------
    rows : sequence of mapping
        The table rows; each maps a column name to its value (shown with ``str``; a float NaN is
        shown as an empty cell; a :class:`Link` as a link, a :class:`Code` as code).
    columns : sequence of str, optional
        The columns to show, in order (default: the keys of the first row).
    caption : str
        Table caption (say what the table shows and how to read it).
    headers : mapping of str to str, optional
        Readable header text per column name (default: the column name itself).
    wrap : sequence of str
        Columns of long text that should wrap.

    Returns
    -------
    str
        HTML markup; in a notebook, ``IPython.display.HTML(html_table(...))``.

    Raises
    ------
    ValueError
        If a row lacks one of the columns, or ``headers``/``wrap`` name an unknown column.

    Examples
    --------
    >>> html_table([{"x": 1, "x < 2": True}], caption="a & b")  # doctest: +NORMALIZE_WHITESPACE
    '<div class="nls-table-wrap"><table class="nls-table"><caption>a &amp; b</caption><thead><tr><th class="num">x</th><th>x &lt; 2</th></tr></thead><tbody><tr><td class="num">1</td><td>True</td></tr></tbody></table></div>'
    """
    cols = list(columns) if columns is not None else list(rows[0]) if rows else []
    for i, r in enumerate(rows):
        missing = [c for c in cols if c not in r]
        if missing:
            raise ValueError(f"rows[{i}] lacks the columns {missing}")
    headers = dict(headers or {})
    for name, given in (("headers", list(headers)), ("wrap", list(wrap))):
        unknown = [c for c in given if c not in cols]
        if unknown:
            raise ValueError(
                f"{name} names columns not in the table: {unknown}; columns are {cols}"
            )
    esc = html.escape
    numeric_col = {
        c: bool(rows) and all(_is_numeric(r[c]) or _cell(r[c]) == "" for r in rows) for c in cols
    }

    def cls(c: str, v: object | None) -> str:
        names = []
        if (v is None and numeric_col[c]) or (v is not None and _is_numeric(v)):
            names.append("num")
        if c in wrap:
            names.append("wrap")
        return f' class="{" ".join(names)}"' if names else ""

    head = "".join(f"<th{cls(c, None)}>{esc(headers.get(c, str(c)))}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td{cls(c, r[c])}>{_cell(r[c])}</td>" for c in cols) + "</tr>"
        for r in rows
    )
    cap = f"<caption>{esc(caption)}</caption>" if caption else ""
    return (
        f'<div class="nls-table-wrap"><table class="nls-table">{cap}'
        f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"
    )
