"""oscillation(): the locus method against exact simulation, the describing function against
its own harmonic-balance equations, stability against perturbed simulations, bad input."""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ivp_reference import simulate_ivp
from scipy.optimize import brentq

from nlservo import (
    Relay,
    Saturation,
    cycle_multipliers,
    dead_zone_mode_boundaries,
    oscillation,
    oscillation_sweep,
    oscillations,
    relay_first_order_frequency,
    simulate,
)

G_FIRST = control.tf([1.0], [1.0, 1.0])
G_NMP = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
G_INT = control.tf([1.0], [1.0, 1.0, 0.0])
PI = math.pi
KICK = [0.5, 0.3]


def _kick(plant):
    n = control.ss(plant).nstates
    return np.r_[KICK, np.zeros(n - 2)]


_MEMO: dict = {}


def _once(fn, plant, element, **kw):
    """``fn(plant, element, **kw)`` (``oscillation`` or ``oscillations``), computed once here.

    Several tests read the same cycles (the limping cycles, the two cycles of 4/(1+s)^3); the
    results are frozen dataclasses that no test modifies, so sharing them changes only the time.
    """
    key = (fn.__name__, tuple(plant.num[0][0]), tuple(plant.den[0][0]), repr(element),
           tuple(sorted((k, repr(v)) for k, v in kw.items())))  # fmt: skip
    if key not in _MEMO:
        _MEMO[key] = fn(plant, element, **kw)
    return _MEMO[key]


def _agree(a, b, rtol=1e-8):
    assert a.mode == b.mode, (a, b)
    assert a.frequency == pytest.approx(b.frequency, rel=rtol)
    np.testing.assert_allclose(a.angles, b.angles, atol=1e2 * rtol)
    assert a.amplitude == pytest.approx(b.amplitude, rel=1e-5)  # sampled peak in simulation
    assert a.dc_input == pytest.approx(b.dc_input, abs=1e-4)  # trapezoid mean in simulation


# --------------------------------------------------------------------------------- case 1
@settings(max_examples=15, deadline=None)
@given(d=st.floats(0.05, 0.9), f=st.floats(-0.9, 0.9))
def test_case1_locus_is_the_closed_form(d, f):
    rho = f * (1 - d)
    osc = oscillation(G_FIRST, Relay(1.0, hysteresis=d), r=rho)
    lam, beta = relay_first_order_frequency(d, rho)
    assert osc.frequency == pytest.approx(float(lam), rel=1e-10)
    assert osc.angles[0] == pytest.approx(float(beta), abs=1e-9)
    assert osc.stable and osc.exact


def test_case1_r0_tanh_and_the_describing_function_misses_it():
    osc = oscillation(G_FIRST * 2.0, Relay(0.5, hysteresis=0.3))  # hK = 1
    assert osc.frequency == pytest.approx(PI / (2 * math.atanh(0.3)), rel=1e-12)
    df = oscillation(G_FIRST, Relay(1.0, hysteresis=0.3), method="describing_function")
    assert df.mode == "none" and df.frequency is None


def test_case1_no_oscillation_when_levels_unreachable():
    osc = oscillation(G_FIRST, Relay(1.0, hysteresis=0.4), r=0.7)
    assert osc.mode == "none" and osc.frequency is None
    sim = oscillation(G_FIRST, Relay(1.0, hysteresis=0.4), r=0.7, method="simulation")
    assert sim.mode == "none"


# --------------------------------------------------------------------------------- relay cases
@pytest.mark.parametrize(
    "plant,element,r",
    [
        (G_NMP, Relay(1.0, hysteresis=0.2), 0.0),
        (G_NMP, Relay(1.0, hysteresis=0.2), 0.3),
        (G_NMP, Relay(1.0, hysteresis=0.05), -0.4),
        (G_NMP, Relay(1.0, deadzone=0.2), 0.0),
        (G_NMP, Relay(1.0, deadzone=0.2), 0.35),
        (G_NMP, Relay(1.0, deadzone=0.1, hysteresis=0.05), 0.2),
        (G_NMP, Relay(1.0, deadzone=0.2), 0.9),  # limping
        (G_NMP, Relay(1.0, deadzone=0.2), -0.9),  # limping, negative
        (G_INT, Relay(1.0, hysteresis=0.1), 0.0),
        (control.tf([2.0], [1.0, 3.0, 3.0, 1.0]), Relay(1.0, hysteresis=0.1), 0.2),
    ],
    ids=["hyst-r0", "hyst-r.3", "hyst-r-.4", "dz-r0", "dz-r.35", "dz-hyst", "limp", "limp-neg",
         "integrator", "third-order"],
)  # fmt: skip
def test_locus_equals_exact_simulation(plant, element, r):
    loc = _once(oscillation, plant, element, r=r)
    sim = oscillation(plant, element, r=r, method="simulation", x0=_kick(plant))
    _agree(loc, sim)
    assert loc.stable is True
    np.testing.assert_allclose(np.abs(loc.multipliers), np.abs(sim.multipliers), atol=1e-7)


