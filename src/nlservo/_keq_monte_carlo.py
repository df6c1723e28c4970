"""K_eq by Monte Carlo, through the actual stateful element driven by a Gaussian process.

The independent check of the closed forms of :mod:`nlservo._keq`: a seeded sample path of a
:class:`~nlservo.GaussianSpectrum` drives the element itself, and ``sigma_z / sigma`` is
estimated with its standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.special
import scipy.stats

from ._elements import Element, HysteresisLimiter
from ._keq import (
    KeqTerms,
)
from ._random_process import SPECTRA, GaussianSpectrum, as_generator
from ._validate import positive_array

__all__ = ["KeqEstimate", "keq_monte_carlo"]


@dataclass(frozen=True)
class KeqEstimate:
    """A Monte-Carlo estimate of ``K_eq`` with its statistics.

    Attributes
    ----------
    keq, keq_se : float
        ``sqrt(mean z^2) / sigma`` and its standard error (from independent realisations).
    ci95 : tuple of float
        95 % confidence interval (Student t over the realisations).
    cross_gain, cross_gain_se : float
        Booton's gain ``E[y z] / E[y^2]`` (not Hopkins' K_eq; shown for comparison).
    branch_fractions : dict of str to float
        Fraction of the samples spent on each branch.
    band_fraction, band_fraction_se : float or None
        Compensated limiter only: fraction of the samples with ``S1 < |y| < S2`` on a held
        branch, the quantity Hopkins models by ``T = m/(1+m)``.
    hopkins_T : float or None
        Hopkins' ``T`` at this ``sigma`` (Eq. 15), for comparison with ``band_fraction``.
    band_edges, band_probability, band_probability_se : ndarray or None
        With ``band_bins > 0``: the held fraction conditional on ``|y|`` in bins of the band.
    bin_edges, bin_probability, bin_probability_se : ndarray or None
        With ``bins``: the output histogram as probabilities per bin ``[a, b)``.
    sigma : float
    spectrum : GaussianSpectrum
    dt : float
    n_chains, n_samples : int
        Independent realisations and the samples kept in each (after the burn-in).
    """

    keq: float
    keq_se: float
    ci95: tuple[float, float]
    cross_gain: float
    cross_gain_se: float
    branch_fractions: dict[str, float]
    band_fraction: float | None
    band_fraction_se: float | None
    hopkins_T: float | None
    sigma: float
    spectrum: GaussianSpectrum
    dt: float
    n_chains: int
    n_samples: int
    band_edges: np.ndarray | None = None
    band_probability: np.ndarray | None = None
    band_probability_se: np.ndarray | None = None
    bin_edges: np.ndarray | None = None
    bin_probability: np.ndarray | None = None
    bin_probability_se: np.ndarray | None = None


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    return float(np.mean(x)), float(np.std(x, ddof=1) / math.sqrt(x.size))


def _ratio_se(num: np.ndarray, den: np.ndarray) -> tuple[float, float]:
    """Pooled ratio sum(num)/sum(den) over independent chains, with its delta-method SE."""
    tot = den.sum()
    if tot <= 0:
        return math.nan, math.nan
    r = num.sum() / tot
    k = num.size
    resid = num - r * den
    se = math.sqrt(np.sum(resid**2) / (k * (k - 1))) / (tot / k)
    return float(r), float(se)


def _element_codes(element: Element, e: np.ndarray) -> tuple[np.ndarray, list[str]]:
    names = list(element.branches)
    code0 = names.index(element.initial_branch(float(e[0])))
    return element._state_sequence(e, code0), names


def keq_monte_carlo(
    element: Element,
    sigma: float,
    *,
    spectrum: str = "first_order",
    bandwidth: float = 1.0,
    dt: float | None = None,
    duration: float | None = None,
    n_chains: int = 16,
    burn_in: float | None = None,
    band_bins: int = 0,
    bins: np.ndarray | None = None,
    seed: int | np.random.Generator = 0,
) -> KeqEstimate:
    """Estimate ``K_eq`` by passing a stationary Gaussian process through the stateful element.

    Parameters
    ----------
    element : Element
        Any element of :mod:`nlservo` (its vectorised stateful ``output`` is used).
    sigma : float
        rms value of the input process (> 0).
    spectrum : {"first_order", "second_order", "gaussian", "band_limited"}
        Spectral shape (see :class:`GaussianSpectrum`); ``"first_order"`` is Eq. 30.
    bandwidth : float
        Corner frequency of the spectrum (> 0).
    dt : float, optional
        Sampling step (default ``0.005 / bandwidth``). The element sees the process only at
        the samples: for the first-order process, which is not differentiable, crossings
        between samples are missed and the band split converges like ``sqrt(dt)``.
    duration : float, optional
        Length of each realisation after the burn-in (default ``400`` correlation times).
    n_chains : int
        Independent realisations (>= 2); the standard errors are their spread.
    burn_in : float, optional
        Initial stretch discarded so the element forgets its rest state (default 10
        correlation times).
    band_bins : int
        If > 0, also estimate the held fraction conditional on ``|y|`` in that many bins of
        the band ``(S1, S2)`` (compensated limiter only).
    bins : array_like, optional
        Edges for an output histogram (probabilities per bin ``[a, b)``).
    seed : int or numpy.random.Generator

    Returns
    -------
    KeqEstimate

    References
    ----------
    Hopkins 1964, Section V.B (the definition of K_eq), Eqs. 12-15 (the ratio m it tests).

    Examples
    --------
    >>> from nlservo import Saturation, keq
    >>> est = keq_monte_carlo(Saturation(0.5), 1.0, duration=200.0, n_chains=8, seed=3)
    >>> abs(est.keq - keq(Saturation(0.5), 1.0)) < 4 * est.keq_se
    True
    """
    s = float(positive_array("sigma", sigma))
    if spectrum not in SPECTRA:
        raise ValueError(f"spectrum must be one of {SPECTRA}, got {spectrum!r}")
    sp = GaussianSpectrum(spectrum, bandwidth, s)
    dt = sp.check_step(0.005 / sp.bandwidth if dt is None else dt)
    tc = sp.correlation_time
    duration = 400.0 * tc if duration is None else float(duration)
    burn_in = 10.0 * tc if burn_in is None else float(burn_in)
    if not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be a finite number > 0, got {duration!r}")
    if not math.isfinite(burn_in) or burn_in < 0:
        raise ValueError(f"burn_in must be a finite number >= 0, got {burn_in!r}")
    if isinstance(n_chains, bool) or not isinstance(n_chains, int | np.integer) or n_chains < 2:
        raise ValueError(f"n_chains must be an integer >= 2, got {n_chains!r}")
    n_keep = int(round(duration / dt))
    n_burn = int(round(burn_in / dt))
    if n_keep < 10:
        raise ValueError(f"duration / dt must give at least 10 samples, got {n_keep}")
    is_hl = isinstance(element, HysteresisLimiter)
    if band_bins and not is_hl:
        raise ValueError("band_bins needs a HysteresisLimiter (the band is S1 < |y| < S2)")
    if isinstance(band_bins, bool) or not isinstance(band_bins, int | np.integer) or band_bins < 0:
        raise ValueError(f"band_bins must be an integer >= 0, got {band_bins!r}")
    edges = None if bins is None else np.asarray(bins, dtype=float)
    if edges is not None and (edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0)):
        raise ValueError("bins must be a strictly increasing 1-D array of at least two edges")

    rng = as_generator(seed)
    k = int(n_chains)
    m2z = np.empty(k)
    myz = np.empty(k)
    m2y = np.empty(k)
    names = list(element.branches)
    counts = np.zeros((k, len(names)))
    band_n = np.zeros(k)
    band_h = np.zeros(k)
    bedges = None
    if band_bins:
        bedges = np.linspace(element.dropout, element.level, int(band_bins) + 1)
        bn = np.zeros((k, band_bins))
        bh = np.zeros((k, band_bins))
    hist = None if edges is None else np.zeros((k, edges.size - 1))
    # Generate chain by chain (bounded memory); each chain has its own stream.
    streams = rng.spawn(k)
    gains = np.array([element.branches[n].gain for n in names])
    offs = np.array([element.branches[n].offset for n in names])
    sampler = sp._chain_sampler(n_burn + n_keep, dt)
    lin = names.index("linear") if is_hl else -1
    # work arrays of the kept samples, reused chain after chain (the statistics are the same
    # numpy reductions of the same contiguous arrays as with fresh temporaries)
    zb, tb = np.empty(n_keep), np.empty(n_keep)
    for c in range(k):
        y_all = sampler(streams[c])
        code_all, _ = _element_codes(element, y_all)
        y, code = y_all[n_burn:], code_all[n_burn:]
        z = np.multiply(gains.take(code), y, out=zb)
        z += offs.take(code)
        m2z[c] = np.mean(np.multiply(z, z, out=tb))
        myz[c] = np.mean(np.multiply(y, z, out=tb))
        m2y[c] = np.mean(np.multiply(y, y, out=tb))
        counts[c] = np.bincount(code, minlength=len(names)) / code.size
        if is_hl:
            a = np.abs(y, out=tb)
            inband = (a > element.dropout) & (a < element.level)
            band_n[c] = np.count_nonzero(inband)
            held_in = inband & (code != lin)
            band_h[c] = np.count_nonzero(held_in)
            if band_bins:
                # the bin: the inner edges below |y| (as searchsorted(bedges, |y|) - 1: in
                # the band the outer edges are always one below, never above)
                a_in = a[inband]
                idx = np.zeros(a_in.size, dtype=np.intp)
                for edge in bedges[1:-1]:
                    idx += a_in > edge
                bn[c] = np.bincount(idx, minlength=band_bins)
                bh[c] = np.bincount(idx, weights=held_in[inband], minlength=band_bins)
        if hist is not None:
            hist[c] = np.histogram(z, bins=edges)[0] / z.size
    mz, mz_se = _mean_se(m2z)
    K = math.sqrt(mz) / s
    K_se = mz_se / (2 * K * s * s)
    tq = float(scipy.stats.t.ppf(0.975, k - 1))
    cross, cross_se = _ratio_se(myz, m2y)
    bf = bf_se = hop_T = None
    bprob = bprob_se = None
    if is_hl:
        bf, bf_se = _ratio_se(band_h, band_n)
        hop_T = KeqTerms.exact(element.dropout / s, element.level / s).T
        if band_bins:
            pr = [_ratio_se(bh[:, j], bn[:, j]) for j in range(band_bins)]
            bprob = np.array([p[0] for p in pr])
            bprob_se = np.array([p[1] for p in pr])
    hp = hse = None
    if hist is not None:
        hp = hist.mean(axis=0)
        hse = hist.std(axis=0, ddof=1) / math.sqrt(k)
    return KeqEstimate(
        keq=K,
        keq_se=K_se,
        ci95=(K - tq * K_se, K + tq * K_se),
        cross_gain=cross,
        cross_gain_se=cross_se,
        branch_fractions={n: float(v) for n, v in zip(names, counts.mean(axis=0), strict=True)},
        band_fraction=bf,
        band_fraction_se=bf_se,
        hopkins_T=hop_T,
        sigma=s,
        spectrum=sp,
        dt=dt,
        n_chains=k,
        n_samples=n_keep,
        band_edges=bedges,
        band_probability=bprob,
        band_probability_se=bprob_se,
        bin_edges=edges,
        bin_probability=hp,
        bin_probability_se=hse,
    )
