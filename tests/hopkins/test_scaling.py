"""The scaling construction against the exact responses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nlservo import HysteresisLimiter, Saturation, simulate
from nlservo.hopkins import (
    hopkins_plant,
    scaling_construction,
)


@pytest.mark.parametrize("zeta", [0.5, 0.8, 1.0, 1.5])
@pytest.mark.parametrize("e0", [0.6, 0.8, 1.3])
@pytest.mark.parametrize("dropout", [None, 0.14, 0.055])
def test_scaling_construction_reproduces_the_exact_response(zeta, e0, dropout):
    el = Saturation(0.5) if dropout is None else HysteresisLimiter(0.5, dropout)
    exact = simulate(hopkins_plant(zeta), el, r=e0, t_end=12.0)
    if zeta > 1:
        ev = exact.events[0]
        slopes = sorted([-zeta - math.sqrt(zeta**2 - 1), -zeta + math.sqrt(zeta**2 - 1)])
        if slopes[0] <= ev.edot / ev.e <= slopes[1]:
            # the linear motion lies between the eigen-lines: it never turns
            with pytest.raises(ValueError, match="not a copy of trajectory 3"):
                scaling_construction(zeta, e0, dropout)
            return
    sc = scaling_construction(zeta, e0, dropout)
    t = np.linspace(0, 12, 97)
    np.testing.assert_allclose(sc.e_at(t), exact.e_at(t), atol=1e-9)
    # the drop-out instant is the engine's switching instant
    assert abs(sc.point.t - exact.events[0].time) < 1e-9


def test_scaling_uses_trajectory3_forward_in_hopkins_case():
    sc = scaling_construction(0.8, 0.8)
    assert 0 < sc.ray_point.t < math.pi / 0.6 and 0 < sc.ratio < 1
    # the mirrored case: critically damped, low dropout
    sc2 = scaling_construction(1.0, 0.8, 0.055)
    assert sc2.ray_point.t < 0 and sc2.ratio < 0


def test_scaling_without_saturation():
    sc = scaling_construction(0.8, 0.4)
    assert sc.ratio == 0.4 and sc.time_shift == 0.0
    exact = simulate(hopkins_plant(0.8), Saturation(0.5), r=0.4, t_end=5)
    assert abs(sc.e_at(2.0) - exact.e_at(2.0)) < 1e-12
    with pytest.raises(ValueError, match="dropout must lie"):
        scaling_construction(0.8, 0.8, 0.7)
