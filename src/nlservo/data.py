"""The theses' tables, quoted numbers and errata, read from ``data/``.

Every thesis number shown in the book comes from here. The CSV files keep each value as the
text printed in the thesis (``"0.40"``, ``".25"``); :meth:`Table.printed` returns those strings
and :meth:`Table.column` the floats. A cell printed empty is a missing value and becomes NaN;
nothing else does: a non-numeric value in a numeric column raises ``ValueError`` naming the
file, the row and the column.

The data directory is ``data/`` next to ``src/`` in the repository (the package is installed
editable), or the directory named by the environment variable ``NLSERVO_DATA``.

Examples
--------
>>> from nlservo import data
>>> t = data.load_table("hopkins1964", 1)
>>> t.meta["parameters"]["dropout"]
0.14
>>> t.where(system="compensated").printed("e_over_e0")[:4]
('1.00', '0.97', '0.90', '0.80')
>>> data.quoted("h64.zeta_least_error")
1.3

References
----------
M. H. Hopkins Jr., *Compensation of a control system with saturation by means of a hysteresis
element*, Ph.D. dissertation, Iowa State University, 1964, Tables 1-21.
A. Ito, *Some aspects on non-linear control systems*, M.Eng. thesis, McMaster University, 1965,
Tables 1-2.
"""

from __future__ import annotations

import csv
import html
import json
import math
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "THESES",
    "Quoted",
    "Table",
    "data_dir",
    "half_unit",
    "list_tables",
    "load_claims",
    "load_equation_errata",
    "load_errata",
    "load_quoted",
    "load_resource",
    "load_table",
    "quoted",
]

#: The two theses, by citation key.
THESES: dict[str, str] = {
    "hopkins1964": (
        "M. H. Hopkins Jr., Compensation of a control system with saturation by means of a "
        "hysteresis element, Ph.D. dissertation, Iowa State University, 1964"
    ),
    "ito1965": (
        "A. Ito, Some aspects on non-linear control systems, M.Eng. thesis, "
        "McMaster University, 1965"
    ),
}

# A number as printed: optional sign, digits with an optional point (or a leading point),
# optional exponent; or an infinity. "nan" is deliberately not a number here.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?inf")
_INTEGER = re.compile(r"[+-]?\d+")
_ENV = "NLSERVO_DATA"


def half_unit(text: str) -> float:
    """Half a unit in the last printed digit of the number ``text``: its rounding bound.

    A value printed as ``0.375`` stands for anything in ``0.375 +- 0.0005``; an integer
    (no decimal point) for ``+- 0.5``.

    Examples
    --------
    >>> half_unit("0.375"), half_unit("-1.5"), half_unit("12")
    (0.0005, 0.05, 0.5)
    """
    t = str(text).strip().lstrip("+-")
    if "." not in t:
        return 0.5
    return 0.5 * 10.0 ** -(len(t.split(".")[1]))


def data_dir() -> Path:
    """Return the directory holding ``datapackage.json`` and the CSV files.

    The environment variable ``NLSERVO_DATA`` overrides the default, which is the ``data/``
    directory of the repository (``src/nlservo/../../data``).

    Returns
    -------
    pathlib.Path
        The resolved data directory.

    Raises
    ------
    FileNotFoundError
        If the directory has no ``datapackage.json``.

    Examples
    --------
    >>> (data_dir() / "datapackage.json").is_file()
    True
    """
    env = os.environ.get(_ENV)
    path = Path(env) if env else Path(__file__).resolve().parents[2] / "data"
    path = path.resolve()
    if not (path / "datapackage.json").is_file():
        raise FileNotFoundError(
            f"no datapackage.json in {path}; set {_ENV} to the nlservo data directory"
        )
    return path


def _package() -> dict[str, Any]:
    with open(data_dir() / "datapackage.json", encoding="utf-8") as fh:
        return json.load(fh)


def _resources() -> dict[str, dict[str, Any]]:
    return {r["name"]: r for r in _package()["resources"]}


def _parse_number(text: str) -> float:
    return float(text)


