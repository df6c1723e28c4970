"""The non-piecewise-linear circuit loop: static curves in the loop."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from nlservo import Relay
from nlservo.hardware import (
    Diode,
    OnOffDeadZone,
    OpAmp,
)


def test_static_curve_knots_monotone():
    from nlservo.hardware import StaticCurve

    x = np.linspace(-1, 1, 2001)
    steep = StaticCurve(
        lambda v: np.tanh(v / 1e-6), x_range=1.0, n=101, knots=np.linspace(-1e-5, 1e-5, 201)
    )
    pchip = StaticCurve(
        lambda v: np.tanh(v / 1e-6),
        x_range=1.0,
        n=101,
        knots=np.linspace(-1e-5, 1e-5, 201),
        monotone=True,
    )
    y = np.array([pchip(v) for v in x])
    assert np.all(np.diff(y) >= 0) and np.max(np.abs(y)) <= 1.0
    assert abs(pchip(5e-7) - math.tanh(0.5)) < 2e-3
    assert abs(steep(0.5) - 1.0) < 1e-9
    with pytest.raises(ValueError, match="^knots must lie"):
        StaticCurve(np.sign, x_range=1.0, knots=[2.0])


def test_onoff_deadzone_curve_in_loop_reduces_to_ideal():
    """The Fig. 15 element, tabulated with knots, oscillates like the ideal dead-zone relay."""
    from nlservo import simulate
    from nlservo.hardware import StaticCurve, simulate_circuit

    nmp = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    d, v = 0.1, 10.0
    g = np.geomspace(1e-9, 0.05, 200)
    knots = np.concatenate([c + s * g for c in (-d, d) for s in (-1.0, 1.0)])
    fine = Diode().scaled(1e-3)
    odz = OnOffDeadZone(v, d * v, amp=OpAmp(1e9), diode=fine, bias_resistance=0.0)
    curve = StaticCurve(odz, 6.0, scale_in=v, scale_out=v, knots=knots, monotone=True)
    osc = simulate_circuit(nmp, curve, r=0.0, t_end=40.0, x0=(0.0, 0.5)).oscillation()
    ideal = simulate(nmp, Relay(1.0, deadzone=d), r=0.0, t_end=40.0, x0=[0.0, 0.5]).oscillation()
    assert osc.frequency == pytest.approx(ideal.frequency, rel=1e-4)


@pytest.mark.parametrize("monotone", [False, True])
def test_static_curve_scalar_evaluation_is_scipys_bit_for_bit(monotone):
    # the per-call scalar evaluator replaces float(spline(e)): same interval, same sums
    from nlservo.hardware import DiodeLimiter, StaticCurve

    knots = np.linspace(-0.21, -0.19, 41)
    curve = StaticCurve(
        DiodeLimiter(2.0), x_range=0.6, n=301, scale_in=10.0, scale_out=10.0,
        knots=knots, monotone=monotone,
    )  # fmt: skip
    rng = np.random.default_rng(11)
    pts = np.concatenate([rng.uniform(-0.6, 0.6, 5000), curve._spline.x, knots + 1e-17])
    got = np.array([curve(float(p)) for p in pts])
    np.testing.assert_array_equal(got, curve._spline(pts))
    assert curve(0.7) == curve._ends[1] + curve._ends[3] * (0.7 - 0.6)  # linear beyond the table


def test_circuit_response_vector_queries_match_the_scalar_ones():
    from nlservo.hardware import ComparatorElement, RegenerativeComparator, simulate_circuit

    comp = RegenerativeComparator.schmitt(10.0, 3.0)
    el = ComparatorElement(comp, 10.0, 1e-3)
    resp = simulate_circuit(
        control.tf([1.0], [1.0, 1.0]), el, r=0.0, t_end=6.0, method="Radau", rtol=1e-7, atol=1e-9
    )
    assert len(resp.pieces) == 1 and resp.pieces[0][4].size > 50
    t = np.concatenate([np.linspace(0.0, 6.0, 301), resp.pieces[0][4][::7]])
    states = resp.states_at(t)
    assert states.shape == (2, t.size)
    np.testing.assert_allclose(
        states, np.array([resp.state_at(tk) for tk in t]).T, rtol=0, atol=1e-15
    )
    e_scalar = np.array([resp._scalar(tk, "e") for tk in t])
    np.testing.assert_allclose(resp.e_at(t), e_scalar, rtol=0, atol=1e-15)
    # the element's scalar output is the comparator's np.clip output
    for z in (-25.0, -0.7, 0.0, 0.3, 1.0, 40.0):
        assert el.output(0.0, np.array([z]), 0) == float(comp.output(z)) / 10.0


def test_crossings_from_the_shared_grid_samples_match_scalar_sampling():
    from nlservo.hardware import DiodeLimiter, StaticCurve, simulate_circuit

    curve = StaticCurve(DiodeLimiter(10.0), x_range=6.0, scale_in=10.0, scale_out=10.0)
    nmp = control.tf([-4.0, 4.0], [1.0, 2.0, 1.0])
    resp = simulate_circuit(nmp, curve, r=0.0, t_end=60.0, x0=[0.0, 0.5])
    osc = resp.oscillation()
    up = resp.crossings(0.0, direction=+1, after=30.0)
    assert up.size >= 5 and (30.0, 60.0) in resp._grid_cache  # one sampling, reused
    # the grid samples equal scalar evaluation, so the bracketing and the roots are unchanged
    t, _, e = resp._grid_e(30.0, 60.0)
    np.testing.assert_allclose(e, [resp._scalar(tk, "e") for tk in t], rtol=0, atol=1e-15)
    for tc in up:
        assert abs(resp._scalar(tc, "e")) < 1e-12
    assert osc.period == pytest.approx(float(np.diff(up)[-1]), rel=1e-3)


def test_vectorised_queries_equal_the_point_by_point_ones():
    # u_at / edot_at on an array: one interpolant call per piece, the element point by point
    # in its piece's mode; the same values as the scalar queries (to rounding in c x)
    import control

    from nlservo.hardware import (
        ComparatorElement,
        DiodeLimiter,
        LatchedCurve,
        RegenerativeComparator,
        StaticCurve,
        simulate_circuit,
    )

    soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    G = control.tf([1], [1, 1.6, 0])
    latched = simulate_circuit(G, LatchedCurve(soft, 0.5, 0.2), r=1.0, t_end=20.0)
    assert len(latched.pieces) >= 2  # the modes change along the response
    comp = RegenerativeComparator.schmitt(10.0, 1.0)
    loop = simulate_circuit(
        control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]),
        ComparatorElement(comp, 10.0, 1e-3),
        r=0.0,
        t_end=6.0,
        method="Radau",
        rtol=1e-7,
        atol=1e-9,
    )
    for resp, t_end in ((latched, 20.0), (loop, 6.0)):
        t = np.linspace(0.0, t_end, 1201)
        for query in (resp.u_at, resp.edot_at):
            vec = query(t)
            pointwise = np.array([query(float(tk)) for tk in t])
            assert vec.shape == t.shape
            np.testing.assert_allclose(vec, pointwise, rtol=0, atol=1e-13)
        assert isinstance(resp.edot_at(1.0), float)


def test_search_grid_is_linspace_between_the_steps():
    # the batched grid against np.linspace(a, b, 9)[:-1] per pair of neighbours, piece by piece
    from nlservo.hardware._loop import CircuitResponse

    rng = np.random.default_rng(3)
    for _ in range(50):
        cuts = np.sort(rng.uniform(0.0, 10.0, 2))
        pieces = []
        for a, b in zip(np.r_[0.0, cuts], np.r_[cuts, 10.0], strict=True):
            steps = np.sort(np.r_[a, rng.uniform(a, b, rng.integers(1, 60)), b])
            pieces.append((a, b, None, 0, steps))
        resp = CircuitResponse(
            A=np.zeros((1, 1)), B=np.zeros((1, 1)), C=np.zeros((1, 1)), element=None, r=0.0,
            t_end=10.0, pieces=pieces,
        )  # fmt: skip
        lo, hi = np.sort(rng.uniform(-1.0, 11.0, 2))
        ref = []
        for p in pieces:
            a, b = max(p[0], lo), min(p[1], hi)
            if b <= a:
                continue
            pts = np.unique(np.r_[a, b, p[4][(p[4] >= a) & (p[4] <= b)]])
            parts = [np.linspace(u, v, 9)[:-1] for u, v in zip(pts[:-1], pts[1:], strict=True)]
            ref.append(np.concatenate([*parts, pts[-1:]]))
        expected = np.unique(np.concatenate(ref)) if ref else np.zeros(0)
        np.testing.assert_array_equal(resp._grid(lo, hi), expected)
