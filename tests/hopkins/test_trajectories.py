"""The shared trajectory helpers: the vectorised root scan against the scalar one and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nlservo.hopkins import linear_overshoot, phase_plane_construction, scaling_construction
from nlservo.hopkins._trajectories import (
    _cross2,
    _grid_values,
    _lin_flow,
    _root_in,
    _TwoWayFlow,
)


def _scalar_only(f):
    """``f`` refusing arrays (float() of one), as a scalar-only caller's function does."""
    return lambda t: float(f(float(t)))


def _ray_cross(zeta: float, e0: float, ray: tuple[float, float]):
    """Point b's function: trajectory 3 from ``(e0, 0)`` against the ray through ``ray``."""
    lin = _TwoWayFlow(_lin_flow(zeta))
    x0 = np.array([e0, 0.0])
    return lambda t: _cross2(lin.state(x0, t), ray)


def test_two_way_state_array_form_is_states_transposed():
    lin = _TwoWayFlow(_lin_flow(0.8))
    x0 = np.array([1.0, -0.2])
    t = np.array([-2.5, -0.1, 0.0, 0.3, 4.0, 70.0])
    cols = lin.state(x0, t)
    assert cols.shape == (2, t.size)
    assert np.array_equal(cols, lin.states(x0, t).T)
    for k, tk in enumerate(t):  # the scalar form: the same single-offset evaluation
        assert np.array_equal(lin.state(x0, float(tk)), lin.states(x0, np.array([tk]))[0])
        assert np.allclose(lin.state(x0, float(tk)), cols[:, k], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("zeta", [0.3, 0.6, 0.8, 0.95, 1.0, 1.2, 1.6, 2.5])
@pytest.mark.parametrize("ray", [(0.5, -0.3), (0.5, -0.15), (0.2, -0.8), (-0.1, 0.05)])
def test_vectorised_scan_gives_the_scalar_root_exactly(zeta, ray):
    f = _ray_cross(zeta, 1.0, ray)
    hi = math.pi / math.sqrt(1 - zeta * zeta) if zeta < 1 else 60.0 / zeta
    grid = np.linspace(1e-12, hi, 401)
    vec = _grid_values(f, grid)
    ref = np.array([f(float(t)) for t in grid])
    # the same signs (the same bracket), the values to rounding
    assert np.array_equal(np.sign(vec), np.sign(ref))
    assert np.allclose(vec, ref, rtol=1e-12, atol=1e-15 * np.max(np.abs(ref)))
    assert _root_in(f, 1e-12, hi) == _root_in(_scalar_only(f), 1e-12, hi)


@pytest.mark.parametrize(
    ("zeta", "e0", "overshoot"),
    [(0.3, 0.8, 0.05), (0.5, 1.0, None), (0.6, 2.0, None), (0.8, 1.0, 0.05), (0.95, 2.0, 0.05)],
)
def test_point_b_against_closed_form(zeta, e0, overshoot):
    # trajectory 3, e = e0 exp(-zeta t) (cos wt + zeta/w sin wt), e' = -(e0/w) exp(-zeta t) sin wt,
    # meets the ray through (a_e, a_v) where tan wt = -w a_v / (zeta a_v + a_e)
    target = linear_overshoot(zeta, e0) if overshoot is None else overshoot
    fig3 = phase_plane_construction(zeta, 0.5, e0, target)
    w = math.sqrt(1 - zeta * zeta)
    ae, av = fig3.a.e, fig3.a.edot
    t_b = math.atan2(-w * av, zeta * av + ae) / w
    assert fig3.b.t == pytest.approx(t_b, rel=1e-13, abs=1e-13)
    decay = e0 * math.exp(-zeta * t_b)
    assert fig3.b.e == pytest.approx(decay * (math.cos(w * t_b) + zeta / w * math.sin(w * t_b)))
    assert fig3.b.edot == pytest.approx(-decay / w * math.sin(w * t_b), rel=1e-12)


def test_root_in_closed_forms_and_fallback():
    # a vectorised f (np.cos) and a scalar-only one (math.cos): the same root, arccos(0.3)
    r_vec = _root_in(lambda t: np.cos(t) - 0.3, 0.0, 3.0)
    r_sc = _root_in(lambda t: math.cos(t) - 0.3, 0.0, 3.0)
    assert r_vec == r_sc
    assert r_vec == pytest.approx(math.acos(0.3), rel=0, abs=4e-16)
    # the first root, not any: cos(t) = 0 at pi/2, 3 pi/2, ...
    assert _root_in(np.cos, 0.0, 10.0) == pytest.approx(math.pi / 2, abs=4e-16)
    assert _root_in(lambda t: np.cos(t) + 2.0, 0.0, 10.0) is None
    # a root on a grid point is returned exactly
    assert _root_in(lambda t: t - 0.75, 0.0, 3.0) == 0.75


def test_vectorised_rounding_cannot_move_the_bracket():
    # the array call differs from the scalar one by a rounding-level amount that flips the
    # sign at a grid point that is a root: the scalar value is used there
    grid = np.linspace(0.0, 3.0, 401)
    c = float(grid[137])

    def f(t):
        return t - c + 1e-18 if np.ndim(t) else t - c

    assert _grid_values(f, grid)[137] == 0.0
    assert _root_in(f, 0.0, 3.0) == c
    # an array call that is not the same function (its ends disagree): point by point
    g = lambda t: np.full(np.shape(t), 5.0) if np.ndim(t) else t - c  # noqa: E731
    assert np.array_equal(_grid_values(g, grid), grid - c)
    assert _root_in(g, 0.0, 3.0) == c


def test_scaling_construction_roots_unchanged_by_the_vectorised_scan(monkeypatch):
    # the scaling construction scans forwards and (overdamped, backwards) over negative times;
    # with the scan forced point by point its numbers are the same to the last bit
    from nlservo.hopkins import _scaling

    cases = [
        (0.8, 0.8, 0.14),
        (1.0, 1.0, 0.14),
        (1.0, 0.8, 0.3),
        (1.2, 2.0, None),
        (2.0, 1.0, None),
    ]
    fast = [scaling_construction(*c) for c in cases]
    monkeypatch.setattr(
        _scaling, "_root_in", lambda f, lo, hi, n=400: _root_in(_scalar_only(f), lo, hi, n)
    )
    slow = [scaling_construction(*c) for c in cases]
    assert fast[1].ray_point.t < 0  # the backwards scan
    for a, b in zip(fast, slow, strict=True):
        assert (a.ray_point, a.ratio, a.time_shift) == (b.ray_point, b.ratio, b.time_shift)


@pytest.mark.parametrize("zeta", [0.05, 0.5, 0.8, 1.0, 1.6])
def test_two_way_scalar_state_is_the_batched_one_to_the_bit(zeta):
    """The one-offset path (AffineFlow.state, forwards and backwards) gives the bits of the
    batched states at that offset, on the linear and the saturated flows."""
    from nlservo.hopkins._trajectories import _sat_flow

    rng = np.random.default_rng(7)
    offsets = [0.0, -0.0, 1e-12, -1e-12, *rng.uniform(-30.0, 30.0, 60), 200.0, -15.0]
    for flow in (_TwoWayFlow(_lin_flow(zeta)), _TwoWayFlow(_sat_flow(zeta, 0.5))):
        for x0 in (np.array([1.0, 0.0]), np.array([-0.05, 0.3])):
            for t in offsets:
                assert np.array_equal(flow.state(x0, t), flow.states(x0, np.array([t]))[0])


def test_overshoot_neighbourhood_and_pell_b_unchanged_by_the_vectorised_scan(monkeypatch):
    # time_near_overshoot and graphical_b_to_overshoot scan a grid in one call; forced point
    # by point (their functions given scalars only) the roots are the same to the last bit
    from nlservo.hopkins import _fig3, _graphical, graphical_b_to_overshoot

    def run():
        near = [
            phase_plane_construction(z, 0.5, 1.0, os).time_near_overshoot(r)
            for z, os in ((0.5, 0.2), (0.8, 0.05))
            for r in (0.01, 0.003)
        ]
        pell = [
            graphical_b_to_overshoot(z, 0.5, 1.0, step=0.4, center=c)
            for z in (0.5, 0.8)
            for c in ("midpoint", "chord", "start")
        ]
        return near, pell

    fast = run()
    scalar = lambda f, lo, hi, n=400: _root_in(_scalar_only(f), lo, hi, n)  # noqa: E731
    monkeypatch.setattr(_fig3, "_root_in", scalar)
    monkeypatch.setattr(_graphical, "_root_in", scalar)
    slow = run()
    assert fast == slow
    assert all(v is not None for v in fast[1])


def test_meets_trajectory3_unchanged_by_the_vectorised_scan(monkeypatch):
    # the scan for trajectory 1 meeting trajectory 3 evaluates its 801 points in one call
    # (Newton on the batched states); point by point (two Brent searches per point, as before)
    # the meeting points are the same to the last bit
    from nlservo.hopkins import _fig3

    # the book's case (zeta = 0.5, e0 = 1), a light and a heavy damping, small and large steps
    cases = [(0.5, 1.0), (0.3, 0.6), (0.95, 1.6)]

    def run():
        out = []
        for z, e0 in cases:
            try:  # Hopkins' zeta = 0.5 criterion: the linear system's overshoot
                c = phase_plane_construction(z, 0.5, e0, linear_overshoot(z, e0))
            except ValueError:
                continue
            out.append(c.meets_trajectory3())
        return out

    fast = run()
    assert len(fast) == len(cases)
    monkeypatch.setattr(_fig3, "_grid_values", lambda f, g: np.array([f(float(x)) for x in g]))
    assert run() == fast
