"""Self-sustained oscillations of a relay or saturation loop, three ways.

``oscillation(plant, element, r, method)`` with

* ``"locus"``: Ito's modified frequency response method. For relays the switching conditions
  (Eqs. 104-105, 121-124) are solved *exactly*: the locus scan of :mod:`nlservo._locus` gives a
  first estimate, which is refined on the exact periodic solution of the piecewise-affine loop
  (unknowns: the state at a switching and the times between switchings), without Ito's
  assumption that the two pulses of the dead-zone relay are pi apart. The solution is then
  checked (the assumed waveform must be the true one: no other threshold is crossed) and its
  stability computed. For saturation the method is Ito's approximation (Section 3.5, the
  clipped-sinusoid output), symmetric case r = 0 only.
* ``"describing_function"``: python-control's ``describing_function_response`` search (on
  arrays) with the element's closed-form describing function, polished by Newton on ``1 + G(jw) N(A) = 0``,
  stability by Loeb's criterion. It ignores a bias r (the sinusoidal input has no d.c. part).
* ``"simulation"``: the exact simulation (:func:`nlservo.simulate`) run to the steady
  oscillation.

Stability of an exact periodic solution: the eigenvalues (multipliers) of the linearised
switching-to-switching return map ``W = prod_k (I - f_k C / (C f_k)) e^{M_k tau_k}``, where
``f_k`` is the vector field just before switching k (Astrom 1995; Goncalves, Megretski and
Dahleh 2001). ``C W = 0``, so one multiplier is structurally 0; the cycle is stable iff all
multipliers lie inside the unit circle.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg
import scipy.optimize
from scipy.optimize import brentq

from ._backlash import Backlash
from ._elements import Element, Relay, Saturation
from ._locus import (
    LocusKernels,
    _saturation_expm,
    critical_function,
    first_root,
    four_switching_locus,
    modified_frequency_response,
    saturation_segments,
    two_switching_locus,
)
from ._lti import AffineFlow, StateSpaceData, as_state_space, expm_batch
from ._periodic import expm_groups, periodic_ac_response
from ._piecewise import Hysteresis, PiecewiseLinear
from ._types import Plant
from ._validate import finite, positive

__all__ = [
    "Oscillation",
    "Waveform",
    "oscillation",
    "oscillations",
    "cycle_multipliers",
    "ModeBoundaries",
    "dead_zone_mode_boundaries",
    "oscillation_sweep",
]

_METHODS = ("locus", "describing_function", "simulation")


@dataclass(frozen=True)
class Oscillation:
    """A predicted or measured self-sustained oscillation of the loop (or its absence).

    Attributes
    ----------
    method : str
        ``"locus"``, ``"describing_function"`` or ``"simulation"``.
    mode : str
        ``"none"`` (no oscillation), ``"normal"`` or ``"limping"`` (a relay with dead zone
        whose output takes only 0 and one sign, Ito 3.4).
    frequency : float or None
        Angular frequency (rad per time unit; with T = 1 this is Ito's lambda). None if there
        is no oscillation.
    period : float or None
    amplitude : float or None
        Peak of ``|e|`` at the element input over a period.
    swing : float or None
        Half the peak-to-peak swing of ``e``.
    angles : tuple of float or None
        Ito's switching angles: ``(beta,)``, the half-width of the +h interval (two switchings,
        limping: of the on interval; saturation: of a saturated interval, Ito's
        ``alpha = pi/2 - beta``), or ``(beta1, beta2)`` for the +h and -h pulses of a dead-zone
        relay.
    dc_input : float or None
        Mean of ``e`` over a period (Ito's ``r_i``); 0 for the describing function, which
        assumes a zero-mean sinusoid.
    stable : bool or None
        Whether the oscillation attracts nearby motions (None if not determined).
    multipliers : ndarray or None
        Eigenvalues of the linearised return map (exact methods), largest modulus first.
    switching_times : ndarray or None
        Switching instants in one period, from the first one.
    states : ndarray or None
        Plant states at those switchings (basis of ``control.ss(plant)``): a start on the cycle.
    branches : tuple of str or None
        The element branch after each switching.
    exact : bool
        True for an exact periodic solution of the loop (relay locus, simulation); False for
        the approximations (describing function, Ito's saturation locus).
    note : str
        Remarks (e.g. coexisting solutions, model differences). When no stable solution was
        found it starts with ``"UNSTABLE"``.
    others : tuple of Oscillation
        The other periodic solutions found by the same method (stable and unstable), beyond
        the one this object describes; empty if there were none. :attr:`all_cycles` gives
        them all.
    """

    method: str
    mode: str
    frequency: float | None = None
    period: float | None = None
    amplitude: float | None = None
    swing: float | None = None
    angles: tuple[float, ...] | None = None
    dc_input: float | None = None
    stable: bool | None = None
    multipliers: np.ndarray | None = field(default=None, repr=False)
    switching_times: np.ndarray | None = field(default=None, repr=False)
    states: np.ndarray | None = field(default=None, repr=False)
    branches: tuple[str, ...] | None = None
    exact: bool = False
    note: str = ""
    others: tuple[Oscillation, ...] = field(default=(), repr=False)

    @property
    def exists(self) -> bool:
        """True if a periodic solution was found (stable or not: see :attr:`sustained`)."""
        return self.mode != "none"

    @property
    def sustained(self) -> bool:
        """True if a periodic solution was found *and* it is stable, i.e. the loop keeps it."""
        return self.exists and self.stable is True

    @property
    def all_cycles(self) -> tuple[Oscillation, ...]:
        """Every periodic solution found: this one first, then ``others``."""
        return ((self,) if self.exists else ()) + tuple(self.others)

    def waveform(
        self, plant: Plant, element: Element, r: float = 0.0, *, npts: int = 2048
    ) -> Waveform:
        """One period of the element input and output of this oscillation.

        For an exact result (relay locus, simulation) this is the true motion of the loop,
        simulated over one period from ``states`` (so ``plant``, ``element`` and ``r``
        must be the ones the oscillation was computed for; a mismatch is detected). For an
        approximation it is the waveform the method *assumes*: a sinusoid of amplitude
        ``amplitude`` at the element input (describing function), or the sinusoid that
        reaches the saturation corner at the angle ``beta`` of the clipped-sinusoid output
        (Ito's saturation locus, Eq. 189), passed through the element.

        Parameters
        ----------
        plant : control.TransferFunction or control.StateSpace
        element : Element
        r : float
            The reference the oscillation belongs to (exact results only).
        npts : int
            Samples per period (>= 64, even).

        Returns
        -------
        Waveform

        Raises
        ------
        ValueError
            If there is no oscillation, ``npts`` is out of range, or (exact results) the
            simulated period does not close on ``states`` (wrong plant, element or r).

        References
        ----------
        Ito 1965, Section 3.5 and Fig. 45 (input and output waveforms of the saturation).

        Examples
        --------
        >>> import control
        >>> from nlservo import Saturation
        >>> G = 2.6 * control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
        >>> sim = oscillation(G, Saturation(1.0), method="simulation", x0=[0.3, 0.0])
        >>> loc = oscillation(G, Saturation(1.0))
        >>> w_true, w_assumed = sim.waveform(G, Saturation(1.0)), loc.waveform(G, Saturation(1.0))
        >>> bool(w_true.saturated_fraction > w_assumed.saturated_fraction)   # wider in truth
        True
        >>> w_assumed.input_distortion < 1e-12 < 0.05 < w_true.input_distortion
        True
        """
        if not self.exists:
            raise ValueError("there is no oscillation (mode 'none'): no waveform")
        npts = int(npts)
        if npts < 64 or npts % 2:
            raise ValueError(f"npts must be an even integer >= 64, got {npts}")
        if isinstance(element, Saturation):
            level = element.level
        elif isinstance(element, Relay):
            level = element.h
        else:
            raise ValueError("element must be a Relay or a Saturation")
        theta = 2 * math.pi * np.arange(npts) / npts
        if self.exact:
            from ._simulate import simulate

            r = finite("r", r)
            resp = simulate(plant, element, r=r, t_end=self.period * (1 + 1e-9),
                            x0=self.states[0], branch0=self.branches[0])  # fmt: skip
            x_end = np.asarray(resp.x_at(self.period), float)
            scale = 1.0 + float(np.max(np.abs(self.states[0])))
            if float(np.max(np.abs(x_end - self.states[0]))) > 1e-6 * scale:
                raise ValueError(
                    "the simulated period does not close on the oscillation's states: "
                    "plant, element or r (default 0) differ from those of the oscillation"
                )
            t = theta / self.frequency
            e = np.asarray(resp.e_at(t), float)
            u = np.asarray(resp.u_at(t), float)
        else:
            if isinstance(element, Saturation) and self.method == "locus":
                amp = element.corner / math.cos(self.angles[0])
            else:
                amp = float(self.amplitude)
            e = (self.dc_input or 0.0) + amp * np.cos(theta)
            # two periods through the element (its memory settles in the first), keep the second
            u = element.output(np.concatenate([e, e]))[0][npts:]
        return Waveform(theta=theta, e=e, u=u, level=level, assumed=not self.exact,
                        method=self.method)  # fmt: skip


@dataclass(frozen=True)
class Waveform:
    """One period of the element input ``e`` and output ``u`` of an oscillation.

    Returned by :meth:`Oscillation.waveform`: the true motion for an exact result, the
    waveform the method assumes for an approximation. Uniform samples in the angle
    ``theta = omega t`` over ``[0, 2 pi)``.

    Attributes
    ----------
    theta, e, u : ndarray
        Angles and the element input and output there.
    level : float
        The output limit (saturation level, relay output ``h``).
    assumed : bool
        True if this is the waveform an approximate method assumes, False for a true motion.
    method : str
        The method of the oscillation it belongs to.
    """

    theta: np.ndarray = field(repr=False)
    e: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    level: float
    assumed: bool
    method: str

    @property
    def saturated_fraction(self) -> float:
        """Fraction of the period with the output at a limit, ``|u| = level``."""
        return float(np.mean(np.abs(self.u) >= self.level * (1 - 1e-12)))

    def harmonics(self, signal: str = "e", nmax: int = 40) -> np.ndarray:
        """Complex Fourier coefficients ``c_1 .. c_nmax`` of ``e`` or ``u``, time-aligned.

        ``x(theta) = c_0 + Re sum_n c_n e^{j n theta}``; the waveform is shifted in time so
        that ``c_1`` is real and positive (waveforms that differ by a time shift have the
        same aligned coefficients).

        Parameters
        ----------
        signal : {"e", "u"}
        nmax : int
            Highest harmonic (1 <= nmax < npts / 2).

        Returns
        -------
        ndarray of complex, shape (nmax,)

        Raises
        ------
        ValueError
            On a bad ``signal`` or ``nmax``, or a signal without fundamental.
        """
        if signal not in ("e", "u"):
            raise ValueError(f"signal must be 'e' or 'u', got {signal!r}")
        x = self.e if signal == "e" else self.u
        nmax = int(nmax)
        if not 1 <= nmax < x.size // 2:
            raise ValueError(f"nmax must be in [1, {x.size // 2 - 1}], got {nmax}")
        c = 2 * np.fft.rfft(x)[1 : nmax + 1] / x.size
        if abs(c[0]) <= 1e-14 * (1 + float(np.max(np.abs(x)))):
            raise ValueError(f"{signal} has no fundamental component")
        n = np.arange(1, nmax + 1)
        return c * np.exp(-1j * n * np.angle(c[0]))

    @property
    def input_distortion(self) -> float:
        """Harmonic distortion of the element input: ``sqrt(sum_{n>=2} |c_n|^2) / |c_1|``.

        0 for the sinusoid the describing function and Ito's saturation locus assume (to
        rounding); it measures how far the true input is from it.
        """
        c = self.harmonics("e", self.e.size // 2 - 1)
        return float(np.linalg.norm(c[1:]) / abs(c[0]))

    def output_mismatch(self, other: Waveform, nmax: int = 40) -> float:
        """Distance of the two outputs after a time shift aligning their fundamentals.

        ``||c_n(u) - c_n(u_other)||_2 / |c_1(u)|`` over ``n = 1 .. nmax`` (by Parseval the
        relative RMS distance of their a.c. parts, up to harmonic ``nmax``).

        Parameters
        ----------
        other : Waveform
        nmax : int
            Highest harmonic compared.

        Returns
        -------
        float

        Examples
        --------
        >>> import control
        >>> from nlservo import Relay
        >>> G = control.tf([1.0], [1.0, 1.0])
        >>> osc = oscillation(G, Relay(1.0, hysteresis=0.5))
        >>> w = osc.waveform(G, Relay(1.0, hysteresis=0.5))
        >>> w.saturated_fraction, w.output_mismatch(w)
        (1.0, 0.0)
        """
        a = self.harmonics("u", nmax)
        b = other.harmonics("u", nmax)
        return float(np.linalg.norm(a - b) / abs(a[0]))


def _none(method: str, note: str) -> Oscillation:
    return Oscillation(method=method, mode="none", note=note)


# --------------------------------------------------------------------------------------------
# exact periodic solutions of the piecewise-affine loop
_FLOWS: dict = {}  # (M, b) -> AffineFlow: a plant's relay branches recur in every cycle


def _segment_flow(M: np.ndarray, b: np.ndarray) -> AffineFlow:
    """The exact flow of ``x' = M x + b`` for dense grids of states along a segment.

    :meth:`AffineFlow.states` (a Taylor series about anchor points, exact to rounding) gives
    a grid of states at a fraction of the cost of one augmented exponential per grid point;
    the two agree to a few units of the last place (tests)."""
    key = (M.shape, M.tobytes(), b.tobytes())
    flow = _FLOWS.get(key)
    if flow is None:
        if len(_FLOWS) >= 64:
            _FLOWS.clear()
        flow = _FLOWS[key] = AffineFlow(M, b)
    return flow


class _Cycle:
    """The loop on a cyclic branch sequence: shooting equations, validation, multipliers."""

    def __init__(self, ss: StateSpaceData, element: Element, r: float, branches: list[str]):
        self.ss, self.element, self.r = ss, element, float(r)
        self.branches = list(branches)
        m = len(branches)
        n = ss.order
        self.m, self.n = m, n
        self.M, self.b, self.aug = [], [], []
        self.thr, self.dirn = [], []
        for k, br in enumerate(branches):
            b = element.branches[br]
            M = ss.A - b.gain * np.outer(ss.B, ss.C)
            bb = ss.B * (b.gain * self.r + b.offset)
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n] = M
            aug[:n, n] = bb
            self.M.append(M)
            self.b.append(bb)
            self.aug.append(aug)
            nxt = branches[(k + 1) % m]
            trs = [tr for tr in element.transitions(br) if tr.target == nxt]
            if not trs:
                raise ValueError(f"no transition from branch {br!r} to {nxt!r}")
            self.thr.append(trs[0].threshold)
            self.dirn.append(trs[0].direction)

    # propagation -----------------------------------------------------------------------------
    def _states(self, x0: np.ndarray, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plant states at the switchings (``xs[0] = x0``) and the segments' transition
        matrices, from one batched exponential of the augmented segment matrices."""
        n, m = self.n, self.m
        E = expm_batch(np.stack([self.aug[k] * taus[k] for k in range(m)]))
        xs = np.empty((m + 1, n))
        xs[0] = x0
        Phis = E[:, :n, :n]
        for k in range(m):
            xs[k + 1] = Phis[k] @ xs[k] + E[k, :n, n]
        return xs, Phis

    def _grid_states(self, k: int, x0: np.ndarray, tt: np.ndarray) -> np.ndarray:
        """States on segment ``k`` at the offsets ``tt`` from ``x0`` (a dense grid)."""
        return _segment_flow(self.M[k], self.b[k]).states(x0, tt)

    def _rates(self, xs: np.ndarray) -> np.ndarray:
        """``x'`` at the end of each segment (just before its switching)."""
        return np.array([self.M[k] @ xs[k + 1] + self.b[k] for k in range(self.m)])

    def propagate(self, x0: np.ndarray, taus: np.ndarray):
        xs, Phis = self._states(x0, taus)
        return xs, Phis, self._rates(xs)

    def periodic_guess(self, taus: np.ndarray) -> np.ndarray:
        n, m = self.n, self.m
        E = expm_batch(np.stack([self.aug[k] * taus[k] for k in range(m)]))
        Phi = np.eye(n + 1)
        for k in range(m):
            Phi = E[k] @ Phi
        lhs = np.eye(n) - Phi[:n, :n]
        sol, *_ = np.linalg.lstsq(lhs, Phi[:n, n], rcond=1e-12)
        return sol

    def residual(self, z: np.ndarray, r: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        F, jac = self._residual_lazy(z, r)
        return F, jac()

    def _residual_lazy(self, z: np.ndarray, r: float | None = None):
        """The shooting residual ``F`` and a function computing its Jacobian on demand (the
        Newton line search needs ``J`` only at the points it accepts)."""
        n, m = self.n, self.m
        x0, taus = z[:n], z[n : n + m]
        xs, Phis = self._states(x0, taus)
        return self._residual_from(z, xs, Phis, self.r if r is None else r)

    def _residual_lazy_many(self, Z: np.ndarray, rs: np.ndarray | None = None) -> list:
        """:meth:`_residual_lazy` at each row of ``Z`` (the same values, bit for bit), with
        one batched exponential for all rows; None for a row where it would raise."""
        n, m = self.n, self.m
        # aug_k * tau_k for every row: the same products as one row at a time
        X = np.stack(self.aug)[None] * Z[:, n : n + m, None, None]
        Es = expm_groups(X)
        good = [i for i, E in enumerate(Es) if E is not None]
        out: list = [None] * len(Z)
        if not good:
            return out
        E = np.stack([Es[i] for i in good])
        xs = np.empty((len(good), m + 1, n))
        xs[:, 0] = Z[good, :n]
        Phis = E[:, :, :n, :n]
        for k in range(m):  # stacked matrix-vector products: the same as one by one
            xs[:, k + 1] = (Phis[:, k] @ xs[:, k, :, None])[:, :, 0] + E[:, k, :n, n]
        for j, i in enumerate(good):
            out[i] = self._residual_from(Z[i], xs[j], Phis[j], self.r if rs is None else rs[i])
        return out

    def _residual_from(self, z: np.ndarray, xs: np.ndarray, Phis: np.ndarray, r: float):
        n, m = self.n, self.m
        x0 = z[:n]
        F = np.empty(n + m)
        C = self.ss.C
        for k in range(m):
            F[n + k] = r - C @ xs[k + 1] - self.thr[k]
        F[:n] = xs[m] - x0

        def jac() -> np.ndarray:
            fs = self._rates(xs)
            J = np.zeros((n + m, n + m))
            Jx = np.eye(n)
            Jt = np.zeros((n, m))
            for k in range(m):
                Jx = Phis[k] @ Jx
                Jt = Phis[k] @ Jt
                Jt[:, k] += fs[k]
                J[n + k, :n] = -C @ Jx
                J[n + k, n:] = -C @ Jt
            J[:n, :n] = Jx - np.eye(n)
            J[:n, n:] = Jt
            return J

        return F, jac

    def _newton(self, fun, z: np.ndarray, maxiter: int = 60, fun_many=None) -> np.ndarray:
        """Damped Newton iteration; ``fun(z)`` returns ``(F, jac)`` with ``jac()`` the
        Jacobian at ``z``, evaluated only for accepted points (a rejected trial point of the
        line search needs only ``F``). The line search tries ``t = t0, t0/2, ...`` (30 points)
        and takes the first that reduces ``|F|``; when the full step fails, ``fun_many``
        (rows of trial points -> list of ``fun`` results, None where ``fun`` would raise)
        evaluates the others at once. The iterates are those of the one-by-one search."""
        n, m = self.n, self.m
        F, jac = fun(z)
        J = jac()
        scale = 1.0 + float(np.max(np.abs(z)))
        for _ in range(maxiter):
            nf = float(np.linalg.norm(F))
            if nf < 1e-13 * scale:
                break
            try:
                step = np.linalg.solve(J, -F)
            except np.linalg.LinAlgError:
                step = np.linalg.lstsq(J, -F, rcond=None)[0]
            t = 1.0
            dt = step[n : n + m]
            neg = dt < 0
            if np.any(neg):  # keep the durations positive
                t = min(1.0, 0.9 * float(np.min(-z[n : n + m][neg] / dt[neg])))
            accepted = False
            trials = []
            for _ in range(30):
                trials.append((t, z + t * step))
                t *= 0.5
            for i, (t, zt) in enumerate(trials):
                if i == 0 or fun_many is None:
                    try:
                        with np.errstate(all="ignore"):
                            res = fun(zt)
                    except (OverflowError, np.linalg.LinAlgError):
                        res = None
                else:
                    if i == 1:  # the full step failed: the other trial points in one batch
                        with np.errstate(all="ignore"):
                            batch = fun_many(np.array([zz for _, zz in trials[1:]]))
                    res = batch[i - 1]
                if res is None:
                    continue
                Ft, jac_t = res
                if not np.all(np.isfinite(Ft)):
                    continue
                nt = float(np.linalg.norm(Ft))
                if nt < (1 - 1e-4 * t) * nf or nt < 1e-13 * scale:
                    with np.errstate(all="ignore"):
                        Jt = jac_t()
                    if not np.all(np.isfinite(Jt)):
                        continue
                    z, F, J = zt, Ft, Jt
                    accepted = True
                    break
            if not accepted:
                raise RuntimeError("Newton iteration on the switching conditions stalled")
        else:
            raise RuntimeError("Newton iteration on the switching conditions did not converge")
        if np.linalg.norm(F) > 1e-9 * scale:
            raise RuntimeError("Newton iteration on the switching conditions did not converge")
        if np.any(z[n : n + m] <= 0):
            raise RuntimeError("a switching interval became non-positive")
        return z

    def solve(self, x0: np.ndarray, taus: np.ndarray, maxiter: int = 60) -> tuple[np.ndarray, ...]:
        """Exact cycle at this r: unknowns the state at switching 0 and the intervals."""
        z = np.concatenate([np.asarray(x0, float), np.asarray(taus, float)])
        z = self._newton(self._residual_lazy, z, maxiter, self._residual_lazy_many)
        return z[: self.n], z[self.n :]

    def solve_free_r(
        self, x0: np.ndarray, taus: np.ndarray, r0: float, j: int, frac: float
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Exact cycle with interval j fixed to the fraction ``frac`` of the period and r free
        (relays only: the flows do not depend on r). Parameterising by a switching angle, as
        Ito does, follows a family of cycles through folds in r."""
        if any(b.gain != 0 for b in self.element.branches.values()):
            raise ValueError("free-r continuation needs a relay (no linear branch)")
        n, m = self.n, self.m

        def fun(z):
            return extend(z, *self._residual_lazy(z[:-1], r=float(z[-1])))

        def extend(z, F0, jac0):
            F = np.append(F0, z[n + j] - frac * np.sum(z[n : n + m]))

            def jac():
                J = np.zeros((n + m + 1, n + m + 1))
                J[: n + m, : n + m] = jac0()
                J[n : n + m, -1] = 1.0  # d(switching residual)/dr
                J[-1, n : n + m] = -frac
                J[-1, n + j] += 1.0
                return J

            return F, jac

        def fun_many(Z):
            out = []
            for z, res in zip(
                Z, self._residual_lazy_many(Z[:, :-1], [float(v) for v in Z[:, -1]]), strict=True
            ):
                out.append(None if res is None else extend(z, *res))
            return out

        z = np.concatenate([np.asarray(x0, float), np.asarray(taus, float), [float(r0)]])
        z = self._newton(fun, z, fun_many=fun_many)
        self.r = float(z[-1])
        return z[:n], z[n : n + m], float(z[-1])

    # checks ----------------------------------------------------------------------------------
    def validate(self, x0: np.ndarray, taus: np.ndarray, npts: int = 400) -> str:
        """'' if the assumed switching sequence is the true motion, else the reason."""
        xs, _, fs = self.propagate(x0, taus)
        C = self.ss.C
        scale = max(1.0, float(np.max(np.abs(self.r - xs @ C))))
        tol = 1e-9 * scale
        for k, br in enumerate(self.branches):
            rate = -(C @ fs[k]) * self.dirn[k]
            if not rate > tol:
                return (
                    f"switching {k} ({br} -> {self.branches[(k + 1) % self.m]}) is not a crossing"
                )
            tt = np.linspace(0.0, taus[k], npts)
            x = self._grid_states(k, xs[k], tt)
            e = self.r - x @ C
            edot = -(x @ self.M[k].T + self.b[k]) @ C
            for tr in self.element.transitions(br):
                g = tr.direction * (e - tr.threshold)
                gd = tr.direction * edot
                designated = tr.target == self.branches[(k + 1) % self.m]
                inner = g[1:-1] if designated else g
                if inner.size and float(np.max(inner)) > tol:
                    return (
                        f"e crosses {tr.threshold:g} on branch {br!r} before the assumed switching"
                    )
                # a maximum between grid points
                idx = np.nonzero((gd[:-1] > 0) & (gd[1:] <= 0))[0]
                for i in idx:
                    if designated and i >= npts - 3:
                        continue
                    t_lo, t_hi = tt[i], tt[i + 1]

                    def gdot(t, k=k, tr=tr):
                        Ei = expm_batch(self.aug[k] * t)
                        xi = Ei[: self.n, : self.n] @ xs[k] + Ei[: self.n, self.n]
                        return float(-tr.direction * ((self.M[k] @ xi + self.b[k]) @ C))

                    try:
                        tm = brentq(gdot, t_lo, t_hi, xtol=1e-14)
                    except ValueError:
                        continue
                    Ei = expm_batch(self.aug[k] * tm)
                    xi = Ei[: self.n, : self.n] @ xs[k] + Ei[: self.n, self.n]
                    gm = tr.direction * (self.r - xi @ C - tr.threshold)
                    if gm > tol:
                        return f"e crosses {tr.threshold:g} on branch {br!r} before the assumed switching"
                if abs(g[0]) <= tol and gd[0] >= -tol and not designated:
                    return f"the motion slides on the threshold {tr.threshold:g} (chattering)"
        return ""

    def multipliers(self, x0: np.ndarray, taus: np.ndarray) -> np.ndarray:
        _, Phis, fs = self.propagate(x0, taus)
        C = self.ss.C
        W = np.eye(self.n)
        for k in range(self.m):
            P = np.eye(self.n) - np.outer(fs[k], C) / float(C @ fs[k])
            W = P @ Phis[k] @ W
        mu = np.linalg.eigvals(W)
        return mu[np.argsort(-np.abs(mu))]

    def waveform(self, x0: np.ndarray, taus: np.ndarray, npts: int = 400):
        xs, _, _ = self.propagate(x0, taus)
        C = self.ss.C
        es, means = [], 0.0
        for k in range(self.m):
            tt = np.linspace(0.0, taus[k], npts)
            x = self._grid_states(k, xs[k], tt)
            e = self.r - x @ C
            es.append(e)
            means += float(np.trapezoid(e, tt))
        return np.concatenate(es), means / float(np.sum(taus)), xs[:-1]

    def mean_e(self, x0: np.ndarray, taus: np.ndarray) -> float:
        """Exact mean of e over the period (integral of C x by an augmented exponential)."""
        n = self.n
        xs, _, _ = self.propagate(x0, taus)
        total = 0.0
        for k in range(self.m):
            big = np.zeros((n + 2, n + 2))
            big[: n + 1, : n + 1] = self.aug[k]
            big[n + 1, :n] = self.ss.C
            E = expm_batch(big * taus[k])
            z0 = np.concatenate([xs[k], [1.0, 0.0]])
            total += float((E @ z0)[n + 1])
        P = float(np.sum(taus))
        return self.r - total / P


def _peak_and_swing(cyc: _Cycle, x0: np.ndarray, taus: np.ndarray) -> tuple[float, float]:
    """``(max |e|, (max e - min e) / 2)`` over the period, exact to rounding.

    Each extremum of ``e`` is bracketed on a grid of each segment and refined as a root of
    ``de/dt = -C (M x + b)`` (Brent's method to 1e-15 in time; ``e`` is flat there, so its
    value is exact to rounding); the switching instants (segment ends) are candidates too.
    """
    xs, _, _ = cyc.propagate(x0, taus)
    n, C = cyc.n, cyc.ss.C
    hi, lo = -math.inf, math.inf
    for k in range(cyc.m):
        aug, M, bb = cyc.aug[k], cyc.M[k], cyc.b[k]

        def state(t, aug=aug, k=k):
            E = expm_batch(aug * t)
            return E[:n, :n] @ xs[k] + E[:n, n]

        def rate(t, M=M, bb=bb, state=state):
            return -float(C @ (M @ state(t) + bb))

        tt = np.linspace(0.0, taus[k], 400)
        E = expm_batch(aug[None] * tt[:, None, None])
        x = E[:, :n, :n] @ xs[k] + E[:, :n, n]
        ed = -((x @ M.T + bb) @ C)
        cand = [cyc.r - float(C @ xs[k]), cyc.r - float(C @ xs[k + 1])]
        for i in np.nonzero(np.sign(ed[:-1]) * np.sign(ed[1:]) < 0)[0]:
            t_ext = brentq(rate, tt[i], tt[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps)
            cand.append(cyc.r - float(C @ state(t_ext)))
        cand.extend((cyc.r - x @ C)[ed == 0.0].tolist())
        hi, lo = max(hi, *cand), min(lo, *cand)
    return max(abs(hi), abs(lo)), 0.5 * (hi - lo)


def cycle_multipliers(
    plant: Plant,
    element: Element,
    r: float,
    branches: list[str] | tuple[str, ...],
    states: np.ndarray,
    switching_times: np.ndarray,
    period: float,
) -> np.ndarray:
    """Multipliers of the linearised return map of a periodic switching motion.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
    element : Element
    r : float
        Reference.
    branches : sequence of str
        Branch after each switching of the period (cyclic).
    states : (m, n) array_like
        Plant states at the switchings.
    switching_times : (m,) array_like
        Switching instants from the first one (starting at 0).
    period : float

    Returns
    -------
    ndarray of complex
        Eigenvalues of ``W = prod (I - f_k C / (C f_k)) e^{M_k tau_k}``, largest modulus first
        (one is structurally 0). The motion is orbitally stable iff all have modulus < 1.

    Raises
    ------
    ValueError
        If the inputs are inconsistent (lengths, a branch sequence the element cannot follow).

    References
    ----------
    K. J. Astrom, "Oscillations in systems with relay feedback", IMA Volumes in Mathematics
    and its Applications 74, 1995; J. M. Goncalves, A. Megretski, M. A. Dahleh, "Global
    stability of relay feedback systems", IEEE TAC 46(4), 2001. Ito 1965 (Part II) does not
    discuss stability.

    Examples
    --------
    >>> import control
    >>> from nlservo import Relay
    >>> osc = oscillation(control.tf([1.0], [1.0, 1.0]), Relay(1.0, hysteresis=0.5))
    >>> mu = cycle_multipliers(control.tf([1.0], [1.0, 1.0]), Relay(1.0, hysteresis=0.5), 0.0,
    ...                        osc.branches, osc.states, osc.switching_times, osc.period)
    >>> bool(abs(mu[0]) < 1e-12)        # first order: the return map is exactly contracting
    True
    """
    ss = as_state_space(plant)
    states = np.atleast_2d(np.asarray(states, float))
    st = np.asarray(switching_times, float).reshape(-1)
    m = len(branches)
    if states.shape != (m, ss.order) or st.size != m:
        raise ValueError("branches, states and switching_times must describe the same switchings")
    taus = np.diff(np.append(st, float(period)))
    if np.any(taus <= 0):
        raise ValueError("switching_times must increase and lie within one period")
    cyc = _Cycle(ss, element, r, list(branches))
    return cyc.multipliers(states[0], taus)


# --------------------------------------------------------------------------------------------
# the locus method
def _scan_two(ker: LocusKernels, lam: np.ndarray, betas: np.ndarray, im_target, re_fun):
    """For each beta the roots lambda of Im A = im_target(beta); returns candidate (lam, beta)
    where re_fun(lam, beta, A) changes sign along the lowest-root branch."""
    A = _kernel_grid(ker, "two", lam, betas)
    res = A.imag - im_target(betas[None, :])
    roots = np.full(betas.size, np.nan)
    for j in range(betas.size):
        s = np.sign(res[:, j])
        idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
        if idx.size:
            i = idx[0]
            x0, x1, f0, f1 = lam[i], lam[i + 1], res[i, j], res[i + 1, j]
            roots[j] = x0 - f0 * (x1 - x0) / (f1 - f0)
    ok = np.isfinite(roots)
    cands = []
    if np.count_nonzero(ok) < 2:
        return cands
    br = betas[ok]
    rl = roots[ok]
    Ar = two_switching_locus(ker, rl, br)
    val = re_fun(rl, br, Ar)
    for i in range(br.size - 1):
        if val[i] == 0 or val[i] * val[i + 1] < 0:
            w = val[i] / (val[i] - val[i + 1]) if val[i] != val[i + 1] else 0.0
            cands.append((rl[i] + w * (rl[i + 1] - rl[i]), br[i] + w * (br[i + 1] - br[i])))
    return cands


def _kernel_grid(ker, kind: str, lam: np.ndarray, betas: np.ndarray) -> np.ndarray:
    """The locus on the scan grid (lambda down, beta across; ``kind`` "two": two switchings,
    "four": four, beta1 = beta2). It depends on neither the element nor r, so each plant's
    kernels keep it for every later scan (read-only)."""
    cache = ker.__dict__.setdefault("_grids", {})
    key = (kind, lam.tobytes(), betas.tobytes())
    if key not in cache:
        L, B = np.meshgrid(lam, betas, indexing="ij")
        if kind == "two":
            A = two_switching_locus(ker, L, B)
        else:
            A = four_switching_locus(ker, L, B, B)
        A.flags.writeable = False
        cache[key] = A
    return cache[key]


def _lam_grid(ss: StateSpaceData, T: float) -> np.ndarray:
    """Search grid of angular frequencies: lambda = omega T from 1e-2 to 1e2."""
    return np.geomspace(1e-2, 1e2, 300) / T


def _ito_angles(branches, durations, w: float, mode: str, element) -> tuple[float, ...]:
    """Ito's switching angles from the time spent on each output branch in one period.

    Half the time on a branch times the frequency: the half-width of the +h pulse (and of
    the -h pulse with a dead zone), of the on pulse in the limping mode, of the clipped part
    of the period for a saturation.
    """
    dur: dict[str, float] = {}
    for br, tau in zip(branches, durations, strict=True):
        dur[br] = dur.get(br, 0.0) + float(tau)
    if isinstance(element, Saturation):
        return (0.5 * w * dur.get("upper", 0.0),)
    if mode == "limping":
        return (0.5 * w * dur["plus" if "plus" in dur else "minus"],)
    if "off" in dur:
        return (0.5 * w * dur.get("plus", 0.0), 0.5 * w * dur.get("minus", 0.0))
    return (0.5 * w * dur.get("plus", 0.0),)


def _result_from_cycle(
    cyc: _Cycle, x0: np.ndarray, taus: np.ndarray, mode: str, method: str, note: str = ""
) -> Oscillation:
    P = float(np.sum(taus))
    w = 2 * math.pi / P
    mu = cyc.multipliers(x0, taus)
    stable = bool(np.max(np.abs(mu)) < 1 - 1e-9)
    peak, swing = _peak_and_swing(cyc, x0, taus)
    xs, _, _ = cyc.propagate(x0, taus)
    st = np.concatenate([[0.0], np.cumsum(taus)[:-1]])
    angles = _ito_angles(cyc.branches, taus, w, mode, cyc.element)
    return Oscillation(
        method=method,
        mode=mode,
        frequency=w,
        period=P,
        amplitude=peak,
        swing=swing,
        angles=angles,
        dc_input=cyc.mean_e(x0, taus),
        stable=stable,
        multipliers=mu,
        switching_times=st,
        states=xs[:-1].copy(),
        branches=tuple(cyc.branches),
        exact=True,
        note=note,
    )


def _polish(ss, element, r, branches, omega, taus_frac) -> tuple | None:
    """Exact cycle from a locus estimate; None if Newton fails."""
    P = 2 * math.pi / omega
    taus = np.asarray(taus_frac, float) * P
    try:
        cyc = _Cycle(ss, element, r, branches)
        x0 = cyc.periodic_guess(taus)
        x0, taus = cyc.solve(x0, taus)
    except (RuntimeError, np.linalg.LinAlgError, ValueError):
        return None
    reason = cyc.validate(x0, taus)
    return cyc, x0, taus, reason


def _dedupe(found: list[Oscillation]) -> list[Oscillation]:
    out: list[Oscillation] = []
    for o in found:
        if not any(
            q.mode == o.mode
            and abs(q.frequency - o.frequency) < 1e-8 * o.frequency
            and abs(q.amplitude - o.amplitude) < 1e-8 * max(1.0, o.amplitude)
            for q in out
        ):
            out.append(o)
    return out


def _polished_two(ss, element, r: float, branches, cands, mode: str) -> list[Oscillation]:
    """Exact two-switching cycles from the locus candidates ``(lambda, beta)``; the ones that
    fail to converge or to validate are dropped."""
    found = []
    for lv, bv in cands:
        out = _polish(ss, element, r, branches, lv, [bv / math.pi, 1 - bv / math.pi])
        if out is None:
            continue
        cyc, x0, taus, reason = out
        if not reason:
            found.append(_result_from_cycle(cyc, x0, taus, mode, "locus"))
    return found


def _locus_relay_two(ss, element: Relay, r: float, T: float) -> list[Oscillation]:
    h, D = element.h, element.hysteresis
    ker = _Kernels_for(ss, T)
    g0 = ss.dc_gain()
    lam = _lam_grid(ss, T)
    results = []
    if not math.isfinite(g0):
        betas_c = [(0.5 * math.pi)]

        def f(lv):
            A = two_switching_locus(ker, lv, np.full_like(lv, 0.5 * math.pi))
            return A.imag + math.pi * D / (4 * h)

        root = first_root(f, lam[0], lam[-1], num=lam.size)
        cands = [] if root is None else [(root, betas_c[0])]
    else:
        betas = np.unique(np.concatenate([np.linspace(0.02, math.pi - 0.02, 121), [0.5 * math.pi]]))

        def re_fun(lv, bv, A):
            return (2 * h / math.pi) * np.sin(2 * bv) * A.real + h * g0 * (2 * bv / math.pi - 1) - r

        cands = _scan_two(
            ker, lam, betas, lambda bv: -math.pi * D / (4 * h * np.sin(bv) ** 2), re_fun
        )
    results += _polished_two(ss, element, r, ["plus", "minus"], cands, "normal")
    return _dedupe(results)


class _SeriesKernels:
    """Truncated-series kernels for the candidate scans (the exact polish follows)."""

    method = "series"
    band = 1e-3

    def __init__(self, ss: StateSpaceData, nharm: int = 300) -> None:
        self.ss = ss
        self.n = np.arange(1, nharm + 1, dtype=float)

    #: The sums over the distinct (lam, x) pairs are read from one table of matrix products
    #: when that table has at most this many entries per requested point (a scan grid: lam
    #: along one axis, x along the other); scattered points are summed point by point.
    table_ratio = 2.0

    def many(self, lam: np.ndarray, *xs: np.ndarray) -> list[tuple[np.ndarray, ...]]:
        """``(SR, SI, dSR)`` for each ``x``: sum_n Re G(jn lam) sin(n x) / n,
        sum_n Im G(jn lam) cos(n x) / n and sum_n Re G(jn lam) cos(n x), n = 1..nharm."""
        shape = np.broadcast_shapes(np.shape(lam), *(np.shape(x) for x in xs))
        w = np.broadcast_to(lam, shape).reshape(-1)
        uniq, inv = np.unique(w, return_inverse=True)
        G = _gain_curve(self.ss, (uniq[:, None] * self.n[None, :]).reshape(-1)).reshape(
            uniq.size, -1
        )
        re, im = G.real, G.imag
        out = []
        for x in xs:
            xv = np.broadcast_to(x, shape).reshape(-1)
            xu, xinv = np.unique(xv, return_inverse=True)
            if uniq.size * xu.size <= self.table_ratio * max(xv.size, 1):
                # each sum is a matrix product over n: (lam values x n) @ (n x x values)
                nx = xu[:, None] * self.n[None, :]
                s, c = np.sin(nx).T, np.cos(nx).T
                SR = ((re / self.n) @ s)[inv, xinv].reshape(shape)
                SI = ((im / self.n) @ c)[inv, xinv].reshape(shape)
                dSR = (re @ c)[inv, xinv].reshape(shape)
            else:
                xf = xv[:, None] * self.n[None, :]
                rp, ip = re[inv], im[inv]
                SR = np.sum(rp * np.sin(xf) / self.n, axis=1).reshape(shape)
                SI = np.sum(ip * np.cos(xf) / self.n, axis=1).reshape(shape)
                dSR = np.sum(rp * np.cos(xf), axis=1).reshape(shape)
            out.append((SR, SI, dSR))
        return out

    def __call__(self, lam, x):
        return self.many(lam, x)[0]

    def rho_inf(self, lam):
        return -float(self.ss.C @ self.ss.A @ self.ss.B) / np.asarray(lam, float) ** 2


_KERNELS: dict = {}  # plant matrices -> kernels (with their scan grids), the latest few


def _Kernels_for(ss: StateSpaceData, T: float):
    """Kernels for the scans: Ito's closed forms where they apply, else a truncated series.
    Kept per plant, so that the scan grids are computed once for all elements and r."""
    key = (ss.A.shape, ss.A.tobytes(), ss.B.tobytes(), ss.C.tobytes())
    if key not in _KERNELS:
        sys = control.ss(ss.A, ss.B.reshape(-1, 1), ss.C.reshape(1, -1), 0.0)
        ker = LocusKernels(sys, 1.0, "auto")
        if len(_KERNELS) >= 8:
            del _KERNELS[next(iter(_KERNELS))]
        _KERNELS[key] = ker if ker.method == "closed" else _SeriesKernels(ss)
    return _KERNELS[key]


def _locus_limping(ss, element: Relay, r: float, T: float) -> list[Oscillation]:
    """Limping mode: output 0 and +h (r > 0) or 0 and -h (r < 0), two switchings."""
    if r == 0:
        return []
    h, d, D = element.h, element.deadzone, element.hysteresis
    g0 = ss.dc_gain()
    if not math.isfinite(g0):
        return []  # an integrator plant cannot keep a non-zero mean input
    sgn = 1.0 if r > 0 else -1.0
    ra = abs(r)
    ker = _Kernels_for(ss, T)
    lam = _lam_grid(ss, T)
    betas = np.linspace(0.02, math.pi - 0.02, 121)

    def re_fun(lv, bv, A):
        return (1 / math.pi) * np.sin(2 * bv) * A.real + g0 * bv / math.pi - (ra - d) / h

    cands = _scan_two(ker, lam, betas, lambda bv: -math.pi * D / (2 * h * np.sin(bv) ** 2), re_fun)
    results = []
    on, rest = ("plus", "off") if sgn > 0 else ("minus", "off")
    results += _polished_two(ss, element, r, [on, rest], cands, "limping")
    return _dedupe(results)


def _locus_dead_zone_normal(ss, element: Relay, r: float, T: float) -> list[Oscillation]:
    """Normal mode of a relay with dead zone: four switchings. Symmetric solutions at r = 0 by
    the locus (exact there), then continued in r on the exact switching conditions."""
    h, d, D = element.h, element.deadzone, element.hysteresis
    ker = _Kernels_for(ss, T)
    lam = _lam_grid(ss, T)
    betas = np.linspace(0.02, 0.5 * math.pi - 0.005, 120)
    A = _kernel_grid(ker, "four", lam, betas)
    res = A.imag + math.pi * D / (h * (2 * np.sin(betas[None, :])) ** 2)
    roots = np.full(betas.size, np.nan)
    for j in range(betas.size):
        s = np.sign(res[:, j])
        idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
        if idx.size:
            i = idx[0]
            roots[j] = lam[i] - res[i, j] * (lam[i + 1] - lam[i]) / (res[i + 1, j] - res[i, j])
    ok = np.isfinite(roots)
    cands = []
    if np.count_nonzero(ok) >= 2:
        br, rl = betas[ok], roots[ok]
        Ar = four_switching_locus(ker, rl, br, br)
        dval = -(1 / math.pi) * 2 * np.cos(br) * 2 * np.sin(br) * h * Ar.real - d
        for i in range(br.size - 1):
            if dval[i] * dval[i + 1] < 0:
                w = dval[i] / (dval[i] - dval[i + 1])
                cands.append((rl[i] + w * (rl[i + 1] - rl[i]), br[i] + w * (br[i + 1] - br[i])))
    branches = ["plus", "off", "minus", "off"]
    results = []
    for lv, bv in cands:
        frac = [bv / math.pi, 0.5 - bv / math.pi, bv / math.pi, 0.5 - bv / math.pi]
        out = _polish(ss, element, 0.0, branches, lv, frac)
        if out is None:
            continue
        cyc, x0, taus, reason = out
        out = _continue_in_r(ss, element, branches, cyc, x0, taus, r)
        if out is None:
            continue
        cyc, x0, taus = out
        reason = cyc.validate(x0, taus)
        if reason:
            continue
        results.append(_result_from_cycle(cyc, x0, taus, "normal", "locus"))
    return _dedupe(results)


def _smallest_singular(cyc: _Cycle, x0: np.ndarray, taus: np.ndarray) -> float:
    """Smallest singular value of the shooting Jacobian at an accepted cycle."""
    J = cyc._residual_lazy(np.concatenate([x0, taus]))[1]()
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def _continue_in_r(
    ss: StateSpaceData,
    element: Element,
    branches: list[str],
    cyc: _Cycle,
    x0: np.ndarray,
    taus: np.ndarray,
    r: float,
    detect_end: bool = True,
) -> tuple[_Cycle, np.ndarray, np.ndarray] | None:
    """Continue the exact cycle ``(x0, taus)`` of ``cyc`` (at ``cyc.r``) in r to ``r``.

    Natural continuation: the step starts at an eighth of the distance, grows by 1.5 after a
    solved step and halves after a failed one; the branch is given up (None) when the step
    falls below ``1e-6 max(1, |r|)``.

    With ``detect_end``, a failed step also checks whether the branch ends well short of
    ``r``. At a fold in r the smallest singular value ``s`` of the shooting Jacobian vanishes
    like ``sqrt(r_f - r)`` (concave in r, so the secant through the last two solved points,
    on a branch where ``s`` decreases, reaches zero at an ``r_e`` beyond the fold); where the
    cycle's period diverges (an off interval growing as the cycle approaches the rest point
    at the dead zone's edge, as the narrow-pulse branch does at ``r = delta``) it vanishes
    about linearly, so the secant's zero is close to the end. When the failed trial point lies
    beyond ``r_e``, and ``r`` beyond ``r_e`` by at least the distance from the last solved
    point to ``r_e``, the halving could only creep up to the end (about 20 failed Newton
    solves, most of the cost of a call) and then give up: the branch is given up at once,
    with the same verdict (None). The halving could differ only if a Newton solve from near
    the end jumped onto another branch; tests/test_dead_zone_continuation.py compares both
    on every branch of a set of loops and biases.

    Parameters
    ----------
    ss, element, branches
        The loop and the cycle's branch sequence.
    cyc, x0, taus
        The solved cycle to start from (``cyc.r`` its r).
    r
        The target bias.
    detect_end
        Give up early on a branch that ends short of ``r`` (see above); False gives the plain
        halving.

    Returns
    -------
    tuple or None
        ``(cyc, x0, taus)`` at ``r``; None when the branch could not be continued to ``r``.
    """
    r_now = cyc.r
    step = (r - r_now) / 8
    hist: list[tuple[float, float]] = []  # (r, smallest singular value) at solved points
    while r_now != r:
        r_try = r if abs(r - r_now) <= abs(step) else r_now + step
        try:
            cyc_t = _Cycle(ss, element, r_try, branches)
            x_t, t_t = cyc_t.solve(x0, taus)
        except (RuntimeError, np.linalg.LinAlgError):
            if detect_end and len(hist) >= 2 and hist[-1][0] == r_now:
                (ra, sa), (rb, sb) = hist[-2], hist[-1]
                if 0 < sb < sa:
                    r_end = rb + sb * (rb - ra) / (sa - sb)
                    sgn = 1.0 if r > r_now else -1.0
                    gap = sgn * (r_end - r_now)
                    if sgn * (r_try - r_end) > 0 and sgn * (r - r_end) >= gap:
                        return None
            step *= 0.5
            if abs(step) < 1e-6 * max(1.0, abs(r)):
                return None
            continue
        cyc, x0, taus, r_now = cyc_t, x_t, t_t, r_try
        if detect_end:
            hist.append((r_now, _smallest_singular(cyc, x0, taus)))
        step *= 1.5
    return cyc, x0, taus


def _sat_locus(ss, element: Saturation, r: float, T: float) -> list[Oscillation]:
    if r != 0:
        raise ValueError(
            "the locus method for saturation is Ito's symmetric case (Section 3.5): r must be 0"
        )
    sys = control.ss(ss.A, ss.B.reshape(-1, 1), ss.C.reshape(1, -1), 0.0)
    lam = np.geomspace(1e-2, 1e2, 160) / T
    sys_ss = as_state_space(sys)

    def locus(x, bv: float) -> np.ndarray:
        # modified_frequency_response(sys, x, bv, waveform="saturation"), the same arithmetic
        # without re-validating the arguments (x > 0 and 0 < bv < pi/2 by construction here)
        lam_b, beta_b = np.broadcast_arrays(np.asarray(x, float), np.asarray(bv, float))
        return _saturation_expm(sys_ss, lam_b.astype(float), beta_b.astype(float))

    def im_root(bv: float, lo: float | None = None, hi: float | None = None) -> float | None:
        def g(x):
            return locus(x, bv).imag

        if lo is None:
            return first_root(g, lam[0], lam[-1], num=lam.size)
        return first_root(g, lo, hi, num=6)

    def resid(lv: float, bv: float) -> float:
        A = locus(lv, bv)
        return float(A.real - critical_function(element, bv).real)

    betas = np.linspace(0.005, 0.5 * math.pi - 0.01, 16)
    roots = [im_root(float(bv)) for bv in betas]
    vals = [
        resid(lv, float(bv)) if lv is not None else None
        for lv, bv in zip(roots, betas, strict=True)
    ]
    out = []
    for i in range(betas.size - 1):
        if vals[i] is None or vals[i + 1] is None or vals[i] * vals[i + 1] >= 0:
            continue
        lo, hi = sorted((roots[i], roots[i + 1]))
        lo, hi = 0.95 * lo, 1.05 * hi

        def h_beta(bv: float, lo: float = lo, hi: float = hi) -> tuple[float, float]:
            lv = im_root(bv, lo, hi)
            if lv is None:  # the root left the narrow bracket: search the whole range
                lv = im_root(bv)
            if lv is None:  # pragma: no cover - the bracket comes from the grid
                raise RuntimeError("lost the root of Im A")
            return resid(lv, bv), lv

        bsol = brentq(lambda bv: h_beta(bv)[0], betas[i], betas[i + 1], xtol=1e-12)
        out.append(_sat_result(ss, sys, element, h_beta(bsol)[1], bsol, T))
    return out


def _sat_result(ss, sys, element: Saturation, lam: float, beta: float, T: float) -> Oscillation:
    w = lam / T
    # the element input implied by Ito's method: e = -c_ac for the assumed output
    segs = saturation_segments(beta, element.level)
    th = np.linspace(-beta, 2 * math.pi - beta, 4001)[:-1]
    y, _, _ = periodic_ac_response(ss, np.array([w]), segs, th[None, :])
    e = -y[0]

    # stability: Loeb's criterion with the locus in place of G and beta as the amplitude
    def H(bv, wv):
        A = modified_frequency_response(sys, wv * T, bv, waveform="saturation")
        return complex(1.0 - A / critical_function(element, bv))

    db, dw = 1e-5, 1e-6 * w
    HA = (H(beta + db, w) - H(beta - db, w)) / (2 * db)
    Hw = (H(beta, w + dw) - H(beta, w - dw)) / (2 * dw)
    stable = bool(HA.real * Hw.imag - HA.imag * Hw.real > 0)
    return Oscillation(
        method="locus",
        mode="normal",
        frequency=w,
        period=2 * math.pi / w,
        amplitude=float(np.max(np.abs(e))),
        swing=0.5 * float(np.max(e) - np.min(e)),
        angles=(beta,),
        dc_input=0.0,
        stable=stable,
        exact=False,
        note=(
            "Ito's approximation: assumed clipped-sinusoid output of amplitude "
            f"{element.corner / math.cos(beta):.6g} at the element input; stability by the "
            "harmonic-balance (Loeb) criterion applied to the locus"
        ),
    )


def _pick(found: list[Oscillation], method: str, mode: str | None) -> Oscillation:
    if mode is not None:
        found = [o for o in found if o.mode == mode]
    if not found:
        return _none(method, "no oscillation found" + (f" in mode {mode!r}" if mode else ""))
    stable = [o for o in found if o.stable]
    pick = (stable or found)[0]
    others = tuple(o for o in found if o is not pick)
    note = pick.note
    if not stable:
        what = "not determined" if pick.stable is None else "unstable"
        note = (
            f"UNSTABLE: no stable oscillation found; this periodic solution's stability is "
            f"{what} (stable={pick.stable}), so the loop need not sustain it"
            + ("; " + note if note else "")
        )
    if others:
        extra = "; ".join(
            f"{o.mode} at frequency {o.frequency:.6g} ({'stable' if o.stable else 'unstable'})"
            for o in others
        )
        note = (note + "; " if note else "") + "also (see .others): " + extra
    return dataclasses.replace(pick, note=note, others=others)


# --------------------------------------------------------------------------------------------
# describing function
def _df(plant, ss: StateSpaceData, element: Element, r: float, T: float) -> list[Oscillation]:
    omega = np.geomspace(1e-3, 1e3, 800) / T
    G = _gain_curve(ss, omega)
    a_min, a_max = _df_amplitudes(element, float(np.max(np.abs(G))))
    A = np.geomspace(a_min * (1 + 1e-9), a_max, 150)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pts = _df_intersections(plant, element, A, omega)
    out: list[Oscillation] = []

    def F(z):
        a, w = z
        if a <= a_min or w <= 0:
            return [1e3, 1e3]
        v = 1 + complex(_gain_curve(ss, np.array([w]))[0]) * element.describing_function(a)
        return [v.real, v.imag]

    for a0, w0 in pts:
        sol = scipy.optimize.root(F, [a0, w0], method="hybr", options={"xtol": 1e-13})
        a, w = (float(v) for v in sol.x)
        if np.linalg.norm(F([a, w])) > 1e-9:
            continue

        stable = _df_cycle_stable(ss, element, a, w)
        if not isinstance(element, Saturation | Relay):
            angles = None  # switching angles are Ito's, for his relays and saturation
        elif isinstance(element, Saturation):
            angles = (math.acos(min(1.0, element.corner / a)),)
        elif element.has_deadzone:
            half = 0.5 * (math.acos(min(1, element.on / a)) + math.acos(min(1, element.off / a)))
            angles = (half, half)
        else:
            angles = (0.5 * math.pi,)
        note = "describing function (first harmonic of a sinusoidal input)"
        if r != 0:
            note += "; it ignores the bias r (the sinusoid at the element input has no d.c. part)"
        out.append(
            Oscillation(
                method="describing_function",
                mode="normal",
                frequency=w,
                period=2 * math.pi / w,
                amplitude=a,
                swing=a,
                angles=angles,
                dc_input=0.0,
                stable=stable,
                exact=False,
                note=note,
            )
        )
    uniq: list[Oscillation] = []
    for o in out:
        if not any(
            abs(o.frequency - q.frequency) < 1e-7 * o.frequency
            and abs(o.amplitude - q.amplitude) < 1e-7 * o.amplitude
            for q in uniq
        ):
            uniq.append(o)
    return uniq


def _df_intersections(plant, element: Element, A: np.ndarray, omega: np.ndarray) -> list:
    """Every crossing of the Nyquist curve and the -1/N(A) locus, refined: the intersections
    of python-control's ``describing_function_response(plant, element, A, omega=omega,
    refine=True)``, with its test of every pair of segments (the same arithmetic, in the same
    order) done on arrays instead of in a Python double loop over 150 x 800 pairs."""
    resp = control.nyquist_response(plant, omega, warn_encirclements=False, warn_nyquist=False)
    H_omega, H_vals = resp.contour.imag, plant(resp.contour)
    N_vals = -1 / control.describing_function(element, A)
    L1a, L1t = N_vals[:-1, None], (N_vals[1:] - N_vals[:-1])[:, None]
    L2a, L2t = H_vals[None, :-1], (H_vals[1:] - H_vals[:-1])[None, :]
    b = L1a - L2a
    detM = L1t.imag * L2t.real - L1t.real * L2t.imag
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = (L2t.imag * b.real - L2t.real * b.imag) / detM
        s2 = (L1t.imag * b.real - L1t.real * b.imag) / detM
    hit = ~(np.abs(detM) < 1e-8) & ~((s1 < 0) | (s1 > 1)) & ~((s2 < 0) | (s2 > 1))

    def cost(x):
        if x[0] < 0 or x[1] < 0:
            return 1
        return abs(1 + plant(1j * x[1]) * control.describing_function(element, x[0])) ** 2

    pts = []
    for i, j in zip(*np.nonzero(hit), strict=True):
        a0 = (1 - s1[i, j]) * A[i] + s1[i, j] * A[i + 1]
        w0 = (1 - s2[i, j]) * H_omega[j] + s2[i, j] * H_omega[j + 1]
        res = scipy.optimize.minimize(cost, [a0, w0])
        pts.append((res.x[0], res.x[1]) if res.success else (a0, w0))
    return pts


def _df_amplitudes(element: Element, gain_max: float) -> tuple[float, float]:
    """The amplitude range searched for intersections: from where the element first switches
    to well past where its output scale, through the plant's largest gain, can carry it."""
    if isinstance(element, Relay):
        a_min = element.on if element.on > 0 else 1e-6 * element.h
        level = element.h
    elif isinstance(element, Saturation):
        a_min, level = element.corner, element.level
    elif isinstance(element, Backlash):
        # N depends on A / width only: a cycle, if any, lies within a few decades of the play
        if element.width == 0:
            raise ValueError(
                "Backlash(width=0) is a linear gain: it has no describing-function cycle"
            )
        return element.half, 1e4 * element.width
    elif isinstance(element, PiecewiseLinear | Hysteresis):
        levels = element.switching_levels()
        positive = [abs(v) for v in levels if v != 0.0]
        a_min = (
            1e-6 * max(positive, default=1.0) if not positive or 0.0 in levels else min(positive)
        )
        return a_min, 1e4 * max(max(positive, default=1.0), a_min)
    else:
        raise ValueError(
            "method='describing_function' supports Relay, Saturation, Backlash, PiecewiseLinear "
            f"and Hysteresis elements, got {type(element).__name__}"
        )
    return a_min, 20.0 * (level * gain_max + a_min) + 10 * a_min


def _rhp_count(A: np.ndarray, BC: np.ndarray, N: complex) -> int:
    """Closed-loop poles of ``1 + N G(s)`` in the open right half-plane (eigenvalues of
    ``A - N B C``, complex for a complex N)."""
    lam = np.linalg.eigvals(A - N * BC)
    scale = max(1.0, float(np.max(np.abs(lam))))
    return int(np.sum(lam.real > 1e-10 * scale))


def _df_cycle_stable(ss: StateSpaceData, element: Element, a: float, w: float) -> bool:
    """Stability of the describing-function cycle at amplitude ``a``, frequency ``w``.

    The loop with the element replaced by the gain ``N(A)`` is examined just below and just
    above the intersection: the cycle is stable when increasing the amplitude takes the loop
    from more to fewer right-half-plane closed-loop poles (a perturbation that grows the
    amplitude meets a loop that shrinks it, and conversely). Right for any number of
    intersections and any plant, where the local (Loeb) test reads only the crossing's sense
    and rates every intersection of python-control's ``H_multiple`` stable. Stable means: no
    right-half-plane pole just above the intersection and some just below.
    """
    A, B, C = ss.A, ss.B, ss.C
    if ss.order > 1:  # a similarity scaling by powers of two: same spectrum, better conditioned
        A, (sc, _) = scipy.linalg.matrix_balance(ss.A, permute=False, separate=True)
        B, C = B / sc, C * sc
    BC = np.outer(B, C)
    for d in (1e-4, 1e-3, 1e-2):
        below = _rhp_count(A, BC, element.describing_function(a * (1 - d)))
        above = _rhp_count(A, BC, element.describing_function(a * (1 + d)))
        if below != above:
            # Stable: a larger amplitude meets a stable loop (it decays back), a smaller one a
            # loop whose crossing pair is unstable (it grows back). Other right-half-plane
            # poles above the intersection make the amplitude run on past it: unstable.
            return above == 0
    return False


def _gain_curve(ss: StateSpaceData, w: np.ndarray) -> np.ndarray:
    n = ss.order
    Mx = 1j * w[:, None, None] * np.eye(n)[None] - ss.A[None]
    x = np.linalg.solve(Mx, np.broadcast_to(ss.B, (w.size, n))[..., None])[..., 0]
    return x @ ss.C


# --------------------------------------------------------------------------------------------
# simulation
def _cycle_window(resp, osc) -> list:
    """The switching events of the one steady period that ``osc`` was measured on."""
    t_hi = osc.t_start + osc.period * (1 - 1e-12)
    return [e for e in resp.events if osc.t_start <= e.time < t_hi]


def _simulated_oscillation(osc, window, element, *, multipliers=None, note: str) -> Oscillation:
    """An :class:`Oscillation` from a steady oscillation measured on an exact simulation."""
    branches = tuple(e.target for e in window)
    w = osc.frequency
    angles = _ito_angles(branches, np.diff(np.append(osc.switching_times, osc.period)), w,
                         osc.mode, element)  # fmt: skip
    return Oscillation(
        method="simulation",
        mode=osc.mode,
        frequency=w,
        period=osc.period,
        amplitude=osc.amplitude,
        swing=osc.swing,
        angles=angles,
        dc_input=osc.dc_input,
        stable=True,
        multipliers=multipliers,
        switching_times=osc.switching_times,
        states=np.array([e.x for e in window]),
        branches=branches,
        exact=True,
        note=note,
    )


def _start_equilibrium(ss: StateSpaceData, element: Element, r: float, x0) -> tuple | None:
    """``(x, kick)`` if the start ``x0`` (rest if None) is an equilibrium of its branch: ``kick``
    is a small displacement along the most unstable mode, or None for an equilibrium without
    an unstable mode (the loop stays there). None if the start is not an equilibrium."""
    from ._simulate import _initial_branch, _Loop

    x = np.zeros(ss.order) if x0 is None else np.asarray(x0, float).reshape(-1)
    if x.shape != (ss.order,) or not np.all(np.isfinite(x)):
        return None  # simulate() reports the bad x0
    loop = _Loop(ss, element, r)
    try:
        branch = _initial_branch(loop, element, x, None)
    except ValueError:
        return None
    flow = loop.flow(branch)
    f = flow.derivative(x)
    scale = np.abs(flow.M) @ np.abs(x) + np.abs(flow.b)
    if np.any(np.abs(f) > 1e-12 * np.maximum(scale, 1e-300)) and np.any(f != 0):
        return None
    lam, vec = np.linalg.eig(flow.M)
    k = int(np.argmax(lam.real))
    if lam[k].real <= 1e-12 * max(1.0, float(np.max(np.abs(lam)))):
        return x, None
    v = np.real(vec[:, k]) if np.any(np.real(vec[:, k])) else np.imag(vec[:, k])
    size = 1e-6 * max(1.0, float(np.max(np.abs(x))), abs(r))
    return x, size * v / float(np.max(np.abs(v)))


def _sim(plant, ss, element: Element, r: float, x0, t_end, T: float) -> Oscillation:
    from ._simulate import ChatteringError, simulate

    rates = -np.real(np.linalg.eigvals(ss.A))
    slow = float(np.min(rates[rates > 1e-9])) if np.any(rates > 1e-9) else 1.0
    horizon = float(t_end) if t_end is not None else max(200.0 * T, 60.0 / slow)
    x_start = None if x0 is None else np.asarray(x0, float)
    branch0 = None
    total = 0.0
    last_err = ""
    start_note = ""
    eq = _start_equilibrium(ss, element, r, x_start)
    if eq is not None:
        x_eq, mode = eq
        if mode is None:
            return _none(
                "simulation",
                "no oscillation from this start: the loop is at a stable equilibrium "
                f"(x0 = {np.array2string(x_eq, precision=4)}, r = {r:g}) and never moves; a "
                "cycle, if any, needs a kick (x0)",
            )
        # An unstable equilibrium: the exact solution stays there for ever, every
        # neighbouring one leaves it. Start from a small kick along the unstable mode.
        x_start = x_eq + mode
        start_note = (
            f"; the start is an unstable equilibrium, so the simulation starts from it kicked "
            f"by {float(np.max(np.abs(mode))):.1e} along its unstable mode"
        )
    for _attempt in range(6):
        try:
            resp = simulate(plant, element, r=r, t_end=horizon, x0=x_start, branch0=branch0)
        except ChatteringError as exc:
            return _none("simulation", f"no oscillation: sliding mode ({exc})")
        total += horizon
        try:
            osc = resp.oscillation(rtol=1e-10)
        except ValueError as exc:
            last_err = str(exc)
            ev = resp.events
            if not ev or ev[-1].time < resp.t_end - 0.5 * horizon:
                return _none(
                    "simulation",
                    f"no oscillation: the loop settles (last switching at t = "
                    f"{ev[-1].time if ev else 0.0:.6g} of {total:.6g})",
                )
            seg = resp.segments[-1]
            x_start = resp.x_at(resp.t_end)
            branch0 = seg.branch
            horizon *= 2
            continue
        window = _cycle_window(resp, osc)
        branches = tuple(e.target for e in window)
        states = np.array([e.x for e in window])
        try:
            mu = cycle_multipliers(
                plant, element, r, branches, states, osc.switching_times, osc.period
            )
        except (ValueError, ZeroDivisionError):  # pragma: no cover
            mu = None
        return _simulated_oscillation(
            osc,
            window,
            element,
            multipliers=mu,
            note=f"exact simulation to t = {total:.6g}{start_note}",
        )
    return _none("simulation", f"no steady oscillation detected by t = {total:.6g}: {last_err}")


# --------------------------------------------------------------------------------------------
# public API
def _check(plant, element, r, method, T):
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if not isinstance(element, Element):
        raise ValueError(f"element must be an nlservo Element, got {type(element).__name__}")
    r = finite("r", r)
    T = positive("T", T)
    return as_state_space(plant), r, T


def oscillations(
    plant: Plant, element: Element, r: float = 0.0, *, T: float = 1.0
) -> list[Oscillation]:
    """Every periodic solution the locus method finds (stable and unstable), all modes.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO plant (gain included).
    element : Relay or Saturation
    r : float
        Constant reference (d.c. input to the loop).
    T : float
        Frequency normalisation of the locus scan (``lambda = omega T``).

    Returns
    -------
    list of Oscillation
        Possibly empty (no oscillation).

    Raises
    ------
    ValueError
        On bad input, or for a saturation with ``r != 0``.

    References
    ----------
    Ito 1965, Part II, Sections 2-3.

    Examples
    --------
    A dead-zone relay around 4/(1+s)^3 has a small unstable and a large stable oscillation:

    >>> import control
    >>> from nlservo import Relay
    >>> found = oscillations(control.tf([4.0], [1.0, 3.0, 3.0, 1.0]), Relay(1.0, deadzone=0.3))
    >>> [(round(o.frequency, 4), o.stable) for o in found]
    [(1.6368, False), (1.7249, True)]
    """
    ss, r, T = _check(plant, element, r, "locus", T)
    if isinstance(element, Saturation):
        return _sat_locus(ss, element, r, T)
    if not isinstance(element, Relay):
        raise ValueError(
            "method='locus' applies to relays (Relay) and to Saturation: Ito's modified "
            "frequency response locus assumes the element's output waveform, which a "
            f"{type(element).__name__} does not fix; use method='describing_function' "
            "(approximate) or method='simulation' (exact)"
        )
    if element.has_deadzone:
        return _locus_dead_zone_normal(ss, element, r, T) + _locus_limping(ss, element, r, T)
    return _locus_relay_two(ss, element, r, T)


def oscillation(
    plant: Plant,
    element: Element,
    r: float = 0.0,
    method: str = "locus",
    *,
    mode: str | None = None,
    x0: np.ndarray | None = None,
    t_end: float | None = None,
    T: float = 1.0,
) -> Oscillation:
    """The self-sustained oscillation of the loop ``e = r - c, u = element(e), c = plant u``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO plant, gain included.
    element : Relay or Saturation
        The nonlinearity (any :class:`Element` for ``method="simulation"``).
    r : float
        Constant reference.
    method : {"locus", "describing_function", "simulation"}
        See the module notes. ``"locus"`` is exact for relays (and checked), Ito's
        approximation for saturation (r = 0 only).
    mode : {"normal", "limping"}, optional
        Restrict the locus and describing-function answers to one mode.
    x0 : array_like, optional
        Initial plant state for ``"simulation"`` (default rest; a dead-zone relay with
        ``|r| < delta`` needs a kick to start oscillating).
    t_end : float, optional
        First simulation horizon (doubled until the oscillation is steady).
    T : float
        Frequency normalisation (``lambda = omega T``).

    Returns
    -------
    Oscillation
        With ``mode == "none"`` and ``frequency`` None if there is no oscillation. When several
        solutions coexist, a stable one is returned and the others (stable or unstable) are in
        its ``others`` tuple (``all_cycles`` gives them all; ``note`` names them too). If
        *only* unstable solutions exist, the first one is returned with ``stable=False``,
        ``sustained`` False and a ``note`` starting with ``"UNSTABLE"``: its ``mode``
        (``"normal"`` or ``"limping"``) describes the waveform of a periodic solution that the
        loop does not sustain, and its frequency is not an observable oscillation. Test
        ``osc.sustained`` (or ``osc.stable``), not only ``osc.exists``.

    Raises
    ------
    ValueError
        On a bad method, element, reference or plant.

    References
    ----------
    Ito 1965, Part II (Eqs. 101-196); K. J. Astrom, "Oscillations in systems with relay
    feedback", 1995 (stability of relay oscillations).

    Examples
    --------
    On-off with hysteresis and K/(1+sT), r = 0: ``delta/hK = tanh(pi/(2 lambda))`` (Eq. 160):

    >>> import control, math
    >>> from nlservo import Relay
    >>> osc = oscillation(control.tf([1.0], [1.0, 1.0]), Relay(1.0, hysteresis=0.5))
    >>> bool(abs(osc.frequency - math.pi / (2 * math.atanh(0.5))) < 1e-10), osc.stable
    (True, True)
    >>> oscillation(control.tf([1.0], [1.0, 1.0]), Relay(1.0, hysteresis=0.5),
    ...             method="describing_function").mode   # the DF misses it
    'none'

    A stable and an unstable cycle coexist: the stable one is returned, the unstable one is in
    ``others``:

    >>> G3 = control.tf([4.0], [1.0, 3.0, 3.0, 1.0])
    >>> osc = oscillation(G3, Relay(1.0, deadzone=0.3))
    >>> osc.sustained, [(round(o.frequency, 4), o.stable) for o in osc.others]
    (True, [(1.6368, False)])

    A conditionally stable loop, ``(s + 1)^2 / s^3`` with a saturation, has only an unstable
    cycle (it separates the motions that settle from those that diverge): it is returned
    flagged, never as a sustained oscillation:

    >>> Gc = control.tf([1.0, 2.0, 1.0], [1.0, 0.0, 0.0, 0.0])
    >>> u = oscillation(Gc, Saturation(1.0), method="describing_function")
    >>> u.exists, u.stable, u.sustained, u.note.startswith("UNSTABLE")
    (True, False, False, True)
    """
    ss, r, T = _check(plant, element, r, method, T)
    if mode not in (None, "normal", "limping"):
        raise ValueError(f"mode must be None, 'normal' or 'limping', got {mode!r}")
    if method == "simulation":
        if x0 is not None:
            x0 = np.asarray(x0, float).reshape(-1)
            if x0.shape != (ss.order,):
                raise ValueError(f"x0 must have length {ss.order} (the plant order)")
        return _sim(plant, ss, element, r, x0, t_end, T)
    if method == "describing_function":
        found = _df(plant, ss, element, r, T)
        if mode == "limping":
            found = []
        if not found:
            return _none("describing_function", "no intersection of G(jw) with -1/N(A)")
        return _pick(found, method, None)
    found = oscillations(plant, element, r, T=T)
    return _pick(found, method, mode)


# --------------------------------------------------------------------------------------------
# the modes of the relay with dead zone (Ito 3.4): families of exact cycles, boundaries, sweeps
@dataclass(frozen=True)
class ModeBoundaries:
    """The modes of a relay with dead zone in a loop with a stable plant, for r >= 0.

    Attributes
    ----------
    r_normal_end : float
        The normal (four-switching) mode exists for ``0 <= r < r_normal_end``. There its element
        input reaches the negative switching level only tangentially (the minimum of ``e``
        before the -h pulse equals ``-(d + D)``): a grazing of the cycle. This is Ito's boundary
        condition (p. 49: "the d.c. input minus the peak of the output equal to delta") for the
        normal mode.
    r_limping_start : float
        The limping mode exists for ``r_limping_start < r < r_end``; at ``r_limping_start`` its
        element input just touches the negative switching level (the same condition for the
        limping waveform).
    r_end : float
        Above ``r_end = d - D + h G(0)`` the relay stays on (equilibrium), no oscillation.
    r_start : float
        Below ``r_start = d + D`` the loop at rest stays at rest: an initial kick is needed.
    normal_family, limping_family : dict of str to ndarray
        The two families of exact cycles: ``beta2`` (normal) or ``beta`` (limping), ``r``,
        ``frequency``, ``stable``, ``valid`` (the assumed switching sequence is the true motion)
        and ``min_e`` (minimum of e over the period).

    Notes
    -----
    A boundary is NaN when the mode has no such end: e.g. with a narrow dead zone the normal
    mode persists up to ``r_end`` (its +h interval grows without bound) and the limping mode
    never exists (its input always reaches the negative level); then ``r_normal_end`` is
    close to ``r_end`` and ``r_limping_start`` is NaN.
    """

    r_normal_end: float
    r_limping_start: float
    r_end: float
    r_start: float
    normal_family: dict = field(repr=False)
    limping_family: dict = field(repr=False)

    @property
    def hysteresis(self) -> float:
        """Width ``r_normal_end - r_limping_start`` of the band where both modes coexist."""
        return self.r_normal_end - self.r_limping_start


def _family_record(cyc: _Cycle, x0, taus, par: float, fam: dict, min_e: float | None = None) -> str:
    reason = cyc.validate(x0, taus)
    if min_e is None:  # else the caller has sampled this cycle's waveform (npts=600) already
        e, _, _ = cyc.waveform(x0, taus, npts=600)
        min_e = float(np.min(e))
    mu = cyc.multipliers(x0, taus)
    fam["r"].append(cyc.r)
    fam["frequency"].append(2 * math.pi / float(np.sum(taus)))
    fam["stable"].append(bool(np.max(np.abs(mu)) < 1))
    fam["valid"].append(not reason)
    fam["min_e"].append(min_e)
    fam["_par"].append(par)
    return reason


def dead_zone_mode_boundaries(
    plant: Plant, element: Relay, *, T: float = 1.0, n_points: int = 40
) -> ModeBoundaries:
    """The mode boundaries of the on-off with dead zone (Ito 3.4) from exact cycle families.

    Both families are parameterised by a switching angle with r free (Ito's own way of
    parameterising his loci): the normal mode by the half-width ``beta2`` of the -h pulse, from
    the symmetric cycle at r = 0 down to the grazing where it ceases; the limping mode by the
    half-width ``beta`` of its on pulse. Each boundary is located by Brent's method on the
    grazing condition.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Stable plant with finite, positive d.c. gain.
    element : Relay
        A relay with a dead zone (and optionally hysteresis).
    T : float
        Frequency normalisation of the locus scans.
    n_points : int
        Points on each family (>= 10).

    Returns
    -------
    ModeBoundaries

    Raises
    ------
    ValueError
        If the relay has no dead zone, the plant has no finite positive d.c. gain, or there is
        no normal oscillation at r = 0 (the dead zone is too wide).

    References
    ----------
    Ito 1965, Section 3.4 (the three modes and the hysteresis of the mode change, p. 49-50).

    Examples
    --------
    >>> import control
    >>> from nlservo import Relay
    >>> mb = dead_zone_mode_boundaries(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]),
    ...                                Relay(1.0, deadzone=0.2), n_points=16)
    >>> bool(mb.r_start < mb.r_limping_start < mb.r_normal_end < mb.r_end)
    True
    """
    if not isinstance(element, Relay) or not element.has_deadzone:
        raise ValueError("element must be a Relay with a dead zone (deadzone > 0)")
    n_points = int(n_points)
    if n_points < 10:
        raise ValueError(f"n_points must be >= 10, got {n_points}")
    ss, _, T = _check(plant, element, 0.0, "locus", T)
    g0 = ss.dc_gain()
    if not math.isfinite(g0) or g0 <= 0:
        raise ValueError("the plant must have a finite, positive d.c. gain")
    h, d, D = element.h, element.deadzone, element.hysteresis
    level = d + D
    sym = [o for o in _locus_dead_zone_normal(ss, element, 0.0, T) if o.stable]
    if not sym:
        raise ValueError("no stable normal oscillation at r = 0: the dead zone is too wide")
    start = sym[0]
    keys = ("r", "frequency", "stable", "valid", "min_e", "_par")
    # --- normal family in beta2 (interval 2 = the -h pulse); ends at the grazing of the
    # off -> minus switching (its crossing rate -> 0)
    cyc = _Cycle(ss, element, 0.0, list(start.branches))
    taus = np.diff(np.append(start.switching_times, start.period))
    x0 = start.states[0]
    fam: dict = {k: [] for k in keys}
    last_ok = None
    first_bad = None
    for b2 in np.linspace(start.angles[1], 0.02, 4 * n_points):
        try:
            x0, taus, _ = cyc.solve_free_r(x0, taus, cyc.r, 2, b2 / math.pi)
        except (RuntimeError, np.linalg.LinAlgError):
            break
        reason = _family_record(cyc, x0, taus, b2, fam)
        if reason:
            first_bad = (b2, x0.copy(), taus.copy(), cyc.r)
            break
        last_ok = (b2, x0.copy(), taus.copy(), cyc.r)
    normal = {("beta2" if k == "_par" else k): np.array(v) for k, v in fam.items()}
    r_normal_end = float("nan")
    if last_ok is not None and first_bad is None:
        r_normal_end = float(np.max(normal["r"]))  # followed to the end of the grid
    elif last_ok is not None and first_bad is not None:
        C = ss.C

        def member(b2: float):
            xa, ta, _ = cyc.solve_free_r(last_ok[1], last_ok[2], last_ok[3], 2, b2 / math.pi)
            return xa, ta, cyc.r

        def rate(b2: float) -> float:
            xa, ta, _ = member(b2)
            _, _, fs = cyc.propagate(xa, ta)
            return float(-(C @ fs[1]) * cyc.dirn[1])

        lo_b, hi_b = first_bad[0], last_ok[0]
        try:
            sign_change = rate(lo_b) * rate(hi_b) < 0
        except (RuntimeError, np.linalg.LinAlgError):  # pragma: no cover
            sign_change = False
        if sign_change:  # the -h pulse is triggered tangentially: a grazing
            bg = brentq(rate, lo_b, hi_b, xtol=1e-13)
        else:  # another condition fails (e.g. the +h interval grows without bound): bisect
            for _ in range(60):
                mid = 0.5 * (lo_b + hi_b)
                try:
                    xa, ta, _ = member(mid)
                    ok = not cyc.validate(xa, ta)
                except (RuntimeError, np.linalg.LinAlgError):
                    ok = False
                lo_b, hi_b = (lo_b, mid) if ok else (mid, hi_b)
            bg = hi_b
        r_normal_end = member(bg)[2]
    # --- limping family in beta (interval 0 = the on pulse)
    r_end = d - D + h * g0
    lim: list[Oscillation] = []
    r_try = r_end
    # a limping cycle to start from: try references from near r_end downwards
    for r_try in np.linspace(r_end, level, 12)[1:-1] if r_end > level else []:
        lim = [o for o in _locus_limping(ss, element, float(r_try), T) if o.mode == "limping"]
        if lim:
            break
    lfam: dict = {k: [] for k in keys}
    r_limping_start = float("nan")
    if lim:
        o = lim[0]
        r_try = float(r_try)
        lc = _Cycle(ss, element, r_try, list(o.branches))
        taus_l = np.diff(np.append(o.switching_times, o.period))
        members = []
        for grid in (
            np.linspace(o.angles[0], 0.03, n_points),
            np.linspace(o.angles[0], math.pi - 0.03, n_points),
        ):
            xb, tb = o.states[0].copy(), taus_l.copy()
            lc.r = r_try
            for bv in grid[1:]:
                try:
                    xb, tb, _ = lc.solve_free_r(xb, tb, lc.r, 0, bv / math.pi)
                except (RuntimeError, np.linalg.LinAlgError):
                    break
                e, _, _ = lc.waveform(xb, tb, npts=600)
                members.append((bv, xb.copy(), tb.copy(), lc.r, float(np.min(e))))
        members.sort(key=lambda mm: mm[0])
        for bv, xb, tb, rb, min_e in members:
            lc.r = rb
            _family_record(lc, xb, tb, bv, lfam, min_e)
        g = np.array([mm[4] for mm in members]) + level
        idx = np.nonzero(g[:-1] * g[1:] < 0)[0]
        if idx.size:
            j = int(idx[0])
            m0 = members[j]

            def graze(bv: float) -> float:
                xb, tb, _ = lc.solve_free_r(m0[1], m0[2], m0[3], 0, bv / math.pi)
                es, _, xs = lc.waveform(xb, tb, npts=200)
                # refine the minimum of e on the off interval by a bounded search
                k0 = 1
                t_lo = 0.0
                t_hi = float(tb[k0])

                def e_at(t: float) -> float:
                    Ei = expm_batch(lc.aug[k0] * t)
                    xi = Ei[: lc.n, : lc.n] @ xs[k0] + Ei[: lc.n, lc.n]
                    return float(lc.r - xi @ ss.C)

                res = scipy.optimize.minimize_scalar(
                    e_at, bounds=(t_lo, t_hi), method="bounded", options={"xatol": 1e-13}
                )
                return min(float(res.fun), float(np.min(es))) + level

            bg = brentq(graze, members[j][0], members[j + 1][0], xtol=1e-13)
            lc.solve_free_r(m0[1], m0[2], m0[3], 0, bg / math.pi)
            r_limping_start = lc.r
    limping = {("beta" if k == "_par" else k): np.array(v) for k, v in lfam.items()}
    return ModeBoundaries(
        r_normal_end=r_normal_end,
        r_limping_start=r_limping_start,
        r_end=r_end,
        r_start=level,
        normal_family=normal,
        limping_family=limping,
    )


def oscillation_sweep(
    plant: Plant,
    element: Element,
    r_values: np.ndarray,
    *,
    x0: np.ndarray | None = None,
    t_settle: float = 300.0,
) -> list[Oscillation]:
    """Exact simulations at a sequence of references, each starting where the last one ended.

    This is the experiment that shows a hysteresis of the oscillation mode: sweep r up, then
    down, carrying the state of the loop over from one value to the next.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
    element : Element
    r_values : array_like
        The references, in the order applied.
    x0 : array_like, optional
        Initial plant state (default rest).
    t_settle : float
        Simulated time at each r (> 0); the steady oscillation is detected at the end.

    Returns
    -------
    list of Oscillation
        One per r (``mode == "none"`` where the loop settles or has not become periodic).

    Raises
    ------
    ValueError
        On bad arguments.

    References
    ----------
    Ito 1965, Section 3.4 (the hysteresis of the mode change, observed on the analog computer).

    Examples
    --------
    >>> import control
    >>> from nlservo import Relay
    >>> out = oscillation_sweep(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]), Relay(1.0, deadzone=0.2),
    ...                         [0.3, 0.9], x0=[0.5, 0.0], t_settle=150.0)
    >>> [o.mode for o in out]
    ['normal', 'limping']
    """
    from ._simulate import ChatteringError, simulate

    ss = as_state_space(plant)
    r_values = np.asarray(r_values, float).reshape(-1)
    if r_values.size == 0 or not np.all(np.isfinite(r_values)):
        raise ValueError("r_values must be a non-empty sequence of finite numbers")
    t_settle = float(t_settle)
    if not math.isfinite(t_settle) or t_settle <= 0:
        raise ValueError(f"t_settle must be > 0, got {t_settle!r}")
    x = np.zeros(ss.order) if x0 is None else np.asarray(x0, float).reshape(-1)
    if x.shape != (ss.order,):
        raise ValueError(f"x0 must have length {ss.order} (the plant order)")
    branch = None
    out = []
    for r in r_values:
        try:
            resp = simulate(plant, element, r=float(r), t_end=t_settle, x0=x, branch0=branch)
        except ChatteringError as exc:
            out.append(_none("simulation", f"sliding mode: {exc}"))
            continue
        except ValueError:  # the carried-over branch is inconsistent with the new r
            resp = simulate(plant, element, r=float(r), t_end=t_settle, x0=x)
        x = resp.x_at(resp.t_end)
        branch = resp.segments[-1].branch
        try:
            osc = resp.oscillation(rtol=1e-9)
        except ValueError as exc:
            out.append(_none("simulation", f"r = {r:g}: {exc}"))
            continue
        out.append(
            _simulated_oscillation(
                osc, _cycle_window(resp, osc), element, note=f"sweep step at r = {r:g}"
            )
        )
    return out
