"""Backlash: the play operator, its describing function against control's and a Fourier integral."""

import math

import control
import numpy as np
import pytest
from scipy.integrate import quad

from nlservo._backlash import Backlash, held


def steady_output(bl, A, theta):
    """The play operator's periodic output for A sin(theta), by hand (independent)."""
    w, k = bl.width, bl.slope
    # falling from the top: held at k(A - w/2) until e = A - w, then engaged down
    t_fall = math.pi - math.asin(1 - w / A)
    t_rise = math.pi + t_fall
    th = (theta - math.pi / 2) % (2 * math.pi) + math.pi / 2
    e = A * math.sin(th)
    if th < t_fall:
        return k * (A - w / 2)
    if th < 1.5 * math.pi:
        return k * (e + w / 2)
    if th < t_rise:
        return k * (-A + w / 2)
    return k * (e - w / 2)


@pytest.mark.parametrize("width, slope", [(0.2, 1.0), (1.0, 2.5), (1.9, 0.7)])
@pytest.mark.parametrize("A", [0.3, 0.55, 1.0, 4.0])
def test_describing_function(width, slope, A):
    bl = Backlash(width, slope)
    if A <= width / 2:
        assert bl.describing_function(A) == 0
        return
    ctl = control.friction_backlash_nonlinearity(width).describing_function(A)
    assert bl.describing_function(A) == pytest.approx(slope * ctl, abs=1e-14)
    cuts = sorted(
        {
            math.pi / 2,
            math.pi - math.asin(1 - width / A),
            1.5 * math.pi,
            2 * math.pi - math.asin(1 - width / A),
            2.5 * math.pi,
        }
    )
    re = im = 0.0
    for a, b in zip(cuts, cuts[1:], strict=False):
        re += quad(lambda t: steady_output(bl, A, t) * math.sin(t), a, b, epsabs=1e-13)[0]
        im += quad(lambda t: steady_output(bl, A, t) * math.cos(t), a, b, epsabs=1e-13)[0]
    assert bl.describing_function(A) == pytest.approx(complex(re, im) / (math.pi * A), abs=1e-12)


def test_output_matches_controls_element_and_stays_on_the_play():
    rng = np.random.default_rng(7)
    e = np.cumsum(rng.normal(0, 0.05, 2000))
    bl, ref = Backlash(0.3), control.friction_backlash_nonlinearity(0.3)
    u, branch = bl.output(e)
    np.testing.assert_allclose(u, [ref(x) for x in e], atol=1e-12)
    assert np.all(np.abs(e - u) <= 0.15 + 1e-12)  # the output lies on the characteristic
    for k in range(e.size):
        bl.check_branch(branch[k], e[k], tol=1e-12)


@pytest.mark.filterwarnings("ignore:not able to refine result")
def test_inside_controls_describing_function_response():
    # The same answer as control's own backlash element, on the same grid.
    H = control.tf([2.0], [1, 1, 1, 0])  # a type-1 servo with lag: a backlash limit cycle
    grid = np.linspace(0.11, 3, 60)
    ours = control.describing_function_response(H, Backlash(0.2), grid).intersections
    ref = control.describing_function_response(
        H, control.friction_backlash_nonlinearity(0.2), grid
    ).intersections
    assert len(ours) == len(ref) >= 1
    np.testing.assert_allclose(np.array(ours), np.array(ref), rtol=1e-9)


def test_branches_and_errors():
    bl = Backlash(0.4)
    assert bl.initial_branch(0.0) == held(0.0)
    assert bl.initial_branch(1.0) == held(0.8)
    assert bl.branches[held(0.25)].offset == 0.25
    assert held(0.25) in bl.branches and "held:x" not in bl.branches
    with pytest.raises(ValueError, match="inconsistent"):
        bl.check_branch(held(0.0), 0.5)
    with pytest.raises(ValueError, match="width"):
        Backlash(-1.0)
    with pytest.raises(ValueError, match="slope"):
        Backlash(0.1, slope=0.0)
    with pytest.raises(ValueError, match="boolean"):
        Backlash(True)