def test_locus_against_solve_ivp():
    loc = _once(oscillation, G_NMP, Relay(1.0, deadzone=0.2), r=0.35)
    ivp = simulate_ivp(G_NMP, Relay(1.0, deadzone=0.2), r=0.35, t_end=80.0, x0=KICK)
    times = np.array([e.time for e in ivp.events if e.source == "off" and e.target == "plus"])
    assert 2 * PI / np.diff(times)[-1] == pytest.approx(loc.frequency, rel=1e-7)


def test_limping_mode_and_its_waveform():
    loc = _once(oscillation, G_NMP, Relay(1.0, deadzone=0.2), r=0.9)
    assert loc.mode == "limping" and set(loc.branches) == {"plus", "off"}
    neg = _once(oscillation, G_NMP, Relay(1.0, deadzone=0.2), r=-0.9)
    assert neg.mode == "limping" and set(neg.branches) == {"minus", "off"}
    assert neg.frequency == pytest.approx(loc.frequency, rel=1e-10)


# --------------------------------------------------------------------------------- none
def test_wide_dead_zone_has_no_oscillation():
    el = Relay(1.0, deadzone=0.5)
    assert oscillation(G_NMP, el).mode == "none"
    assert oscillations(G_NMP, el) == []
    assert oscillation(G_NMP, el, method="describing_function").mode == "none"
    sim = oscillation(G_NMP, el, method="simulation", x0=[2.0, 1.0])
    assert sim.mode == "none" and sim.frequency is None


def test_dead_zone_needs_a_kick_below_its_width():
    el = Relay(1.0, deadzone=0.2)
    assert oscillation(G_NMP, el, r=0.1, method="simulation").mode == "none"  # from rest
    kicked = oscillation(G_NMP, el, r=0.1, method="simulation", x0=KICK)
    assert kicked.mode == "normal"
    assert kicked.frequency == pytest.approx(oscillation(G_NMP, el, r=0.1).frequency, rel=1e-8)
    assert oscillation(G_NMP, el, r=0.3, method="simulation").mode == "normal"  # starts itself


def test_relay_stays_on_beyond_r_end():
    el = Relay(1.0, deadzone=0.2)
    assert oscillation(G_NMP, el, r=1.3).mode == "none"
    assert oscillation(G_NMP, el, r=1.3, method="simulation").mode == "none"


# --------------------------------------------------------------------------------- stability
def test_unstable_small_dead_zone_cycle_is_reported_and_repels():
    # 4/(1+s)^3 with a dead-zone relay: a small unstable and a large stable cycle (as the
    # describing function predicts)
    plant = control.tf([4.0], [1.0, 3.0, 3.0, 1.0])
    el = Relay(1.0, deadzone=0.3)
    found = _once(oscillations, plant, el)
    unstable = [o for o in found if not o.stable]
    stable = [o for o in found if o.stable]
    assert len(unstable) == 1 and len(stable) == 1
    u = unstable[0]
    assert np.max(np.abs(u.multipliers)) > 1
    assert u.amplitude < stable[0].amplitude
    # default answer: the stable one, with the unstable one named in the note
    pick = _once(oscillation, plant, el)
    assert pick.stable and "unstable" in pick.note
    # a start slightly inside the unstable cycle decays to rest, slightly outside grows to the
    # stable one
    x_on = u.states[0]
    inside = simulate(plant, el, r=0.0, t_end=200.0, x0=0.98 * x_on, branch0="off")
    assert not inside.events or inside.events[-1].time < 100.0  # settles
    outside = oscillation(plant, el, method="simulation", x0=1.02 * x_on)
    assert outside.frequency == pytest.approx(stable[0].frequency, rel=1e-8)


