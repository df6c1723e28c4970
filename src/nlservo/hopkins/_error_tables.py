"""Tables 1-9 (``e/e0`` against time): the printed cells against the exact responses.

A response against a printed table cell by cell (:func:`compare_with_table`), the bound a
graphical reading implies (:func:`graphical_bounds`), the time scale and the time lag that
best map the exact response onto a printed column (:func:`fit_time_scale`,
:func:`fit_time_lag`) and the dropout that best fits a compensated column
(:func:`fit_dropout`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from .._elements import HysteresisLimiter
from .._simulate import Response, simulate
from .._validate import finite as _finite
from .._validate import positive as _positive
from ..report import html_table
from ._graphical import graphical_error
from ._servo import hopkins_elements, hopkins_plant

__all__ = [
    "graphical_bounds",
    "printed_crossing_time",
    "fit_time_scale",
    "CellComparison",
    "SeriesSummary",
    "TableComparison",
    "compare_with_table",
    "fit_dropout",
    "TimeLag",
    "fit_time_lag",
]


def graphical_bounds(
    table: Any,
    responses: Mapping[str, Response],
    *,
    step: float = 0.4,
    rounding: float = 0.005,
) -> dict[str, float]:
    """The stated accuracy of each printed column of Tables 1-9: graphical error + rounding.

    For each system of the table, the largest deviation of a Pell construction with the
    thesis' step from the exact response at the printed times (:func:`graphical_error`,
    enveloping the three centre rules), plus half a unit of the printed last digit.

    Parameters
    ----------
    table : nlservo.data.Table
        One of Tables 1-9; ``table.meta["parameters"]`` gives ``zeta, e0, dropout,
        saturation``.
    responses : mapping
        System name -> exact :class:`~nlservo.Response` (:func:`hopkins_responses`).
    step : float
        Time step of the construction (> 0); Hopkins' marks are 0.4 apart.
    rounding : float
        Half a unit of the printed precision (>= 0; 0.005 for two decimals).

    Returns
    -------
    dict of str to float

    References
    ----------
    Hopkins 1964, Section II.A.1 (Fig. 3, timing marks every 0.4) and Tables 1-9.

    Examples
    --------
    >>> from nlservo.hopkins import hopkins_responses
    >>> from nlservo.data import load_table
    >>> t = load_table("hopkins1964", 4)
    >>> b = graphical_bounds(t, hopkins_responses(1.0, 1.0, 0.055))
    >>> sorted(b), bool(0.02 < b["linear"] < 0.1)
    (['compensated', 'linear', 'uncompensated'], True)
    """
    p = table.meta["parameters"]
    zeta, e0 = float(p["zeta"]), float(p["e0"])
    step = _positive("step", step)
    rounding = _finite("rounding", rounding)
    if rounding < 0:
        raise ValueError(f"rounding must be a finite number >= 0, got {rounding!r}")
    els = hopkins_elements(float(p["saturation"]), float(p["dropout"]))
    out = {}
    for s in dict.fromkeys(table.printed("system")):
        T = table.where(system=s).column("T")
        err = graphical_error(zeta, els[s], e0, T, step=step, response=responses[s])
        out[s] = float(err.max()) + rounding
    return out


def printed_crossing_time(
    times: Sequence[float] | np.ndarray, values: Sequence[float] | np.ndarray, level: float
) -> float:
    """First time a printed column falls to ``level``, by linear interpolation between cells.

    Parameters
    ----------
    times, values : array_like
        Printed ``T`` and values, in order.
    level : float
        The level (e.g. ``0.05 / e0`` for Hopkins' settling band in units of ``e/e0``).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the column never falls to ``level`` (the message says so) or the inputs are bad.

    References
    ----------
    Hopkins 1964, Tables 1-9 and the definition of T_s before Table 10.

    Examples
    --------
    >>> printed_crossing_time([0, 1, 2], [1.0, 0.5, 0.0], 0.25)
    1.5
    """
    T = np.asarray(times, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float).reshape(-1)
    if T.shape != v.shape or T.size < 2:
        raise ValueError("times and values must be arrays of the same length >= 2")
    level = _finite("level", level)
    below = np.flatnonzero(v <= level)
    if below.size == 0:
        raise ValueError(f"the printed column never falls to level = {level}")
    k = int(below[0])
    if k == 0:
        return float(T[0])
    t0, t1, v0, v1 = T[k - 1], T[k], v[k - 1], v[k]
    return float(t0 + (v0 - level) * (t1 - t0) / (v0 - v1))


def fit_time_scale(
    printed: Sequence[float] | np.ndarray, exact: Sequence[float] | np.ndarray
) -> tuple[float, float, float]:
    """The time-scale factor ``k`` that best maps exact times onto printed ones (least squares).

    Parameters
    ----------
    printed, exact : array_like
        Corresponding times (same length >= 1, exact ones not all zero).

    Returns
    -------
    k, rms_before, rms_after : float
        ``k = sum(p e) / sum(e^2)``; rms of ``printed - exact`` and of ``printed - k exact``.

    References
    ----------
    Hopkins 1964, Tables 10-12 (the analog-computer study, Section II.B).

    Examples
    --------
    >>> k, before, after = fit_time_scale([1.1, 2.2], [1.0, 2.0])
    >>> round(k, 12), round(after, 12)
    (1.1, 0.0)
    """
    p = np.asarray(printed, dtype=float).reshape(-1)
    e = np.asarray(exact, dtype=float).reshape(-1)
    if p.shape != e.shape or p.size == 0 or not np.any(e):
        raise ValueError("printed and exact must have the same length >= 1 (exact not all 0)")
    k = float(p @ e / (e @ e))
    return k, float(np.sqrt(np.mean((p - e) ** 2))), float(np.sqrt(np.mean((p - k * e) ** 2)))


@dataclass(frozen=True)
class CellComparison:
    """One printed cell against its recomputed value.

    ``flag`` is ``"erratum"`` for a cell listed in ``errata.csv``, ``"beyond"`` for a cell
    outside the stated bound that is not listed, ``""`` otherwise.
    """

    system: str
    T: float
    printed: str
    value: float
    recomputed: float
    deviation: float
    row: int
    bound: float
    flag: str
    likely: str = ""


@dataclass(frozen=True)
class SeriesSummary:
    """Deviation statistics of one system's column (cells listed in the errata excluded)."""

    system: str
    n: int
    n_errata: int
    max_abs: float
    rms: float
    max_abs_all: float
    bound: float
    n_beyond: int


@dataclass(frozen=True)
class TableComparison:
    """A printed table of ``e/e0`` against the exact responses, cell by cell."""

    table: str
    caption: str
    cells: tuple[CellComparison, ...]

    def series(self) -> list[SeriesSummary]:
        """Per-system statistics: largest and rms deviation outside the errata, and the bound."""
        out = []
        for s in dict.fromkeys(c.system for c in self.cells):
            cs = [c for c in self.cells if c.system == s]
            ok = [c for c in cs if c.flag != "erratum"]
            dev = np.array([c.deviation for c in ok]) if ok else np.zeros(0)
            dev_all = np.array([c.deviation for c in cs])
            out.append(
                SeriesSummary(
                    system=s,
                    n=len(cs),
                    n_errata=len(cs) - len(ok),
                    max_abs=float(np.max(np.abs(dev))) if dev.size else 0.0,
                    rms=float(np.sqrt(np.mean(dev**2))) if dev.size else 0.0,
                    max_abs_all=float(np.max(np.abs(dev_all))),
                    bound=max(c.bound for c in cs),
                    n_beyond=sum(c.flag == "beyond" for c in cs),
                )
            )
        return out

    @property
    def max_abs(self) -> float:
        """Largest deviation outside the errata, over all series."""
        return max(s.max_abs for s in self.series())

    @property
    def rms(self) -> float:
        """rms deviation outside the errata, over all cells."""
        dev = np.array([c.deviation for c in self.cells if c.flag != "erratum"])
        return float(np.sqrt(np.mean(dev**2))) if dev.size else 0.0

    def beyond(self) -> list[CellComparison]:
        """Cells outside the bound that the errata do not explain."""
        return [c for c in self.cells if c.flag == "beyond"]

    def rows(self) -> list[dict[str, Any]]:
        """The cells as dicts (for display or export)."""
        return [c.__dict__.copy() for c in self.cells]

    def _repr_html_(self) -> str:
        cells = [
            {
                "system": c.system,
                "T": f"{c.T:g}",
                "printed": c.printed,
                "recomputed": f"{c.recomputed:.3f}",
                "deviation": f"{c.deviation:+.3f}",
                "bound": f"{c.bound:.3f}",
                "flag": c.flag + (f" (likely {c.likely})" if c.likely else ""),
            }
            for c in self.cells
        ]
        series = [
            {
                "system": s.system,
                "cells": s.n,
                "errata": s.n_errata,
                "max |dev|": f"{s.max_abs:.3f}",
                "rms": f"{s.rms:.3f}",
                "bound": f"{s.bound:.3f}",
                "beyond": s.n_beyond,
            }
            for s in self.series()
        ]
        return html_table(cells, caption=f"{self.caption}: printed vs exact") + html_table(
            series, caption="per series (errata excluded)"
        )


def _errata_for(errata: Any, table_name: str) -> dict[tuple[int, str], str]:
    """``{(row, column): likely}`` of the errata rows of one table."""
    if errata is None:
        return {}
    out: dict[tuple[int, str], str] = {}
    for r in errata.rows() if hasattr(errata, "rows") else errata:
        if r["table"] == table_name:
            out[(int(r["row"]), str(r["column"]))] = str(r["likely"])
    return out


def compare_with_table(
    table: Any,
    responses: Mapping[str, Any],
    e0: float,
    *,
    bound: float | Mapping[str, float],
    errata: Any = None,
) -> TableComparison:
    """Every printed cell of one of Hopkins' Tables 1-9 against the exact response.

    Parameters
    ----------
    table : nlservo.data.Table
        A table with columns ``system, T, e_over_e0`` (``load_table("hopkins1964", n)``).
    responses : mapping
        System name -> response (anything with ``e_at(T)``), for every system in the table.
    e0 : float
        The step of the table (> 0): the recomputed value is ``e_at(T) / e0``.
    bound : float or mapping
        The stated accuracy (in ``e/e0``), one value or one per system (e.g. from
        :func:`graphical_error` plus the printed rounding). Cells beyond it that are not in the
        errata are flagged ``"beyond"``.
    errata : nlservo.data.Table, optional
        ``load_errata()``; its rows for this table flag the cells ``"erratum"`` (excluded from
        the statistics, shown with the likely value).

    Returns
    -------
    TableComparison

    Raises
    ------
    ValueError
        If a system of the table has no response, ``e0`` or a bound is not positive.

    References
    ----------
    Hopkins 1964, Section II.A.3, Tables 1-9.

    Examples
    --------
    >>> from nlservo.hopkins import hopkins_responses
    >>> from nlservo.data import load_table, load_errata
    >>> resp = hopkins_responses(0.8, 1.0, 0.14)
    >>> cmp = compare_with_table(load_table("hopkins1964", 1), resp, 1.0, bound=0.07,
    ...                          errata=load_errata())
    >>> s = cmp.series()[2]
    >>> s.system, s.n, round(s.max_abs, 3)
    ('linear', 12, 0.024)
    """
    e0 = _positive("e0", e0)
    systems = list(dict.fromkeys(table.printed("system")))
    missing = [s for s in systems if s not in responses]
    if missing:
        raise ValueError(f"responses must have an entry for every system; missing {missing}")
    if isinstance(bound, Mapping):
        bounds = {s: _positive(f"bound[{s!r}]", bound[s]) for s in systems if s in bound}
        if len(bounds) != len(systems):
            raise ValueError(f"bound must give a value for every system {systems}")
    else:
        b = _positive("bound", bound)
        bounds = {s: b for s in systems}
    flagged = _errata_for(errata, table.name)
    cells = []
    printed = table.printed("e_over_e0")
    values = table.column("e_over_e0")
    Ts = table.column("T")
    names = table.printed("system")
    for k, row in enumerate(table.row_numbers):
        s = names[k]
        rec = float(responses[s].e_at(float(Ts[k]))) / e0
        dev = float(values[k] - rec)
        key = (row, "e_over_e0")
        if key in flagged:
            flag, likely = "erratum", flagged[key]
        elif abs(dev) > bounds[s]:
            flag, likely = "beyond", ""
        else:
            flag, likely = "", ""
        cells.append(
            CellComparison(
                s,
                float(Ts[k]),
                printed[k],
                float(values[k]),
                rec,
                dev,
                row,
                bounds[s],
                flag,
                likely,
            )
        )
    return TableComparison(table.name, str(table.meta.get("caption", table.name)), tuple(cells))


def fit_dropout(
    times: Sequence[float] | np.ndarray,
    values: Sequence[float] | np.ndarray,
    zeta: float,
    e0: float,
    *,
    level: float = 0.5,
) -> tuple[float, float]:
    """The dropout point whose exact compensated response best fits printed ``e/e0`` values.

    Least squares over the given cells (leave out the misprints), bounded search in
    ``(0, level)``.

    Parameters
    ----------
    times, values : array_like
        Printed ``T`` and ``e/e0`` of a compensated column.
    zeta : float
        Damping ratio (> 0).
    e0 : float
        Step (> 0).
    level : float
        Saturation level (> 0).

    Returns
    -------
    dropout, rms : float
        The best-fitting dropout and the rms deviation it leaves.

    References
    ----------
    Hopkins 1964, Tables 1-9 (compensated columns) and their captions (the dropout points).

    Examples
    --------
    A column computed with dropout 0.2 is fitted back:

    >>> from nlservo.hopkins import hopkins_responses
    >>> r = hopkins_responses(0.5, 1.0, 0.2)["compensated"]
    >>> T = np.arange(0, 4.4, 0.4)
    >>> d, rms = fit_dropout(T, r.e_at(T), 0.5, 1.0)
    >>> round(d, 4), rms < 1e-6
    (0.2, True)
    """
    zeta = _positive("zeta", zeta)
    e0 = _positive("e0", e0)
    level = _positive("level", level)
    T = np.asarray(times, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float).reshape(-1)
    if T.shape != v.shape or T.size < 2:
        raise ValueError("times and values must be arrays of the same length >= 2")
    if np.any(T < 0) or not (np.all(np.isfinite(T)) and np.all(np.isfinite(v))):
        raise ValueError("times must be finite and >= 0, values finite")
    plant = hopkins_plant(zeta)
    t_end = float(T.max()) + 1.0

    def rms(d: float) -> float:
        r = simulate(plant, HysteresisLimiter(level, d), r=e0, t_end=t_end)
        return float(np.sqrt(np.mean((np.asarray(r.e_at(T)) / e0 - v) ** 2)))

    res = minimize_scalar(
        rms,
        bounds=(level * 1e-3, level * (1 - 1e-3)),
        method="bounded",
        options={"xatol": 1e-7},
    )
    return float(res.x), float(res.fun)


@dataclass(frozen=True)
class TimeLag:
    """A printed column against the exact response delayed by ``lag`` (> 0: printed behind).

    Attributes
    ----------
    lag : float
        The least-squares delay of the printed column.
    rms_before, rms_after : float
        rms of ``printed - exact(T)`` and of ``printed - exact(T - lag)``.
    deviations : ndarray
        ``printed - exact(T - lag)`` per cell.
    """

    lag: float
    rms_before: float
    rms_after: float
    deviations: np.ndarray


def fit_time_lag(
    times: Sequence[float] | np.ndarray,
    values: Sequence[float] | np.ndarray,
    response: Any,
    e0: float,
    *,
    max_lag: float = 0.5,
) -> TimeLag:
    """The uniform time lag that best maps the exact response onto a printed column.

    A graphical construction that reads a switching instant or a time shift off its timing
    marks a little late puts every later value behind the exact curve by the same time. The
    lag minimises ``rms(printed(T) - e(T - lag) / e0)`` (bounded search; ``e(t < 0) = e(0)``).

    Parameters
    ----------
    times, values : array_like
        Printed ``T`` and ``e/e0`` (leave out the misprints).
    response : Response
        The exact response (anything with ``e_at``).
    e0 : float
        Step (> 0).
    max_lag : float
        Search range ``[-max_lag, max_lag]`` (> 0).

    Returns
    -------
    TimeLag

    References
    ----------
    Hopkins 1964, Section II.A.1 (the time-scaled trajectories) and Tables 1-9.

    Examples
    --------
    A column read 0.1 late is recognised:

    >>> from nlservo.hopkins import hopkins_responses
    >>> r = hopkins_responses(0.8, 1.0, 0.14)["linear"]
    >>> T = np.arange(0.4, 6.0, 0.4)
    >>> fit = fit_time_lag(T, r.e_at(T - 0.1), r, 1.0)
    >>> round(fit.lag, 4), fit.rms_after < 1e-6
    (0.1, True)
    """
    T = np.asarray(times, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float).reshape(-1)
    if T.shape != v.shape or T.size < 2:
        raise ValueError("times and values must be arrays of the same length >= 2")
    if not (np.all(np.isfinite(T)) and np.all(np.isfinite(v))) or np.any(T < 0):
        raise ValueError("times must be finite and >= 0, values finite")
    e0 = _positive("e0", e0)
    max_lag = _positive("max_lag", max_lag)

    def dev(lag: float) -> np.ndarray:
        return v - np.asarray(response.e_at(np.clip(T - lag, 0.0, None)), dtype=float) / e0

    def rms(lag: float) -> float:
        return float(np.sqrt(np.mean(dev(lag) ** 2)))

    res = minimize_scalar(
        rms, bounds=(-max_lag, max_lag), method="bounded", options={"xatol": 1e-7}
    )
    lag = float(res.x)
    return TimeLag(lag, rms(0.0), rms(lag), dev(lag))
