"""Issue 14, item 3: badly scaled realisations (balanced internally, bounded work and memory)."""

import control
import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from nlservo import Relay, simulate
from nlservo._lti import AffineFlow, as_state_space


def _reference(M, b, x0, tau):
    n = M.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = M, b
    return (scipy.linalg.expm(aug * tau) @ np.r_[x0, 1.0])[:n]


def test_companion_form_is_balanced_and_far_offsets_need_no_anchor_table():
    # pade(0.5, 7)/(s + 1) in python-control's companion form: ||A|| ~ 1e11 while the poles
    # are below 40 rad/s. Old main stepped in 1/||A|| and asked for 109 GiB of anchors.
    plant = control.tf(*control.pade(0.5, 7)) * control.tf([1], [1, 1])
    ss = as_state_space(plant)
    M = ss.A - np.outer(ss.B, ss.C)
    b = ss.B * 1.0
    flow = AffineFlow(M, b)
    assert flow.H > 1e4 / np.abs(M).sum(axis=0).max()  # the step of the balanced matrix
    x0 = np.linspace(-1, 1, ss.order) * 1e-3
    for tau in (0.3, 7.0, 40.0):  # the output (the states differ in scale by 1e13)
        ref = float(ss.C @ _reference(M, b, x0, tau))
        assert float(ss.C @ flow.state(x0, tau)) == pytest.approx(ref, rel=1e-9)
    y, _ = flow.output_at(x0, ss.C, 40.0)
    assert y == pytest.approx(float(ss.C @ _reference(M, b, x0, 40.0)), rel=1e-9)


def test_stiff_flow_far_offset_is_bounded():
    lam = -np.logspace(0, 6, 7)
    M = np.diag(lam) + np.diag(np.ones(6), 1)
    flow = AffineFlow(M, np.ones(7))
    x = flow.state(np.ones(7), 1e4)  # 1e10 steps of 1/||M||
    np.testing.assert_allclose(x, -np.linalg.solve(M, np.ones(7)), rtol=1e-9)


def test_relay_around_a_pade_delay_matches_solve_ivp():
    plant = control.tf(*control.pade(0.5, 7)) * control.tf([1], [1, 1])
    ss = as_state_space(plant)
    x0 = np.zeros(ss.order)
    x0[-1] = 0.5 / ss.C[-1]
    relay = Relay(1.0, hysteresis=0.1)
    resp = simulate(plant, relay, r=0.0, t_end=12.0, x0=x0)
    assert len(resp.events) >= 6
    A, B, C = ss.A, ss.B, ss.C
    x, t0, branch = x0.copy(), 0.0, relay.initial_branch(float(-C @ x0))
    for ev in resp.events[:6]:
        (tr,) = relay.transitions(branch)
        u = relay.branches[branch].offset

        def event(t, x, tr=tr):
            return tr.direction * (-C @ x - tr.threshold)

        event.terminal, event.direction = True, 1
        # The loop is not stiff (its poles lie within 40 rad/s; only the realisation is badly
        # scaled): an explicit eighth-order method is the reference, at the same tolerances
        # (Radau took 12,400 steps and 4 s for the six intervals, DOP853 takes 500).
        sol = solve_ivp(lambda t, x, u=u: A @ x + B * u, (t0, 50.0), x, method="DOP853",
                        events=event, rtol=1e-11, atol=1e-13)  # fmt: skip
        t0, x, branch = float(sol.t_events[0][0]), sol.y_events[0][0], tr.target
        assert ev.time == pytest.approx(t0, abs=1e-6)