def test_coexisting_cycles_are_all_returned_not_only_named_in_the_note():
    plant = control.tf([4.0], [1.0, 3.0, 3.0, 1.0])
    el = Relay(1.0, deadzone=0.3)
    pick = _once(oscillation, plant, el)
    assert pick.sustained and not pick.note.startswith("UNSTABLE")
    assert len(pick.others) == 1 and pick.others[0].stable is False
    assert [o.stable for o in pick.all_cycles] == [True, False]
    found = _once(oscillations, plant, el)
    assert {o.frequency for o in pick.all_cycles} == {o.frequency for o in found}


@pytest.mark.parametrize("method", ["locus", "describing_function"])
def test_only_an_unstable_cycle_is_flagged_never_a_sustained_oscillation(method):
    # conditionally stable loop: (s+1)^2/s^3 is stable in closed loop with unit gain, the
    # saturation lowers the gain and a large motion diverges; the periodic solution between
    # the two is unstable, and it is the only one
    plant = control.tf([1.0, 2.0, 1.0], [1.0, 0.0, 0.0, 0.0])
    osc = oscillation(plant, Saturation(1.0), method=method)
    assert osc.exists and osc.stable is False and not osc.sustained
    assert osc.note.startswith("UNSTABLE")
    assert osc.others == () and osc.all_cycles == (osc,)
    none = oscillation(G_NMP, Relay(1.0, deadzone=0.5))
    assert not none.exists and not none.sustained and none.all_cycles == ()


def test_waveforms_true_and_assumed():
    # relay: the exact waveform crosses the switching levels at the switchings
    el = Relay(1.0, hysteresis=0.2)
    osc = _once(oscillation, G_NMP, el, r=0.3)
    w = osc.waveform(G_NMP, el, r=0.3, npts=512)
    assert w.saturated_fraction == 1.0 and not w.assumed
    assert w.e[0] == pytest.approx(0.2, abs=1e-9)  # first switching: on at e = +delta
    assert np.mean(w.u > 0) == pytest.approx(osc.angles[0] / PI, abs=2 / 512)
    sim = oscillation(G_NMP, el, r=0.3, method="simulation")
    ws = sim.waveform(G_NMP, el, r=0.3, npts=512)
    np.testing.assert_allclose(ws.harmonics("e", 10), w.harmonics("e", 10), atol=1e-8)
    assert ws.output_mismatch(w) < 1e-9  # both start at the same switching
    with pytest.raises(ValueError, match="r"):
        osc.waveform(G_NMP, el)  # r forgotten: the period does not close
    with pytest.raises(ValueError, match="npts"):
        osc.waveform(G_NMP, el, r=0.3, npts=63)
    with pytest.raises(ValueError, match="no oscillation"):
        oscillation(G_NMP, Relay(1.0, deadzone=0.5)).waveform(G_NMP, Relay(1.0, deadzone=0.5))
    # saturation: the locus assumes a sinusoidal input clipped for a fraction 2 beta / pi
    plant = 2.6 * G_NMP
    loc = oscillation(plant, Saturation(1.0))
    wa = loc.waveform(plant, Saturation(1.0), npts=4096)
    assert wa.assumed and wa.input_distortion < 1e-12
    assert wa.saturated_fraction == pytest.approx(2 * loc.angles[0] / PI, abs=2 / 4096)
    ws = oscillation(plant, Saturation(1.0), method="simulation", x0=[0.3, 0.0]).waveform(
        plant, Saturation(1.0), npts=4096
    )
    assert ws.input_distortion > 0.05 and ws.saturated_fraction > wa.saturated_fraction
    assert 0.01 < ws.output_mismatch(wa) < 0.1
    # describing function: the sinusoid of its amplitude
    df = oscillation(plant, Saturation(1.0), method="describing_function")
    wd = df.waveform(plant, Saturation(1.0))
    assert float(np.max(wd.e)) == pytest.approx(df.amplitude) and wd.input_distortion < 1e-12
    c = wd.harmonics("u", 5)
    assert c[0].imag == pytest.approx(0.0, abs=1e-12) and c[0].real > 0
    with pytest.raises(ValueError, match="signal"):
        wd.harmonics("x")
    with pytest.raises(ValueError, match="nmax"):
        wd.harmonics("u", 0)


def test_spurious_solution_of_the_switching_equations_is_rejected():
    # With the non-minimum-phase plant the describing function still predicts a small
    # unstable cycle; Ito's switching equations have a narrow-pulse solution there, but in it
    # e reaches -delta while rising: not a motion of the loop. Only the large cycle is found.
    el = Relay(1.0, deadzone=0.2)
    df = oscillation(G_NMP, el, method="describing_function")
    assert "unstable" in df.note
    found = oscillations(G_NMP, el)
    assert len(found) == 1 and found[0].stable


