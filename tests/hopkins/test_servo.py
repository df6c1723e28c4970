"""Hopkins' normalised servo: plant, elements, the linear overshoot (Eq. 1)."""

from __future__ import annotations

import pytest

from nlservo import HysteresisLimiter, Linear, simulate
from nlservo.hopkins import (
    hopkins_elements,
    hopkins_plant,
    linear_overshoot,
)


def test_plant_and_elements():
    G = hopkins_plant(0.5)
    assert G.den[0][0].tolist() == [1.0, 1.0, 0.0]
    els = hopkins_elements(0.5, 0.2)
    assert isinstance(els["compensated"], HysteresisLimiter) and els["compensated"].dropout == 0.2
    with pytest.raises(ValueError, match="zeta must be"):
        hopkins_plant(0.0)
    with pytest.raises(ValueError, match="dropout must lie"):
        hopkins_elements(0.5, 0.6)


@pytest.mark.parametrize("zeta", [0.3, 0.5, 0.8, 0.95])
def test_linear_overshoot_matches_simulation(zeta):
    m = simulate(hopkins_plant(zeta), Linear(), r=0.7, t_end=40).metrics(0.05)
    assert abs(linear_overshoot(zeta, 0.7) - m.overshoot) < 1e-10
    assert linear_overshoot(1.2) == 0.0
