"""Operational amplifiers, summers, integrators and the computer plant, against closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nlservo.hardware import (
    Integrator,
    OpAmp,
    Summer,
    computer_plant,
    rescale_time,
    scale_patch,
)

K2W_LIKE = OpAmp(15000.0, pole_hz=4.4 / 2e-6 / (2 * math.pi * 15000.0), output_limit=50.0)


def _freqresp(sys, w):
    return np.array([complex(sys(1j * wk)) for wk in np.atleast_1d(w)])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"dc_gain": 1.0},
        {"dc_gain": -5.0},
        {"dc_gain": 1e4, "pole_hz": 0.0},
        {"dc_gain": 1e4, "output_limit": -1.0},
        {"dc_gain": 1e4, "drift_per_day": -1e-3},
        {"dc_gain": float("nan")},
    ],
)
def test_opamp_rejects_bad_values(kwargs):
    with pytest.raises(ValueError):
        OpAmp(**kwargs)


def test_usa3_and_table1():
    pytest.importorskip("nlservo.data")
    usa3 = OpAmp.usa3()
    assert usa3.unity_gain_hz == pytest.approx(1e6, rel=1e-6)
    k2w = OpAmp.from_table1("K2-W")
    assert k2w.dc_gain == 15000.0
    # a unity-gain inverter of a single-pole amplifier: 10-90 % rise 2.2 / (omega_t / 2)
    inv = Summer(k2w)
    t_rise = 2.2 / (2 * math.pi * inv.bandwidth_hz())
    assert t_rise == pytest.approx(2e-6, rel=2e-4)
    assert k2w.output_limit == 50.0
    with pytest.raises(ValueError, match="amplifier"):
        OpAmp.from_table1("K3")
    with pytest.raises(ValueError, match="gain"):
        OpAmp.from_table1("K2-W", gain="typ")


@settings(max_examples=30, deadline=None)
@given(
    a0=st.floats(10.0, 1e9),
    g=st.lists(st.floats(0.1, 10.0), min_size=1, max_size=3),
)
def test_summer_closed_form(a0, g):
    s = Summer(OpAmp(a0), tuple(g))
    N = 1 + sum(g)
    assert s.gain_error() == pytest.approx(N / (a0 + N))
    assert control.dcgain(s.tf()) == pytest.approx(-g[0] * (1 - N / (a0 + N)), rel=1e-12)


def test_summer_ideal_limit():
    errs = [Summer(OpAmp(a)).gain_error() for a in (1e2, 1e4, 1e6, 1e8)]
    assert np.all(np.diff(errs) < 0) and errs[-1] < 3e-8
    assert Summer(OpAmp.ideal()).gain_error() == 0.0
    with pytest.raises(ValueError, match="gains"):
        Summer(OpAmp(1e4), (1.0, -1.0))


@settings(max_examples=40, deadline=None)
@given(
    a0=st.floats(100.0, 1e9),
    fp=st.floats(1e-3, 1e3),
    rc=st.floats(1e-4, 10.0),
    g=st.floats(0.1, 10.0),
)
def test_integrator_poles_closed_form(a0, fp, rc, g):
    integ = Integrator(OpAmp(a0, pole_hz=fp), rc=rc, gains=(g,))
    closed = np.sort_complex(integ.poles())
    numeric = np.sort_complex(control.poles(integ.tf()))
    np.testing.assert_allclose(closed, numeric, rtol=1e-6)
    # the slow pole is the leak, -c/b of the quadratic to first order
    a, b, c = 1 / (2 * math.pi * fp), 1 + a0 + g / (rc * 2 * math.pi * fp), g / rc
    if a * c / b**2 < 1e-4:  # well-separated poles
        assert integ.leak_pole() == pytest.approx(-c / b, rel=1e-3)


def test_integrator_leak_exact_without_pole():
    integ = Integrator(OpAmp(15000.0), rc=0.5, gains=(1.0, 2.0))
    assert integ.leak_pole() == -3.0 / (0.5 * 15001.0)
    assert float(np.real(control.poles(integ.tf())[0])) == pytest.approx(integ.leak_pole())


def test_integrator_ideal_limit():
    w = np.array([0.1, 1.0, 10.0])
    ideal = -1.0 / (1j * w * 0.01)
    errs = []
    for a0 in (1e3, 1e5, 1e7):
        integ = Integrator(OpAmp(a0, pole_hz=1e8 / a0), rc=0.01)
        errs.append(np.max(np.abs(_freqresp(integ.tf(), w) / ideal - 1)))
    # the error is the leak, 1 / (omega RC A0) at the lowest frequency
    assert errs[2] == pytest.approx(1 / (0.1 * 0.01 * 1e7), rel=1e-2)
    assert errs[0] > errs[1] > errs[2]
    assert Integrator(OpAmp.ideal()).leak_pole() == 0.0


def test_integrator_drift():
    integ = Integrator(OpAmp(1e4, output_limit=100.0), rc=1.0)
    assert integ.drift_rate(5e-3) == 5e-3
    assert integ.time_to_limit(5e-3) == pytest.approx(2e4)
    with pytest.raises(ValueError, match="rc"):
        Integrator(OpAmp(1e4), rc=0.0)


def test_computer_plant_ideal_and_finite():
    G = control.tf([1.0], [1.0, 1.6, 0.0])
    same = computer_plant(G, OpAmp.ideal())
    w = np.array([0.3, 1.0, 3.0])
    np.testing.assert_allclose(_freqresp(same, w), _freqresp(G, w), rtol=1e-12)
    a0 = 15000.0
    leaky = computer_plant(G, OpAmp(a0))
    eps, k = 1.0 / (1.0 + a0), a0 / (1.0 + a0)
    # every integrator 1/s -> k/(s + eps) exactly (unit RC, no pole)
    expect = control.tf([k * k], np.polymul([1.0, eps], [1.0, eps + 1.6 * k]))
    np.testing.assert_allclose(_freqresp(leaky, w), _freqresp(expect, w), rtol=1e-10)
    full = computer_plant(G, K2W_LIKE, summer=K2W_LIKE)
    assert len(control.poles(full)) == 5
    np.testing.assert_allclose(_freqresp(full, w), _freqresp(G, w), rtol=1e-3)
    with pytest.raises(ValueError, match="strictly proper"):
        computer_plant(control.tf([1.0, 0.0], [1.0, 1.0]), OpAmp(1e4))


def test_rescale_time_round_trip():
    H = control.tf([2.0, 1.0], [3.0, 1.0, 5.0])
    back = rescale_time(rescale_time(H, 4.0), 0.25)
    w = np.array([0.1, 2.0])
    np.testing.assert_allclose(_freqresp(back, w), _freqresp(H, w), rtol=1e-12)
    with pytest.raises(ValueError, match="time_scale"):
        rescale_time(H, -1.0)


def test_scale_patch_fast_integrators():
    G = control.ss(control.tf([1.0], [1.0, 1.0]))
    patch = scale_patch(G, x_max=[2.0], u_max=1.0, time_scale=1e-3, integrator_rc=1e-3)
    np.testing.assert_allclose(patch.potentiometers, [[1.0, 0.5]])
    back = patch.to_problem()
    np.testing.assert_allclose(np.asarray(back.A), [[-1.0]])
    np.testing.assert_allclose(np.asarray(back.B), [[1.0]])
