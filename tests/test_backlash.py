"""Backlash: the play operator, its describing function against control's and a Fourier integral."""

import math

import control
import numpy as np
import pytest
from scipy.integrate import quad

from nlservo import Backlash
from nlservo._backlash import held  # the held-branch name (internal)


def steady_output(bl, A, theta):
    """The play operator's periodic output for A sin(theta), by hand (independent)."""
    w, k = bl.width, bl.slope
    # falling from the top: held at k(A - w/2) until e = A - w, then engaged down
    t_fall = math.pi - math.asin(1 - w / A)
    t_rise = math.pi + t_fall
    th = (theta - math.pi / 2) % (2 * math.pi) + math.pi / 2
    e = A * math.sin(th)
    if th < t_fall:
        return k * (A - w / 2)
    if th < 1.5 * math.pi:
        return k * (e + w / 2)
    if th < t_rise:
        return k * (-A + w / 2)
    return k * (e - w / 2)


@pytest.mark.parametrize("width, slope", [(0.2, 1.0), (1.0, 2.5), (1.9, 0.7)])
@pytest.mark.parametrize("A", [0.3, 0.55, 1.0, 4.0])
def test_describing_function(width, slope, A):
    bl = Backlash(width, slope)
    if A <= width / 2:
        assert bl.describing_function(A) == 0
        return
    ctl = control.friction_backlash_nonlinearity(width).describing_function(A)
    assert bl.describing_function(A) == pytest.approx(slope * ctl, abs=1e-14)
    cuts = sorted(
        {
            math.pi / 2,
            math.pi - math.asin(1 - width / A),
            1.5 * math.pi,
            2 * math.pi - math.asin(1 - width / A),
            2.5 * math.pi,
        }
    )
    re = im = 0.0
    for a, b in zip(cuts, cuts[1:], strict=False):
        re += quad(lambda t: steady_output(bl, A, t) * math.sin(t), a, b, epsabs=1e-13)[0]
        im += quad(lambda t: steady_output(bl, A, t) * math.cos(t), a, b, epsabs=1e-13)[0]
    assert bl.describing_function(A) == pytest.approx(complex(re, im) / (math.pi * A), abs=1e-12)


def test_output_matches_controls_element_and_stays_on_the_play():
    rng = np.random.default_rng(7)
    e = np.cumsum(rng.normal(0, 0.05, 2000))
    bl, ref = Backlash(0.3), control.friction_backlash_nonlinearity(0.3)
    u, branch = bl.output(e)
    np.testing.assert_allclose(u, [ref(x) for x in e], atol=1e-12)
    assert np.all(np.abs(e - u) <= 0.15 + 1e-12)  # the output lies on the characteristic
    for k in range(e.size):
        bl.check_branch(branch[k], e[k], tol=1e-12)


@pytest.mark.filterwarnings("ignore:not able to refine result")
def test_inside_controls_describing_function_response():
    # The same answer as control's own backlash element, on the same grid.
    H = control.tf([2.0], [1, 1, 1, 0])  # a type-1 servo with lag: a backlash limit cycle
    grid = np.linspace(0.11, 3, 60)
    ours = control.describing_function_response(H, Backlash(0.2), grid).intersections
    ref = control.describing_function_response(
        H, control.friction_backlash_nonlinearity(0.2), grid
    ).intersections
    assert len(ours) == len(ref) >= 1
    np.testing.assert_allclose(np.array(ours), np.array(ref), rtol=1e-9)


def test_branches_and_errors():
    bl = Backlash(0.4)
    assert bl.initial_branch(0.0) == held(0.0)
    assert bl.initial_branch(1.0) == held(0.8)
    assert bl.branches[held(0.25)].offset == 0.25
    assert held(0.25) in bl.branches and "held:x" not in bl.branches
    with pytest.raises(ValueError, match="inconsistent"):
        bl.check_branch(held(0.0), 0.5)
    with pytest.raises(ValueError, match="width"):
        Backlash(-1.0)
    with pytest.raises(ValueError, match="slope"):
        Backlash(0.1, slope=0.0)
    with pytest.raises(ValueError, match="boolean"):
        Backlash(True)


# --- exact simulation -------------------------------------------------------------------------
from scipy.integrate import solve_ivp  # noqa: E402

from nlservo import simulate  # noqa: E402


def ivp_backlash(plant, width, slope, r, t_end, rtol=1e-11):
    """Independent reference: solve_ivp with events for the loop with backlash (strictly proper
    plant): held segments end when e crosses the play's edge, engaged ones when de/dt = 0."""
    ss = control.ss(plant)
    A, B, C = np.asarray(ss.A), np.asarray(ss.B).ravel(), np.asarray(ss.C).ravel()
    half = width / 2
    x, t = np.zeros(A.shape[0]), 0.0
    e0 = r
    z = slope * (e0 - half) if e0 > half else slope * (e0 + half) if e0 < -half else 0.0
    mode = "held"
    ts, es, us = [], [], []

    def u_of(xv, mode, z):
        e = r - C @ xv
        return z if mode == "held" else slope * (e - half if mode == "up" else e + half)

    while t < t_end:
        rhs = lambda _t, xv, mode=mode, z=z: A @ xv + B * u_of(xv, mode, z)  # noqa: E731
        if mode == "held":
            c = z / slope
            ev_up = lambda _t, xv, c=c: (r - C @ xv) - (c + half)  # noqa: E731
            ev_dn = lambda _t, xv, c=c: (r - C @ xv) - (c - half)  # noqa: E731
            ev_up.terminal, ev_up.direction = True, 1
            ev_dn.terminal, ev_dn.direction = True, -1
            events = [ev_up, ev_dn]
        else:
            rate = lambda _t, xv, rhs=rhs: -(C @ rhs(_t, xv))  # noqa: E731
            rate.terminal, rate.direction = True, (-1 if mode == "up" else 1)
            events = [rate]
        sol = solve_ivp(
            rhs,
            (t, t_end),
            x,
            method="DOP853",
            rtol=rtol,
            atol=1e-13,
            events=events,
            dense_output=True,
        )
        tt = np.linspace(t, sol.t[-1], 200)
        xs = sol.sol(tt)
        ts.append(tt)
        es.append(r - C @ xs)
        us.append([u_of(xs[:, k], mode, z) for k in range(tt.size)])
        x, t = sol.y[:, -1], sol.t[-1]
        if sol.status != 1:
            break
        e = r - C @ x
        if mode == "held":
            mode = "up" if sol.t_events[0].size else "down"
            # step off the edge so the event does not fire again at once
        else:
            z, mode = u_of(x, mode, z), "held"
        del e
    return sol, np.concatenate(ts), np.concatenate(es), np.concatenate(us)