@dataclass(frozen=True, eq=False)
class Table:
    """One table of a thesis (or ``errata.csv``), cells kept as printed.

    Attributes
    ----------
    name : str
        Resource name in ``datapackage.json``, e.g. ``"hopkins1964-table06"``.
    columns : tuple of str
        Column names, in file order.
    meta : dict
        The resource's metadata: ``caption``, ``parameters``, ``ocr_decisions``, ``schema``,
        ``thesis``, ``table_number``, ``source``, ``path`` (relative to :func:`data_dir`) ...
        (everything ``datapackage.json`` gives for the resource but its name).
    row_numbers : tuple of int
        1-based numbers of the rows in the CSV file (header not counted); a table returned by
        :meth:`where` keeps the numbers of the rows it selected.

    Notes
    -----
    Numeric columns are returned as floats by :meth:`column`; a cell printed empty becomes NaN
    and is the only source of NaN.

    Examples
    --------
    >>> t = load_table("hopkins1964", 20)
    >>> t.columns
    ('sigma', 'keq_uncompensated', 'keq_compensated')
    >>> len(t), float(t.column("keq_compensated")[1])
    (7, 0.987)
    >>> t.where(sigma=0.75).rows()
    [{'sigma': 0.75, 'keq_uncompensated': 0.523, 'keq_compensated': 0.568}]
    """

    name: str
    columns: tuple[str, ...]
    meta: dict[str, Any]
    _cells: tuple[tuple[str, ...], ...] = field(repr=False)
    row_numbers: tuple[int, ...] = field(repr=False)

    # ----------------------------------------------------------------- access
    def _types(self) -> dict[str, str]:
        return {f["name"]: f.get("type", "string") for f in self.meta["schema"]["fields"]}

    def _col_index(self, col: str) -> int:
        try:
            return self.columns.index(col)
        except ValueError:
            raise ValueError(
                f"column must be one of {list(self.columns)} for {self.name}, got {col!r}"
            ) from None

    def __len__(self) -> int:
        return len(self._cells)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.rows())

    def printed(self, col: str) -> tuple[str, ...]:
        """Return the cells of column `col` as printed (strings, ``""`` for empty cells).

        Parameters
        ----------
        col : str
            Column name.

        Returns
        -------
        tuple of str

        Examples
        --------
        >>> load_table("hopkins1964", 13).printed("sigma")
        ('0', '.25', '.50', '.75', '1.00', '1.25', '1.50')
        """
        i = self._col_index(col)
        return tuple(r[i] for r in self._cells)

    def column(self, col: str) -> np.ndarray:
        """Return numeric column `col` as floats; NaN only where the cell is printed empty.

        Parameters
        ----------
        col : str
            Name of a column of type number or integer.

        Returns
        -------
        numpy.ndarray of float

        Raises
        ------
        ValueError
            If `col` is not a column or is a text column.

        Examples
        --------
        >>> load_table("hopkins1964", 17).column("keq")[:3]
        array([1.   , 0.987, 0.76 ])
        >>> load_table("hopkins1964", 17).column("W")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: column must be one of ['sigma', 'T_bracket', ...
        """
        i = self._col_index(col)
        if self._types().get(col) not in ("number", "integer"):
            raise ValueError(f"column {col!r} of {self.name} is text; use printed({col!r}) instead")
        return np.array([_parse_number(r[i]) if r[i] != "" else math.nan for r in self._cells])

    def value(self, text: str, col: str) -> Any:
        """Convert one printed cell of column `col` to its typed value (float, int or str)."""
        typ = self._types().get(col, "string")
        if text == "":
            return math.nan if typ in ("number", "integer") else ""
        if typ == "number":
            return _parse_number(text)
        if typ == "integer":
            return int(text)
        return text

    def rows(self) -> list[dict[str, Any]]:
        """Return the rows as dicts of typed values (float for numbers, NaN if empty, str).

        Examples
        --------
        >>> load_table("hopkins1964", 10).rows()[0]["Ts"]
        3.6
        """
        return [
            {c: self.value(v, c) for c, v in zip(self.columns, r, strict=True)} for r in self._cells
        ]

    def where(self, **equal: Any) -> Table:
        """Return the rows whose columns equal the given values.

        Strings are compared with the printed text; numbers numerically with the parsed value.

        Parameters
        ----------
        **equal
            ``column=value`` pairs, all of which must hold.

        Returns
        -------
        Table
            Same name and metadata, the selected rows (``row_numbers`` keeps their numbers).

        Examples
        --------
        >>> t = load_table("hopkins1964", 6)
        >>> len(t.where(system="linear")), len(t.where(system="linear", T=1.2))
        (12, 1)
        """
        idx = {c: self._col_index(c) for c in equal}
        keep = []
        for k, r in enumerate(self._cells):
            ok = True
            for c, want in equal.items():
                cell = r[idx[c]]
                if isinstance(want, str):
                    ok = cell == want
                else:
                    got = self.value(cell, c)
                    ok = isinstance(got, (int, float)) and not math.isnan(got) and got == want
                if not ok:
                    break
            if ok:
                keep.append(k)
        return Table(
            self.name,
            self.columns,
            self.meta,
            tuple(self._cells[k] for k in keep),
            tuple(self.row_numbers[k] for k in keep),
        )

    def index(self, **equal: Any) -> int:
        """Return the 1-based CSV row number of the single row matching ``column=value`` pairs.

        This is the ``row`` of ``errata.csv``.

        Raises
        ------
        ValueError
            If no row or more than one row matches.

        Examples
        --------
        >>> load_table("hopkins1964", 6).index(system="uncompensated", T=6.15)
        14
        """
        sel = self.where(**equal)
        if len(sel) != 1:
            raise ValueError(f"{equal} matches {len(sel)} rows of {self.name}, need exactly 1")
        return sel.row_numbers[0]

    def key(self, row: int) -> dict[str, str]:
        """Return the printed cells that identify CSV row number `row` (1-based).

        The key is the shortest run of leading columns whose printed values are unique over
        the table, e.g. ``system, T`` for Hopkins Tables 1-9 and ``sigma`` for Tables 13-20.

        Parameters
        ----------
        row : int
            1-based CSV row number, as in ``row_numbers`` and in ``errata.csv``.

        Returns
        -------
        dict of str to str

        Raises
        ------
        ValueError
            If `row` is not one of ``row_numbers``.

        Examples
        --------
        >>> load_table("hopkins1964", 6).key(14)
        {'system': 'uncompensated', 'T': '6.15'}
        >>> load_table("hopkins1964", 19).key(6)
        {'sigma': '1.50'}
        """
        if row not in self.row_numbers:
            raise ValueError(
                f"row must be one of the CSV row numbers {self.row_numbers[0]}.."
                f"{self.row_numbers[-1]} of {self.name}, got {row!r}"
            )
        width = len(self.columns)
        for k in range(1, len(self.columns) + 1):
            if len({r[:k] for r in self._cells}) == len(self._cells):
                width = k
                break
        cells = self._cells[self.row_numbers.index(row)]
        return dict(zip(self.columns[:width], cells[:width], strict=True))

    # ---------------------------------------------------------------- display
    def to_markdown(self) -> str:
        """Return the table as a Markdown pipe table of the printed cells.

        Examples
        --------
        >>> load_table("hopkins1964", 20).to_markdown().splitlines()[2].strip("| ").split(" | ")
        ['0', '1.00', '1.00']
        """
        lines = [
            "| " + " | ".join(self.columns) + " |",
            "|" + "|".join("---" for _ in self.columns) + "|",
        ]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in self._cells]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        cap = html.escape(str(self.meta.get("caption", self.name)))
        head = "".join(f"<th>{html.escape(c)}</th>" for c in self.columns)
        body = "".join(
            "<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in r) + "</tr>" for r in self._cells
        )
        return (
            f"<table><caption>{cap}</caption><thead><tr>{head}</tr></thead>"
            f"<tbody>{body}</tbody></table>"
        )

    def __repr__(self) -> str:
        return f"Table({self.name!r}, {len(self)} rows, columns={self.columns})"


