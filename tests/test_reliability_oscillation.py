"""Issue 14, items 1 and 7: the describing-function cycle's stability, and the simulation
method started from an equilibrium."""

import control
import numpy as np
import pytest

from nlservo import Relay, Saturation, oscillation

_S = control.tf("s")
_H_MULTIPLE = 4 * control.tf(*control.pade(5, 4)) / (_S**3 + 2 * _S**2 + 2 * _S + 1)


@pytest.mark.parametrize("element", [Saturation(1.0), Relay(1.0), Relay(1.0, hysteresis=0.1)])
def test_df_returns_the_stable_cycle_of_python_controls_h_multiple(element):
    # Old main rated every intersection stable and returned 1.327 (saturation), 3.63 (relay).
    osc = oscillation(_H_MULTIPLE, element, method="describing_function")
    assert osc.stable is True
    assert osc.frequency == pytest.approx(0.444, abs=5e-3)
    assert osc.others and all(o.stable is False for o in osc.others)
    assert all(o.frequency > 1.0 for o in osc.others)


def _count_rhp(plant, N):
    cl = control.feedback(N * plant, 1)
    return int(np.sum(np.real(control.poles(cl)) > 1e-9))


def test_df_stability_matches_closed_loop_pole_counts_on_a_conditionally_stable_loop():
    # 20 (s + 1)^2 / (s (s + 0.1)^2 (s + 10)) ... a conditionally stable loop: the Nyquist curve
    # crosses the negative real axis twice; with saturation (N falls from 1 to 0 as A grows)
    # the smaller-amplitude intersection is unstable, the larger one stable.
    plant = 20 * (_S + 1) ** 2 / (_S * (_S + 0.1) ** 2 * (_S + 10))
    found = oscillation(plant, Saturation(0.1), method="describing_function").all_cycles
    assert len(found) >= 1
    sat = Saturation(0.1)
    for o in found:
        a = o.amplitude
        below = _count_rhp(plant, sat.describing_function(a * 0.999).real)
        above = _count_rhp(plant, sat.describing_function(a * 1.001).real)
        assert o.stable is (above == 0 < below)


def test_df_stability_agrees_with_the_exact_cycle_stability():
    # A relay with hysteresis around 4/(1+s)^3 has one describing-function cycle; the exact
    # (locus) cycle is stable, and so must the describing-function one be.
    plant = control.tf([4], [1, 3, 3, 1])
    df = oscillation(plant, Relay(1.0, hysteresis=0.1), method="describing_function")
    ex = oscillation(plant, Relay(1.0, hysteresis=0.1), method="locus")
    assert df.stable is True and ex.stable is True
    assert df.frequency == pytest.approx(ex.frequency, rel=0.1)


def test_simulation_from_an_unstable_equilibrium_is_kicked():
    # Ito's case 4: saturation and K(1 - s)/(1 + s)^2, r = 0, from rest. Old main: "settles".
    plant = control.tf([-3, 3], [1, 2, 1])
    osc = oscillation(plant, Saturation(1.0), method="simulation")
    assert osc.exists and osc.stable is True
    assert "unstable equilibrium" in osc.note and "kicked" in osc.note
    df = oscillation(plant, Saturation(1.0), method="describing_function")
    assert osc.frequency == pytest.approx(df.frequency, rel=0.1)


@pytest.mark.parametrize(
    "plant", [control.tf([1], [1, 1, 0]), control.tf([4], [1, 3, 3, 1])], ids=["integrator", "lag3"]
)
def test_simulation_at_a_stable_equilibrium_says_so(plant):
    osc = oscillation(plant, Relay(1.0, deadzone=0.2), method="simulation")
    assert not osc.exists
    assert "stable equilibrium" in osc.note and "kick" in osc.note
    assert "settles" not in osc.note
    kicked = oscillation(
        plant,
        Relay(1.0, deadzone=0.2),
        method="simulation",
        x0=[0.0] * (len(plant.den[0][0]) - 2) + [2.0],
    )
    assert "stable equilibrium" not in kicked.note


@pytest.mark.parametrize(
    ("plant", "element"),
    [
        (control.tf([4], [1, 3, 3, 1]), Relay(1.0, hysteresis=0.1)),
        (control.tf([1], [1, 1, 0]), Relay(1.0, hysteresis=0.1)),
        (control.tf([4], [1, 3, 3, 1]), Relay(1.0, deadzone=0.2)),
        (control.tf([2, 1], [1, 2, 2, 1, 0]), Relay(1.0, hysteresis=0.05)),
    ],
)
def test_locus_amplitude_is_exact(plant, element):
    # Old main took the maximum of 2000 samples per segment: 5e-9 to 4e-7 too low.
    from nlservo import simulate

    osc = oscillation(plant, element, method="locus")
    assert osc.exact
    resp = simulate(plant, element, r=0.0, t_end=osc.period * (1 + 1e-9), x0=osc.states[0],
                    branch0=osc.branches[0])  # fmt: skip
    e_ext = [resp.e_at(t) for t in resp.crossings_of_rate(0.0)] + [ev.e for ev in resp.events]
    assert osc.amplitude == pytest.approx(max(abs(v) for v in e_ext), rel=1e-12)
    assert osc.swing == pytest.approx(0.5 * (max(e_ext) - min(e_ext)), rel=1e-12)
