"""Cell-by-cell check of Hopkins' Tables 13-21 (the K_eq calculation of Section V).

Every printed cell is compared with

* its **exact** value (the formulas of Eqs. 12-28 and 35 at the exact ``sigma``), and
* the value its own **rule** gives from the printed cells it was computed from (a normal-table
  look-up at the printed argument, a product or sum of printed columns, a copy from an earlier
  table): the thesis' arithmetic redone.

A cell then *agrees* (within half a unit of its last printed digit of the exact value), is a
*rounding* consequence (it follows from its printed inputs within their printed precision), is
*carried* (it follows from its printed inputs, one of which is wrong), or is a *slip* (it does
not follow from its inputs). Repairing a set of cells (recomputing them by their rules and
everything downstream) shows what each slip changes in K_eq.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .._elements import HysteresisLimiter
from .._keq import _Q, KeqTerms, _Phi, _phi  # the normal density and its tails
from ..data import half_unit
from ..report import html_table
from ._eq35 import rms_error

__all__ = ["CellCheck", "KeqTableCheck", "check_keq_tables"]

Ref = tuple[int, str]  # (table, column) on the same sigma row
Key = tuple[int, float, str]  # (table, sigma, column)


@dataclass(frozen=True)
class _Rule:
    inputs: tuple[Ref, ...]
    func: Callable[..., float]
    leaf: bool = False  # a normal-table look-up (or a constant): tolerance one unit


def _rules(S1: float, S2: float) -> dict[Ref, _Rule]:
    copy = lambda v: v  # noqa: E731
    R: dict[Ref, _Rule] = {}
    for t in (13, 14):
        R[(t, "s1_over_sigma")] = _Rule(((t, "sigma"),), lambda s: S1 / s, leaf=True)
    for t in (13, 15, 18):
        R[(t, "s2_over_sigma")] = _Rule(((t, "sigma"),), lambda s: S2 / s, leaf=True)
    R[(13, "W")] = _Rule(((13, "s1_over_sigma"),), lambda x: _Phi(x) - 0.5, leaf=True)
    R[(13, "X")] = _Rule(((13, "s1_over_sigma"),), _Q, leaf=True)
    R[(13, "Y")] = _Rule(((13, "s2_over_sigma"),), lambda x: _Phi(x) - 0.5, leaf=True)
    R[(13, "Z")] = _Rule(((13, "s2_over_sigma"),), _Q, leaf=True)
    # Table 14: m from Eq. 12 with Table 13's Z and W, then the T term of Eq. 24
    R[(14, "m")] = _Rule(((13, "Z"), (13, "W")), lambda z, w: z / (0.5 + w))
    R[(14, "R")] = _Rule(((14, "m"),), lambda m: 1 / (1 + m))
    R[(14, "T")] = _Rule(((14, "m"),), lambda m: m / (1 + m))
    R[(14, "U")] = _Rule(((14, "s1_over_sigma"),), _phi, leaf=True)
    R[(14, "minus_s1_over_sigma_U")] = _Rule(
        ((14, "s1_over_sigma"), (14, "U")), lambda x, u: -x * u
    )
    R[(14, "W")] = _Rule(((14, "s1_over_sigma"),), lambda x: _Phi(x) - 0.5, leaf=True)
    R[(14, "bracket")] = _Rule(((14, "minus_s1_over_sigma_U"), (14, "W")), lambda a, b: a + b)
    R[(14, "T_bracket")] = _Rule(((14, "T"), (14, "bracket")), lambda a, b: a * b)
    # Table 15: the R term
    R[(15, "m")] = _Rule(((14, "m"),), copy)
    R[(15, "R")] = _Rule(((15, "m"),), lambda m: 1 / (1 + m))
    R[(15, "V")] = _Rule(((15, "s2_over_sigma"),), _phi, leaf=True)
    R[(15, "minus_s2_over_sigma_V")] = _Rule(
        ((15, "s2_over_sigma"), (15, "V")), lambda x, v: -x * v
    )
    R[(15, "Y")] = _Rule(((15, "s2_over_sigma"),), lambda x: _Phi(x) - 0.5, leaf=True)
    R[(15, "bracket")] = _Rule(((15, "minus_s2_over_sigma_V"), (15, "Y")), lambda a, b: a + b)
    R[(15, "R_bracket")] = _Rule(((15, "R"), (15, "bracket")), lambda a, b: a * b)
    # Table 16: the (S2/sigma)^2 terms; the ".25" columns print S2^2
    R[(16, "T")] = _Rule(((14, "T"),), copy)
    R[(16, "s2_squared_T")] = _Rule((), lambda: S2 * S2, leaf=True)
    R[(16, "X")] = _Rule(((13, "X"),), copy)
    R[(16, "T_s2_over_sigma_sq_X")] = _Rule(
        ((16, "T"), (16, "s2_squared_T"), (16, "X"), (16, "sigma")),
        lambda t, s2, x, s: t * s2 * x / (s * s),
    )
    R[(16, "R")] = _Rule(((15, "R"),), copy)
    R[(16, "s2_squared_R")] = _Rule((), lambda: S2 * S2, leaf=True)
    R[(16, "Z")] = _Rule(((13, "Z"),), copy)
    R[(16, "R_s2_over_sigma_sq_Z")] = _Rule(
        ((16, "R"), (16, "s2_squared_R"), (16, "Z"), (16, "sigma")),
        lambda r, s2, z, s: r * s2 * z / (s * s),
    )
    # Table 17: the sum of Eq. 24
    R[(17, "T_bracket")] = _Rule(((14, "T_bracket"),), copy)
    R[(17, "R_bracket")] = _Rule(((15, "R_bracket"),), copy)
    R[(17, "T_s2_over_sigma_sq_X")] = _Rule(((16, "T_s2_over_sigma_sq_X"),), copy)
    R[(17, "R_s2_over_sigma_sq_Z")] = _Rule(((16, "R_s2_over_sigma_sq_Z"),), copy)
    R[(17, "half_sigma_z_over_sigma_sq")] = _Rule(
        (
            (17, "T_bracket"),
            (17, "R_bracket"),
            (17, "T_s2_over_sigma_sq_X"),
            (17, "R_s2_over_sigma_sq_Z"),
        ),
        lambda a, b, c, d: a + b + c + d,
    )
    R[(17, "sigma_z_over_sigma_sq")] = _Rule(((17, "half_sigma_z_over_sigma_sq"),), lambda h: 2 * h)
    R[(17, "keq")] = _Rule(((17, "sigma_z_over_sigma_sq"),), lambda q: math.sqrt(max(q, 0.0)))
    # Tables 18-19: the plain limiter, Eqs. 27-28
    R[(18, "A")] = _Rule(((18, "s2_over_sigma"), (15, "V")), lambda x, v: -x * v)
    R[(18, "B")] = _Rule(((13, "Y"),), copy)
    R[(18, "C")] = _Rule(((18, "s2_over_sigma"), (13, "Z")), lambda x, z: x * x * z)
    R[(19, "half_sigma_z_over_sigma_sq")] = _Rule(
        ((18, "A"), (18, "B"), (18, "C")), lambda a, b, c: a + b + c
    )
    R[(19, "sigma_z_over_sigma_sq")] = _Rule(((19, "half_sigma_z_over_sigma_sq"),), lambda h: 2 * h)
    R[(19, "keq")] = _Rule(((19, "sigma_z_over_sigma_sq"),), lambda q: math.sqrt(max(q, 0.0)))
    # Table 20: the summary
    R[(20, "keq_uncompensated")] = _Rule(((19, "keq"),), copy)
    R[(20, "keq_compensated")] = _Rule(((17, "keq"),), copy)
    return R


_EXACT_ATTR = {
    "bracket": {14: "bracket_T", 15: "bracket_R"},
    "half_sigma_z_over_sigma_sq": {
        17: "half_ratio_sq_compensated",
        19: "half_ratio_sq_uncompensated",
    },
    "keq": {17: "keq_compensated", 19: "keq_uncompensated"},
}


def _exact(table: int, col: str, sigma: float, S1: float, S2: float) -> float:
    if sigma == 0.0:  # the printed limit rows: the element is linear
        if col in ("sigma_z_over_sigma_sq", "keq", "keq_compensated", "keq_uncompensated"):
            return 1.0
        raise KeyError(col)
    t = KeqTerms.exact(S1 / sigma, S2 / sigma)
    if col in ("s2_squared_T", "s2_squared_R"):
        return S2 * S2
    if col == "sigma_z_over_sigma_sq":
        return 2 * (t.half_ratio_sq_compensated if table == 17 else t.half_ratio_sq_uncompensated)
    if col in _EXACT_ATTR:
        return float(getattr(t, _EXACT_ATTR[col][table]))
    return float(getattr(t, col))


def _propagated(func: Callable[..., float], x: list[float], h: list[float]) -> float:
    """First-order effect on ``func`` of inputs known to +-h each."""
    tot = 0.0
    for j, hj in enumerate(h):
        if hj:
            up, dn = list(x), list(x)
            up[j] += hj
            dn[j] -= hj
            tot += abs(func(*up) - func(*dn)) / 2
    return tot


# printed constants that are exact (S2^2 = 0.25 with S2 = 0.5), not rounded values
_EXACT_COLUMNS = ("s2_squared_T", "s2_squared_R")


@dataclass(frozen=True)
class CellCheck:
    """One printed cell of Tables 13-21 against its exact value and its own rule.

    Attributes
    ----------
    table : int
        Table number.
    row : int
        1-based data row of the table's CSV (the ``row`` of ``errata.csv``).
    sigma : float
        The row's sigma (Tables 13-20) or ``nan`` (Table 21).
    label : str
        Row label (``"sigma = 0.25"`` or ``"zeta = 1.3, K_eq = 0.6"``).
    column : str
    printed : str
        The cell as printed.
    value : float
    exact : float
        Exact value (the formulas at the exact sigma).
    from_inputs : float
        The cell's rule applied to the printed cells it is computed from.
    tolerance : float
        Allowed ``|value - from_inputs|``: half a unit of the last printed digit plus the
        printed precision of the inputs carried through the rule (for a normal-table look-up,
        the spread of a 4-decimal table read in steps of 0.01 about the printed argument).
    status : str
        ``"agrees"``, ``"rounding"``, ``"carried"`` or ``"slip"``.
    expected : float
        For a slip, what the cell should have been given its inputs as the thesis used them
        (the printed ones, or for a misprinted input the value its own rule gives, whichever
        is nearer); otherwise ``from_inputs``.
    """

    table: int
    row: int
    sigma: float
    label: str
    column: str
    printed: str
    value: float
    exact: float
    from_inputs: float
    tolerance: float
    status: str
    expected: float

    @property
    def own_error(self) -> float:
        """``value - expected``: the cell's own arithmetic error."""
        return self.value - self.expected

    @property
    def deviation(self) -> float:
        """``value - exact``."""
        return self.value - self.exact

    @property
    def key(self) -> Key:
        return (self.table, self.sigma, self.column)


