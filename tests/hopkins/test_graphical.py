"""Error models of Hopkins' graphical constructions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nlservo import Saturation
from nlservo.hopkins import (
    graphical_error,
    phase_plane_construction,
)


def test_graphical_error_shrinks_with_the_step():
    T = np.arange(0, 6.01, 0.4)
    coarse = graphical_error(0.8, Saturation(0.5), 1.0, T, step=0.4)
    fine = graphical_error(0.8, Saturation(0.5), 1.0, T, step=0.05)
    assert coarse.max() > 0.02
    assert fine.max() < coarse.max() / 5
    with pytest.raises(ValueError, match="times must be"):
        graphical_error(0.8, Saturation(0.5), 1.0, [-1.0])


def test_time_near_overshoot_and_graphical_b_to_overshoot():
    from nlservo.hopkins import graphical_b_to_overshoot

    fig3 = phase_plane_construction(0.8)
    w = fig3.time_near_overshoot(0.01)
    x_os = fig3.trajectory3(np.array([fig3.overshoot_time_3]))[0]
    x_w = fig3.trajectory3(np.array([fig3.overshoot_time_3 - w]))[0]
    assert math.isclose(math.hypot(*(x_w - x_os)), 0.01, rel_tol=1e-6)
    assert fig3.time_near_overshoot(0.02) > w
    with pytest.raises(ValueError, match="radius"):
        fig3.time_near_overshoot(0.0)
    with pytest.raises(ValueError, match="no overshoot"):
        phase_plane_construction(1.0).time_near_overshoot(0.01)
    # a fine Pell construction converges to the exact count
    fine = graphical_b_to_overshoot(0.8, step=0.01, center="chord")
    assert abs(fine - fig3.b_to_overshoot) < 1e-3
    with pytest.raises(ValueError, match="zeta"):
        graphical_b_to_overshoot(1.0)