def _read(resource: dict[str, Any], root: Path) -> Table:
    """Read and validate one resource against its schema."""
    path = root / resource["path"]
    fields = resource["schema"]["fields"]
    names = tuple(f["name"] for f in fields)
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = tuple(next(reader))
        except StopIteration:
            raise ValueError(f"{path}: empty file, expected header {list(names)}") from None
        if header != names:
            raise ValueError(f"{path}: header {list(header)} differs from schema {list(names)}")
        cells = []
        for lineno, row in enumerate(reader, start=2):
            if len(row) != len(names):
                raise ValueError(
                    f"{path}, row {lineno - 1} (line {lineno}): {len(row)} cells, "
                    f"expected {len(names)}"
                )
            for f, v in zip(fields, row, strict=True):
                _check_cell(path, lineno, f, v)
            cells.append(tuple(row))
    expected = resource.get("stats", {}).get("rows")
    if expected is not None and expected != len(cells):
        raise ValueError(
            f"{path}: {len(cells)} data rows, datapackage.json stats.rows says {expected}"
        )
    meta = {k: v for k, v in resource.items() if k != "name"}
    return Table(resource["name"], names, meta, tuple(cells), tuple(range(1, len(cells) + 1)))


def _check_cell(path: Path, lineno: int, f: Mapping[str, Any], v: str) -> None:
    where = f"{path}, row {lineno - 1} (line {lineno}), column {f['name']!r}"
    cons = f.get("constraints", {})
    if v == "":
        if cons.get("required"):
            raise ValueError(f"{where}: empty cell in a required column")
        return
    typ = f.get("type", "string")
    if typ == "number" and not _NUMBER.fullmatch(v):
        raise ValueError(f"{where}: {v!r} is not a number")
    if typ == "integer" and not _INTEGER.fullmatch(v):
        raise ValueError(f"{where}: {v!r} is not an integer")
    if "enum" in cons and v not in cons["enum"]:
        raise ValueError(f"{where}: {v!r} is not one of {cons['enum']}")
    if "minimum" in cons and typ in ("number", "integer") and float(v) < cons["minimum"]:
        raise ValueError(f"{where}: {v!r} is below the minimum {cons['minimum']}")


