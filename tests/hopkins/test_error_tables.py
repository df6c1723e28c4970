"""Tables 1-9 (e/e0 against time) against the exact responses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from nlservo import Saturation
from nlservo.data import load_errata, load_table
from nlservo.hopkins import (
    compare_with_table,
    fit_dropout,
    fit_time_scale,
    graphical_bounds,
    graphical_error,
    hopkins_elements,
    hopkins_responses,
    printed_crossing_time,
)


@dataclass
class _Const:
    value: float

    def e_at(self, t):
        return self.value


def test_compare_with_table_by_hand():
    t = load_table("hopkins1964", 1)
    resp = {s: _Const(0.5) for s in ("uncompensated", "compensated", "linear")}
    cmp = compare_with_table(t, resp, 1.0, bound=0.3)
    cells = [c for c in cmp.cells if c.system == "linear"]
    printed = t.where(system="linear").column("e_over_e0")
    np.testing.assert_allclose([c.deviation for c in cells], printed - 0.5)
    s = {x.system: x for x in cmp.series()}["linear"]
    assert s.max_abs == pytest.approx(np.max(np.abs(printed - 0.5)))
    assert s.rms == pytest.approx(np.sqrt(np.mean((printed - 0.5) ** 2)))
    assert s.n_beyond == int(np.sum(np.abs(printed - 0.5) > 0.3))
    html = cmp._repr_html_()  # the book's one table renderer: cells, then the per-series summary
    assert html.count('class="nls-table"') == 2
    assert html.count("<tr>") == (1 + len(cmp.cells)) + (1 + len(cmp.series()))
    with pytest.raises(ValueError, match="missing"):
        compare_with_table(t, {"linear": _Const(0.0)}, 1.0, bound=0.1)
    with pytest.raises(ValueError, match="bound must"):
        compare_with_table(t, resp, 1.0, bound=0.0)


def test_compare_with_table_flags_errata():
    t = load_table("hopkins1964", 7)
    resp = hopkins_responses(0.5, 1.0, 0.215)
    cmp = compare_with_table(t, resp, 1.0, bound=0.07, errata=load_errata())
    flagged = [c for c in cmp.cells if c.flag == "erratum"]
    # the lost minus signs of the uncompensated column and the 0.67 of the linear one
    assert {(c.system, c.T) for c in flagged} >= {("uncompensated", 3.6), ("linear", 1.2)}
    assert all(c.likely for c in flagged)
    assert cmp.max_abs < max(abs(c.deviation) for c in cmp.cells)


def test_exact_responses_are_close_to_the_printed_linear_columns():
    # Hopkins' linear columns are graphical: about 0.02 from the exact curve, never 0.05
    for n, zeta in [(1, 0.8), (4, 1.0)]:
        t = load_table("hopkins1964", n)
        cmp = compare_with_table(t, hopkins_responses(zeta, 1.0, 0.1), 1.0, bound=0.05)
        s = {x.system: x for x in cmp.series()}["linear"]
        assert 0.005 < s.max_abs < 0.03


def test_fit_dropout_validation():
    with pytest.raises(ValueError, match="same length"):
        fit_dropout([0.0], [1.0], 0.8, 1.0)


def test_graphical_bounds_per_system():
    t = load_table("hopkins1964", 1)
    resp = hopkins_responses(0.8, 1.0, 0.14)
    b = graphical_bounds(t, resp)
    # the start-centre construction dominates; the exact response itself is not a bound
    for s, v in b.items():
        T = t.where(system=s).column("T")
        err = graphical_error(0.8, hopkins_elements(0.5, 0.14)[s], 1.0, T, response=resp[s])
        assert v == pytest.approx(err.max() + 0.005)
    fine = graphical_bounds(t, resp, step=0.05, rounding=0.0)
    assert all(fine[s] < b[s] / 3 for s in b)
    with pytest.raises(ValueError, match="rounding must be"):
        graphical_bounds(t, resp, rounding=-1)


def test_printed_crossing_time():
    assert printed_crossing_time([0, 1, 2], [1.0, 0.6, 0.2], 0.4) == pytest.approx(1.5)
    assert printed_crossing_time([0, 1], [0.1, 0.0], 0.2) == 0.0
    with pytest.raises(ValueError, match="never falls"):
        printed_crossing_time([0, 1], [1.0, 0.9], 0.5)


def test_fit_time_scale_recovers_a_factor():
    rng = np.random.default_rng(7)
    e = rng.uniform(1, 6, 30)
    k, before, after = fit_time_scale(1.04 * e, e)
    assert k == pytest.approx(1.04) and after < 1e-12 < before
    with pytest.raises(ValueError, match="same length"):
        fit_time_scale([1.0], [0.0])


def test_fit_time_lag_and_pell_rule_rms():
    from nlservo.hopkins import fit_time_lag, pell_rule_rms

    r = hopkins_responses(1.0, 1.0, 0.055)["uncompensated"]
    T = np.arange(0.0, 6.0, 0.4)
    fit = fit_time_lag(T, np.asarray(r.e_at(np.clip(T + 0.07, 0, None))), r, 1.0)
    assert abs(fit.lag + 0.07) < 1e-5 and fit.rms_after < 1e-6 < fit.rms_before
    assert fit.deviations.shape == T.shape
    with pytest.raises(ValueError, match="times"):
        fit_time_lag([1.0], [0.5], r, 1.0)
    from nlservo.hopkins import pell_response

    v = pell_response(1.0, Saturation(0.5), 1.0, 0.4, 5.6, center="start").at(T)[0]
    rr = pell_rule_rms(1.0, Saturation(0.5), 1.0, T, v)
    assert min(rr, key=rr.get) == "start" and rr["start"] < 1e-12
    with pytest.raises(ValueError, match="centers"):
        pell_rule_rms(1.0, Saturation(0.5), 1.0, T, v, centers=())