class KeqTableCheck:
    """The result of :func:`check_keq_tables`.

    Attributes
    ----------
    cells : list of CellCheck
    S1, S2 : float
    """

    def __init__(
        self,
        cells: list[CellCheck],
        rules: dict[Ref, _Rule],
        printed: dict[Key, float],
        halfulp: dict[Key, float],
        S1: float,
        S2: float,
        immune: dict[Key, set[Key]] | None = None,
    ) -> None:
        self.cells = cells
        self._immune = dict(immune or {})
        self._rules = rules
        self._printed = printed
        self._halfulp = halfulp
        self.S1, self.S2 = S1, S2
        self._by_key = {c.key: c for c in cells if c.table != 21}

    def used_corrected_input(self, cell: CellCheck) -> bool:
        """True if the cell follows from the corrected value of a misprinted input."""
        return cell.key in self._immune

    def table(self, number: int) -> list[CellCheck]:
        """The checked cells of Table ``number``, in row order."""
        return [c for c in self.cells if c.table == number]

    def slips(self) -> list[CellCheck]:
        """The cells that do not follow from their printed inputs."""
        return [c for c in self.cells if c.status == "slip"]

    def cell(self, table: int, sigma: float, column: str) -> CellCheck:
        """The check of one cell of Tables 13-20."""
        try:
            return self._by_key[(table, float(sigma), column)]
        except KeyError:
            raise ValueError(
                f"no printed cell ({table}, sigma = {sigma}, {column!r}) in Tables 13-20"
            ) from None

    def max_deviation(self, number: int) -> float:
        """Largest ``|printed - exact|`` in Table ``number``."""
        return max(abs(c.deviation) for c in self.table(number))

    def repair(
        self, cells: list[CellCheck] | None = None, pinned: list[CellCheck] | None = None
    ) -> dict[Key, float]:
        """Recompute ``cells`` (default: all slips) by their rules, and everything downstream.

        Cells not downstream of a repaired one keep their printed values, and so do the
        ``pinned`` cells whatever their inputs: the result is the thesis' own calculation with
        only those cells put right.

        Returns
        -------
        dict
            ``(table, sigma, column) -> value`` for every printed cell of Tables 13-20.
        """
        fix = {c.key for c in (self.slips() if cells is None else cells) if c.table != 21}
        pin = {c.key for c in (pinned or [])}
        cur = dict(self._printed)
        changed: set[Key] = set()
        for key in self._printed:  # insertion order = dependency order (tables, then columns)
            t, s, col = key
            rule = self._rules.get((t, col))
            if rule is None or s == 0.0 or key in pin:
                continue
            ins = [(it, s, ic) for it, ic in rule.inputs]
            if key in fix or any(i in changed for i in ins):
                cur[key] = rule.func(*[cur[i] for i in ins])
                changed.add(key)
        return cur

    def keq_effect(self, cell: CellCheck) -> dict[str, float]:
        """What the slip ``cell`` changes in Table 20's K_eq at its sigma.

        Starting from the calculation with every slip repaired, the cell's own error
        (:attr:`CellCheck.own_error`, its printed value minus what its inputs give) is put back
        and carried downstream; the change of both K_eq columns is returned. Chained errors are
        thus counted once, where they arise.

        Returns
        -------
        dict
            ``{"sigma": s, "compensated": dK, "uncompensated": dK}``.
        """
        if cell.table == 21:
            raise ValueError("Table 21 does not feed K_eq")
        s = cell.sigma
        base = self.repair()
        cur = dict(base)
        rule = self._rules[(cell.table, cell.column)]
        ins = [(it, s, ic) for it, ic in rule.inputs]
        cur[cell.key] = rule.func(*[cur[i] for i in ins]) + cell.own_error
        changed = {cell.key}
        keys = list(self._printed)
        for key in keys[keys.index(cell.key) + 1 :]:
            t, ks, col = key
            r = self._rules.get((t, col))
            if r is None or ks != s or cell.key in self._immune.get(key, ()):
                continue  # computed from the right value of this misprint: unaffected
            ri = [(it, ks, ic) for it, ic in r.inputs]
            if any(i in changed for i in ri):
                cur[key] = r.func(*[cur[i] for i in ri])
                changed.add(key)
        return {
            "sigma": s,
            "compensated": cur[(20, s, "keq_compensated")] - base[(20, s, "keq_compensated")],
            "uncompensated": cur[(20, s, "keq_uncompensated")] - base[(20, s, "keq_uncompensated")],
        }

    def repaired_keq(self) -> dict[float, tuple[float, float]]:
        """Table 20 recomputed with every slip repaired: ``sigma -> (uncomp., comp.)``."""
        rep = self.repair()
        return {
            s: (rep[(20, s, "keq_uncompensated")], rep[(20, s, "keq_compensated")])
            for (t, s, col) in rep
            if t == 20 and col == "keq_compensated"
        }

    def counts(self, number: int) -> dict[str, int]:
        """Number of cells of each status in Table ``number``."""
        out = {"agrees": 0, "rounding": 0, "carried": 0, "slip": 0}
        for c in self.table(number):
            out[c.status] += 1
        return out

    def table_html(self, number: int, caption: str = "") -> str:
        """An HTML table of Table ``number``: printed, exact, from inputs, deviation, status."""
        rows = [
            {
                "row": c.label,
                "column": c.column,
                "printed": c.printed,
                "exact": f"{c.exact:.5g}",
                "from printed inputs": f"{c.from_inputs:.5g}",
                "printed - exact": f"{c.deviation:+.2e}",
                "tolerance": f"{c.tolerance:.1e}",
                "status": c.status,
            }
            for c in self.table(number)
        ]
        return html_table(rows, caption=caption)

    def _repr_html_(self) -> str:
        rows = []
        for n in sorted({c.table for c in self.cells}):
            k = self.counts(n)
            rows.append(
                {
                    "table": n,
                    "cells": len(self.table(n)),
                    "agree": k["agrees"],
                    "rounding": k["rounding"],
                    "carried": k["carried"],
                    "slips": k["slip"],
                    "max |printed - exact|": f"{self.max_deviation(n):.2e}",
                }
            )
        return html_table(rows)