def test_multipliers_match_a_finite_difference_return_map():
    # near the end of the normal mode the dominant multiplier is about 0.2: measurable
    el = Relay(1.0, deadzone=0.2)
    osc = oscillation(G_NMP, el, r=0.651)
    mu = float(np.max(np.abs(osc.multipliers)))
    assert 0.05 < mu < 1
    x0 = osc.states[0]
    C = control.ss(G_NMP).C.reshape(-1)
    tangent = np.array([C[1], -C[0]]) / np.linalg.norm(C)  # keeps C x, i.e. e, fixed
    resp = simulate(G_NMP, el, r=0.651, t_end=6 * osc.period, x0=x0 + 1e-6 * tangent,
                    branch0=osc.branches[0])  # fmt: skip
    key = (osc.branches[-1], osc.branches[0])
    same = [e for e in resp.events if (e.source, e.target) == key]
    dev = np.array([np.linalg.norm(e.x - x0) for e in same[:4]])
    ratios = dev[1:] / dev[:-1]
    assert ratios[-1] == pytest.approx(mu, rel=0.02)


def test_cycle_multipliers_input_checks():
    osc = oscillation(G_NMP, Relay(1.0, hysteresis=0.2))
    with pytest.raises(ValueError, match="same switchings"):
        cycle_multipliers(G_NMP, Relay(1.0, hysteresis=0.2), 0.0, osc.branches, osc.states[:1],
                          osc.switching_times, osc.period)  # fmt: skip


# --------------------------------------------------------------------------------- DF
def test_describing_function_solves_harmonic_balance():
    el = Relay(1.0, hysteresis=0.2)
    df = oscillation(G_NMP, el, method="describing_function")
    G = control.tf(G_NMP)(1j * df.frequency)
    assert abs(1 + G * el.describing_function(df.amplitude)) < 1e-10
    # independent: Im and Re of G(jw) on the line Im = -pi delta / 4h, by bisection
    w = brentq(lambda x: control.tf(G_NMP)(1j * x).imag + PI * 0.2 / 4, 1.0, 1.7)
    assert df.frequency == pytest.approx(w, rel=1e-9)
    assert df.stable
    biased = oscillation(G_NMP, el, r=0.3, method="describing_function")
    assert biased.frequency == pytest.approx(df.frequency) and "ignores the bias" in biased.note


@pytest.mark.parametrize("K", [2.5, 4.0])
def test_describing_function_saturation_is_sqrt3(K):
    df = oscillation(K * G_NMP, Saturation(1.0), method="describing_function")
    assert df.frequency == pytest.approx(math.sqrt(3), rel=1e-10)
    assert Saturation(1.0).describing_function(df.amplitude).real == pytest.approx(2 / K)


# --------------------------------------------------------------------------------- saturation
def test_saturation_locus_worse_than_df_near_clipping_better_at_high_gain():
    errs = {}
    for K in (2.5, 10.0):
        plant = K * G_NMP
        sim = oscillation(plant, Saturation(1.0), method="simulation", x0=[0.3, 0.0])
        loc = oscillation(plant, Saturation(1.0))
        df = oscillation(plant, Saturation(1.0), method="describing_function")
        errs[K] = (loc.frequency / sim.frequency - 1, df.frequency / sim.frequency - 1)
        assert not loc.exact and loc.stable
    assert abs(errs[2.5][0]) > abs(errs[2.5][1])
    assert abs(errs[10.0][0]) < abs(errs[10.0][1])


def test_saturation_below_critical_gain_has_no_oscillation():
    plant = 1.5 * G_NMP
    assert oscillation(plant, Saturation(1.0)).mode == "none"
    assert oscillation(plant, Saturation(1.0), method="describing_function").mode == "none"
    assert oscillation(plant, Saturation(1.0), method="simulation", x0=[0.5, 0.0]).mode == "none"


