"""The design map over (zeta, e0) and the design for a real servo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nlservo import HysteresisLimiter, simulate
from nlservo.hopkins import (
    design_map,
    hopkins_plant,
    phase_plane_construction,
)


def test_design_map_small_grid():
    dm = design_map([0.5, 0.8, 1.0], [0.4, 0.8, 1.0])
    assert dm.dropout.shape == (3, 3)
    assert not dm.feasible[:, 0].any() and "never saturates" in dm.reason[0, 0]
    assert "already overshoots" in dm.reason[0, 2]
    for i, zeta in enumerate([0.8, 1.0], start=1):
        for j, e0 in enumerate([0.8, 1.0], start=1):
            d = phase_plane_construction(zeta, 0.5, e0, 0.05).dropout
            assert abs(dm.dropout[i, j] - d) < 1e-7
            assert dm.gain[i, j] > 1.0  # the compensator settles faster
    # the setting designed for the largest step gives the limit there, a little less below
    assert abs(dm.overshoot_at_design[1, 2] - 0.05) < 1e-7
    assert 0.045 < dm.overshoot_at_design[1, 1] < 0.05  # weakly dependent on the step
    with pytest.raises(ValueError, match="zetas must"):
        design_map([0.0], [1.0])
    with pytest.raises(ValueError, match="settling must be"):
        design_map([0.8], [1.0], settling="x")


def test_design_for_servo_matches_normalised_design():
    from nlservo.hopkins import design_for_servo

    d = design_for_servo(10.0, 0.8, 2.0, 4.0, 0.2)
    fig3 = phase_plane_construction(0.8, 0.5, 1.0, 0.05)
    assert math.isclose(d.dropout_normalised, fig3.dropout, rel_tol=1e-12)
    assert math.isclose(d.dropout, fig3.dropout * 4.0, rel_tol=1e-12)
    # the real servo simulated in seconds and degrees overshoots exactly the limit
    import control

    G = control.tf([100.0], [1.0, 16.0, 0.0])
    el = HysteresisLimiter(2.0, d.dropout)
    m = simulate(G, el, r=4.0, t_end=3.0).metrics(0.2)
    assert math.isclose(m.overshoot, 0.2, rel_tol=1e-6)
    assert math.isclose(m.first_entry_time, d.ts_compensated, rel_tol=1e-6)
    assert d.gain > 1.0
    with pytest.raises(ValueError, match="step"):
        design_for_servo(10.0, 0.8, 2.0, 1.0, 0.2)


def test_design_map_overshoot_at_design_is_the_simulated_one():
    # the row's design cell reuses its own compensated response; every cell of the row
    # equals the response simulated here with the row's setting, to the last bit
    dm = design_map([0.8, 1.2], [0.6, 1.0, 1.5], settling="settled")
    for i, zeta in enumerate(dm.zetas):
        ok = np.flatnonzero(dm.feasible[i])
        d_row = float(dm.dropout[i, ok[-1]])
        for j in ok:
            el = HysteresisLimiter(0.5, d_row)
            m = simulate(hopkins_plant(zeta), el, r=dm.e0s[j]).metrics(0.05)
            assert dm.overshoot_at_design[i, j] == m.overshoot
        assert abs(dm.overshoot_at_design[i, ok[-1]] - 0.05) < 1e-7