def check_keq_tables(
    element: HysteresisLimiter, tables: dict[int, object] | None = None
) -> KeqTableCheck:
    """Check every printed cell of Hopkins' Tables 13-21 (Section V).

    Parameters
    ----------
    element : HysteresisLimiter
        The compensated limiter of the tables (``S1 = 0.12``, ``S2 = 0.5``).
    tables : dict of int to nlservo.data.Table, optional
        Tables 13-21 (default: loaded with :func:`nlservo.data.load_table`).

    Returns
    -------
    KeqTableCheck

    Notes
    -----
    The rules (which printed cells each cell is computed from) are re-derived from the column
    headers and Eqs. 12-28: ``m = Z / (1/2 + W)`` with Table 13's ``Z`` and ``W`` (Eq. 12,
    reconstructed), normal-table look-ups at the printed arguments ``S1/sigma`` and
    ``S2/sigma``, the products and sums of Eq. 24, copies between tables. The ``sigma = 0`` row
    is the limit ``K_eq = 1``.

    References
    ----------
    Hopkins 1964, Eqs. 12-28 and 35, Tables 13-21.

    Examples
    --------
    >>> chk = check_keq_tables(HysteresisLimiter(0.5, 0.12))
    >>> c = chk.cell(19, 0.75, "half_sigma_z_over_sigma_sq")
    >>> c.printed, round(c.from_inputs, 4), c.status      # A + B + C added as 0.1371
    ('.1371', 0.1471, 'slip')
    >>> round(chk.keq_effect(c)["uncompensated"], 3)       # K_eq 0.542 -> 0.523
    -0.019
    """
    if not isinstance(element, HysteresisLimiter):
        raise ValueError(f"element must be a HysteresisLimiter, got {type(element).__name__}")
    if tables is None:
        from .. import data

        tables = {n: data.load_table("hopkins1964", n) for n in range(13, 22)}
    missing = [n for n in range(13, 22) if n not in tables]
    if missing:
        raise ValueError(f"tables must hold Tables 13-21, missing {missing}")
    S1, S2 = element.dropout, element.level
    rules = _rules(S1, S2)
    printed: dict[Key, float] = {}
    texts: dict[Key, tuple[str, int]] = {}
    halfulp: dict[Key, float] = {}
    for n in range(13, 21):
        tab = tables[n]
        sig = tab.column("sigma")
        for col in tab.columns:
            vals = tab.column(col)
            txt = tab.printed(col)
            # a value printed "0" carries the precision of the finest entry of its column
            col_hu = min((half_unit(t) for t in txt if t.strip() not in ("", "0")), default=0.5)
            for s, v, t, rn in zip(sig, vals, txt, tab.row_numbers, strict=True):
                key = (n, float(s), col)
                if col == "sigma":
                    printed[key] = float(s)
                    halfulp[key] = 0.0
                    continue
                if t == "":
                    continue
                printed[key] = float(v)
                texts[key] = (t, rn)
                halfulp[key] = half_unit(t) if t.strip() != "0" else col_hu
                if col in _EXACT_COLUMNS:
                    halfulp[key] = 0.0

    # one pass in dependency order (tables, then columns, then rows)
    status: dict[Key, str] = {}
    fromin: dict[Key, float] = {}
    immune: dict[Key, set[Key]] = {}
    cells: list[CellCheck] = []
    for key, (text, rn) in texts.items():
        n, s, col = key
        v = printed[key]
        hu = halfulp[key]
        ex = _exact(n, col, s, S1, S2)
        rule = rules[(n, col)]
        label = f"sigma = {_text_sigma(tables[n], s)}"
        if s == 0.0:  # limit rows: nothing to compute from
            st = "agrees" if abs(v - ex) <= hu * (1 + 1e-9) else "slip"
            status[key], fromin[key] = st, ex
            cells.append(CellCheck(n, rn, s, label, col, text, v, ex, ex, hu, st, ex))
            continue
        ins = [(it, s, ic) for it, ic in rule.inputs]
        if any(i not in printed for i in ins):
            raise ValueError(f"Table {n}, sigma = {s}: an input of {col!r} is not printed")
        x = [printed[i] for i in ins]
        fi = rule.func(*x)
        # inputs with a slip replaced by what their own rule gives (one level): a cell
        # computed from the right value of a misprinted input follows from these
        x1 = [fromin[i] if status.get(i) == "slip" else printed[i] for i in ins]
        fr = rule.func(*x1)
        if rule.leaf:
            # a normal-table look-up: any reading of a 4-decimal table in steps of 0.01 at the
            # printed argument, with or without interpolation
            cand = [fi]
            if ins:
                a = x[0]
                cand += [rule.func(math.floor(a * 100) / 100), rule.func(math.ceil(a * 100) / 100)]
            lo, hi = min(cand) - hu, max(cand) + hu
            tol = hu + (max(cand) - min(cand))
            follows = lo - 1e-12 <= v <= hi + 1e-12
            follows_rep = follows
        else:
            tol = hu + _propagated(rule.func, x, [halfulp[i] for i in ins])
            follows = abs(v - fi) <= tol * (1 + 1e-9)
            tol_r = hu + _propagated(rule.func, x1, [halfulp[i] for i in ins])
            follows_rep = abs(v - fr) <= tol_r * (1 + 1e-9)
        bad_in = any(status.get(i) in ("slip", "carried") for i in ins)
        if abs(v - ex) <= hu * (1 + 1e-9):
            st = "agrees"
        elif follows and bad_in and follows_rep and abs(v - fr) < abs(v - fi):
            st = "rounding"  # nearer the value from the corrected input: computed from it
            follows = False
        elif follows:
            st = "carried" if bad_in else "rounding"
        elif follows_rep:
            st = "rounding"  # computed from the right value; an input was misprinted
        else:
            st = "slip"
        if st in ("agrees", "rounding") and not follows:
            # right although a printed input is wrong: computed from that input's right value
            immune[key] = {i for i in ins if status.get(i) == "slip"}
        status[key] = st
        fromin[key] = fi
        expected = fi
        if st == "slip" and not rule.leaf and abs(v - fr) < abs(v - fi):
            tol_r = hu + _propagated(rule.func, x1, [halfulp[i] for i in ins])
            if abs(v - fr) <= 10 * tol_r:
                expected = fr  # computed from the right value of a misprinted input
        cells.append(CellCheck(n, rn, s, label, col, text, v, ex, fi, tol, st, expected))

    # Table 21: Eq. 35 (three-figure slide-rule results: one unit of the last digit allowed)
    t21 = tables[21]
    for z, k, v, text, rn in zip(
        t21.column("zeta"),
        t21.column("keq"),
        t21.column("sigma_e"),
        t21.printed("sigma_e"),
        t21.row_numbers,
        strict=True,
    ):
        ex = rms_error(float(k), float(z))
        hu = half_unit(text)
        d = abs(v - ex)
        st = (
            "agrees" if d <= hu * (1 + 1e-9) else "rounding" if d <= 2 * hu * (1 + 1e-9) else "slip"
        )
        zl = "inf" if math.isinf(z) else f"{z:g}"
        cells.append(
            CellCheck(
                21,
                rn,
                math.nan,
                f"zeta = {zl}, K_eq = {k:g}",
                "sigma_e",
                text,
                float(v),
                ex,
                ex,
                2 * hu,
                st,
                ex,
            )
        )
    return KeqTableCheck(cells, rules, printed, halfulp, S1, S2, immune)


def _text_sigma(table: object, s: float) -> str:
    """The sigma of a row as printed."""
    for v, t in zip(table.column("sigma"), table.printed("sigma"), strict=True):
        if float(v) == s:
            return t
    return f"{s:g}"
