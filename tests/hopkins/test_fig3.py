"""Fig. 3: the dropout point by Hopkins' trajectory-2 rule, against the engine's root finding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from nlservo import HysteresisLimiter, Saturation, dropout_for_overshoot, simulate
from nlservo.hopkins import (
    hopkins_plant,
    linear_overshoot,
    phase_plane_construction,
)


@pytest.mark.parametrize(
    ("zeta", "e0", "overshoot"),
    [(0.8, 1.0, 0.05), (1.0, 1.0, 0.05), (0.8, 0.8, 0.05), (1.5, 2.0, 0.03), (0.5, 1.0, 0.2)],
)
def test_dropout_agrees_with_engine_root_finding(zeta, e0, overshoot):
    # two independent methods: the phase-plane intersection of trajectories 1 and 2, and
    # Brent's method on the overshoot of simulated responses
    fig3 = phase_plane_construction(zeta, 0.5, e0, overshoot)
    d = dropout_for_overshoot(hopkins_plant(zeta), 0.5, e0, overshoot)
    assert abs(fig3.dropout - d) < 1e-8
    m = simulate(hopkins_plant(zeta), HysteresisLimiter(0.5, fig3.dropout), r=e0).metrics()
    assert abs(m.overshoot - overshoot) < 1e-9


@settings(max_examples=15, deadline=None)
@given(
    zeta=st.floats(0.6, 1.6),
    e0=st.floats(0.7, 2.0),
    frac=st.floats(0.05, 0.95),
)
def test_dropout_property(zeta, e0, frac):
    # any overshoot between the uncompensated one and the one of holding saturation to e = 0
    plant = hopkins_plant(zeta)
    lo = simulate(plant, Saturation(0.5), r=e0).metrics().overshoot
    hi = simulate(plant, HysteresisLimiter(0.5, 1e-9), r=e0).metrics().overshoot
    assume(hi - lo > 1e-3)
    target = lo + frac * (hi - lo)
    fig3 = phase_plane_construction(zeta, 0.5, e0, target)
    assert 0 < fig3.dropout < 0.5
    m = simulate(plant, HysteresisLimiter(0.5, fig3.dropout), r=e0).metrics()
    assert abs(m.overshoot - target) < 1e-8


def test_fig3_points_by_definition():
    f = phase_plane_construction(0.8)
    # a and c on trajectory 1, b and the trajectory-3 points against an ODE solver
    sol = solve_ivp(
        lambda t, y: [y[1], -1.6 * y[1] - 0.5],
        (0, 4),
        [1.0, 0.0],
        t_eval=sorted([f.a.t, f.c.t, f.e.t]),
        rtol=1e-12,
        atol=1e-13,
    )
    assert f.a.t < f.e.t < f.c.t
    assert abs(sol.y[0][0] - 0.5) < 1e-9 and abs(sol.y[1][0] - f.a.edot) < 1e-9
    assert abs(sol.y[0][1] - f.e.e) < 1e-9 and abs(sol.y[1][1] - f.e.edot) < 1e-9
    assert abs(sol.y[0][2]) < 1e-9 and abs(sol.y[1][2] - f.c.edot) < 1e-9
    # b lies on the ray O-a and on trajectory 3
    assert abs(f.b.e * f.a.edot - f.b.edot * f.a.e) < 1e-12
    x3 = f.trajectory3([f.b.t])[0]
    assert np.allclose(x3, [f.b.e, f.b.edot], atol=1e-12)
    # trajectory 2 ends at d with zero rate
    x2 = f.trajectory2([f.trajectory2_duration])[0]
    assert np.allclose(x2, [-0.05, 0.0], atol=1e-10)
    assert abs(f.overshoot_time_3 - math.pi / 0.6) < 1e-12
    assert f.b_to_overshoot == pytest.approx(math.pi / 0.6 - f.b.t)
    assert f.e.hopkins() == (-f.e.e, -f.e.edot)


def test_zeta05_criterion_trajectory3():
    # a dropout where trajectory 1 meets trajectory 3 gives the linear system's overshoot
    f = phase_plane_construction(0.5, overshoot=linear_overshoot(0.5))
    p = f.meets_trajectory3()
    assert abs(p.e - f.dropout) < 1e-9
    m = simulate(hopkins_plant(0.5), HysteresisLimiter(0.5, p.e), r=1.0).metrics()
    assert abs(m.overshoot - linear_overshoot(0.5)) < 1e-9


def test_infeasible_overshoot_says_so():
    with pytest.raises(ValueError, match=r"must lie between 0\.127"):
        phase_plane_construction(0.5, overshoot=0.05)
    with pytest.raises(ValueError, match="must lie between"):
        phase_plane_construction(0.8, overshoot=0.5)
    with pytest.raises(ValueError, match="e0 must exceed"):
        phase_plane_construction(0.8, e0=0.4)
