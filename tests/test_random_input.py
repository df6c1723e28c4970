"""Tests of Hopkins Section V: K_eq, the output density, Eq. 35, the operating point, the
Monte-Carlo estimates and the sampled random-input loop.

Every closed form is checked against an independent computation: quadrature of the two
single-valued characteristics (Eq. 20 from scratch), python-control's describing function and
H2 norm, a boundary-value solve of the hitting-probability equation, scipy's ``solve_ivp`` and
nlservo's exact switching simulator, and Monte Carlo where the model is exact.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

import nlservo
from nlservo import (
    EQ30,
    GaussianSpectrum,
    HysteresisLimiter,
    KeqTerms,
    Linear,
    Relay,
    Saturation,
    branch_probability,
    keq,
    keq_monte_carlo,
    keq_terms,
    output_density,
    simulate_random_loop,
    simulate_sampled_loop,
)
from nlservo._random_loop import _branch_table, _MarkovInput, _position, _search_thresholds
from nlservo.hopkins import rms_error

S1, S2 = 0.12, 0.5
HL = HysteresisLimiter(S2, S1)
SAT = Saturation(S2)
SIGMAS = [0.05, 0.25, 0.5, 0.75, 1.0, 1.5, 3.0]


def gauss(y: float, s: float) -> float:
    return math.exp(-0.5 * (y / s) ** 2) / (s * math.sqrt(2 * math.pi))


def mean_square_by_quadrature(s: float, T: float) -> float:
    """Eq. 20 from scratch: a fraction T of the density sees Fig. 35, 1 - T sees Fig. 36."""

    def upper(y: float) -> float:  # Fig. 35: linear below S1, S2 above
        return y if abs(y) < S1 else math.copysign(S2, y)

    def lower(y: float) -> float:  # Fig. 36: plain saturation
        return max(-S2, min(S2, y))

    f = lambda y: (T * upper(y) ** 2 + (1 - T) * lower(y) ** 2) * gauss(y, s)  # noqa: E731
    pts = [-S2, -S1, S1, S2]
    val, _ = scipy.integrate.quad(f, -40 * s, 40 * s, points=pts, limit=400, epsabs=1e-14)
    return val


# --------------------------------------------------------------------------------------------
# Eqs. 12-28: closed forms against quadrature
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("s", SIGMAS)
def test_keq_compensated_equals_quadrature_of_two_characteristics(s):
    T = keq_terms(HL, s).T
    assert keq(HL, s) ** 2 * s * s == pytest.approx(mean_square_by_quadrature(s, T), rel=1e-10)


@pytest.mark.parametrize("s", SIGMAS)
def test_keq_saturation_equals_quadrature(s):
    assert keq(SAT, s) ** 2 * s * s == pytest.approx(mean_square_by_quadrature(s, 0.0), rel=1e-10)


def test_keq_saturation_with_slope_scales():
    sat = Saturation(1.0, slope=2.0)  # corner 0.5
    for s in (0.3, 1.0, 2.0):
        assert keq(sat, s) == pytest.approx(2.0 * keq(Saturation(0.5), s), rel=1e-13)


def test_m_reconstructed_from_table14_is_beyond_S2_over_below_S1():
    # Eq. 12 (garbled in the OCR): m = P(y > S2) / P(y < S1); the printed m of Table 14
    # (0.0334, 0.267, 0.447, 0.564, 0.640) follows to within 0.002.
    for s, m_printed in [(0.25, 0.0334), (0.5, 0.267), (0.75, 0.447), (1.0, 0.564), (1.25, 0.640)]:
        m = scipy.stats.norm.sf(S2 / s) / scipy.stats.norm.cdf(S1 / s)
        assert keq_terms(HL, s).m == pytest.approx(m, rel=1e-12)
        assert abs(m - m_printed) < 0.002
    # the printed 0.881 at sigma = 1.5 is not m: it follows from the misprinted Z = 0.4695
    t15 = KeqTerms.exact(S1 / 1.5, S2 / 1.5)
    assert abs(t15.m - 0.881) > 0.15
    assert t15.with_values(Z=0.4695).m == pytest.approx(0.881, abs=0.002)


def test_R_plus_T_is_one_and_atom_equals_T():
    for s in SIGMAS:
        t = keq_terms(HL, s)
        assert t.R + t.T == pytest.approx(1.0, abs=1e-15)
        # an identity of Hopkins' model: the atom at S2 has mass T X + R Z = T
        assert output_density(HL, s).atom_mass == pytest.approx(t.T, rel=1e-12)


def test_keq_limits_and_monotonicity():
    s = np.geomspace(0.01, 50, 200)
    for el in (HL, SAT):
        k = keq(el, s)
        # (Hopkins' compensated K_eq rises very slightly above 1 near sigma = 0.15: the held
        # branch outputs S2 > y; decreasing from sigma = 0.2 on)
        assert np.all(np.diff(k[s > 0.2]) < 0)
        assert k[0] == pytest.approx(1.0, abs=1e-12) and np.all(k < 1.001)
        assert s[-1] * k[-1] == pytest.approx(S2, rel=0.02)
    # the compensator holds the output higher: larger K_eq at every sigma
    assert np.all(keq(HL, s[s > 0.1]) > keq(SAT, s[s > 0.1]))


def test_keq_against_python_control_describing_function_limits():
    pc_sat = control.saturation_nonlinearity(S2)
    # small input: both are the linear gain
    assert keq(SAT, 1e-3) == pytest.approx(abs(control.describing_function(pc_sat, 1e-3)))
    assert keq(SAT, 1e-3) == pytest.approx(1.0, abs=1e-15)
    # large input: the output becomes a relay of level S2; its rms is S2 (K_eq sigma -> S2) and
    # its fundamental amplitude 4 S2 / pi (N(A) A -> 4 S2 / pi), so both limits give S2
    big = 1e5
    assert big * keq(SAT, big) == pytest.approx(S2, rel=1e-4)
    assert math.pi / 4 * big * abs(control.describing_function(pc_sat, big)) == pytest.approx(
        S2, rel=1e-4
    )
    # and our element's closed-form describing function is python-control's
    for A in (0.2, 0.7, 3.0):
        assert SAT.describing_function(A) == pytest.approx(
            control.describing_function(pc_sat, A), rel=1e-12
        )


def test_output_density_mass_and_mean_square():
    for split in ("hopkins", "first_order"):
        for el in (HL, SAT):
            for s in (0.2, 0.5, 1.3):
                d = output_density(el, s, split=split)
                assert d.total_mass() == pytest.approx(1.0, abs=1e-11)
                assert d.mean_square() == pytest.approx(
                    (keq(el, s, split=split) * s) ** 2, rel=1e-9
                )


def test_output_density_interval_probability_matches_quadrature():
    d = output_density(HL, 0.6)
    for a, b in [(-0.3, 0.05), (0.0, 0.1), (0.1, 0.3), (0.2, 0.45)]:
        val, _ = scipy.integrate.quad(lambda z: float(d.continuous(z)), a, b, points=[S1, -S1])
        assert d.interval_probability(a, b) == pytest.approx(val, abs=1e-12)
    assert d.interval_probability(0.45, 0.55) == pytest.approx(
        scipy.integrate.quad(lambda z: float(d.continuous(z)), 0.45, 0.5)[0] + d.atom_mass,
        abs=1e-12,
    )
    # Eq. 18: the density in the band is P(y)/(1+m), below S1 it is P(y)
    t = keq_terms(HL, 0.6)
    assert float(d.continuous(0.3)) == pytest.approx(t.R * gauss(0.3, 0.6), rel=1e-13)
    assert float(d.continuous(0.05)) == pytest.approx(gauss(0.05, 0.6), rel=1e-13)
    assert float(d.upper(0.05)) == pytest.approx(t.T * gauss(0.05, 0.6), rel=1e-13)
    assert float(d.continuous(0.6)) == 0.0


# --------------------------------------------------------------------------------------------
# the first-order (Ornstein-Uhlenbeck) split
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("s", [0.2, 0.5, 1.0])
def test_first_order_split_solves_the_hitting_probability_equation(s):
    # h solves sigma^2 h'' - y h' = 0 (the OU generator, any bandwidth), h(S1) = 0, h(S2) = 1
    y = np.linspace(S1, S2, 60)

    def rhs(x, u):
        return np.vstack([u[1], x * u[1] / s**2])

    sol = scipy.integrate.solve_bvp(
        rhs, lambda a, b: np.array([a[0], b[0] - 1]), y, np.vstack([(y - S1) / (S2 - S1), y * 0])
    )
    assert sol.success
    yy = np.linspace(S1 + 1e-3, S2 - 1e-3, 25)
    np.testing.assert_allclose(
        branch_probability(HL, s, yy, split="first_order"), sol.sol(yy)[0], atol=1e-6
    )


def test_held_fraction_against_quadrature_of_branch_probability():
    for s in (0.3, 0.8):
        assert nlservo.held_fraction(HL, s) == pytest.approx(keq_terms(HL, s).T, rel=1e-14)
        num, _ = scipy.integrate.quad(
            lambda y, s=s: float(branch_probability(HL, s, y, split="first_order")) * gauss(y, s),
            S1,
            S2,
        )
        den = scipy.stats.norm.cdf(S2 / s) - scipy.stats.norm.cdf(S1 / s)
        assert nlservo.held_fraction(HL, s, split="first_order") == pytest.approx(
            num / den, rel=1e-9
        )
    with pytest.raises(ValueError, match="element"):
        nlservo.held_fraction(SAT, 1.0)


def test_loop_difference_paired():
    p = control.tf([1], [1, 2.0, 0])
    kw = dict(dt=0.02, duration=30.0, burn_in=5.0, n_chains=10, seed=3)
    a = simulate_random_loop(p, HL, **kw)
    b = simulate_random_loop(p, SAT, **kw)
    d, se = nlservo.loop_difference(a, b)
    assert d == pytest.approx(a.sigma_e - b.sigma_e, rel=1e-14)
    assert 0 < se < 0.2 * math.hypot(a.sigma_e_se, b.sigma_e_se)  # pairing pays
    dx, _ = nlservo.loop_difference(a, b, extrapolate=True)
    assert dx == pytest.approx(a.sigma_e_extrapolated - b.sigma_e_extrapolated, rel=1e-14)
    other = simulate_random_loop(p, SAT, **{**kw, "seed": 4})
    with pytest.raises(ValueError, match="same input"):
        nlservo.loop_difference(a, other)


def _assert_same_run(a, b):
    """Every field of two RandomLoopResult equal bit for bit (arrays, dicts, floats)."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape and np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