# --------------------------------------------------------------------------------- modes
def test_mode_boundaries_and_hysteresis_against_sweeps():
    el = Relay(1.0, deadzone=0.2)
    mb = dead_zone_mode_boundaries(G_NMP, el, n_points=20)
    assert mb.r_start == 0.2 and mb.r_end == pytest.approx(1.2)
    assert mb.r_start < mb.r_limping_start < mb.r_normal_end < mb.r_end
    lo, hi = mb.r_limping_start, mb.r_normal_end
    eps = 0.2 * (hi - lo)
    # up: normal survives to just below r_normal_end, then becomes limping
    up = oscillation_sweep(G_NMP, el, [hi - 0.3, hi - eps, hi + eps], x0=KICK, t_settle=200.0)
    assert [o.mode for o in up] == ["normal", "normal", "limping"]
    # down: limping survives to just above r_limping_start, then becomes normal
    down = oscillation_sweep(G_NMP, el, [lo + eps, lo - eps], x0=up[-1].states[0], t_settle=200.0)
    assert [o.mode for o in down] == ["limping", "normal"]
    # the families meet the boundaries
    fam = mb.limping_family
    valid = fam["valid"]
    assert np.min(fam["r"][valid]) >= lo - 1e-6


# --------------------------------------------------------------------------------- errors
def test_bad_input_raises():
    with pytest.raises(ValueError, match="method"):
        oscillation(G_NMP, Relay(1.0), method="harmonic")
    with pytest.raises(ValueError, match="r must be a finite real number"):
        oscillation(G_NMP, Relay(1.0, hysteresis=0.1), r=math.nan)
    with pytest.raises(ValueError, match="r must be 0"):
        oscillation(3 * G_NMP, Saturation(1.0), r=0.1)
    with pytest.raises(ValueError, match="mode"):
        oscillation(G_NMP, Relay(1.0, hysteresis=0.1), mode="chaotic")
    with pytest.raises(ValueError, match="x0"):
        oscillation(G_NMP, Relay(1.0, hysteresis=0.1), method="simulation", x0=[1.0])
    with pytest.raises(ValueError, match="element"):
        oscillation(G_NMP, "relay")
    with pytest.raises(ValueError, match="T must be"):
        oscillation(G_NMP, Relay(1.0, hysteresis=0.1), T=-1.0)
    with pytest.raises(ValueError, match="dead zone"):
        dead_zone_mode_boundaries(G_NMP, Relay(1.0, hysteresis=0.1))
    with pytest.raises(ValueError, match="strictly proper"):
        oscillation(control.tf([1.0, 0.0], [1.0, 1.0]), Relay(1.0, hysteresis=0.1))


# --------------------------------------------------------------------------------------------
# fast paths: the same arithmetic as the straightforward code, bit for bit
def _expm_reference(X):
    """The plain degree-18 Horner scaling and squaring that ``expm_batch`` implements."""
    X = np.asarray(X, dtype=float)
    if X.ndim == 2:
        return _expm_reference(X[None])[0]
    norm = float(np.max(np.abs(X).sum(axis=-2)))
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    Y = X / (2.0**s)
    eye = np.eye(X.shape[-1])
    E = np.broadcast_to(eye, X.shape).copy()
    for k in range(18, 0, -1):
        E = eye + (Y @ E) / k
    for _ in range(s):
        E = E @ E
    return E


def test_expm_batch_is_the_plain_horner_bit_for_bit():
    import scipy.linalg

    from nlservo._lti import expm_batch

    rng = np.random.default_rng(3)
    for _ in range(400):
        N, m = int(rng.integers(1, 5)), int(rng.integers(1, 9))
        X = rng.standard_normal((N, m, m)) * 10 ** rng.uniform(-3, 2)
        for Z in (X, X[0], X.transpose(0, 2, 1), X[0].T):
            assert np.array_equal(expm_batch(Z), _expm_reference(Z))
    X = rng.standard_normal((3, 4, 4))
    ref = np.array([scipy.linalg.expm(x) for x in X])
    assert np.max(np.abs(expm_batch(X) - ref)) <= 1e-13 * np.max(np.abs(ref))
    assert expm_batch(np.zeros((0, 3, 3))).shape == (0, 3, 3)


def test_lazy_jacobian_residual_matches_the_eager_one():
    from nlservo._lti import as_state_space
    from nlservo._oscillation import _Cycle

    cyc = _Cycle(
        as_state_space(G_NMP), Relay(1.0, deadzone=0.2), 0.1, ["plus", "off", "minus", "off"]
    )
    z = np.array([0.1, 0.2, 1.0, 1.2, 0.9, 1.1])
    F, jac = cyc._residual_lazy(z)
    xs, Phis, fs = cyc.propagate(z[:2], z[2:])
    C, n, m = cyc.ss.C, 2, 4
    F_ref = np.r_[xs[m] - z[:n], [0.1 - C @ xs[k + 1] - cyc.thr[k] for k in range(m)]]
    assert np.array_equal(F, F_ref)
    # the Jacobian against central differences of F
    J = jac()
    h = 1e-6
    Jd = np.column_stack([
        (cyc._residual_lazy(z + h * e)[0] - cyc._residual_lazy(z - h * e)[0]) / (2 * h)
        for e in np.eye(z.size)
    ])  # fmt: skip
    assert np.allclose(J, Jd, rtol=1e-6, atol=1e-8)
    assert np.array_equal(cyc.residual(z)[1], J)


