"""Tables 10-12 (figures of merit) against the exact metrics."""

from __future__ import annotations

import math

import pytest

from nlservo.data import load_table
from nlservo.hopkins import (
    compare_metrics_table,
    hopkins_responses,
    percent_consistency,
)


def test_compare_metrics_table_and_percent_check():
    t = load_table("hopkins1964", 10)
    metrics = {}
    for e0 in (1.0, 0.8, 0.6):
        for s, r in hopkins_responses(0.8, e0, 0.14).items():
            metrics[(s, 0.8, e0)] = r.metrics(0.05)
    first = compare_metrics_table(t, metrics, settling="first_entry")
    settled = compare_metrics_table(t, metrics, settling="settled")
    ts_first = [c for c in first.cells if c.column == "Ts"]
    ts_settled = [c for c in settled.cells if c.column == "Ts"]
    # the compensated rows (overshoot 0.054 > 0.05) separate the two definitions
    assert (
        sum(
            abs(a.recomputed - b.recomputed) > 0.5
            for a, b in zip(ts_first, ts_settled, strict=True)
        )
        == 3
    )
    summ = first.column_summary()
    assert set(summ) == {"Td", "Tr", "Ts", "overshoot", "overshoot_percent"}
    assert all(math.isfinite(v["max_abs"]) for v in summ.values())
    assert percent_consistency(t) == []
    assert [r["row"] for r in percent_consistency(load_table("hopkins1964", 12))] == [5]
    with pytest.raises(ValueError, match="settling must be"):
        compare_metrics_table(t, metrics, settling="last")
    with pytest.raises(ValueError, match="metrics must have"):
        compare_metrics_table(t, {}, settling="settled")


def test_reading_tolerance_and_metrics_with_tolerance():
    from nlservo.hopkins import reading_tolerance

    resp = hopkins_responses(1.0, 1.0, 0.055)
    r = resp["linear"]
    tol = reading_tolerance(r, amplitude=0.01, time=0.05)
    m = r.metrics(0.05)
    assert math.isclose(tol["Td"], 0.05 + 0.01 / abs(float(r.edot_at(m.delay_time))))
    assert tol["Tr"] > 2 * 0.05 and tol["overshoot_percent"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="amplitude"):
        reading_tolerance(r, amplitude=-1)
    t = load_table("hopkins1964", 11).where(e0=1.0)
    metrics = {(s, 1.0, 1.0): x.metrics(0.05) for s, x in resp.items()}
    tols = {(s, 1.0, 1.0): reading_tolerance(x) for s, x in resp.items()}
    cmp = compare_metrics_table(t, metrics, tolerance=tols, time_scale=1.04)
    td = [c for c in cmp.cells if c.column == "Td"]
    assert [round(c.recomputed / 1.04, 2) for c in td] == [1.68, 2.5, 2.5]
    assert all(c.tolerance is not None for c in cmp.cells)
    assert all((c.flag == "beyond") == (abs(c.deviation) > c.tolerance) for c in cmp.cells)
    summ = cmp.column_summary()
    assert summ["Td"]["n_beyond"] == len([c for c in cmp.beyond() if c.column == "Td"])
    assert "tolerance" in cmp._repr_html_()
    with pytest.raises(ValueError, match="time_scale"):
        compare_metrics_table(t, metrics, time_scale=0.0)