@pytest.mark.parametrize(
    "inp, halving",
    [(None, True), (None, False), (GaussianSpectrum("gaussian", 1.0, 1.0), True)],
)
def test_random_loop_paired_equals_separate_runs(inp, halving):
    # several elements stepped in one loop on the same input paths: each result is bit for
    # bit that of its own run with the same seed (elements with different thresholds, so the
    # merged branch table is exercised; 3 chains: matmul sizes off the BLAS block sizes)
    p = control.tf([1], [1, 0.6, 0])
    els = [HL, SAT, Relay(0.3, hysteresis=0.1), Linear(1.0)]
    for k in (3, 20):
        kw = dict(input=inp, dt=0.01, duration=12.0, burn_in=3.0, n_chains=k, halving=halving)
        runs = simulate_random_loop(p, els, seed=5, **kw)
        assert isinstance(runs, tuple) and len(runs) == len(els)
        for el, run in zip(els, runs, strict=True):
            _assert_same_run(run, simulate_random_loop(p, el, seed=5, **kw))
        assert len({r.sigma_e for r in runs}) == len(els)  # the elements really differ
        _assert_same_run(simulate_random_loop(p, (SAT,), seed=5, **kw)[0], runs[1])
    d, se = nlservo.loop_difference(*runs[:2])
    assert se > 0 and d == pytest.approx(runs[0].sigma_e - runs[1].sigma_e, rel=1e-14)
    for bad in ([], [HL, "sat"], SAT.level):
        with pytest.raises(ValueError, match="element"):
            simulate_random_loop(p, bad, **kw)