SERVO = control.tf([0.8], [0.5, 1.5, 1, 0])  # a stable type-1 servo whose backlash cycles


@pytest.mark.parametrize("width, slope", [(0.2, 1.0), (0.5, 1.3)])
def test_simulation_against_solve_ivp_with_events(width, slope):
    _, t, e_ref, u_ref = ivp_backlash(SERVO, width, slope, r=1.0, t_end=40.0)
    resp = simulate(SERVO, Backlash(width, slope), r=1.0, t=t, t_end=40.0)
    np.testing.assert_allclose(resp.e, e_ref, atol=2e-8)
    np.testing.assert_allclose(resp.u, u_ref, atol=2e-8)
    kinds = {ev.kind for ev in resp.events}
    assert kinds == {"reversal", "engage"}
    assert len(resp.events) >= 8


def test_output_always_on_the_characteristic_along_a_response():
    bl = Backlash(0.3, slope=2.0)
    resp = simulate(SERVO, bl, r=0.7, t_end=60.0)
    u_dev = np.abs(resp.e - resp.u / bl.slope)
    assert np.all(u_dev <= bl.half + 1e-12)  # never outside the play
    for seg in resp.segments:  # engaged segments lie on the edges of the play
        tt = np.linspace(seg.t0, seg.t1, 7)
        e = resp._loop.e(seg.states(tt), seg.branch) if hasattr(resp, "_loop") else None
        if e is None or seg.branch.startswith("held"):
            continue
        u = bl.branch_output(seg.branch, e)
        np.testing.assert_allclose(np.abs(e - u / bl.slope), bl.half, atol=1e-12)


def test_grazing_the_edge_of_the_play():
    # An undamped plant holding output 0: c oscillates with amplitude a about 0, so e = -c
    # touches the edge of a play of half-width 1 tangentially when a = 1 (a grazing contact).
    plant = control.ss([[0, 1], [-1, 0]], [[0], [1]], [[1, 0]], [[0]])
    grid = np.linspace(0, 20, 2001)
    resp = simulate(plant, Backlash(2.0), r=0.0, x0=[1.0, 0.0], t=grid, t_end=20)
    np.testing.assert_allclose(resp.u, 0.0, atol=1e-12)  # touched, never pushed
    np.testing.assert_allclose(resp.e, -np.cos(grid), atol=1e-12)
    # a hair past the edge pushes the output by about that hair, no more
    resp = simulate(plant, Backlash(2.0), r=0.0, x0=[1.0 + 1e-9, 0.0], t=grid, t_end=20)
    first = grid < 3.0  # before the next contact, at t = pi
    assert 0 < np.max(np.abs(resp.u[first])) < 2e-9


def test_oscillation_describing_function_and_exact():
    from nlservo import oscillation

    plant = control.tf([4.0], [1, 1, 0])
    df = oscillation(plant, Backlash(0.2), method="describing_function")
    ex = oscillation(plant, Backlash(0.2), r=1.0, method="simulation")
    assert df.stable and not df.exact and ex.exact
    # the first-harmonic balance holds at the reported cycle
    G = complex(control.evalfr(plant, 1j * df.frequency))
    assert abs(1 + Backlash(0.2).describing_function(df.amplitude) * G) < 1e-9
    # against the exact cycle: a few percent, as the book states
    assert abs(df.amplitude / ex.amplitude - 1) < 0.05
    assert abs(df.frequency / ex.frequency - 1) < 0.05
    # homogeneity: twice the play, twice the amplitude, the same frequency
    ex2 = oscillation(plant, Backlash(0.4), r=1.0, method="simulation")
    # (the simulated cycle has converged to detect_oscillation's rtol 1e-7, not further)
    assert ex2.amplitude == pytest.approx(2 * ex.amplitude, rel=1e-6)
    assert ex2.frequency == pytest.approx(ex.frequency, rel=1e-6)
    none = oscillation(control.tf([1.5], [1, 1, 0]), Backlash(0.2), method="describing_function")
    assert none.mode == "none"
    with pytest.raises(ValueError, match="applies to relays"):
        oscillation(plant, Backlash(0.2), method="locus")


def test_a_response_reports_its_hunting_cycle():
    # detect_oscillation keys switchings by branch family: the held value in a held branch's
    # name converges only with the cycle, so it must not decide what "the same switching" is
    resp = simulate(control.tf([4.0], [1, 1, 0]), Backlash(0.2), r=1.0, t_end=400)
    osc = resp.oscillation()
    assert osc.mode == "normal" and osc.frequency == pytest.approx(1.21515, rel=1e-4)
    assert Backlash(0.2).branch_family(held(0.3)) == "held"