def _table_name(thesis: str, number: int) -> str:
    return f"{thesis}-table{number:02d}" if thesis == "hopkins1964" else f"{thesis}-table{number}"


def list_tables() -> list[tuple[str, int]]:
    """List the tables in the data package as ``(thesis, number)`` pairs, in package order.

    Examples
    --------
    >>> tabs = list_tables()
    >>> tabs[0], tabs[-1], len(tabs)
    (('hopkins1964', 1), ('ito1965', 2), 23)
    """
    return [
        (r["thesis"], int(r["table_number"]))
        for r in _package()["resources"]
        if "table_number" in r
    ]


def load_table(thesis: str, number: int) -> Table:
    """Load table `number` of `thesis`, validated against its schema.

    Parameters
    ----------
    thesis : {"hopkins1964", "ito1965"}
        Citation key of the thesis.
    number : int
        Table number as printed in the thesis (Hopkins 1-21, Ito 1-2).

    Returns
    -------
    Table

    Raises
    ------
    ValueError
        If `thesis` or `number` is not in the package (the message names the allowed values),
        or if a cell does not match the schema (the message names file, row and column).

    Examples
    --------
    >>> t = load_table("hopkins1964", 11)
    >>> t.meta["caption_reconstructed"], t.meta["parameters"]["zeta"]
    (True, 1.0)
    >>> load_table("ito1965", 1).where(amplifier="K2-W", quantity="open_loop_gain_dc").rows()[0][
    ...     "value_min"
    ... ]
    15000.0
    >>> load_table("hopkins1964", 22)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: number must be one of [1, 2, ..., 21] for thesis 'hopkins1964', got 22

    References
    ----------
    Hopkins (1964) Tables 1-21; Ito (1965) Tables 1-2.
    """
    if thesis not in THESES:
        raise ValueError(f"thesis must be one of {sorted(THESES)}, got {thesis!r}")
    numbers = [n for t, n in list_tables() if t == thesis]
    if (
        isinstance(number, bool)
        or not isinstance(number, (int, np.integer))
        or number not in numbers
    ):
        shown = f"[{numbers[0]}, {numbers[1]}, ..., {numbers[-1]}]" if len(numbers) > 3 else numbers
        raise ValueError(f"number must be one of {shown} for thesis {thesis!r}, got {number!r}")
    return load_resource(_table_name(thesis, int(number)))