def test_search_thresholds_give_the_branch_positions():
    # one left search in the merged thresholds counts t < e plus t <= e exactly: at the
    # thresholds, one ulp either side, beyond the ends, and for an element without thresholds
    for el in (HL, SAT, Relay(0.3, hysteresis=0.1, deadzone=0.2), Linear(1.0)):
        t = _branch_table(el)[0]
        e = np.concatenate(
            [t, np.nextafter(t, np.inf), np.nextafter(t, -np.inf), [-9.0, -0.3, 0.0, 0.07, 9.0]]
        )
        e = np.concatenate([e, np.random.default_rng(1).uniform(-1, 1, 200)])
        np.testing.assert_array_equal(
            np.searchsorted(_search_thresholds(t), e), _position(t, e), err_msg=repr(el)
        )


@pytest.mark.parametrize("kind", ["first_order", "second_order"])
def test_markov_input_block_draws_equal_step_draws(kind):
    # the input noise drawn in blocks of steps: the same samples, bit for bit, as one draw per
    # step, and a generator passed in is left in the same state (1100 steps: a partial block)
    sp = GaussianSpectrum(kind, 1.0, 0.7)
    g_step, g_block = np.random.default_rng(8), np.random.default_rng(8)
    by_step = _MarkovInput(sp, 0.01, 5, g_step)
    by_block = _MarkovInput(sp, 0.01, 5, g_block, n_steps=1100)
    a = np.array([by_step.next() for _ in range(1100)])
    b = np.array([by_block.next() for _ in range(1100)])
    assert np.array_equal(a, b) and np.array_equal(by_step.state, by_block.state)
    assert g_step.random() == g_block.random()


def test_branch_probability_outside_band_and_symmetry():
    y = np.array([-0.7, -0.3, -0.05, 0.0, 0.05, 0.3, 0.7])
    for split in ("hopkins", "first_order"):
        p = branch_probability(HL, 0.5, y, split=split)
        np.testing.assert_array_equal(p[[0, 6]], [1.0, 1.0])
        np.testing.assert_array_equal(p[[2, 3, 4]], [0.0, 0.0, 0.0])
        assert p[1] == pytest.approx(p[5])


# --------------------------------------------------------------------------------------------
# Monte Carlo through the stateful element
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["first_order", "second_order", "gaussian", "band_limited"])
def test_monte_carlo_saturation_within_confidence_interval(kind):
    # a static element: K_eq depends only on the Gaussian marginal, whatever the spectrum
    for s in (0.4, 1.0):
        est = keq_monte_carlo(SAT, s, spectrum=kind, dt=0.05, duration=300.0, n_chains=12, seed=11)
        z = (est.keq - keq(SAT, s)) / est.keq_se
        assert abs(z) < 4.0, (kind, s, est.keq, keq(SAT, s), est.keq_se)
        # Booton's gain for the limiter is 2 Phi(a/sigma) - 1 (Price's theorem)
        booton = 2 * scipy.stats.norm.cdf(S2 / s) - 1
        assert abs(est.cross_gain - booton) < 4 * est.cross_gain_se


