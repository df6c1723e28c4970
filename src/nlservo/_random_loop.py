"""The sampled closed loop with a random input: the quasi-linear analysis checked by simulation.

:func:`simulate_sampled_loop` runs a loop with a nonlinear element, driven by a seeded Gaussian
process, on a fine grid (exact discretisation of the plant); :func:`simulate_random_loop`
estimates the loop's rms error and K_eq with their standard errors; :func:`loop_difference`
compares two element choices on the same input path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.signal
import scipy.special
import scipy.stats

from ._elements import Element, HysteresisLimiter
from ._keq import (
    _check_input,
)
from ._keq_monte_carlo import _mean_se, _ratio_se
from ._lti import as_state_space
from ._random_process import GaussianSpectrum, as_generator
from ._types import Plant

__all__ = [
    "SampledLoop",
    "simulate_sampled_loop",
    "RandomLoopResult",
    "simulate_random_loop",
    "loop_difference",
]


def _positions(t: np.ndarray) -> list[float]:
    """One input value for each position on the line cut by the sorted thresholds ``t``:
    below ``t[0]``, each threshold itself, and the midpoint of each gap (past ``t[-1]``: one
    above it); ``[0.0]`` when there is no threshold."""
    if not t.size:
        return [0.0]
    rep = [t[0] - 1.0]
    for i in range(t.size):
        rep.append(t[i])
        rep.append((t[i] + t[i + 1]) / 2 if i < t.size - 1 else t[-1] + 1.0)
    return rep


def _branch_table(element: Element) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Next-branch table for one sample, reproducing ``Element._state_sequence_loop``.

    The input line is cut at every threshold; position ``2i`` is the open interval with ``i``
    thresholds below the input, ``2i + 1`` the threshold ``t_(i+1)`` itself. Returns
    ``(thresholds, table[state, position], gains, offsets)``.
    """
    names = list(element.branches)
    thr = sorted({tr.threshold for n in names for tr in element.transitions(n)})
    t = np.array(thr, dtype=float)
    rep = _positions(t)
    table = np.empty((len(names), len(rep)), dtype=np.intp)
    for s0 in range(len(names)):
        for j, x in enumerate(rep):
            table[s0, j] = element._state_sequence_loop(np.array([x]), s0)[0]
    gains = np.array([element.branches[n].gain for n in names])
    offs = np.array([element.branches[n].offset for n in names])
    return t, table, gains, offs


