"""Hopkins' Eq. 10 (``traversal_time``) and the vectorised phase curve against closed forms.

The saturated servo ``1 / (s (s + 2 zeta))`` behind a unit-slope amplifier saturating at L,
stepped from rest at ``e0 > L``, obeys in closed form (derived by hand):

- saturated (``e > L``): ``e'' + 2 zeta e' = -L``, so
  ``e(t) = e0 - L (t / (2 zeta) - (1 - exp(-2 zeta t)) / (4 zeta^2))``,
  ``e'(t) = -L (1 - exp(-2 zeta t)) / (2 zeta)``;
- linear (``|e| < L``), for ``zeta = 1``: ``e'' + 2 e' + e = 0`` from ``(L, v_L)`` at ``t_L``,
  so ``e(t_L + s) = (L + (L + v_L) s) exp(-s)``.

The times where ``e`` takes a value are the roots of these closed forms; Eq. 10 must give their
differences. An independent quadrature (QAWS, :func:`scipy.integrate.quad` with the algebraic
weight ``(e0 - e)^(-1/2)`` for the start from rest) checks the area itself.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from plants import hopkins
from scipy.integrate import quad
from scipy.optimize import brentq

from nlservo import (
    HysteresisLimiter,
    Saturation,
    one_reversal,
    phase_curve,
    simulate,
    time_optimal,
    traversal_time,
)
from nlservo._lti import AffineFlow

L = 0.5


def _saturated_e(t: float, zeta: float, e0: float) -> float:
    a = 2.0 * zeta
    return e0 - L * (t / a - (1.0 - math.exp(-a * t)) / (a * a))


def _saturated_edot(t: float, zeta: float) -> float:
    a = 2.0 * zeta
    return -L * (1.0 - math.exp(-a * t)) / a


def _saturated_time(e: float, zeta: float, e0: float) -> float:
    """Closed-form time at which the saturated arc reaches ``e`` (L <= e < e0)."""
    if e == e0:
        return 0.0
    return brentq(lambda t: _saturated_e(t, zeta, e0) - e, 0.0, 100.0, xtol=1e-15, rtol=1e-15)


def _critically_damped_time(e: float, e0: float) -> float:
    """Closed-form time at which the zeta = 1 servo reaches ``e`` in the linear region."""
    t_l = _saturated_time(L, 1.0, e0)
    v_l = _saturated_edot(t_l, 1.0)
    s = brentq(lambda s: (L + (L + v_l) * s) * math.exp(-s) - e, 0.0, 50.0, xtol=1e-15)
    return t_l + s


@pytest.fixture(scope="module")
def saturated_1():
    return simulate(hopkins(1.0), Saturation(L), r=1.0, t_end=25.0)


def test_eq10_equals_closed_form_times_saturated_and_linear(saturated_1):
    """Through the saturation kink at e = L into the linear region, from rest."""
    resp = saturated_1
    for e2 in (0.9, 0.6, L, 0.3, 0.05, 0.01):
        t_ref = _saturated_time(e2, 1.0, 1.0) if e2 >= L else _critically_damped_time(e2, 1.0)
        assert traversal_time(resp, 1.0, e2) == pytest.approx(t_ref, abs=1e-12)
    # between two interior errors, on either side of the kink, both ways
    t_ref = _critically_damped_time(0.2, 1.0) - _saturated_time(0.8, 1.0, 1.0)
    assert traversal_time(resp, 0.8, 0.2) == pytest.approx(t_ref, abs=1e-12)
    assert traversal_time(resp, 0.2, 0.8) == pytest.approx(-t_ref, abs=1e-12)
    assert traversal_time(resp, 0.7, 0.7) == 0.0


def _rest_distance(t: float, zeta: float) -> float:
    """``e0 - e(t)`` on the saturated arc without cancellation: ``L (x + expm1(-x)) / a^2``,
    ``x = a t``, by its series for small ``x``."""
    a = 2.0 * zeta
    x = a * t
    if x < 0.1:
        phi = sum((-x) ** k / math.factorial(k) for k in range(2, 22))
    else:
        phi = x + math.expm1(-x)
    return L * phi / (a * a)


def test_eq10_against_an_independent_quadrature():
    """Adaptive Gauss-Kronrod quadrature of ``de / |e'|`` on the saturated arc in the variable
    ``sigma = sqrt(e0 - e)`` (in which ``2 sigma / |e'|`` is analytic at the start from rest),
    with ``e'`` from the closed form and the time from ``e0 - e`` computed without
    cancellation: accurate to rounding near the rest, unlike any evaluation through ``e``."""
    zeta, e0 = 0.8, 1.2
    resp = simulate(hopkins(zeta), Saturation(L), r=e0, t_end=20.0)

    def h(sigma: float) -> float:
        if sigma == 0.0:
            return math.sqrt(2.0 / L)  # e0 - e ~ L t^2 / 2 and |e'| ~ L t
        delta = sigma * sigma
        t = brentq(lambda t: _rest_distance(t, zeta) - delta, 0.0, 100.0, xtol=1e-300)
        return 2.0 * sigma / -_saturated_edot(t, zeta)

    ref, err = quad(h, 0.0, math.sqrt(e0 - L), epsabs=1e-13, epsrel=1e-13, limit=200)
    assert err < 1e-12
    assert ref == pytest.approx(_saturated_time(L, zeta, e0), abs=1e-13)  # the test's own check
    assert traversal_time(resp, e0, L) == pytest.approx(ref, abs=1e-12)
    assert traversal_time(resp, e0, 0.7) == pytest.approx(
        quad(h, 0.0, math.sqrt(e0 - 0.7), epsabs=1e-13, epsrel=1e-13)[0], abs=1e-12
    )
    assert traversal_time(resp, e0, L, method="adaptive") == pytest.approx(ref, abs=1e-9)


def test_eq10_close_to_the_rest_points():
    """Starting just below the initial rest, or stopping just short of the turning point, the
    integrand is nearly singular at one end of its piece: still the crossing times."""
    resp = simulate(hopkins(0.3), Saturation(L), r=1.0, t_end=25.0)
    t_turn = float(resp.crossings_of_rate(0.0, after=0.0)[0])
    e_turn = float(resp.e_at(t_turn))
    for d in (1e-2, 1e-4, 1e-6):
        t1 = float(resp.crossings(1.0 - d, -1)[0])
        t2 = float(resp.crossings(e_turn + d, -1)[0])
        assert traversal_time(resp, 1.0 - d, 0.2) == pytest.approx(
            float(resp.crossings(0.2, -1)[0]) - t1, abs=1e-12
        )
        assert traversal_time(resp, 1.0 - d, e_turn + d) == pytest.approx(t2 - t1, abs=1e-12)


@pytest.mark.parametrize(
    ("element", "zeta"),
    [(Saturation(L), 0.5), (HysteresisLimiter(L, 0.11), 1.0), (HysteresisLimiter(L, 0.06), 0.5)],
)
def test_eq10_equals_crossing_times_with_switchings(element, zeta):
    """Hopkins' servos of Figs. 28-31: the area is the crossing time of the band to rounding,
    48 and 96 nodes per smooth piece agree, and the adaptive quadrature agrees."""
    resp = simulate(hopkins(zeta), element, r=1.0, t_end=25.0)
    cross = float(resp.crossings(0.05, -1)[0])
    area = traversal_time(resp, 1.0, 0.05)
    assert area == pytest.approx(cross, abs=1e-12)
    assert traversal_time(resp, 1.0, 0.05, nodes=96) == pytest.approx(area, abs=1e-11)
    assert traversal_time(resp, 1.0, 0.05, method="adaptive") == pytest.approx(area, abs=1e-9)


def test_eq10_up_to_the_turning_point():
    """The run of an underdamped servo ends at rest (the overshoot): 1/e' is singular at both
    ends, and the area is the time of the turning point."""
    resp = simulate(hopkins(0.3), Saturation(L), r=1.0, t_end=25.0)
    t_turn = float(resp.crossings_of_rate(0.0, after=0.0)[0])
    e_turn = float(resp.e_at(t_turn))
    assert e_turn < 0  # it overshoots
    assert traversal_time(resp, 1.0, e_turn) == pytest.approx(t_turn, abs=1e-11)
    t_half = float(resp.crossings(0.0, -1)[0])
    assert traversal_time(resp, 0.0, e_turn) == pytest.approx(t_turn - t_half, abs=1e-11)


def test_eq10_on_optimal_and_chained_responses():
    res = time_optimal(hopkins(1.0), L, 1.0)
    for e2 in (0.6, 0.3, 0.05):
        t_ref = float(res.crossings(e2, -1)[0])
        assert traversal_time(res, 1.0, e2) == pytest.approx(t_ref, abs=1e-12)
    plant3 = control.tf([0.56], [1, 3.3, 2.52, 0])
    chain = one_reversal(plant3, L, 1.0).response
    t_ref = float(chain.crossings(0.05, -1)[0])
    # relative degree 3: from rest e0 - e ~ t^3, so 1/e' ~ (e0 - e)^(-2/3) (the I_s(3, 2)
    # substitution); the flat start costs accuracy: ~1e-10
    assert traversal_time(chain, 1.0, 0.05) == pytest.approx(t_ref, abs=1e-9)
    resp3 = simulate(plant3, HysteresisLimiter(L, 0.125), r=1.0)
    for e2 in (0.5, 0.05):
        t_ref = float(resp3.crossings(e2, -1)[0])
        assert traversal_time(resp3, 1.0, e2) == pytest.approx(t_ref, abs=1e-9)


@given(
    a=st.floats(0.011, 0.999, allow_nan=False),
    b=st.floats(0.011, 0.999, allow_nan=False),
)
@settings(max_examples=25, deadline=None)
def test_eq10_is_the_difference_of_crossing_times(saturated_1, a, b):
    resp = saturated_1
    t_a, t_b = (float(resp.crossings(v, -1)[0]) for v in (a, b))
    assert traversal_time(resp, a, b) == pytest.approx(t_b - t_a, abs=1e-12)
    # additivity through a third point
    m = 0.5 * (a + b)
    total = traversal_time(resp, a, m) + traversal_time(resp, m, b)
    assert total == pytest.approx(traversal_time(resp, a, b), abs=1e-12)


def test_traversal_time_bad_input(saturated_1):
    with pytest.raises(ValueError, match="method"):
        traversal_time(saturated_1, 1.0, 0.05, method="simpson")
    with pytest.raises(ValueError, match="nodes"):
        traversal_time(saturated_1, 1.0, 0.05, nodes=1)
    with pytest.raises(ValueError, match="nodes"):
        traversal_time(saturated_1, 1.0, 0.05, nodes=2.5)
    with pytest.raises(ValueError, match="e2 must lie in the first monotone run"):
        traversal_time(saturated_1, 1.0, -0.5)


def test_phase_curve_vectorised_against_crossings():
    """All points at once, including the ends of the run and the values at the switchings."""
    resp = simulate(hopkins(1.0), HysteresisLimiter(L, 0.11), r=1.0, t_end=25.0)
    t_sw = np.array([ev.time for ev in resp.events])
    e_sw = np.asarray(resp.e_at(t_sw))
    e = np.r_[1.0, np.linspace(0.999, 0.02, 97), e_sw]
    t = np.r_[0.0, [float(resp.crossings(v, -1)[0]) for v in e[1 : -e_sw.size]], t_sw]
    np.testing.assert_allclose(phase_curve(resp, e), resp.edot_at(t), rtol=1e-12, atol=1e-15)
    # the time-optimal trajectory ends at rest at the origin
    res = time_optimal(hopkins(1.0), L, 1.0)
    v = phase_curve(res, [0.0, 0.3, 1.0])
    assert v[0] == pytest.approx(0.0, abs=1e-12) and v[2] == 0.0
    assert v[1] == pytest.approx(res.edot_at(float(res.crossings(0.3, -1)[0])), rel=1e-12)
    assert phase_curve(res, []).size == 0


def test_optimal_result_builds_each_flow_once():
    """TimeOptimalResult keeps one AffineFlow per control value; states are unchanged."""
    res = time_optimal(control.tf([1], [1, 0, 0]), 1.0, 1.0)
    assert res._flow(1.0) is res._flow(1.0)
    t = np.linspace(0.0, 2.0, 9)
    first, again = res.states(t), res.states(t)
    np.testing.assert_array_equal(first, again)
    fresh = AffineFlow(res.plant.A, res.plant.B * 1.0).states(res.node_states[0], t[t < 1.0])
    np.testing.assert_array_equal(first[t < 1.0], fresh)


@pytest.mark.parametrize("element", [Saturation(L), HysteresisLimiter(L, 0.15)])
def test_e_and_rate_is_e_at_and_edot_at_to_the_bit(element):
    """The Newton iteration's one-evaluation (e, e') is the pair e_at, edot_at return
    (simulated and time-optimal responses)."""
    from nlservo._phaseplane import _e_and_rate

    resp = simulate(hopkins(0.8), element, r=1.0, t_end=12.0)
    rng = np.random.default_rng(3)
    for t in (np.sort(rng.uniform(0, 12.0, 40)), rng.uniform(0, 12.0, 40), np.array([2.5])):
        e, ed = _e_and_rate(resp, t)
        assert np.array_equal(e, resp.e_at(t)) and np.array_equal(ed, resp.edot_at(t))
    opt = time_optimal(hopkins(0.8), L, 1.0)  # a time-optimal result: its own states, once
    t = np.linspace(0.0, opt.t_end, 17)
    e, ed = _e_and_rate(opt, t)
    assert np.array_equal(e, opt.e_at(t)) and np.array_equal(ed, opt.edot_at(t))


def test_optimal_results_share_flows_with_the_same_values():
    """Two solves on one plant and level share each control value's flow (built once), and
    its states are those of a freshly built flow, to the bit."""
    plant = control.tf([1], [1, 1.6, 0])
    a, b = time_optimal(plant, L, 1.0), time_optimal(plant, L, 2.0)
    assert a._flow(L) is b._flow(L)
    t = np.linspace(0.0, 3.0, 13)
    fresh = AffineFlow(a.plant.A, a.plant.B * L)
    for res in (a, b):
        np.testing.assert_array_equal(
            res._flow(L).states(res.node_states[0], t), fresh.states(res.node_states[0], t)
        )