def test_monte_carlo_histogram_matches_output_density():
    edges = np.array([-0.7, -0.45, -0.3, -0.15, -0.05, 0.05, 0.15, 0.3, 0.45, 0.7])
    est = keq_monte_carlo(SAT, 0.6, dt=0.05, duration=400.0, n_chains=12, bins=edges, seed=5)
    d = output_density(SAT, 0.6)
    exact = np.array(
        [d.interval_probability(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    )
    assert np.all(np.abs(est.bin_probability - exact) < 4.5 * est.bin_probability_se)
    # the compensated limiter is linear below its dropout point in every model: exact there
    inner = np.array([-0.11, -0.06, 0.0, 0.06, 0.11])
    est = keq_monte_carlo(HL, 0.6, dt=0.02, duration=300.0, n_chains=12, bins=inner, seed=6)
    dh = output_density(HL, 0.6)
    exact = np.array(
        [dh.interval_probability(a, b) for a, b in zip(inner[:-1], inner[1:], strict=True)]
    )
    assert np.all(np.abs(est.bin_probability - exact) < 4.5 * est.bin_probability_se)


def test_monte_carlo_rejects_hopkins_split_and_matches_first_order_split():
    # first-order input: the true held fraction in the band is far from Hopkins' T
    s, dt = 0.5, 0.002
    est = keq_monte_carlo(HL, s, dt=dt, duration=300.0, n_chains=12, seed=7)
    T_hop = keq_terms(HL, s).T
    assert (est.band_fraction - T_hop) / est.band_fraction_se > 10
    # ... and close to the exact continuous-time split; the sampled element misses crossings
    # between samples, a bias of leading order beta * sigma_loc * sqrt(dt) in the thresholds
    # (Broadie-Glasserman-Kou, beta = 0.5826, local diffusion sigma_loc = sqrt(2) sigma)
    shift = 0.5826 * math.sqrt(2) * s * math.sqrt(dt)
    shifted = HysteresisLimiter(S2 + shift, S1 - shift)
    k_exact = keq(HL, s, split="first_order")
    bias = abs(keq(shifted, s, split="first_order") - k_exact)
    assert abs(est.keq - k_exact) < 4 * est.keq_se + bias
    assert abs(est.keq - keq(HL, s)) > abs(est.keq - k_exact)


def test_monte_carlo_is_reproducible_and_validates():
    a = keq_monte_carlo(SAT, 0.5, dt=0.05, duration=20.0, n_chains=3, seed=1)
    b = keq_monte_carlo(SAT, 0.5, dt=0.05, duration=20.0, n_chains=3, seed=1)
    assert a.keq == b.keq
    with pytest.raises(ValueError, match="sigma"):
        keq_monte_carlo(SAT, 0.0)
    with pytest.raises(ValueError, match="spectrum"):
        keq_monte_carlo(SAT, 0.5, spectrum="pink")
    with pytest.raises(ValueError, match="bandwidth"):
        keq_monte_carlo(SAT, 0.5, bandwidth=-1.0)
    with pytest.raises(ValueError, match="dt"):
        keq_monte_carlo(SAT, 0.5, spectrum="gaussian", dt=2.0)
    with pytest.raises(ValueError, match="n_chains"):
        keq_monte_carlo(SAT, 0.5, n_chains=1)
    with pytest.raises(ValueError, match="band_bins"):
        keq_monte_carlo(SAT, 0.5, band_bins=4)
    with pytest.raises(ValueError, match="seed"):
        keq_monte_carlo(SAT, 0.5, seed=None)


def test_keq_bad_input():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="sigma"):
            keq(HL, bad)
    with pytest.raises(ValueError, match="split"):
        keq(HL, 1.0, split="markov")
    with pytest.raises(ValueError, match="element"):
        keq(Relay(1.0, hysteresis=0.1), 1.0)
    with pytest.raises(ValueError, match="element"):
        output_density(Linear(1.0), 1.0)
    assert keq(Linear(-2.0), 0.3) == 2.0


# --------------------------------------------------------------------------------------------
# Gaussian processes
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["first_order", "second_order", "gaussian", "band_limited"])
def test_spectrum_normalisation_and_correlation(kind):
    sp = GaussianSpectrum(kind, bandwidth=1.7, sigma=0.8)
    var, _ = scipy.integrate.quad(lambda w: float(sp.density(w)), 0, np.inf, limit=400)
    if kind == "band_limited":
        var, _ = scipy.integrate.quad(lambda w: float(sp.density(w)), 0, 1.7)
    assert var / math.pi == pytest.approx(0.64, rel=1e-8)
    # rho(tau) is the Fourier transform of the spectrum
    for tau in (0.3, 1.1):
        if kind == "band_limited":
            c, _ = scipy.integrate.quad(
                lambda w, tau=tau: math.pi / 1.7 * 0.64 * math.cos(w * tau), 0, 1.7
            )
        else:  # Fourier integral over [0, inf) (QUADPACK QAWF)
            c, _ = scipy.integrate.quad(
                lambda w: float(sp.density(w)), 0, np.inf, weight="cos", wvar=tau
            )
        assert c / math.pi / 0.64 == pytest.approx(float(sp.correlation(tau)), abs=2e-6)


