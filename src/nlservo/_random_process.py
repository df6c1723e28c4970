"""Stationary zero-mean Gaussian processes for the Monte-Carlo work of Hopkins Section V.

Four spectral shapes, each normalised so that the variance is ``sigma**2`` with the convention
``sigma**2 = (1 / 2 pi) * integral of Phi(omega) d omega`` (Hopkins Eq. 32) and with a corner
(or cut-off) frequency ``bandwidth = w_c``:

=================  ====================================  =================================
kind               spectrum ``Phi(omega) / sigma**2``    correlation ``rho(tau)``
=================  ====================================  =================================
``first_order``    ``2 w_c / (w_c**2 + omega**2)``       ``exp(-w_c |tau|)``
``second_order``   ``4 w_c**3 / (w_c**2 + omega**2)**2`` ``(1 + w_c |tau|) exp(-w_c |tau|)``
``gaussian``       ``sqrt(2 pi) / w_c exp(-omega**2 /    ``exp(-(w_c tau)**2 / 2)``
                   (2 w_c**2))``
``band_limited``   ``pi / w_c`` for ``|omega| < w_c``    ``sin(w_c tau) / (w_c tau)``
=================  ====================================  =================================

The first-order shape is Hopkins' Eq. 30 (``w_c = 1``, ``sigma**2 = 1/2``): the
Ornstein-Uhlenbeck process, continuous but nowhere differentiable. The other three are smoother
(once differentiable, analytic, band-limited) with the same variance.

Sampling is exact wherever possible: the first-order process by its AR(1) recursion (the exact
transition of the Ornstein-Uhlenbeck process over any step), the second-order and Gaussian ones
by circulant embedding of their covariance (exact at the sample instants once the embedding is
non-negative definite, which is checked). The band-limited process, whose sinc covariance decays
too slowly for the embedding, is synthesised on a periodic grid twice the requested length with
the spectrum sampled at the grid frequencies (exactly Gaussian and stationary, with covariance the
periodised sinc; the first half is returned).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.signal

__all__ = ["GaussianSpectrum", "SPECTRA", "as_generator"]

SPECTRA = ("first_order", "second_order", "gaussian", "band_limited")

# Relative size of a negative circulant eigenvalue that is still rounding.
_EIG_TOL = 1e-9


def as_generator(seed: int | np.random.Generator | None) -> np.random.Generator:
    """A seeded :class:`numpy.random.Generator` (``seed`` may already be one).

    Raises
    ------
    ValueError
        If ``seed`` is None (every random generator in nlservo is seeded) or not an integer.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None:
        raise ValueError("seed must be an int or a numpy Generator (results must be reproducible)")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed must be an int or a numpy Generator, got {seed!r}")
    return np.random.default_rng(int(seed))


