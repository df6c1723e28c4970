"""The output density of an element with a Gaussian input (Hopkins 1964, Eqs. 16-19, Figs. 37-39).

:func:`output_density` gives the density of the element's output, the atoms at the saturation
levels included, for a split of the band between the branches; :class:`HistogramCheck` compares
a sampled histogram with it bin by bin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.special
import scipy.stats

from ._elements import HysteresisLimiter, Saturation
from ._keq import (
    _Q,
    _SPLITS,
    KeqTerms,
    _held_barriers,
    _held_probability_ou,
    _held_probability_scalar,
    _hopkins_element,
    _Phi,
    _phi,
)
from ._keq_monte_carlo import KeqEstimate
from ._validate import one_of, positive_array

__all__ = ["OutputDensity", "HistogramCheck", "output_density"]


@dataclass(frozen=True)
class OutputDensity:
    """Output density ``P(z)`` of a limiter for a Gaussian input: a continuous part plus atoms.

    The continuous part lives on ``|z| < level``; the output sits at ``+level`` and ``-level``
    with probability :attr:`atom_mass` each (the Dirac terms of Eqs. 16-18). For the
    compensated limiter the density is the sum of the parts seen by the upper characteristic
    (Fig. 35, :meth:`upper`, Eq. 16) and the lower one (Fig. 36, :meth:`lower`, Eq. 17).

    Attributes
    ----------
    sigma : float
        Input rms value.
    level : float
        Output limit ``S2`` (the atoms sit at ``+-level``).
    dropout : float or None
        ``S1`` for the compensated limiter, None for plain saturation.
    slope : float
        Slope of the linear part.
    split : str
        ``"hopkins"`` or ``"first_order"`` (see :func:`keq`).
    atom_mass_upper, atom_mass_lower : float
        Mass at ``+level`` contributed by the upper (held) and lower characteristics.
    sampling_step : float
        ``w_c dt`` of a sampled element (see :func:`branch_probability`); 0 is continuous time.

    References
    ----------
    Hopkins 1964, Eqs. 16-19, Figs. 37-39.
    """

    sigma: float
    level: float
    dropout: float | None
    slope: float
    split: str
    atom_mass_upper: float
    atom_mass_lower: float
    _T: float = field(repr=False, default=0.0)
    sampling_step: float = 0.0

    @property
    def atom_location(self) -> float:
        return self.level

    @property
    def atom_mass(self) -> float:
        """Probability of ``z = +level`` (the same for ``-level``)."""
        return self.atom_mass_upper + self.atom_mass_lower

    def _p(self, y: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * (y / self.sigma) ** 2) / (self.sigma * math.sqrt(2 * math.pi))

    def _held(self, a: np.ndarray) -> np.ndarray:
        """Probability of the held branch for |y| = a inside the band."""
        if self.split == "hopkins":
            return np.full(a.shape, self._T)
        x1, x2 = self.dropout / self.sigma, self.level / self.sigma
        b1, b2 = _held_barriers(x1, x2, self.split, self.sampling_step, "OutputDensity")
        return _held_probability_ou(a / self.sigma, b1, b2)

    def upper(self, z: float | np.ndarray) -> np.ndarray:
        """Continuous part of ``P_U(z)`` (Eq. 16): the held branch, below the dropout point."""
        a = np.abs(np.asarray(z, dtype=float))
        if self.dropout is None:
            return np.zeros(a.shape)
        if self.split == "hopkins":
            return np.where(a < self.dropout, self._T * self._p(a), 0.0)
        # first-order split: below S1 every sample is on the linear branch
        return np.zeros(a.shape)

    def lower(self, z: float | np.ndarray) -> np.ndarray:
        """Continuous part of ``P_L(z)`` (Eq. 17): the linear branch."""
        a = np.abs(np.asarray(z, dtype=float))
        inside = a < self.level
        if self.dropout is None:
            y = a / self.slope
            return np.where(inside, self._p(y) / self.slope, 0.0)
        if self.split == "hopkins":
            return np.where(inside, (1 - self._T) * self._p(a), 0.0)
        band = (a > self.dropout) & inside
        w = np.where(band, 1.0 - self._held(np.clip(a, self.dropout, self.level)), 1.0)
        return np.where(inside, w * self._p(a), 0.0)

    def continuous(self, z: float | np.ndarray) -> np.ndarray:
        """Continuous part of ``P(z)`` (Eq. 18), an even function."""
        return self.upper(z) + self.lower(z)

    def _cont_mass(self, a: float, b: float) -> float:
        """Integral of the continuous part over [a, b] with 0 <= a <= b."""
        if self.dropout is None:
            hi = min(b, self.level) / self.slope
            lo = min(a, self.level) / self.slope
            return _Phi(hi / self.sigma) - _Phi(lo / self.sigma)
        S1, S2 = self.dropout, self.level

        def gauss(lo: float, hi: float) -> float:
            return _Phi(hi / self.sigma) - _Phi(lo / self.sigma) if hi > lo else 0.0

        inner = gauss(min(a, S1), min(b, S1))
        lo, hi = max(a, S1), min(b, S2)
        if hi <= lo:
            band = 0.0
        elif self.split == "hopkins":
            band = (1 - self._T) * gauss(lo, hi)
        else:
            band, _ = scipy.integrate.quad(
                lambda y: float(1 - self._held(np.array(y))) * float(self._p(np.array(y))),
                lo,
                hi,
                epsabs=1e-13,
            )
        return inner + band

    def interval_probability(self, a: float, b: float) -> float:
        """``P(a <= z < b)``, continuous part and atoms included (``a < b``).

        Keep the edges off ``+-level`` when comparing with a histogram (the atoms sit there).
        """
        a, b = float(a), float(b)
        if not (a < b):
            raise ValueError(f"need a < b, got a = {a!r}, b = {b!r}")
        if b <= 0:
            return self.interval_probability(-b, -a) if a < 0 else 0.0
        if a < 0:
            return self._cont_mass(0.0, -a) + self._cont_mass(0.0, b) + self._atoms_in(a, b)
        return self._cont_mass(a, b) + self._atoms_in(a, b)

    def _atoms_in(self, a: float, b: float) -> float:
        m = 0.0
        for loc in (-self.level, self.level):
            if a <= loc < b:
                m += self.atom_mass
        return m

    def histogram_check(self, estimate: KeqEstimate, *, alpha: float = 0.01) -> HistogramCheck:
        """Compare a Monte-Carlo output histogram with this density, bin by bin.

        Each bin's Monte-Carlo probability is the mean over independent realisations, so
        ``t = (p_MC - p) / se`` follows Student's t with ``n_chains - 1`` degrees of freedom
        when the density is right. The bins are tested together with Bonferroni's
        correction, which holds whatever the correlation between bins: the density is
        accepted at family-wise level ``alpha`` if every ``|t|`` is below
        ``t_{n-1}(1 - alpha / (2 n_bins))``.

        Parameters
        ----------
        estimate : KeqEstimate
            From :func:`keq_monte_carlo` with ``bins`` (keep the edges off ``+-level``).
        alpha : float
            Family-wise level, in (0, 1).

        Returns
        -------
        HistogramCheck

        Examples
        --------
        >>> from nlservo import keq_monte_carlo
        >>> sat = Saturation(0.5)
        >>> est = keq_monte_carlo(sat, 0.5, duration=100.0, n_chains=8, seed=1,
        ...                       bins=[-0.6, -0.499, -0.25, 0.0, 0.25, 0.499, 0.6])
        >>> output_density(sat, 0.5).histogram_check(est).accepted
        True
        """
        if estimate.bin_edges is None:
            raise ValueError("estimate has no histogram: call keq_monte_carlo with bins=...")
        alpha = float(alpha)
        if not (0.0 < alpha < 1.0):
            raise ValueError(f"alpha must lie in (0, 1), got {alpha!r}")
        edges = estimate.bin_edges
        expected = np.array(
            [self.interval_probability(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        )
        diff = estimate.bin_probability - expected
        se = estimate.bin_probability_se
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(se > 0, diff / np.where(se > 0, se, 1.0), np.where(diff == 0, 0.0, np.inf))
        n, dof = t.size, estimate.n_chains - 1
        worst = int(np.argmax(np.abs(t)))
        tmax = float(abs(t[worst]))
        return HistogramCheck(
            edges=edges,
            expected=expected,
            observed=estimate.bin_probability,
            se=se,
            t=t,
            max_abs_t=tmax,
            worst_bin=worst,
            threshold=float(scipy.stats.t.ppf(1.0 - alpha / (2 * n), dof)),
            p_value=float(min(1.0, 2 * n * scipy.stats.t.sf(tmax, dof))),
            alpha=alpha,
        )

    def total_mass(self) -> float:
        """Continuous part plus atoms; 1 up to rounding."""
        return 2 * self._cont_mass(0.0, self.level) + 2 * self.atom_mass

    def mean_square(self) -> float:
        """``sigma_z^2 = 2 int_0^inf z^2 P(z) dz`` (Eq. 20), by quadrature of the density."""
        cont, _ = scipy.integrate.quad(
            lambda z: z * z * float(self.continuous(z)),
            0.0,
            self.level,
            points=[self.dropout] if self.dropout else None,
            epsabs=1e-14,
            epsrel=1e-12,
            limit=200,
        )
        return 2 * cont + 2 * self.atom_mass * self.level**2


@dataclass(frozen=True)
class HistogramCheck:
    """A Monte-Carlo histogram against an output density (:meth:`OutputDensity.histogram_check`).

    Attributes
    ----------
    edges : ndarray
        Bin edges.
    expected, observed, se : ndarray
        Bin probabilities of the density, of the Monte Carlo, and the latter's standard errors.
    t : ndarray
        ``(observed - expected) / se`` per bin.
    max_abs_t : float
        Largest ``|t|``, in bin ``worst_bin``.
    worst_bin : int
    threshold : float
        Bonferroni threshold on ``|t|`` at family-wise level ``alpha``.
    p_value : float
        Bonferroni-adjusted p-value of the largest ``|t|`` (``min(1, 2 n P(T > |t|))``).
    alpha : float
    """

    edges: np.ndarray
    expected: np.ndarray
    observed: np.ndarray
    se: np.ndarray
    t: np.ndarray
    max_abs_t: float
    worst_bin: int
    threshold: float
    p_value: float
    alpha: float

    @property
    def accepted(self) -> bool:
        """Every bin within the threshold (the density is not rejected at level ``alpha``)."""
        return self.max_abs_t < self.threshold


def output_density(
    element: HysteresisLimiter | Saturation,
    sigma: float,
    *,
    split: str = "hopkins",
    sampling_step: float = 0.0,
) -> OutputDensity:
    """Output density ``P(z)`` of Hopkins' limiters for a Gaussian input of rms ``sigma``.

    Parameters
    ----------
    element : HysteresisLimiter or Saturation
    sigma : float
        Input rms value (> 0).
    split : {"hopkins", "first_order"}
        The split of the hysteresis band (see :func:`keq`).
    sampling_step : float
        ``w_c dt`` of a sampled element, first-order split only (see
        :func:`branch_probability`); 0 is continuous time.

    Returns
    -------
    OutputDensity

    Notes
    -----
    Eq. 18, re-derived (the OCR misprints the conditions of the Dirac terms as ``z < S2``):
    ``P(z) = P(y=z)`` for ``|z| < S1``, ``P(z) = P(y=z)/(1+m)`` for ``S1 < |z| < S2``, and at
    ``z = S2`` the mass ``[m/(1+m)] P(y > S1) + [1/(1+m)] P(y > S2)``.

    References
    ----------
    Hopkins 1964, Eqs. 16-19, Figs. 37-39.

    Examples
    --------
    >>> d = output_density(HysteresisLimiter(0.5, 0.12), 0.5)
    >>> round(d.atom_mass, 4), round(d.total_mass(), 12)   # the atom mass equals T
    (0.2106, 1.0)
    >>> round(d.mean_square() ** 0.5 / 0.5, 4)       # = K_eq
    0.7608
    """
    el = _hopkins_element(element, "output_density")
    split = one_of("split", split, _SPLITS)
    s = float(positive_array("sigma", sigma))
    if isinstance(el, Saturation):
        q = _Q(el.corner / s)
        return OutputDensity(s, el.level, None, el.slope, split, 0.0, q)
    x1, x2 = el.dropout / s, el.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "output_density")
    terms = KeqTerms.exact(x1, x2)
    if split == "hopkins":
        up, low = terms.T * terms.X, terms.R * terms.Z
        return OutputDensity(s, el.level, el.dropout, 1.0, split, up, low, terms.T)
    h = _held_probability_scalar(b1, b2)
    held, _ = scipy.integrate.quad(lambda u: h(u) * _phi(u), x1, x2, epsabs=1e-14)
    return OutputDensity(
        s, el.level, el.dropout, 1.0, split, held, terms.Z, sampling_step=float(sampling_step)
    )
