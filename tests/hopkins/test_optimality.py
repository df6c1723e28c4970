"""Hopkins' servos against the time-optimal one: settling-time gaps along steps and over (zeta, e0)."""

import math

import numpy as np
import pytest
import scipy.integrate
from plants import hopkins

from nlservo import (
    HysteresisLimiter,
    Saturation,
    dropout_for_overshoot,
    simulate,
    step_metrics,
    time_optimal,
)
from nlservo.hopkins import optimality_gap_map, settling_gap


def test_settling_gap_asymptote_zeta1():
    """For a large step both systems arrive at e = 0.5 at the velocity limit 0.25. The
    optimal one still accelerates there (its reversal is at e = 0.038 < 0.05) and keeps the
    limit speed: 0.45 / 0.25 = 1.8 to e = 0.05; the linear one follows
    e = (0.5 + 0.25 t) exp(-t) (critical damping, e' = -0.25 at t = 0)."""
    t_lin = scipy.optimize.brentq(lambda t: (0.5 + 0.25 * t) * math.exp(-t) - 0.05, 0, 10)
    g = settling_gap(1.0, [4.0, 6.0])
    assert g.difference[-1] == pytest.approx(t_lin - 1.8, abs=1e-6)
    assert np.all(g.switch_error < 0.05)
    assert g.percent[0] > g.percent[1] > 0


def test_settling_gap_matches_eq10_and_metrics():
    g = settling_gap(0.5, [1.0])
    sat = simulate(hopkins(0.5), Saturation(0.5), r=1.0)
    opt = time_optimal(hopkins(0.5), 0.5, 1.0)
    assert g.t_saturated[0] == pytest.approx(sat.metrics(0.05).first_entry_time, rel=1e-12)
    assert g.t_optimal[0] == pytest.approx(opt.crossings(0.05, -1)[0], rel=1e-12)
    with pytest.raises(ValueError, match="e0s must be"):
        settling_gap(1.0, [0.01])
    with pytest.raises(ValueError, match="zeta must be"):
        settling_gap(-1.0, [1.0])


def test_gap_map_cells():
    gm = optimality_gap_map([0.5, 1.0], [0.4, 1.0])
    assert gm.reason[0, 1].startswith("uncompensated overshoot")
    assert gm.reason[1, 0] == "the step does not saturate the amplifier"
    assert gm.dropout[1, 1] == pytest.approx(
        dropout_for_overshoot(hopkins(1.0), 0.5, 1.0, 0.05), rel=1e-8
    )
    assert gm.gap_compensated.mask[0, 1] and not gm.gap_compensated.mask[1, 1]
    # uncompensated, with e0 below the level: linear and slower than the optimal relay
    assert gm.gap_uncompensated[1, 0] > 0
    opt = time_optimal(hopkins(1.0), 0.5, 1.0)
    assert gm.t_optimal[1, 1] == pytest.approx(opt.crossings(0.05, -1)[0], rel=1e-12)
    with pytest.raises(ValueError, match="min_dropout"):
        optimality_gap_map([1.0], [1.0], min_dropout=2.0)


def test_gap_map_min_dropout_when_limit_unreachable():
    """zeta = 1.5, e0 = 2: saturated down to e = 0 the overshoot is below 0.05."""
    gm = optimality_gap_map([1.5], [2.0])
    assert gm.dropout[0, 0] == pytest.approx(0.5e-6)
    m = step_metrics(simulate(hopkins(1.5), HysteresisLimiter(0.5, 0.5e-6), r=2.0), 0.05)
    assert m.overshoot < 0.05
