"""Tables 10-12 (delay, rise and settling times, overshoot): printed against exact metrics.

:func:`compare_metrics_table` compares a printed table with the engine's step metrics cell by
cell; :func:`percent_consistency` checks the printed percent overshoot against the printed
overshoot; :func:`reading_tolerance` is how well a figure of merit can be read off a recorder
trace.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._metrics import StepMetrics
from .._simulate import Response
from .._validate import positive as _positive
from ..report import html_table
from ._error_tables import _errata_for

__all__ = [
    "MetricCell",
    "MetricsComparison",
    "compare_metrics_table",
    "percent_consistency",
    "reading_tolerance",
]


METRIC_COLUMNS = ("Td", "Tr", "Ts", "overshoot", "overshoot_percent")


@dataclass(frozen=True)
class MetricCell:
    """One printed figure of merit against its recomputed value.

    ``flag`` is ``"erratum"`` for a cell listed in ``errata.csv``, ``"beyond"`` for a cell
    outside its ``tolerance`` that is not listed, ``""`` otherwise; ``tolerance`` is None if
    none was given.
    """

    system: str
    zeta: float
    e0: float
    column: str
    printed: str
    value: float
    recomputed: float
    deviation: float
    row: int
    flag: str
    likely: str = ""
    tolerance: float | None = None


@dataclass(frozen=True)
class MetricsComparison:
    """A printed Table 10-12 against the exact metrics, cell by cell.

    ``settling`` records which definition was compared in column ``Ts``:
    ``"first_entry"`` or ``"settled"`` (see :class:`nlservo.StepMetrics`).
    """

    table: str
    cells: tuple[MetricCell, ...]
    settling: str
    time_scale: float = 1.0

    def column_summary(self) -> dict[str, dict[str, float]]:
        """Per column, outside the errata: count, largest, rms and mean deviation, and (if
        tolerances were given) the largest tolerance and the number of cells beyond theirs."""
        out = {}
        for col in METRIC_COLUMNS:
            cs = [c for c in self.cells if c.column == col and c.flag != "erratum"]
            if not cs:
                continue
            dev = np.array([c.deviation for c in cs])
            out[col] = {
                "n": len(cs),
                "max_abs": float(np.max(np.abs(dev))),
                "rms": float(np.sqrt(np.mean(dev**2))),
                "mean": float(np.mean(dev)),
            }
            tols = [c.tolerance for c in cs if c.tolerance is not None]
            if tols:
                out[col]["tolerance"] = float(max(tols))
                out[col]["n_beyond"] = sum(c.flag == "beyond" for c in cs)
        return out

    def beyond(self) -> list[MetricCell]:
        """Cells outside their tolerance that the errata do not explain."""
        return [c for c in self.cells if c.flag == "beyond"]

    def rows(self) -> list[dict[str, Any]]:
        """The cells as dicts."""
        return [c.__dict__.copy() for c in self.cells]

    def _repr_html_(self) -> str:
        rows = []
        keys = list(dict.fromkeys((c.row, c.system, c.zeta, c.e0) for c in self.cells))
        for row, s, z, e0 in keys:
            r: dict[str, object] = {"system": s, "zeta": f"{z:g}", "e0": f"{e0:g}"}
            for col in METRIC_COLUMNS:
                c = next(x for x in self.cells if x.row == row and x.column == col)
                tol = "" if c.tolerance is None else f" (\u00b1{c.tolerance:.2g})"
                note = f"; {c.flag}" + (f", likely {c.likely}" if c.likely else "")
                r[col] = (
                    f"{c.printed} / {c.recomputed:.3g}: {c.deviation:+.3f}{tol}"
                    f"{note if c.flag else ''}"
                )
            rows.append(r)
        summ = []
        for col, d in self.column_summary().items():
            summ.append(
                {
                    "column": col,
                    "cells": d["n"],
                    "max |dev|": f"{d['max_abs']:.3f}",
                    "rms": f"{d['rms']:.3f}",
                    "mean": f"{d['mean']:+.3f}",
                    "largest tolerance": f"{d['tolerance']:.3g}" if "tolerance" in d else "-",
                    "beyond": str(d["n_beyond"]) if "n_beyond" in d else "-",
                }
            )
        scale = "" if self.time_scale == 1.0 else f", exact times \u00d7 {self.time_scale:.4f}"
        caption = (
            f"{self.table}: printed / recomputed: deviation printed - recomputed "
            f"(\u00b1 tolerance) (Ts: {self.settling}{scale})"
        )
        return html_table(rows, caption=caption, wrap=METRIC_COLUMNS) + html_table(
            summ, caption="per column (errata excluded)"
        )


def compare_metrics_table(
    table: Any,
    metrics: Mapping[tuple[str, float, float], StepMetrics],
    *,
    settling: str = "first_entry",
    errata: Any = None,
    tolerance: Mapping[tuple[str, float, float], Mapping[str, float]] | None = None,
    time_scale: float = 1.0,
) -> MetricsComparison:
    """Every printed cell of one of Hopkins' Tables 10-12 against the exact step metrics.

    Parameters
    ----------
    table : nlservo.data.Table
        Columns ``system, zeta, e0, Td, Tr, Ts, overshoot, overshoot_percent``.
    metrics : mapping
        ``(system, zeta, e0) -> StepMetrics`` for every row (``Response.metrics(0.05)``).
    settling : {"first_entry", "settled"}
        Which settling time to compare with ``Ts``: the first entry into the band, or the time
        after which the error stays in it.
    errata : nlservo.data.Table, optional
        ``load_errata()``; listed cells are flagged and excluded from the summaries.
    tolerance : mapping, optional
        ``(system, zeta, e0) -> reading_tolerance(...)`` (keys ``Td, Tr, Ts_first_entry,
        Ts_settled, overshoot, overshoot_percent``); cells beyond theirs are flagged
        ``"beyond"`` unless listed in the errata.
    time_scale : float
        Factor applied to the recomputed times ``Td, Tr, Ts`` (> 0): compare with a
        uniformly stretched time axis (:func:`fit_time_scale`).

    Returns
    -------
    MetricsComparison

    Raises
    ------
    ValueError
        If ``settling`` is not one of the two names or a row has no metrics.

    References
    ----------
    Hopkins 1964, Section II.B.2 (definitions before Table 10), Tables 10-12.

    Examples
    --------
    >>> from nlservo.hopkins import hopkins_responses
    >>> from nlservo.data import load_table
    >>> t = load_table("hopkins1964", 11)
    >>> resp = hopkins_responses(1.0, 1.0, 0.055)
    >>> m = {(s, 1.0, 1.0): r.metrics(0.05) for s, r in resp.items()}
    >>> cmp = compare_metrics_table(t.where(e0=1.0), m)
    >>> [round(c.recomputed, 2) for c in cmp.cells if c.column == "Td"]
    [1.68, 2.5, 2.5]
    """
    if settling not in ("first_entry", "settled"):
        raise ValueError(f"settling must be 'first_entry' or 'settled', got {settling!r}")
    time_scale = _positive("time_scale", time_scale)
    flagged = _errata_for(errata, table.name)
    rows = table.rows()
    cells = []
    for k, (r, rown) in enumerate(zip(rows, table.row_numbers, strict=True)):
        key = (r["system"], float(r["zeta"]), float(r["e0"]))
        if key not in metrics:
            raise ValueError(f"metrics must have an entry for {key}")
        m = metrics[key]
        rec = {
            "Td": time_scale * m.delay_time,
            "Tr": time_scale * m.rise_time,
            "Ts": time_scale
            * (m.first_entry_time if settling == "first_entry" else m.settling_time),
            "overshoot": m.overshoot,
            "overshoot_percent": m.overshoot_percent,
        }
        tol_row = None
        if tolerance is not None:
            if key not in tolerance:
                raise ValueError(f"tolerance must have an entry for {key}")
            t = tolerance[key]
            tol_row = {
                "Td": float(t["Td"]),
                "Tr": float(t["Tr"]),
                "Ts": float(t["Ts_first_entry" if settling == "first_entry" else "Ts_settled"]),
                "overshoot": float(t["overshoot"]),
                "overshoot_percent": float(t["overshoot_percent"]),
            }
        for col in METRIC_COLUMNS:
            printed = table.printed(col)[k]
            val = float(r[col])
            fk = (rown, col)
            dev = val - float(rec[col])
            tol = None if tol_row is None else tol_row[col]
            if fk in flagged:
                flag = "erratum"
            elif tol is not None and abs(dev) > tol:
                flag = "beyond"
            else:
                flag = ""
            cells.append(
                MetricCell(
                    system=r["system"],
                    zeta=key[1],
                    e0=key[2],
                    column=col,
                    printed=printed,
                    value=val,
                    recomputed=float(rec[col]),
                    deviation=dev,
                    row=rown,
                    flag=flag,
                    likely=flagged.get(fk, ""),
                    tolerance=tol,
                )
            )
    return MetricsComparison(table.name, tuple(cells), settling, time_scale)


def percent_consistency(table: Any, tol: float = 0.05) -> list[dict[str, Any]]:
    """Rows of Tables 10-12 whose percent overshoot is not ``100 overshoot / e0``.

    Parameters
    ----------
    table : nlservo.data.Table
        A table with columns ``e0, overshoot, overshoot_percent``.
    tol : float
        Allowed difference in percent points (> 0; the printed precision).

    Returns
    -------
    list of dict
        ``row, system, e0, overshoot, printed_percent, implied_percent`` of each inconsistent
        row.

    References
    ----------
    Hopkins 1964, Tables 10-12.

    Examples
    --------
    >>> from nlservo.data import load_table
    >>> [r["row"] for r in percent_consistency(load_table("hopkins1964", 12))]
    [5]
    """
    tol = _positive("tol", tol)
    out = []
    for r, rown in zip(table.rows(), table.row_numbers, strict=True):
        implied = 100.0 * float(r["overshoot"]) / float(r["e0"])
        if abs(implied - float(r["overshoot_percent"])) > tol:
            out.append(
                {
                    "row": rown,
                    "system": r["system"],
                    "e0": float(r["e0"]),
                    "overshoot": float(r["overshoot"]),
                    "printed_percent": float(r["overshoot_percent"]),
                    "implied_percent": implied,
                }
            )
    return out


def reading_tolerance(
    response: Response,
    band: float = 0.05,
    *,
    amplitude: float = 0.01,
    time: float = 0.05,
) -> dict[str, float]:
    """How well Hopkins' figures of merit can be read off a recorder trace of ``response``.

    A crossing instant read off a trace is uncertain by the time resolution of the chart
    (``time``: reading between the timing marks) plus the amplitude resolution of the trace
    divided by the speed of the error there (``amplitude / |e'|``: a flat crossing is hard
    to place). The rise time adds the tolerances of its two crossings; the overshoot is
    uncertain by ``amplitude``, the percent overshoot by ``100 amplitude / e0``.

    Parameters
    ----------
    response : Response
        The exact step response (from rest).
    band : float
        Settling band, absolute (> 0).
    amplitude : float
        Amplitude resolution of the trace, error units (> 0).
    time : float
        Time resolution of the chart, time units (> 0).

    Returns
    -------
    dict of str to float
        Keys ``Td, Tr, Ts_first_entry, Ts_settled, overshoot, overshoot_percent``.

    References
    ----------
    Hopkins 1964, Section II.B.2 (definitions before Table 10; timing marks of Figs. 18-26).

    Examples
    --------
    >>> from nlservo.hopkins import hopkins_responses
    >>> r = hopkins_responses(0.8, 1.0, 0.14)["linear"]
    >>> tol = reading_tolerance(r)
    >>> round(tol["Td"], 3), round(tol["overshoot"], 3)
    (0.075, 0.01)
    """
    band = _positive("band", band)
    amplitude = _positive("amplitude", amplitude)
    time = _positive("time", time)
    e0 = float(response.e_at(0.0))
    if e0 == 0.0:
        raise ValueError("the response must start from a non-zero error (a step)")
    m = response.metrics(band)

    def at(t: float) -> float:
        speed = abs(float(response.edot_at(t)))
        return time + (amplitude / speed if speed > 0 else math.inf)

    def crossing(frac: float) -> float:
        hits = response.crossings(frac * e0, direction=-1 if e0 > 0 else 1)
        return float(hits[0])

    return {
        "Td": at(m.delay_time),
        "Tr": at(crossing(0.9)) + at(crossing(0.1)),
        "Ts_first_entry": at(m.first_entry_time),
        "Ts_settled": at(m.settling_time),
        "overshoot": amplitude,
        "overshoot_percent": 100.0 * amplitude / abs(e0),
    }