def test_expm_groups_is_expm_batch_per_stack():
    from nlservo._lti import expm_batch
    from nlservo._periodic import expm_groups

    rng = np.random.default_rng(4)
    for _ in range(60):
        p = int(rng.integers(1, 8))
        Xs = [rng.standard_normal((int(rng.integers(0, 5)), p, p)) * 10 ** rng.uniform(-3, 1.5)
              for _ in range(int(rng.integers(1, 6)))]  # fmt: skip
        Xs[0] = np.concatenate([Xs[0], rng.standard_normal((1, p, p))])
        for X, E in zip(Xs, expm_groups(Xs), strict=True):
            assert np.array_equal(E, expm_batch(X) if len(X) else np.zeros((0, p, p)))
    bad = np.full((1, 2, 2), np.inf)
    assert expm_groups([np.eye(2)[None], bad])[1] is None


def test_batched_line_search_gives_the_one_by_one_iterates():
    """The Newton line search evaluates its trial points in one batch: same cycle, bit for bit,
    as evaluating them one at a time, through a fold of the continuation in r (where the
    line search fails often)."""
    from nlservo._lti import as_state_space
    from nlservo._oscillation import _Cycle, _locus_dead_zone_normal

    ss = as_state_space(G_NMP)
    el = Relay(1.0, deadzone=0.2)
    fast = _locus_dead_zone_normal(ss, el, 0.3, 1.0)
    orig = _Cycle._newton

    def one_by_one(self, fun, z, maxiter=60, fun_many=None):
        return orig(self, fun, z, maxiter, None)

    try:
        _Cycle._newton = one_by_one
        slow = _locus_dead_zone_normal(ss, el, 0.3, 1.0)
    finally:
        _Cycle._newton = orig
    assert len(fast) == len(slow) == 1
    assert fast[0].frequency == slow[0].frequency
    assert np.array_equal(fast[0].states, slow[0].states)


def test_cycle_grids_by_the_affine_flow_agree_with_the_augmented_exponential():
    """validate() and waveform() sample each segment by AffineFlow.states: the same states as
    one augmented exponential per grid point, to rounding, and the same verdicts."""
    from nlservo._lti import as_state_space, expm_batch
    from nlservo._oscillation import _Cycle, _locus_dead_zone_normal

    ss = as_state_space(G_NMP)
    el = Relay(1.0, deadzone=0.2)
    osc = _locus_dead_zone_normal(ss, el, 0.3, 1.0)[0]
    cyc = _Cycle(ss, el, 0.3, list(osc.branches))
    taus = np.diff(np.append(osc.switching_times, osc.period))
    xs, _, _ = cyc.propagate(osc.states[0], taus)
    for k in range(cyc.m):
        tt = np.linspace(0.0, taus[k], 600)
        E = expm_batch(cyc.aug[k][None] * tt[:, None, None])
        ref = E[:, :2, :2] @ xs[k] + E[:, :2, 2]
        assert np.max(np.abs(cyc._grid_states(k, xs[k], tt) - ref)) < 1e-14
    assert cyc.validate(osc.states[0], taus) == ""
    e, mean, _ = cyc.waveform(osc.states[0], taus, npts=600)
    assert mean == pytest.approx(cyc.mean_e(osc.states[0], taus), abs=1e-5)
    # a shifted start is not a motion of this branch sequence: the grid finds it
    bad = taus.copy()
    bad[0] *= 1.5
    assert cyc.validate(osc.states[0], bad) != ""


def test_expm_groups_of_one_shape_in_one_array():
    from nlservo._lti import expm_batch
    from nlservo._periodic import expm_groups

    rng = np.random.default_rng(6)
    X = rng.standard_normal((7, 4, 3, 3)) * 10 ** rng.uniform(-2, 1.5, size=(7, 1, 1, 1))
    X[3, 0, 0, 0] = np.inf
    with np.errstate(all="ignore"):
        out = expm_groups(X)
    assert out[3] is None
    for g in (0, 1, 2, 4, 5, 6):
        assert np.array_equal(out[g], expm_batch(X[g]))