@pytest.mark.parametrize("kind", ["first_order", "second_order", "gaussian", "band_limited"])
def test_sampled_covariance(kind):
    sp = GaussianSpectrum(kind, bandwidth=2.0, sigma=1.5)
    x = sp.sample(40000, 0.05, n_chains=8, seed=3)
    for lag in (0, 5, 15):
        prod = (x[:, : x.shape[1] - lag] * x[:, lag:]).mean(axis=1) / 2.25
        m, se = prod.mean(), prod.std(ddof=1) / math.sqrt(8)
        assert abs(m - float(sp.correlation(lag * 0.05))) < 4.5 * se + 1e-3


def test_spectrum_validation():
    with pytest.raises(ValueError, match="kind"):
        GaussianSpectrum("white")
    with pytest.raises(ValueError, match="bandwidth"):
        GaussianSpectrum("first_order", bandwidth=0.0)
    with pytest.raises(ValueError, match="sigma"):
        GaussianSpectrum("first_order", sigma=-1.0)
    with pytest.raises(ValueError, match="n must"):
        EQ30.sample(1, 0.1)
    # the first-order process is exact at any step
    assert EQ30.sample(10, 5.0).shape == (10,)


# --------------------------------------------------------------------------------------------
# the sampled loop
# --------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), which=st.integers(0, 4))
def test_branch_table_reproduces_the_loop_reference(seed, which):
    el = [
        HL,
        SAT,
        Relay(1.0, hysteresis=0.2),
        Relay(1.0, hysteresis=0.1, deadzone=0.3),
        Linear(2.0),
    ][which]
    rng = np.random.default_rng(seed)
    e = rng.normal(0, 0.5, 300)
    e[::17] = 0.3  # exact threshold values too
    names = list(el.branches)
    code0 = names.index(el.initial_branch(float(e[0])))
    ref = el._state_sequence_loop(e, code0)
    t, table, _, _ = _branch_table(el)
    s, got = code0, []
    for x in e:
        s = int(table[s, _position(t, np.array([x]))[0]])
        got.append(s)
    np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("code0", [0, 1, 2])
def test_hysteresis_state_sequence_equals_the_loop_on_long_paths(code0):
    # the region-run form of HysteresisLimiter._state_sequence against the reference loop on
    # sampled paths that jump across the dropout band, sit on the thresholds exactly and
    # start on any branch (a long rough path, a coarse one, and threshold values only)
    rng = np.random.default_rng(21 + code0)
    L, d = HL.level, HL.dropout
    marks = np.array([-L, -d, d, L, 0.0, np.nextafter(L, 1), np.nextafter(-d, -1), 0.3, -0.3])
    paths = [
        GaussianSpectrum("first_order", 1.0, 0.5).sample(20000, 0.01, seed=code0),
        rng.normal(0, 0.6, 3000),
        rng.choice(marks, 3000),
    ]
    for e in paths:
        np.testing.assert_array_equal(
            HL._state_sequence(e, code0), HL._state_sequence_loop(e, code0)
        )
    assert HL._state_sequence(np.zeros(0), code0).size == 0


def _ivp_loop(zeta: float, r, t_end: float):
    """Unity-feedback loop with a static limiter, by solve_ivp (independent reference): the
    error ``e(t)`` as a function of time (dense output)."""

    def f(t, x):
        e = r(t) - x[0]
        return [x[1], max(-S2, min(S2, e)) - 2 * zeta * x[1]]

    sol = scipy.integrate.solve_ivp(
        f, (0, t_end), [0, 0], dense_output=True, rtol=1e-10, atol=1e-12, max_step=0.01
    )
    return lambda t: r(t) - sol.sol(t)[0]


def test_sampled_loop_converges_to_solve_ivp_first_order():
    z = 0.8
    plant = control.tf([1], [1, 2 * z, 0])
    r = lambda t: 0.9 * np.sin(0.7 * t) + 0.4 * np.cos(1.9 * t)  # noqa: E731
    grids = {dt: dt * np.arange(int(round(20 / dt)) + 1) for dt in (0.02, 0.01, 0.005)}
    ref_e = _ivp_loop(z, r, max(t[-1] for t in grids.values()))  # one reference for all steps
    errs = []
    for dt, t in grids.items():
        run = simulate_sampled_loop(plant, SAT, r(t), dt)
        ref = ref_e(t)
        errs.append(np.max(np.abs(run.e - ref)))
    assert errs[2] < 0.01
    assert 1.6 < errs[0] / errs[1] < 2.4 and 1.6 < errs[1] / errs[2] < 2.4  # first order


