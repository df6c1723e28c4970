"""The step-response side of V.C: settling with the designed compensator against without."""

import math

import numpy as np
import pytest

from nlservo import Saturation, dropout_for_overshoot, simulate
from nlservo.hopkins import hopkins_plant, settling_comparison


def test_settling_comparison_design_rules():
    sc = settling_comparison([0.5, 1.0, 2.0], fixed_dropout=0.12)
    assert sc.criterion == ("linear overshoot", "overshoot limit", "limit not reached")
    # Hopkins' 0.215 at zeta = 0.5 (criterion of the hopkins2a chapter), within 0.003
    assert abs(sc.dropout[0] - 0.215) < 0.003
    # the closed-form design equals the engine's root finding
    d_engine = dropout_for_overshoot(hopkins_plant(1.0), 0.5, 1.0, 0.05)
    assert abs(sc.dropout[1] - d_engine) < 1e-6
    assert abs(sc.overshoot_designed[1] - 0.05) < 1e-6
    assert sc.overshoot_designed[2] < 0.05
    # the times are those of step_metrics on the exact responses
    m = simulate(hopkins_plant(1.0), Saturation(0.5), r=1.0, t_end=60).metrics()
    assert sc.first_entry_uncompensated[1] == pytest.approx(m.first_entry_time, abs=1e-6)
    assert sc.shortens("first_entry").all() and sc.shortens("settled", "fixed")[1:].all()
    # at zeta = 0.5 the designed compensator settles (for good) a hair sooner: a marginal case
    assert sc.ranges("settled") == [(0.5, 2.0)] and 0 < sc.saving()[0] < 0.01
    assert np.allclose(sc.saving(), sc.settled_uncompensated - sc.settled_designed)


def test_settling_comparison_sustained_oscillation_and_bad_input():
    sc = settling_comparison([0.1], t_end=30.0)  # the compensated loop keeps oscillating
    assert math.isinf(sc.settled_designed[0]) and math.isnan(sc.overshoot_designed[0])
    assert not sc.shortens("settled")[0]
    for kw in ({"e0": 0.4}, {"band": 0.0}, {"fixed_dropout": 0.6}, {"t_end": -1.0}):
        with pytest.raises(ValueError):
            settling_comparison([1.0], **kw)
    with pytest.raises(ValueError, match="zetas"):
        settling_comparison([0.0])
    with pytest.raises(ValueError, match="fixed"):
        sc.saving("settled", "fixed")
    with pytest.raises(ValueError, match="reading"):
        sc.saving("sometime")
