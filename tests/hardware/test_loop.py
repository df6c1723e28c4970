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