def test_sampled_loop_against_exact_switching_simulator():
    # step of 1.0 into the compensated zeta = 0.8 loop (Hopkins II.A, dropout 0.14)
    el = HysteresisLimiter(0.5, 0.14)
    plant = control.tf([1], [1, 1.6, 0])
    exact = nlservo.simulate(plant, el, r=1.0, t_end=8.0)
    errs = []
    for dt in (0.004, 0.002, 0.001):
        n = int(round(8 / dt)) + 1
        run = simulate_sampled_loop(plant, el, np.ones(n), dt)
        ref = np.array([exact.e_at(t) for t in run.t])
        errs.append(np.max(np.abs(run.e - ref)))
    assert errs[-1] < 2e-3
    assert errs[0] > errs[1] > errs[2]


def test_random_loop_linear_element_matches_eq35():
    # with a linear element the quasi-linear theory is exact: only sampling and statistics
    z, k = 1.0, 0.8
    res = simulate_random_loop(
        control.tf([k], [1, 2 * z, 0]),
        Linear(1.0),
        dt=0.01,
        duration=200.0,
        burn_in=30.0,
        n_chains=40,
        seed=2,
    )
    assert abs(res.sigma_e - rms_error(k, z)) < 4 * res.sigma_e_se + 2 * abs(res.halving_difference)
    cv, cv_se = res.estimate(extrapolate=True, control_variate=True)
    assert cv_se < 0.7 * res.sigma_e_se  # the input's own mean square explains much noise
    assert abs(cv - rms_error(k, z)) < 4 * cv_se + abs(res.halving_difference)
    assert np.mean(res.chain_input_mean_square) == pytest.approx(0.5, rel=0.05)
    assert abs(res.excess_kurtosis) < 4 * res.excess_kurtosis_se + 0.02
    assert res.keq_measured == pytest.approx(1.0, rel=1e-12)


def test_random_loop_validation_and_reproducibility():
    plant = control.tf([1], [1, 2.0, 0])
    a = simulate_random_loop(plant, HL, dt=0.02, duration=10.0, burn_in=2.0, n_chains=4, seed=9)
    b = simulate_random_loop(plant, HL, dt=0.02, duration=10.0, burn_in=2.0, n_chains=4, seed=9)
    assert a.sigma_e == b.sigma_e and a.band_fraction == b.band_fraction
    with pytest.raises(ValueError, match="dt"):
        simulate_random_loop(plant, HL, dt=0.5)
    with pytest.raises(ValueError, match="n_chains"):
        simulate_random_loop(plant, HL, n_chains=1)
    with pytest.raises(ValueError, match="input"):
        simulate_random_loop(plant, HL, input="first_order")
    with pytest.raises(ValueError, match="plant"):
        simulate_random_loop(control.tf([1, 0, 0], [1, 2, 1]), HL)


@pytest.mark.parametrize(
    "inp, halving",
    [(None, True), (None, False), (GaussianSpectrum("second_order", 1.0, 0.8), True)],
)
def test_random_loop_plant_sweep_equals_separate_runs(inp, halving):
    # a sweep of plants stepped in one loop (different burn-ins, so the runs start at different
    # steps and are reset to rest there; a third-order plant and one with another output row go
    # to their own groups): each result is bit for bit that of a separate call
    plants = [
        control.tf([1], [1, 0.6, 0]),
        control.tf([1], [1, 2.0, 0]),
        control.tf([2], [1, 3.0, 2.0, 0]),
        control.tf([1, 1], [1, 3.0, 0]),
        control.tf([1], [1, 1.2, 0]),
    ]
    burn = [3.0, 0.0, 1.0, 2.0, 1.24]  # 1.24 / 0.02 = 62 steps: rounded to even with halving

    def seeds():  # ints and a generator
        return [5, 6, 7, np.random.default_rng(8), 9]

    kw = dict(input=inp, dt=0.02, duration=8.0, n_chains=3, halving=halving)
    els = (Relay(0.3, hysteresis=0.1), HL, SAT)  # the relay's first branch has an offset
    sweep = simulate_random_loop(plants, els, burn_in=burn, seed=seeds(), **kw)
    assert isinstance(sweep, list) and len(sweep) == len(plants)
    for i, (p, b, runs) in enumerate(zip(plants, burn, sweep, strict=True)):
        for el, run in zip(els, runs, strict=True):
            _assert_same_run(run, simulate_random_loop(p, el, burn_in=b, seed=seeds()[i], **kw))
    single = simulate_random_loop(plants[:2], SAT, burn_in=burn[:2], seed=seeds()[:2], **kw)
    _assert_same_run(single[1], sweep[1][2])
    # one seed for all plants: each run as a separate call with that seed
    same_seed = simulate_random_loop(plants[:2], SAT, burn_in=1.0, seed=4, **kw)
    _assert_same_run(same_seed[1], simulate_random_loop(plants[1], SAT, burn_in=1.0, seed=4, **kw))
    with pytest.raises(ValueError, match="seed"):
        simulate_random_loop(plants[:2], SAT, seed=[1], **kw)
    g = np.random.default_rng(1)
    with pytest.raises(ValueError, match="generator"):
        simulate_random_loop(plants[:2], SAT, seed=[g, g], **kw)
    with pytest.raises(ValueError, match="burn_in"):
        simulate_random_loop(plants[:2], SAT, burn_in=[1.0, -1.0], **kw)
    with pytest.raises(ValueError, match="plant"):
        simulate_random_loop([], SAT, **kw)
    with pytest.raises(ValueError, match="burn_in"):
        simulate_random_loop(plants[0], SAT, burn_in=[1.0], **kw)