def load_resource(name: str) -> Table:
    """Load any resource of the package by name (``"hopkins1964-table06"``, ``"errata"`` ...).

    Parameters
    ----------
    name : str
        Resource name in ``datapackage.json`` (the ``table`` column of ``errata.csv``).

    Returns
    -------
    Table

    Raises
    ------
    ValueError
        If there is no such resource (the message lists the names), or on a schema violation.

    Examples
    --------
    >>> load_resource("hopkins1964-table21").where(zeta=float("inf")).printed("sigma_e")[0]
    '0.707'
    """
    res = _resources()
    if name not in res:
        raise ValueError(f"name must be one of {sorted(res)}, got {name!r}")
    return _read(res[name], data_dir())


def load_errata() -> Table:
    """Load ``errata.csv``: suspected misprints, one row per printed cell.

    Columns ``table, row, column, printed, likely, evidence, found_in``; ``table`` is a resource
    name (see :func:`load_resource`) and ``row`` the 1-based data row of that table's CSV.

    Examples
    --------
    >>> e = load_errata()
    >>> r = e.where(table="hopkins1964-table19", column="half_sigma_z_over_sigma_sq").rows()[-1]
    >>> r["printed"], r["likely"]
    ('.6454', '.0454')
    """
    return load_resource("errata")


def load_equation_errata() -> Table:
    """Load ``errata_equations.csv``: suspected errors in the theses' equations and text.

    One row per equation (or sentence) whose printed form, as the OCR reads it, disagrees with
    its re-derivation: columns ``thesis, location, printed, likely, cause, evidence, found_in,
    checked_by``. ``cause`` is ``"OCR"`` for a garble, ``"OCR or thesis"`` where only the scan
    could tell; ``checked_by`` names the test that verifies the corrected form independently.
    Misprinted table cells are in :func:`load_errata` instead.

    Examples
    --------
    >>> r = load_equation_errata().where(thesis="ito1965", location="Eq. 161").rows()[0]
    >>> r["likely"]
    'r/hK = -sinh((pi - 2 beta)/lambda)/sinh(pi/lambda)'
    """
    return load_resource("errata-equations")


def load_claims() -> Table:
    """Load ``claims.csv``: the theses' claims that the book checks, one row each.

    Columns ``key, thesis, location, quote, chapter``. The verdicts are not data: each chapter
    derives its verdict at build time (:func:`nlservo.report.record_claim`).

    Examples
    --------
    >>> r = load_claims().where(key="h64.IIA.dropout").rows()[0]
    >>> r["chapter"]
    'hopkins2a_phase_plane'
    """
    return load_resource("claims")


class Quoted(NamedTuple):
    """A number quoted in the text of a thesis (one row of ``quoted.csv``)."""

    value: float
    unit: str
    thesis: str
    location: str
    quote: str


def load_quoted(key: str | None = None) -> Quoted | dict[str, Quoted]:
    """Load the numbers the theses quote outside their tables.

    Parameters
    ----------
    key : str, optional
        A key such as ``"h64.dropout_zeta08"``. If omitted, all keys are returned.

    Returns
    -------
    Quoted or dict of str to Quoted
        ``Quoted(value, unit, thesis, location, quote)``, or a mapping key -> Quoted.

    Raises
    ------
    ValueError
        If `key` is not in ``quoted.csv`` (the message lists the keys).

    Examples
    --------
    >>> q = load_quoted("h64.scaling_ratio")
    >>> q.value, q.location
    (0.659, 'II.A.1 (Fig. 3, scaling step 1)')
    >>> len(load_quoted()) > 50
    True
    """
    t = load_resource("quoted")
    out = {
        r["key"]: Quoted(float(r["value"]), r["unit"], r["thesis"], r["location"], r["quote"])
        for r in t.rows()
    }
    if key is None:
        return out
    if key not in out:
        raise ValueError(f"key must be one of {sorted(out)}, got {key!r}")
    return out[key]


def quoted(key: str) -> float:
    """Return the value of quoted number `key` (shortcut for ``load_quoted(key).value``).

    Examples
    --------
    >>> quoted("i65.usa3_gain")
    100000000.0
    >>> quoted("h64.nonexistent")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: key must be one of [...], got 'h64.nonexistent'
    """
    q = load_quoted(key)
    assert isinstance(q, Quoted)
    return q.value