@dataclass(frozen=True)
class GaussianSpectrum:
    """A stationary zero-mean Gaussian process given by its spectral shape.

    Parameters
    ----------
    kind : {"first_order", "second_order", "gaussian", "band_limited"}
        Spectral shape (see the module notes). ``"first_order"`` is Hopkins' Eq. 30.
    bandwidth : float
        Corner or cut-off frequency ``w_c`` (rad per time unit), > 0.
    sigma : float
        Root-mean-square value, > 0.

    References
    ----------
    Hopkins 1964, Eq. 30 (the first-order input spectrum) and Eq. 32 (the ``1/(2 pi)``
    convention of the mean square).

    Examples
    --------
    >>> sp = GaussianSpectrum("first_order", bandwidth=1.0, sigma=0.5 ** 0.5)
    >>> round(float(sp.density(0.0)), 12)       # Eq. 30 at omega = 0
    1.0
    >>> x = sp.sample(4000, 0.05, seed=1)
    >>> x.shape
    (4000,)
    """

    kind: str = "first_order"
    bandwidth: float = 1.0
    sigma: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in SPECTRA:
            raise ValueError(f"spectrum kind must be one of {SPECTRA}, got {self.kind!r}")
        for name in ("bandwidth", "sigma"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v <= 0.0:
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
            object.__setattr__(self, name, v)

    # --- second-order statistics -------------------------------------------------------------
    def density(self, omega: float | np.ndarray) -> np.ndarray:
        """Two-sided power spectral density ``Phi(omega)``; ``(1/2pi) int Phi = sigma**2``."""
        w = np.abs(np.asarray(omega, dtype=float))
        wc, s2 = self.bandwidth, self.sigma**2
        if self.kind == "first_order":
            return s2 * 2 * wc / (wc**2 + w**2)
        if self.kind == "second_order":
            return s2 * 4 * wc**3 / (wc**2 + w**2) ** 2
        if self.kind == "gaussian":
            return s2 * math.sqrt(2 * math.pi) / wc * np.exp(-(w**2) / (2 * wc**2))
        return np.where(w < wc, s2 * math.pi / wc, np.where(w == wc, s2 * math.pi / (2 * wc), 0.0))

    def correlation(self, tau: float | np.ndarray) -> np.ndarray:
        """Normalised autocorrelation ``rho(tau)`` (``rho(0) = 1``)."""
        a = self.bandwidth * np.abs(np.asarray(tau, dtype=float))
        if self.kind == "first_order":
            return np.exp(-a)
        if self.kind == "second_order":
            return (1 + a) * np.exp(-a)
        if self.kind == "gaussian":
            return np.exp(-(a**2) / 2)
        return np.sinc(a / math.pi)

    @property
    def correlation_time(self) -> float:
        """Integral time scale ``int_0^inf rho(tau) d tau``."""
        wc = self.bandwidth
        return {
            "first_order": 1.0 / wc,
            "second_order": 2.0 / wc,
            "gaussian": math.sqrt(math.pi / 2) / wc,
            "band_limited": math.pi / (2 * wc),
        }[self.kind]

    # --- sampling ----------------------------------------------------------------------------
    def check_step(self, dt: float) -> float:
        """Validate a sampling step for this spectrum and return it as a float.

        The first-order process is sampled exactly at any step. The smooth shapes must be
        resolved: ``bandwidth * dt <= 1`` (the band-limited one is then well inside Nyquist,
        ``w_c < pi / dt``).
        """
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        if self.kind != "first_order" and self.bandwidth * dt > 1.0:
            raise ValueError(
                f"dt must satisfy bandwidth * dt <= 1 for the {self.kind} spectrum "
                f"(dt <= {1.0 / self.bandwidth:.6g}), got dt = {dt!r}"
            )
        return dt

    def sample(
        self,
        n: int,
        dt: float,
        *,
        n_chains: int | None = None,
        seed: int | np.random.Generator = 0,
    ) -> np.ndarray:
        """Sample the process at ``n`` instants ``0, dt, ..., (n-1) dt``, stationary from the start.

        Parameters
        ----------
        n : int
            Samples per realisation (>= 2).
        dt : float
            Sampling step (> 0; ``bandwidth * dt <= 1`` for the smooth shapes).
        n_chains : int, optional
            Number of independent realisations; the result then has shape ``(n_chains, n)``.
        seed : int or numpy.random.Generator
            Seed of the random generator (default 0).

        Returns
        -------
        ndarray
            Shape ``(n,)`` or ``(n_chains, n)``.
        """
        n = _count("n", n, minimum=2)
        dt = self.check_step(dt)
        k = 1 if n_chains is None else _count("n_chains", n_chains, minimum=1)
        rng = as_generator(seed)
        if self.kind == "first_order":
            x = self._sample_ar1(n, dt, k, rng)
        else:
            x = self._sample_fft(n, dt, k, rng)
        return x[0] if n_chains is None else x

    def _chain_sampler(self, n: int, dt: float) -> _ChainSampler:
        """A sampler of single realisations with its work arrays allocated once.

        ``s = sp._chain_sampler(n, dt); s(rng)`` returns bit for bit
        ``sp.sample(n, dt, seed=rng)`` (the same generator calls in the same order); the result
        may share memory with the sampler's work arrays (use it before the next call).
        """
        n = _count("n", n, minimum=2)
        return _ChainSampler(self, n, self.check_step(dt))

    def _sample_ar1(self, n: int, dt: float, k: int, rng: np.random.Generator) -> np.ndarray:
        a = math.exp(-self.bandwidth * dt)
        w = rng.standard_normal((k, n))
        w[:, 1:] *= self.sigma * math.sqrt(-math.expm1(-2 * self.bandwidth * dt))
        w[:, 0] *= self.sigma  # the stationary initial value
        return scipy.signal.lfilter([1.0], [1.0, -a], w, axis=1)

    def _eigenvalues(self, n: int, dt: float) -> np.ndarray:
        """Eigenvalues of a circulant (even length >= 2(n-1)) whose first n lags are the covariance."""
        return _circulant_eigenvalues(self, n, dt)

    def _sample_fft(self, n: int, dt: float, k: int, rng: np.random.Generator) -> np.ndarray:
        if k == 1:  # one realisation: the real part only, by the sampler of single chains
            return self._chain_sampler(n, dt)(rng)[None, :].copy()
        lam = self._eigenvalues(n, dt)
        m = lam.size
        scale = np.sqrt(lam / m)
        out = np.empty((k, n))
        pairs = (k + 1) // 2
        block = max(1, min(pairs, 2**24 // m))  # bound the memory of one batch of FFTs
        row = 0
        for start in range(0, pairs, block):
            b = min(block, pairs - start)
            z = rng.standard_normal((b, m)) + 1j * rng.standard_normal((b, m))
            y = np.fft.fft(scale * z, axis=1)[:, :n]
            both = np.empty((2 * b, n))
            both[0::2] = y.real
            both[1::2] = y.imag
            take = min(2 * b, k - row)
            out[row : row + take] = both[:take]
            row += take
        return out


class _ChainSampler:
    """One realisation at a time, as :meth:`GaussianSpectrum.sample` with ``n_chains=None``.

    A realisation of the smooth shapes is ``Re(fft(scale * (a + 1j b)))[:n]`` with ``a``, ``b``
    two normal vectors drawn in that order (the first of the pair that :meth:`sample` draws by
    one complex FFT). Only the real part is kept, so it is computed by one real FFT of the same
    length, half the work of the complex one (:func:`_real_part_of_fft`); the normal vectors
    are drawn into work arrays (the many large temporaries of a call, page faults on every
    fresh allocation, are what this saves).
    """

    def __init__(self, sp: GaussianSpectrum, n: int, dt: float) -> None:
        self.sp, self.n, self.dt = sp, n, dt
        if sp.kind == "first_order":
            self.a = math.exp(-sp.bandwidth * dt)
            self.c = sp.sigma * math.sqrt(-math.expm1(-2 * sp.bandwidth * dt))
            self.w = np.empty(n)
        else:
            lam = sp._eigenvalues(n, dt)
            self.m = lam.size
            self.scale = np.sqrt(lam / self.m)
            self.p = np.empty(self.m)
            self.q = np.empty(self.m)
            self.half = np.empty(self.m // 2 + 1, dtype=complex)

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        if self.sp.kind == "first_order":
            w = rng.standard_normal(out=self.w)
            w[1:] *= self.c
            w[0] *= self.sp.sigma  # the stationary initial value
            return scipy.signal.lfilter([1.0], [1.0, -self.a], w)
        rng.standard_normal(out=self.p)
        np.multiply(self.scale, self.p, out=self.p)
        rng.standard_normal(out=self.q)
        np.multiply(self.scale, self.q, out=self.q)
        return _real_part_of_fft(self.p, self.q, self.n, self.half)


def _real_part_of_fft(p: np.ndarray, q: np.ndarray, n: int, half: np.ndarray) -> np.ndarray:
    """``Re(np.fft.fft(p + 1j q))[:n]`` for real ``p``, ``q`` of even length ``m >= 2 (n - 1)``.

    With ``theta = 2 pi j k / m`` the real part is ``sum_j p_j cos(theta) + q_j sin(theta)``;
    pairing ``j`` with ``m - j`` (``cos`` even, ``sin`` odd in ``j``) makes it
    ``c_0 + c_h (-1)^k + 2 Re sum_(0<j<h) c_j exp(i theta)`` (``h = m/2``) with
    ``c_j = (p_j + p_(m-j)) / 2 + 1j (q_(m-j) - q_j) / 2``, ``c_0 = p_0``, ``c_h = p_h``: the
    unscaled inverse real FFT of ``c`` (no symmetry of ``p`` or ``q`` is assumed). ``half`` is
    a complex work array of ``h + 1`` entries.

    Parameters
    ----------
    p, q : ndarray
        Real and imaginary parts of the FFT input (length ``m``, even).
    n : int
        Number of leading outputs returned (``n - 1 <= m / 2``).
    half : ndarray
        Complex work array of length ``m // 2 + 1`` (overwritten).

    Returns
    -------
    ndarray
        ``n`` real values (a view of a fresh array).
    """
    m = p.size
    h = m // 2
    re, im = half.real, half.imag
    re[0], re[h] = p[0], p[h]
    np.add(p[1:h], p[m - 1 : h : -1], out=re[1:h])
    re[1:h] *= 0.5
    im[0] = im[h] = 0.0
    np.subtract(q[m - 1 : h : -1], q[1:h], out=im[1:h])
    im[1:h] *= 0.5
    return scipy.fft.irfft(half, n=m, norm="forward")[:n]


@functools.lru_cache(maxsize=16)
def _circulant_eigenvalues(sp: GaussianSpectrum, n: int, dt: float) -> np.ndarray:
    m = scipy.fft.next_fast_len(2 * (n - 1))
    while m % 2:
        m = scipy.fft.next_fast_len(m + 1)
    if sp.kind == "band_limited":
        omega = 2 * math.pi * np.fft.fftfreq(m, d=dt)
        lam = sp.density(omega) / dt
        return lam * (m * sp.sigma**2 / lam.sum())  # variance exactly sigma**2
    c = sp.sigma**2 * sp.correlation(dt * np.arange(m // 2 + 1))
    row = np.concatenate([c, c[-2:0:-1]])
    lam = np.fft.fft(row).real
    if lam.min() < -_EIG_TOL * lam.max():
        raise ValueError(
            f"n = {n} samples are too few to embed the {sp.kind} covariance exactly "
            f"(negative circulant eigenvalue {lam.min():.3g}); use a longer record"
        )
    lam = np.clip(lam, 0.0, None)
    lam.setflags(write=False)
    return lam


def _count(name: str, value: int, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