def test_random_loop_sweep_against_the_sampled_loop():
    # independent check of a late-starting run of a sweep: with no burn-in its recorded error
    # path is simulate_sampled_loop's (scalar stepping, matrix-vector products) on its input
    plants = [control.tf([1], [1, 0.6, 0]), control.tf([1], [1, 2.0, 0])]
    kw = dict(dt=0.01, duration=6.0, n_chains=2, burn_in=[2.0, 0.0], seed=[3, 4])
    runs = simulate_random_loop(plants, HL, **kw)
    ref = simulate_sampled_loop(plants[1], HL, runs[1].r_path, 0.01)
    np.testing.assert_allclose(runs[1].e_path, ref.e, rtol=0, atol=1e-12)
    assert np.max(np.abs(runs[1].e_path)) > 0.3  # the element switched


@pytest.mark.parametrize("kind", ["first_order", "second_order"])
def test_markov_input_blocks_equal_step_draws(kind):
    # block() returns the values of as many next() calls, bit for bit, for any split into
    # blocks (across the noise blocks of 512 steps), and leaves the same state and generator
    sp = GaussianSpectrum(kind, 1.3, 0.7)
    g_step, g_block = np.random.default_rng(11), np.random.default_rng(11)
    by_step = _MarkovInput(sp, 0.01, 4, g_step, n_steps=1400)
    by_block = _MarkovInput(sp, 0.01, 4, g_block, n_steps=1400)
    a = np.array([by_step.next() for _ in range(1400)])
    b = np.concatenate([by_block.block(n) for n in (1, 300, 511, 2, 586)])
    assert a.view(np.int64).tolist() == b.view(np.int64).tolist()
    assert np.array_equal(by_step.state, by_block.state)
    assert g_step.random() == g_block.random()


@pytest.mark.parametrize("kind", ["first_order", "second_order", "gaussian", "band_limited"])
def test_chain_sampler_equals_sample(kind):
    # the single-realisation sampler with work arrays: bit for bit sample(n, dt, seed=rng),
    # call after call (the work arrays are overwritten), the generators left in step
    sp = GaussianSpectrum(kind, 0.8, 0.6)
    smp = sp._chain_sampler(3001, 0.01)
    ga, gb = np.random.default_rng(2).spawn(3), np.random.default_rng(2).spawn(3)
    for a, b in zip(ga, gb, strict=True):
        x, y = sp.sample(3001, 0.01, seed=a), smp(b)
        assert x.view(np.int64).tolist() == y.view(np.int64).tolist()
        assert a.random() == b.random()
    with pytest.raises(ValueError, match="n must"):
        sp._chain_sampler(1, 0.01)


@pytest.mark.parametrize("kind", ["second_order", "gaussian", "band_limited"])
def test_chain_sampler_is_the_real_part_of_the_complex_fft(kind):
    # the real FFT of the single-chain sampler against the complex FFT it replaces (the first
    # realisation of the pair sample draws): the same normal vectors, the real part of
    # fft(scale * (a + 1j b)), to rounding; and against a direct sum at a few instants
    from nlservo._random_process import _real_part_of_fft

    sp = GaussianSpectrum(kind, 0.8, 0.6)
    n = 3001
    smp = sp._chain_sampler(n, 0.01)
    x = smp(np.random.default_rng(9)).copy()
    g = np.random.default_rng(9)
    a, b = g.standard_normal(smp.m), g.standard_normal(smp.m)
    ref = np.fft.fft(smp.scale * a + 1j * (smp.scale * b)).real[:n]
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-14 * np.sqrt(smp.m) * np.abs(ref).max())
    assert np.std(x) > 0.3  # a realisation of rms 0.6, not a degenerate one
    j = np.arange(smp.m)
    for k in (0, 1, 777, n - 1):
        th = 2 * np.pi * (j * k % smp.m) / smp.m
        direct = np.sum(smp.scale * a * np.cos(th) + smp.scale * b * np.sin(th))
        assert abs(x[k] - direct) < 1e-12
    # no symmetry of the inputs is assumed: random p, q of an even length
    p, q = g.standard_normal(10), g.standard_normal(10)
    got = _real_part_of_fft(p, q, 6, np.empty(6, dtype=complex))
    np.testing.assert_allclose(got, np.fft.fft(p + 1j * q).real[:6], rtol=0, atol=1e-13)