def _position(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    return np.searchsorted(t, e, side="left") + np.searchsorted(t, e, side="right")


def _search_thresholds(t: np.ndarray) -> np.ndarray:
    """``s`` with ``np.searchsorted(s, e) == _position(t, e)``: one search instead of two.

    ``_position`` counts ``t < e`` plus ``t <= e``; ``t <= e`` exactly when the double just
    below ``t`` is ``< e``, so both counts are one left search in ``t`` merged with those.
    """
    return np.sort(np.concatenate([t, np.nextafter(t, -np.inf)]))


def _discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold transition ``x+ = Phi x + Gamma u`` over ``dt``."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B
    E = scipy.linalg.expm(aug * dt)
    return E[:n, :n], E[:n, n]


@dataclass(frozen=True)
class SampledLoop:
    """One run of the sampled loop: samples at ``t_k = k dt``.

    Attributes
    ----------
    t, r, e, u, c : ndarray
        Time, input, error ``e = r - c``, element output (held over ``[t_k, t_k + dt)``) and
        plant output, at the sample instants.
    branch : ndarray of str
        Branch of the element after each sample.
    """

    t: np.ndarray
    r: np.ndarray
    e: np.ndarray
    u: np.ndarray
    c: np.ndarray
    branch: np.ndarray


def _check_dt(dt: float, A: np.ndarray, B: np.ndarray, C: np.ndarray, wc: float) -> float:
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    rate = max(
        wc,
        float(np.max(np.abs(np.linalg.eigvals(A)))),
        float(np.max(np.abs(np.linalg.eigvals(A - np.outer(B, C))))),
    )
    if dt * rate > 0.1:
        raise ValueError(
            f"dt must be <= 0.1 / {rate:.4g} = {0.1 / rate:.4g} (the fastest rate of the plant, "
            f"the unit-gain loop and the input), got {dt!r}"
        )
    return dt


def simulate_sampled_loop(
    plant: Plant,
    element: Element,
    r: np.ndarray,
    dt: float,
    *,
    x0: np.ndarray | None = None,
    branch0: str | None = None,
) -> SampledLoop:
    """The loop ``e = r - c``, ``u = N(e)``, ``c = G u`` sampled every ``dt``.

    At each instant ``t_k`` the error ``e_k = r_k - C x_k`` is formed, the stateful element
    gives ``u_k``, and ``u_k`` is held until ``t_(k+1)``; the plant moves over the step by its
    exact zero-order-hold transition (matrix exponential). The only approximation is the
    hold of ``u`` (and switching only at the samples): first order in ``dt`` for a smooth
    input; for an input that is not differentiable (first-order spectrum) the branch timing of
    a hysteresis element converges more slowly. Check by halving ``dt``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO continuous-time plant.
    element : Element
    r : array_like
        Input samples ``r(t_k)``.
    dt : float
        Step (> 0, at most a tenth of the fastest time constant).
    x0 : array_like, optional
        Initial plant state (default rest).
    branch0 : str, optional
        Initial branch (default: ``element.initial_branch(e_0)``).

    Returns
    -------
    SampledLoop

    References
    ----------
    Hopkins 1964, Fig. 41 (the loop of Section V.C).

    Examples
    --------
    >>> from nlservo import Saturation
    >>> import control
    >>> run = simulate_sampled_loop(control.tf([1], [1, 2, 0]), Saturation(0.5),
    ...                             np.ones(4001), 0.005)
    >>> abs(float(run.e[-1])) < 1e-4           # a unit step has settled by t = 20
    True
    """
    ss = as_state_space(plant)
    rr = np.asarray(r, dtype=float).reshape(-1)
    if rr.size == 0 or not np.all(np.isfinite(rr)):
        raise ValueError("r must be a non-empty array of finite values")
    dt = _check_dt(dt, ss.A, ss.B, ss.C, 0.0)
    Phi, Gam = _discretise(ss.A, ss.B, dt)
    t_thr, table, gains, offs = _branch_table(element)
    names = list(element.branches)
    x = np.zeros(ss.order) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x.shape != (ss.order,):
        raise ValueError(f"x0 must have {ss.order} entries, got {x.size}")
    n = rr.size
    e = np.empty(n)
    u = np.empty(n)
    c = np.empty(n)
    code = np.empty(n, dtype=np.intp)
    e0 = rr[0] - ss.C @ x
    if branch0 is None:
        s = names.index(element.initial_branch(float(e0)))
    else:
        element.check_branch(branch0, float(e0))
        s = names.index(branch0)
    for k in range(n):
        c[k] = ss.C @ x
        e[k] = rr[k] - c[k]
        s = int(table[s, _position(t_thr, np.array([e[k]]))[0]])
        code[k] = s
        u[k] = gains[s] * e[k] + offs[s]
        x = Phi @ x + Gam * u[k]
    return SampledLoop(
        t=dt * np.arange(n), r=rr, e=e, u=u, c=c, branch=np.array(names, dtype=object)[code]
    )


class _MarkovInput:
    """Exact sampling, step by step, of first- and second-order Gaussian inputs (many chains).

    With ``n_steps`` (the number of :meth:`next` calls to come) the driving noise is drawn in
    blocks of steps instead of one call per step: the same numbers from the generator (it fills
    a block in the order of the separate draws), and never more than ``n_steps`` steps of it, so
    a generator passed in is left in the same state.
    """

    _BLOCK = 512

    def __init__(
        self,
        sp: GaussianSpectrum,
        dt: float,
        k: int,
        rng: np.random.Generator,
        n_steps: int | None = None,
    ):
        self.rng, self.k = rng, k
        self._left = n_steps  # steps of noise not yet drawn (None: draw at every step)
        self._noise = np.empty((0, k, 1))
        self._i = 0
        wc, s = sp.bandwidth, sp.sigma
        if sp.kind == "first_order":
            Ac = np.array([[-wc]])
            G = np.array([s * math.sqrt(2 * wc)])
        else:  # second order: q' = -wc q + g w, r' = -wc r + wc q, g^2 = 4 sigma^2 wc
            Ac = np.array([[-wc, 0.0], [wc, -wc]])
            G = np.array([2 * s * math.sqrt(wc), 0.0])
        P = scipy.linalg.solve_continuous_lyapunov(Ac, -np.outer(G, G))
        F = scipy.linalg.expm(Ac * dt)
        Qd = P - F @ P @ F.T
        self.F = F
        self.Lq = _psd_sqrt(Qd)
        self.state = rng.standard_normal((k, Ac.shape[0])) @ _psd_sqrt(P).T

    def next(self) -> np.ndarray:
        r = self.state[:, -1].copy()
        if self._left is None:
            w = self.rng.standard_normal((self.k, self.F.shape[0]))
            self.state = self.state @ self.F.T + w @ self.Lq.T
            return r
        if self._i == self._noise.shape[0]:
            self._draw_block()
        self.state = self.state @ self.F.T + self._noise[self._i]
        self._i += 1
        return r

    def _draw_block(self) -> None:
        b = min(self._BLOCK, self._left)
        if b <= 0:
            raise RuntimeError("_MarkovInput: more steps than n_steps")  # pragma: no cover
        w = self.rng.standard_normal((b, self.k, self.F.shape[0]))
        if self.F.shape[0] == 1:
            # one product per sample: w @ Lq.T (one (k, 1) @ (1, 1) product per step) rounds
            # w * Lq once, as the elementwise product does; no per-step BLAS call
            self._noise = w * self.Lq[0, 0]
        else:
            self._noise = w @ self.Lq.T  # one (k, d) @ Lq.T product per step
        self._left -= b
        self._i = 0

    def block(self, b: int) -> np.ndarray:
        """The next ``b`` values, shape ``(b, k)``: bit for bit ``b`` calls of :meth:`next`.

        The first-order recursion ``s+ = s f + w`` runs over the block in one
        :func:`scipy.signal.lfilter` call (``y = w + z``, ``z = f y``: the same two roundings
        per step as the matrix products of :meth:`next`); the second-order one steps.
        """
        if self._left is None or self.F.shape[0] != 1:
            return np.array([self.next() for _ in range(b)]).reshape(b, self.k)
        out = np.empty((b, self.k))
        f = float(self.F[0, 0])
        fill = 0
        while fill < b:
            if self._i == self._noise.shape[0]:
                self._draw_block()
            take = min(b - fill, self._noise.shape[0] - self._i)
            w = self._noise[self._i : self._i + take, :, 0]
            s0 = self.state[:, 0]
            y, _ = scipy.signal.lfilter([1.0], [1.0, -f], w, axis=0, zi=(s0 * f)[None, :])
            out[fill] = s0
            out[fill + 1 : fill + take] = y[: take - 1]
            self.state = y[take - 1][:, None].copy()
            self._i += take
            fill += take
        return out


def _psd_sqrt(M: np.ndarray) -> np.ndarray:
    vals, vecs = np.linalg.eigh(0.5 * (M + M.T))
    return vecs * np.sqrt(np.clip(vals, 0.0, None))


@dataclass(frozen=True)
class RandomLoopResult:
    """Statistics of the sampled loop of Fig. 41 driven by a stationary Gaussian input.

    Attributes
    ----------
    sigma_e, sigma_e_se : float
        rms error at the step ``dt`` and its standard error (independent realisations).
    ci95 : tuple of float
        95 % confidence interval of ``sigma_e`` (Student t).
    sigma_e_coarse : float or None
        rms error on the same input paths with the step ``2 dt`` (if ``halving``).
    halving_difference, halving_difference_se : float or None
        ``sigma_e_coarse - sigma_e`` and its (paired) standard error: the discretisation error
        of the ``dt`` run is about ``difference / (2^p - 1)`` for a method of order ``p``.
    sigma_u : float
        rms element output.
    keq_measured, keq_measured_se : float
        ``sigma_u / sigma_e``, the equivalent gain the element shows in the loop.
    excess_kurtosis, excess_kurtosis_se : float
        Of the error samples (0 for a Gaussian error, the assumption of V.B.3).
    branch_fractions : dict of str to float
    band_fraction : float or None
        Compensated limiter: held fraction of the samples with ``S1 < |e| < S2``.
    dt, duration, burn_in : float
    n_chains : int
    input : GaussianSpectrum
    t, e_path, r_path : ndarray
        The first realisation (after the burn-in), for plotting.
    chain_mean_square, chain_mean_square_coarse : ndarray
        Mean square error of each realisation (step ``dt`` and ``2 dt``), for paired
        comparisons (:func:`loop_difference`).
    chain_input_mean_square : ndarray
        Mean square of the input samples of each realisation (a control variate: its
        expectation is ``input.sigma**2`` exactly).
    """

    sigma_e: float
    sigma_e_se: float
    ci95: tuple[float, float]
    sigma_e_coarse: float | None
    halving_difference: float | None
    halving_difference_se: float | None
    sigma_u: float
    keq_measured: float
    keq_measured_se: float
    excess_kurtosis: float
    excess_kurtosis_se: float
    branch_fractions: dict[str, float]
    band_fraction: float | None
    dt: float
    duration: float
    burn_in: float
    n_chains: int
    input: GaussianSpectrum
    t: np.ndarray
    e_path: np.ndarray
    r_path: np.ndarray
    chain_mean_square: np.ndarray
    chain_mean_square_coarse: np.ndarray | None
    chain_input_mean_square: np.ndarray

    def estimate(
        self, *, extrapolate: bool = False, control_variate: bool = False
    ) -> tuple[float, float]:
        """The rms error with its standard error, optionally refined.

        Parameters
        ----------
        extrapolate : bool
            First-order extrapolation to ``dt -> 0`` per realisation,
            ``2 <e^2>_dt - <e^2>_2dt`` (needs ``halving``).
        control_variate : bool
            Remove the part of the error's fluctuation explained by the fluctuation of the
            input's own mean square about its known expectation ``sigma_R^2`` (regression
            control variate over the realisations).

        Returns
        -------
        (float, float)
            ``sigma_e`` and its standard error.
        """
        y = self.chain_mean_square
        if extrapolate:
            if self.chain_mean_square_coarse is None:
                raise ValueError("extrapolate needs a run made with halving=True")
            y = 2 * y - self.chain_mean_square_coarse
        if control_variate:
            x = self.chain_input_mean_square - self.input.sigma**2
            beta = float(np.cov(y, x)[0, 1] / np.var(x, ddof=1))
            y = y - beta * x
        m = float(np.mean(y))
        if m <= 0:
            raise ValueError("the refined mean square is not positive: the run is too short")
        sig = math.sqrt(m)
        se = float(np.std(y, ddof=2 if control_variate else 1) / math.sqrt(y.size)) / (2 * sig)
        return sig, se

    @property
    def sigma_e_extrapolated(self) -> float:
        """First-order (Richardson) extrapolation to ``dt -> 0`` from the steps ``dt``, ``2 dt``.

        ``sqrt(2 <e^2>_dt - <e^2>_2dt)``; raises ``ValueError`` without ``halving``.
        """
        if self.chain_mean_square_coarse is None:
            raise ValueError("sigma_e_extrapolated needs a run made with halving=True")
        return math.sqrt(2 * self.chain_mean_square.mean() - self.chain_mean_square_coarse.mean())


def loop_difference(
    a: RandomLoopResult, b: RandomLoopResult, *, extrapolate: bool = False
) -> tuple[float, float]:
    """Paired difference ``a.sigma_e - b.sigma_e`` of two runs on the same input paths.

    Two runs of :func:`simulate_random_loop` with the same seed, input, step and length see the
    same input realisations; the difference of their rms errors is then far more precise than
    either (common random numbers).

    Parameters
    ----------
    a, b : RandomLoopResult
    extrapolate : bool
        Difference of the step-extrapolated values (:attr:`RandomLoopResult.sigma_e_extrapolated`;
        both runs need ``halving=True``).

    Returns
    -------
    (float, float)
        The difference and its standard error (delta method over the realisations).

    Raises
    ------
    ValueError
        If the runs did not see the same input paths.

    References
    ----------
    Hopkins 1964, Section V.C (the compensated against the uncompensated loop).

    Examples
    --------
    >>> from nlservo import Saturation
    >>> import control
    >>> kw = dict(dt=0.02, duration=20.0, burn_in=5.0, n_chains=8, seed=4)
    >>> p = control.tf([1], [1, 2.0, 0])
    >>> d, se = loop_difference(simulate_random_loop(p, Saturation(0.5), **kw),
    ...                         simulate_random_loop(p, Saturation(0.5), **kw))
    >>> d, se
    (0.0, 0.0)
    """
    same = (
        a.n_chains == b.n_chains
        and a.dt == b.dt
        and a.duration == b.duration
        and a.input == b.input
        and np.array_equal(a.r_path, b.r_path)
    )
    if not same:
        raise ValueError(
            "a and b must be runs on the same input paths (same seed, input, dt, duration, "
            "burn_in and n_chains)"
        )
    ma, mb = a.chain_mean_square, b.chain_mean_square
    sa, sb = a.sigma_e, b.sigma_e
    if extrapolate:
        if a.chain_mean_square_coarse is None or b.chain_mean_square_coarse is None:
            raise ValueError("extrapolate needs runs made with halving=True")
        ma = 2 * ma - a.chain_mean_square_coarse
        mb = 2 * mb - b.chain_mean_square_coarse
        sa, sb = a.sigma_e_extrapolated, b.sigma_e_extrapolated
    d = sa - sb
    g = ma / (2 * sa) - mb / (2 * sb)
    return float(d), float(np.std(g, ddof=1) / math.sqrt(g.size))


def _excess_kurtosis(acc: _Accumulator) -> tuple[float, np.ndarray]:
    """Pooled and per-chain excess kurtosis from the raw power sums (central moments)."""

    def central(e1: np.ndarray, e2: np.ndarray, e3: np.ndarray, e4: np.ndarray, n: float):
        mu, r2, r3, r4 = e1 / n, e2 / n, e3 / n, e4 / n
        m2 = r2 - mu**2
        m4 = r4 - 4 * mu * r3 + 6 * mu**2 * r2 - 3 * mu**4
        return m4 / m2**2 - 3.0

    k = acc.e1.size
    pooled = central(acc.e1.sum(), acc.e2.sum(), acc.e3.sum(), acc.e4.sum(), acc.n * k)
    return float(pooled), central(acc.e1, acc.e2, acc.e3, acc.e4, acc.n)


class _Accumulator:
    """Per-chain running sums of e^2, e^4, u^2, branch counts, band counts."""

    def __init__(self, k: int, nb: int) -> None:
        self.n = 0
        self.e1 = np.zeros(k)
        self.e2 = np.zeros(k)
        self.e3 = np.zeros(k)
        self.e4 = np.zeros(k)
        self.u2 = np.zeros(k)
        self.r2 = np.zeros(k)
        self.cnt = np.zeros((k, nb))
        self.band_n = np.zeros(k)
        self.band_h = np.zeros(k)

    def add(
        self,
        e: np.ndarray,
        u: np.ndarray,
        code: np.ndarray,
        band: tuple | None,
        r: np.ndarray | None = None,
    ) -> None:
        self.n += e.shape[0]
        if r is not None:
            self.r2 += (r * r).sum(axis=0)
        self.e1 += e.sum(axis=0)
        e2 = e * e
        self.e2 += e2.sum(axis=0)
        self.e3 += (e2 * e).sum(axis=0)
        self.e4 += (e2 * e2).sum(axis=0)
        self.u2 += (u * u).sum(axis=0)
        for b in range(self.cnt.shape[1]):
            self.cnt[:, b] += _count_rows(code == b)
        if band is not None:
            s1, s2, lin = band
            a = np.abs(e)
            inb = (a > s1) & (a < s2)
            self.band_n += _count_rows(inb)
            self.band_h += _count_rows(inb & (code != lin))


def _count_rows(mask: np.ndarray) -> np.ndarray:
    """``np.count_nonzero(mask, axis=0)``, summed in the narrowest integer type that holds it."""
    return np.add.reduce(mask, axis=0, dtype=np.uint16 if mask.shape[0] < 2**16 else np.intp)


def _union_tables(
    elements: Sequence[Element],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Next-branch tables of several elements merged into one, on the union of their thresholds.

    Element ``j``'s branches are the states ``first[j] ... first[j] + n_j - 1`` of the merged
    table; its position on its own threshold line is a function of the position on the union
    line (its thresholds are a subset), so ``table[state, union position]`` reproduces each
    element's own ``_branch_table`` exactly. Returns ``(thresholds, table, gains, offsets,
    first)``.
    """
    parts = [_branch_table(el) for el in elements]
    t = np.array(sorted({float(v) for tj, *_ in parts for v in tj}), dtype=float)
    rep = _positions(t)
    rep = np.array(rep)
    first = np.cumsum([0] + [tab.shape[0] for _, tab, _, _ in parts])[:-1]
    table = np.concatenate(
        [f + tab[:, _position(tj, rep)] for f, (tj, tab, _, _) in zip(first, parts, strict=True)]
    )
    gains = np.concatenate([g for _, _, g, _ in parts])
    offs = np.concatenate([o for _, _, _, o in parts])
    return t, table, gains, offs, first


def _per_plant(name: str, value, n: int, multi: bool) -> list:
    """``value`` for each of ``n`` plants: a list or tuple of ``n``, or one value for all."""
    if isinstance(value, list | tuple):
        if not multi:
            raise ValueError(f"{name} must be one value for a single plant, got {value!r}")
        if len(value) != n:
            raise ValueError(f"{name} must be one value or one per plant ({n}), got {len(value)}")
        return list(value)
    return [value] * n


def simulate_random_loop(
    plant: Plant | Sequence[Plant],
    element: Element | Sequence[Element],
    *,
    input: GaussianSpectrum | None = None,  # noqa: A002
    dt: float = 0.01,
    duration: float = 200.0,
    burn_in: float | Sequence[float] = 40.0,
    n_chains: int = 100,
    halving: bool = True,
    seed: int | np.random.Generator | Sequence[int | np.random.Generator] = 0,
) -> RandomLoopResult | tuple[RandomLoopResult, ...] | list:
    """Simulate the loop of Fig. 41 with a stationary Gaussian input and measure the rms error.

    Many independent realisations run side by side (vectorised over realisations, stepped in
    time by :func:`simulate_sampled_loop`'s scheme: exact plant transition over each step, the
    element output held between samples). The input is sampled exactly at the instants (AR(1)
    recursion for the first-order spectrum, the exact two-state recursion for the second-order
    one, FFT synthesis otherwise). With ``halving`` the same input paths are also run with
    the step ``2 dt`` (every other sample) to measure the discretisation error.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace, or a list or tuple of them
        Strictly proper SISO plant, e.g. ``control.tf([1], [1, 2 * zeta, 0])``. Several plants
        (a sweep) are stepped together in one loop; each result is bit for bit the one a
        separate call with that plant (and its ``burn_in`` and ``seed``) gives.
    element : Element or sequence of Element
        The element, or several elements to compare on the same input paths: they are stepped
        together in one loop (one input generation, one pass), and each result is bit for bit
        the one a separate call with the same seed gives.
    input : GaussianSpectrum, optional
        Input process (default :data:`EQ30`, Hopkins' Eq. 30).
    dt : float
        Step (at most a tenth of the fastest time constant of plant, loop and input).
    duration : float
        Length of each realisation after the burn-in.
    burn_in : float, or one per plant
        Initial stretch discarded (the loop starts at rest).
    n_chains : int
        Independent realisations (>= 2).
    halving : bool
        Also run with ``2 dt`` on the same paths.
    seed : int or numpy.random.Generator, or one per plant
        With several plants, one int is the seed of every plant's run (as in separate calls);
        a generator must be given per plant (distinct generators).

    Returns
    -------
    RandomLoopResult or tuple of RandomLoopResult, or a list of them
        One result per element (a tuple, in order, when ``element`` is a sequence); with a
        sequence of plants, a list with that for each plant.

    References
    ----------
    Hopkins 1964, Section V.C, Fig. 41, Eqs. 29-35.

    Examples
    --------
    >>> from nlservo import Linear, Saturation
    >>> from nlservo.hopkins import rms_error
    >>> import control
    >>> p = control.tf([1], [1, 2.0, 0])
    >>> kw = dict(dt=0.02, duration=100.0, burn_in=20.0, n_chains=20, seed=1)
    >>> res = simulate_random_loop(p, Linear(1.0), **kw)
    >>> abs(res.sigma_e - rms_error(1.0, 1.0)) < 4 * res.sigma_e_se + 0.01
    True
    >>> lin, sat = simulate_random_loop(p, [Linear(1.0), Saturation(0.5)], **kw)
    >>> lin.sigma_e == res.sigma_e and sat.sigma_e > lin.sigma_e
    True
    >>> sweep = simulate_random_loop([p, control.tf([1], [1, 1.0, 0])], Linear(1.0), **kw)
    >>> sweep[0].sigma_e == res.sigma_e
    True
    """
    single = isinstance(element, Element)
    elements = (element,) if single else tuple(element) if isinstance(element, list | tuple) else ()
    if not elements or not all(isinstance(el, Element) for el in elements):
        raise ValueError(
            f"element must be an Element or a non-empty list or tuple of Elements, got {element!r}"
        )
    multi = isinstance(plant, list | tuple)
    plants = list(plant) if multi else [plant]
    if not plants:
        raise ValueError("plant must be a plant or a non-empty list or tuple of plants")
    burn_ins = _per_plant("burn_in", burn_in, len(plants), multi)
    seeds = _per_plant("seed", seed, len(plants), multi)
    gens = [s for s in seeds if isinstance(s, np.random.Generator)]
    if len({id(g) for g in gens}) < len(gens):
        raise ValueError("seed: with several plants, give each its own generator (or int seeds)")
    sp = _check_input(input)
    duration = float(duration)
    if not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be a finite number > 0, got {duration!r}")
    if isinstance(n_chains, bool) or not isinstance(n_chains, int | np.integer) or n_chains < 2:
        raise ValueError(f"n_chains must be an integer >= 2, got {n_chains!r}")
    runs = []
    for p, b, s in zip(plants, burn_ins, seeds, strict=True):
        ss = as_state_space(p)
        dt_p = _check_dt(dt, ss.A, ss.B, ss.C, sp.bandwidth)
        if sp.kind != "first_order":
            sp.check_step(2 * dt_p if halving else dt_p)
        b = float(b)
        if not math.isfinite(b) or b < 0:
            raise ValueError(f"burn_in must be a finite number >= 0, got {b!r}")
        runs.append((ss, b, as_generator(s)))
    dt = float(dt)
    # stacked in one loop: runs whose plants have the same order and output row
    groups: dict[tuple, list[int]] = {}
    for i, (ss, _, _) in enumerate(runs):
        groups.setdefault((ss.order, ss.C.tobytes()), []).append(i)
    out: list = [None] * len(runs)
    for idx in groups.values():
        res = _run_loops(
            [runs[i] for i in idx], elements, sp, dt, duration, int(n_chains), bool(halving)
        )
        for i, r in zip(idx, res, strict=True):
            out[i] = r[0] if single else r
    return out if multi else out[0]


def _run_loops(
    runs: list,
    elements: tuple[Element, ...],
    sp: GaussianSpectrum,
    dt: float,
    duration: float,
    k: int,
    halving: bool,
) -> list[tuple[RandomLoopResult, ...]]:
    """Step several runs (plants of one order and output row) together in one loop.

    Run ``z`` is stepped exactly as alone: its own generator, its own step count from its own
    start. The runs' keep phases are aligned (a run with a shorter burn-in starts later, from
    rest), so every run fills its accumulators in the same blocks as a run of its own; the work of each step is one set of numpy calls on arrays stacked over
    runs, elements and realisations, with the matrix products per (run, element) slice.
    """
    R = len(runs)
    m = len(elements)
    n_keep = int(round(duration / dt))
    n_burns = [int(round(b / dt)) for _, b, _ in runs]
    if halving:  # keep both grids aligned: even counts
        n_burns = [nb + nb % 2 for nb in n_burns]
        n_keep += n_keep % 2
    # the runs in the order they start (longest burn-in first): the started runs are always a
    # leading block of the stacked arrays, which grow as runs start
    order = sorted(range(R), key=lambda z: -n_burns[z])
    runs, n_burns = [runs[z] for z in order], [n_burns[z] for z in order]
    g0 = max(n_burns)  # the global step at which every run starts its keep phase
    offs_run = [g0 - nb for nb in n_burns]  # even with halving: the coarse grids stay aligned
    n_glob = g0 + n_keep
    n_x = runs[0][0].order
    C = runs[0][0].C
    # an output row (0, ..., 1, ..., 0) picks a state: x @ C is then that state exactly (the
    # product by one and the products by zero are exact, so are the sums, in any order)
    unit = np.flatnonzero(C)
    pick = int(unit[0]) if unit.size == 1 and C[unit[0]] == 1.0 else None
    disc = [_discretise(ss.A, ss.B, dt) for ss, _, _ in runs]
    disc2 = [_discretise(ss.A, ss.B, 2 * dt) for ss, _, _ in runs]
    # the transition's entries per run, shaped to broadcast over (run, element, chain)
    Phi = np.stack([P for P, _ in disc])[:, None, None]
    Phi2 = np.stack([P for P, _ in disc2])[:, None, None]
    Gam = np.stack([G for _, G in disc])[:, None, None]
    Gam2 = np.stack([G for _, G in disc2])[:, None, None]
    t_thr, table, gains, offs, first = _union_tables(elements)
    names = [list(el.branches) for el in elements]
    bands = [
        (el.dropout, el.level, names[j].index("linear"))
        if isinstance(el, HysteresisLimiter)
        else None
        for j, el in enumerate(elements)
    ]

    def initial_codes(e: np.ndarray) -> np.ndarray:
        return np.array(
            [
                [first[j] + names[j].index(el.initial_branch(float(v))) for v in e[j]]
                for j, el in enumerate(elements)
            ]
        )

    sources = []
    for (_, _, rng), nb in zip(runs, n_burns, strict=True):
        n_tot = nb + n_keep
        if sp.kind in ("first_order", "second_order"):
            sources.append(_MarkovInput(sp, dt, k, rng, n_steps=n_tot))
        else:
            if k * n_tot > 50_000_000:
                raise ValueError(
                    f"n_chains * samples = {k * n_tot} is too large to pre-generate a {sp.kind} "
                    "input (limit 5e7); shorten the run or use a first/second-order spectrum"
                )
            sources.append(sp.sample(n_tot, dt, n_chains=k, seed=rng))

    t_pos = _search_thresholds(t_thr)
    flat, ncol = table.ravel(), table.shape[1]  # the merged table, indexed state * ncol + position
    # the plant state by component: x[i][z, j] holds state i of run z's chains for element j;
    # every step is elementwise (each chain's arithmetic does not depend on what is stacked)
    x = x2 = [np.zeros((0, m, k)) for _ in range(n_x)]  # the started runs
    code = code2 = np.zeros((0, m, k), dtype=np.intp)
    a = 0
    starts: dict[int, list[int]] = {}
    for z, o in enumerate(offs_run):
        starts.setdefault(o, []).append(z)
    fine = [[_Accumulator(k, len(nm)) for nm in names] for _ in range(R)]
    coarse = [[_Accumulator(k, len(nm)) for nm in names] for _ in range(R)]
    block = 512
    buf_e = np.empty((R, m, block, k))
    buf_u = np.empty((R, m, block, k))
    buf_c = np.empty((R, m, block, k), dtype=np.intp)
    buf_r = np.empty((R, block, k))
    cb_e = np.empty((R, m, block // 2, k))
    cb_u = np.empty((R, m, block // 2, k))
    cb_c = np.empty((R, m, block // 2, k), dtype=np.intp)
    rec_e = np.empty((R, m, n_keep))
    rec_r = np.empty((R, n_keep))
    r_chunk = np.zeros((block, R, 1, k))
    bi = cj = 0

    def advance(x, code, step, r, new):
        """One step of the stacked loop (the fine one, or the coarse one of the halving
        check): the error for input ``r``, the element's branches (``code``, extended by the
        runs ``new`` that start now) and output, and the plant state after the step."""
        e = r - (x[pick] if pick is not None else _output(C, x))
        if new is not None:
            code = np.concatenate([code, [initial_codes(e[z]) for z in new]])
        code = flat.take(code * ncol + np.searchsorted(t_pos, e))
        u = gains.take(code) * e + offs.take(code)
        return _transition(*step, x, u), code, e, u

    for g0_chunk in range(0, n_glob, block):
        nc = min(block, n_glob - g0_chunk)
        for z, src in enumerate(sources):  # the input of the chunk's steps, run by run
            lo = max(g0_chunk, offs_run[z])
            if lo >= g0_chunk + nc:
                r_chunk[:nc, z] = 0.0
                continue
            r_chunk[: lo - g0_chunk, z] = 0.0
            s0, s1 = lo - offs_run[z], g0_chunk + nc - offs_run[z]
            vals = src.block(s1 - s0) if isinstance(src, _MarkovInput) else src[:, s0:s1].T
            r_chunk[lo - g0_chunk : nc, z, 0] = vals
        for gi in range(nc):
            g = g0_chunk + gi
            new = starts.get(g)
            if new is not None:  # runs starting now, from rest
                rest = np.zeros((len(new), m, k))
                x = [np.concatenate([xi, rest]) for xi in x]
                x2 = [np.concatenate([xi, rest]) for xi in x2]
                a += len(new)
                step_a = _entries(Phi[:a], Gam[:a], x[0].shape)
                step2_a = _entries(Phi2[:a], Gam2[:a], x[0].shape)
            r = r_chunk[gi, :a]
            x, code, e, u = advance(x, code, step_a, r, new)
            coarse_step = halving and g % 2 == 0
            if coarse_step:
                x2, code2, e2, u2 = advance(x2, code2, step2_a, r, new)
            if g >= g0:
                i = g - g0
                buf_e[:, :, bi], buf_u[:, :, bi], buf_c[:, :, bi], buf_r[:, bi] = (
                    e,
                    u,
                    code,
                    r[:, 0],
                )
                bi += 1
                if coarse_step:
                    cb_e[:, :, cj], cb_u[:, :, cj], cb_c[:, :, cj] = e2, u2, code2
                    cj += 1
                if bi == block or g == n_glob - 1:
                    rec_e[:, :, i + 1 - bi : i + 1] = buf_e[:, :, :bi, 0]
                    rec_r[:, i + 1 - bi : i + 1] = buf_r[:, :bi, 0]
                    for z in range(R):
                        for j in range(m):
                            fine[z][j].add(
                                buf_e[z, j, :bi],
                                buf_u[z, j, :bi],
                                buf_c[z, j, :bi] - first[j],
                                bands[j],
                                buf_r[z, :bi],
                            )
                            if halving and cj:
                                coarse[z][j].add(
                                    cb_e[z, j, :cj],
                                    cb_u[z, j, :cj],
                                    cb_c[z, j, :cj] - first[j],
                                    bands[j],
                                )
                    bi = cj = 0

    results = [
        tuple(
            _loop_result(
                fine[z][j],
                coarse[z][j] if halving else None,
                names[j],
                bands[j],
                dt=dt,
                n_keep=n_keep,
                n_burn=n_burns[z],
                input=sp,
                e_path=rec_e[z, j].copy(),
                r_path=rec_r[z].copy(),
            )
            for j in range(m)
        )
        for z in range(R)
    ]
    out: list = [None] * R
    for z, res in zip(order, results, strict=True):
        out[z] = res
    return out


def _output(C: np.ndarray, x: list[np.ndarray]) -> np.ndarray:
    """``C x`` for the state stored by component (``x[i]`` is state ``i`` of every chain)."""
    y = C[0] * x[0]
    for j in range(1, len(x)):
        y += C[j] * x[j]
    return y


_ONE = object()  # an entry of the transition that is exactly 1 for every run


def _entries(
    Phi: np.ndarray, Gam: np.ndarray, shape: tuple[int, ...]
) -> tuple[list[list[np.ndarray | object | None]], list[np.ndarray]]:
    """The entries ``Phi[..., i, j]`` and ``Gam[..., i]`` (one value per run) spread to arrays
    of the state's ``shape`` for :func:`_transition` (a product of two arrays of one shape is
    much faster than a broadcast one; the values are the same).

    An entry of ``Phi`` that is exactly 0 for every run is ``None`` and one exactly 1 is
    ``_ONE`` (an integrator's row of the exact discretisation has both): its product is then
    skipped, which changes no value (``1 * x`` is ``x``; ``+ 0 * x`` at most the sign of a
    zero).
    """
    n = Gam.shape[-1]

    def spread(v: np.ndarray) -> np.ndarray | object | None:
        if np.all(v == 0.0):
            return None
        if np.all(v == 1.0):
            return _ONE
        return np.broadcast_to(v, shape).copy()

    P = [[spread(Phi[..., i, j]) for j in range(n)] for i in range(n)]
    return P, [np.broadcast_to(Gam[..., i], shape).copy() for i in range(n)]


def _transition(
    P: list[list[np.ndarray | object | None]],
    G: list[np.ndarray],
    x: list[np.ndarray],
    u: np.ndarray,
) -> list[np.ndarray]:
    """``x+ = Phi x + Gam u`` for the state stored by component, elementwise.

    ``P[i][j]`` and ``G[i]`` (from :func:`_entries`) have the shape of the state; state ``i``
    is ``sum_j Phi_ij x_j`` summed in the order of ``j``, plus ``Gam_i u`` (the roundings of
    the matrix product ``Phi @ x`` followed by ``+ Gam * u``), with the products by an exact
    0 or 1 skipped.
    """
    n = len(x)
    out = []
    tmp = np.empty_like(u)
    for i in range(n):
        y = None
        for j in range(n):
            p = P[i][j]
            if p is None:
                continue
            if y is None:
                y = x[j].copy() if p is _ONE else p * x[j]
            else:
                y += x[j] if p is _ONE else np.multiply(p, x[j], out=tmp)
        if y is None:
            y = np.zeros_like(u)
        y += np.multiply(G[i], u, out=tmp)
        out.append(y)
    return out


def _loop_result(
    fine: _Accumulator,
    coarse: _Accumulator | None,
    names: list[str],
    band: tuple | None,
    *,
    dt: float,
    n_keep: int,
    n_burn: int,
    input: GaussianSpectrum,  # noqa: A002
    e_path: np.ndarray,
    r_path: np.ndarray,
) -> RandomLoopResult:
    """The statistics of one element's run from its accumulated sums."""
    k = fine.e2.size
    ms = fine.e2 / fine.n  # per-chain mean squares
    m_ms, se_ms = _mean_se(ms)
    sig = math.sqrt(m_ms)
    sig_se = se_ms / (2 * sig)
    tq = float(scipy.stats.t.ppf(0.975, k - 1))
    sc = dsc = dsc_se = None
    if coarse is not None:
        ms2 = coarse.e2 / coarse.n
        sc = math.sqrt(ms2.mean())
        dsc = sc - sig
        # paired: the same paths; delta method on the per-chain difference of mean squares
        d_ms = ms2 - ms
        dsc_se = float(np.std(d_ms, ddof=1) / math.sqrt(k) / (2 * sig))
    kurt, kurt_chain = _excess_kurtosis(fine)
    kurt_se = float(np.std(kurt_chain, ddof=1) / math.sqrt(k))
    ku, ku_se = _ratio_se(fine.u2, fine.e2)
    return RandomLoopResult(
        sigma_e=sig,
        sigma_e_se=sig_se,
        ci95=(sig - tq * sig_se, sig + tq * sig_se),
        sigma_e_coarse=sc,
        halving_difference=dsc,
        halving_difference_se=dsc_se,
        sigma_u=math.sqrt(fine.u2.sum() / (fine.n * k)),
        keq_measured=math.sqrt(ku),
        keq_measured_se=ku_se / (2 * math.sqrt(ku)),
        excess_kurtosis=kurt,
        excess_kurtosis_se=kurt_se,
        branch_fractions={
            n: float(v) for n, v in zip(names, fine.cnt.sum(axis=0) / (fine.n * k), strict=True)
        },
        band_fraction=None if band is None else float(fine.band_h.sum() / fine.band_n.sum()),
        dt=dt,
        duration=n_keep * dt,
        burn_in=n_burn * dt,
        n_chains=k,
        input=input,
        t=dt * np.arange(n_keep),
        e_path=e_path,
        r_path=r_path,
        chain_mean_square=ms,
        chain_mean_square_coarse=(coarse.e2 / coarse.n) if coarse is not None else None,
        chain_input_mean_square=fine.r2 / fine.n,
    )