def test_scalar_held_probability_equals_the_array_form():
    # the quadratures' integrand with the barrier constants computed once: the values of
    # _held_probability_ou, bit for bit, inside the band, at its ends and clipped outside
    from nlservo._keq import _held_probability_ou, _held_probability_scalar

    for x1, x2 in ((0.24, 1.0), (0.12 / 0.7, 0.5 / 0.7), (0.05, 4.0)):
        h = _held_probability_scalar(x1, x2)
        us = np.r_[np.linspace(x1 - 0.1, x2 + 0.1, 57), x1, x2]
        got = [h(float(u)) for u in us]
        ref = [float(_held_probability_ou(float(u), x1, x2)) for u in us]
        assert got == ref
        assert got[0] == 0.0 and got[-1] == 1.0 and 0.0 < h(0.5 * (x1 + x2)) < 1.0


# --------------------------------------------------------------------------- sampled element
def test_sampling_correction_matches_the_sampled_element():
    """Siegmund's barrier shift predicts the held fraction of the element sampled every dt."""
    hl = HysteresisLimiter(0.5, 0.12)
    cont = nlservo.held_fraction(hl, 0.5, split="first_order")
    for dt in (0.02, 0.08):
        est = keq_monte_carlo(hl, 0.5, dt=dt, duration=400.0, n_chains=40, seed=11)
        model = nlservo.held_fraction(hl, 0.5, split="first_order", sampling_step=dt)
        assert abs(est.band_fraction - model) < 4 * est.band_fraction_se, dt
        k_model = keq(hl, 0.5, split="first_order", sampling_step=dt)
        assert abs(est.keq - k_model) < 4 * est.keq_se, dt
    assert cont - est.band_fraction > 4 * est.band_fraction_se  # at dt = 0.08 the bias is real


def test_sampling_correction_consistency():
    hl = HysteresisLimiter(0.5, 0.12)
    d = nlservo.output_density(hl, 0.7, split="first_order", sampling_step=0.01)
    assert abs(d.total_mass() - 1.0) < 1e-10
    assert (
        abs(
            math.sqrt(d.mean_square()) / 0.7 - keq(hl, 0.7, split="first_order", sampling_step=0.01)
        )
        < 1e-9
    )
    # held fraction = band mass of the held branch / band mass
    band = scipy.stats.norm.cdf(0.5 / 0.7) - scipy.stats.norm.cdf(0.12 / 0.7)
    held = d.atom_mass_upper - 0.0  # the held part of the atom is the held band mass
    assert (
        abs(held / band - nlservo.held_fraction(hl, 0.7, split="first_order", sampling_step=0.01))
        < 1e-9
    )
    # sampling_step = 0 is continuous time
    assert nlservo.held_fraction(hl, 0.7, split="first_order", sampling_step=0.0) == (
        nlservo.held_fraction(hl, 0.7, split="first_order")
    )


@pytest.mark.parametrize(
    "kw",
    [
        {"split": "first_order", "sampling_step": -0.1},
        {"split": "first_order", "sampling_step": math.nan},
        {"split": "hopkins", "sampling_step": 0.01},
        {"split": "first_order", "sampling_step": 5.0},  # shift beyond the dropout barrier
    ],
)
def test_sampling_step_bad_input(kw):
    hl = HysteresisLimiter(0.5, 0.12)
    with pytest.raises(ValueError, match="sampling_step"):
        nlservo.held_fraction(hl, 0.5, **kw)
    with pytest.raises(ValueError, match="sampling_step"):
        nlservo.output_density(hl, 0.5, **kw)


def test_histogram_check_accepts_the_exact_and_rejects_a_wrong_density():
    sat = Saturation(0.5)
    edges = np.r_[-0.6, np.linspace(-0.499, 0.499, 11), 0.6]
    est = keq_monte_carlo(sat, 0.5, duration=200.0, n_chains=10, bins=edges, seed=5)
    good = nlservo.output_density(sat, 0.5).histogram_check(est)
    bad = nlservo.output_density(sat, 0.8).histogram_check(est)
    assert good.accepted and good.p_value > 0.01
    assert not bad.accepted and bad.p_value < 1e-4
    assert good.threshold == pytest.approx(scipy.stats.t.ppf(1 - 0.01 / (2 * 12), 9))
    assert abs(good.expected.sum() - 1.0) < 1e-12
    with pytest.raises(ValueError, match="alpha"):
        nlservo.output_density(sat, 0.5).histogram_check(est, alpha=1.5)
    no_bins = keq_monte_carlo(sat, 0.5, duration=20.0, n_chains=2, seed=5)
    with pytest.raises(ValueError, match="histogram"):
        nlservo.output_density(sat, 0.5).histogram_check(no_bins)
