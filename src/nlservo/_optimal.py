"""Time-optimal (bang-bang) control of a plant with real, non-positive poles.

The problem (Hopkins 1964, Section III; Bogner and Kazda 1954; Pontryagin's "n intervals"
theorem): move the plant ``x' = A x + B u``, ``|u| <= umax``, from rest to rest at the target
output ``r`` in the least time. For real poles the optimal control is bang-bang,
``u = +-umax``, with at most ``n - 1`` switchings; from rest to rest it has exactly ``n - 1``.

The switching times are found *exactly*: the terminal conditions ``x(t_f) = x_target`` are
``n`` equations in the ``n`` unknowns (the ``n - 1`` switching times and ``t_f``); every
segment is a matrix exponential (:class:`nlservo._lti.AffineFlow`), the Jacobian is closed
form, and a damped Newton iteration on the logarithms of the interval lengths (which keeps them
positive) converges to a residual at rounding level. The starting point comes from the
switching curve (second order) or from a small linear programme on a time grid (any order).
Every solution is certified by the maximum principle: the costate ``eta`` that makes the
switching function ``sigma(t) = eta' exp(A (t_f - t)) B`` vanish at the switching times must
have the sign of ``u`` on every interval, which (for a linear plant and a target that is an
admissible equilibrium) proves that no shorter control exists.

For second-order plants without finite zeros the module also gives the switching curve in the
(e, e') phase plane of the error (closed form through Lambert's W for ``k / (s (s + a))``,
Hopkins' Eq. 7 run backwards from the origin) and the time-optimal controller of Hopkins'
Fig. 27b as a feedback law, simulated exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.special

from ._lti import AffineFlow, StateSpaceData, as_state_space
from ._metrics import ResponseBase
from ._response import merge_times
from ._types import Plant
from ._validate import finite as _finite
from ._validate import renamed_keywords

__all__ = [
    "TimeOptimalResult",
    "SwitchingCurve",
    "time_optimal",
    "time_optimal_feedback",
    "switching_curve",
]

_POLE_IMAG_TOL = 1e-9  # relative tolerance for "real" poles
_POLE_POS_TOL = 1e-9  # poles above this are "unstable"
_NEWTON_RTOL = 1e-13  # converged when |x(t_f) - x_target| <= this * scale
_ACCEPT_RTOL = 1e-10  # a solution with a larger relative residual is rejected


# --------------------------------------------------------------------------------------------
# problem set-up and validation
# Flows depend only on (A, b), and an AffineFlow's anchors are deterministic: the solves of a
# sweep (one plant and level, many steps: Hopkins' settling gap, a design map) and their
# results share each flow instead of repeating its eigenvalue problem, with the same values.
_SHARED_FLOWS: dict[tuple[tuple[int, ...], bytes, bytes], AffineFlow] = {}


def _shared_flow(A: np.ndarray, b: np.ndarray) -> AffineFlow:
    """``AffineFlow(A, b)``, built once per ``(A, b)`` (a bounded in-memory cache)."""
    A = np.ascontiguousarray(A, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    key = (A.shape, A.tobytes(), b.tobytes())
    flow = _SHARED_FLOWS.get(key)
    if flow is None:
        if len(_SHARED_FLOWS) > 256:
            _SHARED_FLOWS.clear()
        flow = _SHARED_FLOWS[key] = AffineFlow(A, b)
    return flow


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Problem:
    ss: StateSpaceData
    umax: float
    r: float
    x0: np.ndarray
    x_target: np.ndarray
    u_hold: float
    poles: np.ndarray
    flows: dict[float, AffineFlow] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.ss.order

    def flow(self, u: float) -> AffineFlow:
        fl = self.flows.get(u)
        if fl is None:
            fl = _shared_flow(self.ss.A, self.ss.B * u)
            self.flows[u] = fl
        return fl

    @property
    def scale(self) -> float:
        s = float(np.max(np.abs(self.x_target - self.x0)))
        return s if s > 0 else 1.0


def _real_poles(A: np.ndarray) -> np.ndarray:
    """The eigenvalues of ``A``, sorted, if they are real; a repeated real pole of
    multiplicity m comes back from ``eigvals`` scattered by ~eps**(1/m), which is allowed."""
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(lam))))
    order = np.argsort(lam.real)
    lam = lam[order]
    # clusters: eigenvalues within 1e-2 * scale of their neighbour (single linkage)
    clusters: list[list[complex]] = [[lam[0]]]
    for v in lam[1:]:
        if abs(v - clusters[-1][-1]) <= 1e-2 * scale:
            clusters[-1].append(v)
        else:
            clusters.append([v])
    for cl in clusters:
        m = len(cl)
        tol = _POLE_IMAG_TOL * scale if m == 1 else 10 * np.finfo(float).eps ** (1 / m) * scale
        if max(abs(v.imag) for v in cl) > tol:
            raise ValueError(
                "plant must have real poles (the n - 1 switching theorem and this solver "
                f"need them); got poles {np.round(lam, 6).tolist()}"
            )
    out = []
    for cl in clusters:
        c = float(np.mean([v.real for v in cl])) if len(cl) > 1 else float(cl[0].real)
        out.extend([c] * len(cl) if max(abs(v.imag) for v in cl) > 0 else [v.real for v in cl])
    return np.sort(np.array(out))


def _setup(plant: Plant, umax: float, r: float, x0: Sequence[float] | None) -> _Problem:
    ss = as_state_space(plant)
    umax = _finite("level", umax)
    if umax <= 0:
        raise ValueError(f"level must be a finite number > 0, got {umax!r}")
    r = _finite("r", r)
    n = ss.order
    poles = _real_poles(ss.A)
    scale = max(1.0, float(np.max(np.abs(poles))))
    if np.any(poles > _POLE_POS_TOL * scale):
        raise ValueError(
            "plant poles must be real and <= 0 (stable or integrating); got poles "
            f"{np.round(poles, 6).tolist()}"
        )
    ctrb = np.column_stack([np.linalg.matrix_power(ss.A, k) @ ss.B for k in range(n)])
    if np.linalg.matrix_rank(ctrb, tol=1e-10 * max(1.0, np.max(np.abs(ctrb)))) < n:
        raise ValueError("plant must be controllable (pass a minimal realisation)")
    # rest at the target: A x + B u_hold = 0 and C x = r
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = ss.A
    M[:n, n] = ss.B
    M[n, :n] = ss.C
    if np.linalg.cond(M) > 1e12:
        raise ValueError(
            "plant has a zero at s = 0 (or an unobservable integrator): no constant input "
            "holds its output at rest at r, so there is no rest-to-rest target"
        )
    sol = np.linalg.solve(M, np.r_[np.zeros(n), r])
    x_target, u_hold = sol[:n], float(sol[n])
    if abs(u_hold) < 1e-14 * umax:
        u_hold = 0.0
    if abs(u_hold) >= umax * (1 - 1e-12):
        g0 = ss.dc_gain()
        raise ValueError(
            f"r must satisfy |r| < umax * |G(0)| = {umax * abs(g0):.6g} for this plant: holding "
            f"the output at r needs the constant input r / G(0) = {u_hold:.6g}, strictly inside "
            f"+-umax (at the limit the target is reached only as t -> infinity); got r = {r!r}"
        )
    if x0 is None:
        x0a = np.zeros(n)
    else:
        x0a = np.asarray(x0, dtype=float).reshape(-1)
        if x0a.shape != (n,) or not np.all(np.isfinite(x0a)):
            raise ValueError(f"x0 must be a finite state vector of length {n}, got {x0!r}")
    return _Problem(ss, umax, r, x0a, x_target, u_hold, poles)


def _march(A: np.ndarray, b: np.ndarray, x0: np.ndarray, dt: float, m: int) -> np.ndarray:
    """States of ``x' = A x + b`` at ``0, dt, ..., (m-1) dt`` from ``x0`` by repeated
    multiplication with one augmented exponential (a batched ``expm`` per point is ~100
    times slower; over <= 200 steps the rounding growth stays at ~1e-15)."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = b
    E = scipy.linalg.expm(aug * dt)
    out = np.empty((m, n))
    z = np.r_[np.asarray(x0, dtype=float), 1.0]
    for j in range(m):
        out[j] = z[:n]
        z = E @ z
    return out


# --------------------------------------------------------------------------------------------
# the result
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TimeOptimalResult(ResponseBase):
    """A minimum-time bang-bang control and its exact trajectory.

    Attributes
    ----------
    switch_times : ndarray
        Switching instants ``0 < t_1 < ... < t_k < final_time`` (``k = n - 1`` from rest).
    final_time : float
        Minimum time ``t_f`` at which the plant is at rest at the target.
    u_sequence : ndarray
        The control on each of the ``k + 1`` intervals (``+-umax``, alternating).
    r, umax, u_hold : float
        Target output, control bound, and the constant input that holds the plant at the
        target (0 for a plant with an integrator); the control is ``u_hold`` after ``t_f``.
    x0, x_target : ndarray
        Initial state and the rest state at the target (python-control's state basis).
    residual : float
        ``max |x(t_f) - x_target|`` of the exact trajectory (rounding level, ~1e-13).
    costate : ndarray or None
        The terminal costate ``eta`` of the maximum principle (unit norm) when it is unique
        (``k = n - 1``), else None.
    certified : bool
        True if ``sigma(t) = eta' exp(A (t_f - t)) B`` has the sign of ``u`` on every interval:
        the control satisfies the maximum principle and is therefore time-optimal.
    method : str
        ``"newton"`` (terminal conditions solved) or ``"feedback"`` (switching-curve law).
    switching_curve : SwitchingCurve or None
        For a second-order plant without finite zeros, the time-optimal switching curve in
        the (e, e') phase plane (computed on first access; see :attr:`switching_curve`);
        None for any other plant.

    Notes
    -----
    The object mirrors the exact-evaluation interface of the simulator's ``Response``
    (``x_at``, ``u_at``, ``e_at``, ``edot_at``, ``crossings``), so the phase-plane and
    settling-time helpers accept it. After ``t_f`` the plant rests at the target.
    """

    switch_times: np.ndarray
    final_time: float
    u_sequence: np.ndarray
    r: float
    umax: float
    u_hold: float
    x0: np.ndarray
    x_target: np.ndarray
    residual: float
    costate: np.ndarray | None
    certified: bool
    method: str
    plant: StateSpaceData = field(repr=False)
    node_states: np.ndarray = field(repr=False)

    # --- structure ----------------------------------------------------------------------------
    @property
    def order(self) -> int:
        """Plant order ``n``."""
        return self.plant.order

    @property
    def boundaries(self) -> np.ndarray:
        """``[0, t_1, ..., t_k, t_f]``."""
        return np.r_[0.0, self.switch_times, self.final_time]

    @property
    def durations(self) -> np.ndarray:
        """Interval lengths ``t_{i+1} - t_i``."""
        return np.diff(self.boundaries)

    def _flow(self, u: float) -> AffineFlow:
        # one flow per control value, built once: AffineFlow solves an eigenvalue problem
        # and keeps its anchor states (the result is frozen, so its __dict__ holds the cache)
        flows = self.__dict__.setdefault("_flows", {})
        flow = flows.get(u)
        if flow is None:
            flow = flows[u] = _shared_flow(self.plant.A, self.plant.B * u)
        return flow

    @staticmethod
    def _times(t: float | np.ndarray) -> np.ndarray:
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all(np.isfinite(ta)) or np.any(ta < 0):
            raise ValueError("t must contain finite times >= 0")
        return ta

    def _segment(self, ta: np.ndarray) -> np.ndarray:
        """Index of the interval of each time; ``len(u_sequence)`` means after ``t_f``."""
        idx = np.searchsorted(self.boundaries[1:], ta, side="right")
        return np.minimum(idx, len(self.u_sequence))

    # --- exact evaluation ---------------------------------------------------------------------
    def states(self, t: float | np.ndarray) -> np.ndarray:
        """Exact plant states at the times ``t`` (shape ``(len(t), n)``).

        Examples
        --------
        >>> import control
        >>> res = time_optimal(control.tf([1], [1, 0, 0]), 1.0, 1.0)
        >>> res.states([0.0, 1.0, 2.0, 5.0]).round(12).tolist()
        [[0.0, 0.0], [1.0, 0.5], [0.0, 1.0], [0.0, 1.0]]
        """
        ta = self._times(t)
        seg = self._segment(ta)
        out = np.empty((ta.size, self.order))
        bounds = self.boundaries
        for k, u in enumerate(self.u_sequence):
            m = seg == k
            if np.any(m):
                out[m] = self._flow(float(u)).states(self.node_states[k], ta[m] - bounds[k])
        out[seg == len(self.u_sequence)] = self.x_target
        return out

    def control(self, t: float | np.ndarray) -> np.ndarray:
        """The control ``u(t)`` (right-continuous; ``u_hold`` after ``t_f``)."""
        ta = self._times(t)
        seg = self._segment(ta)
        return np.r_[self.u_sequence, self.u_hold][seg]

    def output(self, t: float | np.ndarray) -> np.ndarray:
        """Plant output ``c(t) = C x(t)``."""
        return self.states(t) @ self.plant.C

    def error(self, t: float | np.ndarray) -> np.ndarray:
        """Error ``e(t) = r - c(t)``."""
        return self.r - self.output(t)

    def error_rate(self, t: float | np.ndarray) -> np.ndarray:
        """Error rate ``e'(t) = -C (A x + B u)`` (right derivative at a switching)."""
        x = self.states(t)
        u = self.control(t)
        return -(x @ self.plant.A.T + np.outer(u, self.plant.B)) @ self.plant.C

    def _error_and_rate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(error(t), error_rate(t))`` from one evaluation of the states (the same
        expressions, so the same bits as the two calls)."""
        x = self.states(t)
        u = self.control(t)
        e = self.r - x @ self.plant.C
        edot = -(x @ self.plant.A.T + np.outer(u, self.plant.B)) @ self.plant.C
        return e, edot

    # --- the interface of the simulator's Response (step_metrics, phase-plane helpers) ------
    @property
    def t_end(self) -> float:
        """End of the interesting part, ``t_f`` (the plant rests at the target afterwards)."""
        return self.final_time

    def x_at(self, t: float | np.ndarray) -> np.ndarray:
        """Plant state at time(s) ``t`` (1-D for a scalar ``t``)."""
        x = self.states(t)
        return x if np.ndim(t) else x[0]

    def u_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Control at time(s) ``t`` (float for a scalar ``t``)."""
        u = self.control(t)
        return u if np.ndim(t) else float(u[0])

    def e_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Error ``e = r - c`` at time(s) ``t`` (float for a scalar ``t``)."""
        e = self.error(t)
        return e if np.ndim(t) else float(e[0])

    def edot_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Error rate at time(s) ``t`` (float for a scalar ``t``)."""
        ed = self.error_rate(t)
        return ed if np.ndim(t) else float(ed[0])

    def final_error(self) -> float:
        """The error at rest at the target (0 up to rounding)."""
        return float(self.r - self.x_target @ self.plant.C)

    @cached_property
    def switching_curve(self) -> SwitchingCurve | None:
        """The switching curve of this problem in the (e, e') phase plane, or None.

        Defined for a second-order plant without finite zeros (where (e, e') is a state of
        the loop): the curve of :func:`switching_curve` for the same plant, ``umax`` and
        ``r``, sampled at 201 points of ``-E <= e <= E`` with ``E`` the largest ``|e|`` on
        the trajectory (1 if the plant starts at rest at the target); ``edot_at`` evaluates
        it at any ``e``. For any other plant (higher order, or a zero) it is None: the
        switching surface is then not a curve in the (e, e') plane. Computed on first access.

        References
        ----------
        Hopkins 1964, Section III, Eq. 7 and Fig. 28.

        Examples
        --------
        Hopkins' plant with zeta = 1 and a relay of 0.5: the optimal trajectory reverses on
        the curve and then runs along it to the origin.

        >>> import control
        >>> res = time_optimal(control.tf([1], [1, 2.0, 0]), 0.5, 1.0)
        >>> sc = res.switching_curve
        >>> sc.method, float(sc.e[0]), float(sc.e[-1])
        ('closed', -1.0, 1.0)
        >>> t1 = float(res.switch_times[0])
        >>> bool(abs(sc.edot_at(res.e_at(t1))[0] - res.edot_at(t1)) < 1e-12)
        True

        A third-order plant has a switching surface, not a curve:

        >>> res3 = time_optimal(control.tf([0.56], [1, 3.3, 2.52, 0]), 0.5, 1.0)
        >>> res3.switching_curve is None
        True
        """
        try:
            poles = _real_poles(self.plant.A)
            prob = _Problem(
                self.plant, self.umax, self.r, self.x0, self.x_target, self.u_hold, poles
            )
            _require_phase_plane(prob, "the switching curve")
        except ValueError:  # complex poles, order != 2 or a zero: no curve in (e, e')
            return None
        e_big = float(np.max(np.abs(self.e)))
        if not e_big > 0:
            e_big = 1.0
        return _sampled_curve(_curve(prob), -e_big, e_big, 201)

    @cached_property
    def _grid(self) -> dict[str, np.ndarray]:
        if self.final_time <= 0:
            t = np.zeros(1)
            x = self.node_states[:1]
            return {"t": t, "x": x, "e": self.r - x @ self.plant.C, "edot": np.zeros(1)}
        return self.sample(1001)

    @property
    def t(self) -> np.ndarray:
        """Default output grid: 1001 points on ``[0, t_f]`` plus the switching instants."""
        return self._grid["t"]

    @property
    def x(self) -> np.ndarray:
        """States on :attr:`t`."""
        return self._grid["x"]

    @property
    def e(self) -> np.ndarray:
        """Error on :attr:`t`."""
        return self._grid["e"]

    @property
    def edot(self) -> np.ndarray:
        """Error rate on :attr:`t`."""
        return self._grid["edot"]

    def sample(self, num: int = 401, t_end: float | None = None) -> dict[str, np.ndarray]:
        """The trajectory on a grid of ``num`` times over ``[0, t_end]`` (default ``t_f``),
        with the switching instants included: keys ``t, x, u, c, e, edot``."""
        if int(num) < 2:
            raise ValueError(f"num must be an integer >= 2, got {num!r}")
        t_end = self.final_time if t_end is None else _finite("t_end", t_end)
        if t_end <= 0:
            raise ValueError(f"t_end must be > 0, got {t_end!r}")
        t = np.union1d(np.linspace(0.0, t_end, int(num)), self.boundaries[self.boundaries <= t_end])
        x = self.states(t)
        return {
            "t": t,
            "x": x,
            "u": self.control(t),
            "c": x @ self.plant.C,
            "e": self.r - x @ self.plant.C,
            "edot": self.error_rate(t),
        }

    def _segment_samples(self, k: int, a: float, b: float, m: int) -> np.ndarray:
        u = float(self.u_sequence[k])
        x0k = self.node_states[k]
        if a > self.boundaries[k]:
            x0k = self._flow(u).state(x0k, a - self.boundaries[k])
        return _march(self.plant.A, self.plant.B * u, x0k, (b - a) / (m - 1), m)

    def _roots(self, level: float, direction: int, lo: float, hi: float, rate: bool) -> list:
        if direction not in (-1, 0, 1):
            raise ValueError(f"direction must be -1, 0 or +1, got {direction!r}")
        out: list[float] = []
        bounds = self.boundaries
        A, B, C = self.plant.A, self.plant.B, self.plant.C
        prev: int | None = None
        for k in range(len(self.u_sequence)):
            a, b = max(bounds[k], lo), min(bounds[k + 1], hi)
            if b <= a:
                continue
            u = float(self.u_sequence[k])
            flow = self._flow(u)
            x_k, t_k = self.node_states[k], bounds[k]

            def g_of(x: np.ndarray, u: float = u) -> np.ndarray:
                if rate:
                    return -(x @ A.T + B * u) @ C - level
                return self.r - x @ C - level

            def g1(s: float, flow=flow, x_k=x_k, t_k=t_k) -> float:
                return float(g_of(flow.state(x_k, s - t_k)[None, :])[0])

            g = g_of(self._segment_samples(k, a, b, 129))
            tt = np.linspace(a, b, 129)
            sg = np.where(g >= 0, 1, -1)  # an exact zero counts as the positive side
            if prev is not None and prev != sg[0] and (direction == 0 or sg[0] == direction):
                out.append(float(a))  # rounding put the two sides of a switching apart
            prev = int(sg[-1])
            for i in np.nonzero(sg[:-1] != sg[1:])[0]:
                d = int(sg[i + 1])
                if direction == 0 or d == direction:
                    fa, fb = g1(tt[i]), g1(tt[i + 1])
                    if fa * fb < 0:
                        out.append(scipy.optimize.brentq(g1, tt[i], tt[i + 1], xtol=1e-15))
                    else:  # the sign change is at rounding level: keep the closer end
                        out.append(float(tt[i] if abs(fa) <= abs(fb) else tt[i + 1]))
        return merge_times(out).tolist()  # a crossing at a switching is seen from both sides

    def crossings(self, level: float, direction: int = 0) -> np.ndarray:
        """Exact times in ``[0, t_f]`` where ``e(t)`` crosses ``level``.

        ``direction`` +1 keeps rising crossings, -1 falling ones, 0 both. Each interval is
        sampled at 129 points and every sign change refined by Brent's method (to ~1e-15), so
        two crossings closer than 1/128 of an interval may be missed.
        """
        level = _finite("level", level)
        return np.array(self._roots(level, direction, 0.0, self.final_time, rate=False))

    def crossings_of_rate(
        self, level: float = 0.0, *, after: float = 0.0, before: float | None = None
    ) -> np.ndarray:
        """Exact times in ``(after, before]`` where the error rate crosses ``level``."""
        level = _finite("level", level)
        before = self.final_time if before is None else float(before)
        t = np.array(self._roots(level, 0, after, before, rate=True))
        return t[(t > after) & (t <= before)] if t.size else t

    def switching_function(self, t: float | np.ndarray) -> np.ndarray:
        """``sigma(t) = eta' exp(A (t_f - t)) B``; ``u = umax sign(sigma)`` on ``[0, t_f]``.

        Raises
        ------
        ValueError
            If the costate is not unique (fewer than ``n - 1`` switchings).
        """
        if self.costate is None:
            raise ValueError("the costate is not unique for fewer than n - 1 switchings")
        ta = self._times(t)
        E = scipy.linalg.expm((self.final_time - ta)[:, None, None] * self.plant.A[None])
        return (E @ self.plant.B) @ self.costate


def _trivial_result(prob: _Problem, method: str) -> TimeOptimalResult:
    """Already at rest at the target: no control interval at all."""
    return TimeOptimalResult(
        switch_times=np.zeros(0),
        final_time=0.0,
        u_sequence=np.zeros(0),
        r=prob.r,
        umax=prob.umax,
        u_hold=prob.u_hold,
        x0=prob.x0.copy(),
        x_target=prob.x_target.copy(),
        residual=0.0,
        costate=None,
        certified=True,
        method=method,
        plant=prob.ss,
        node_states=prob.x0[None, :].copy(),
    )


def _node_states(prob: _Problem, u_seq: np.ndarray, tau: np.ndarray) -> np.ndarray:
    xs = [prob.x0]
    for u, d in zip(u_seq, tau, strict=True):
        xs.append(prob.flow(float(u)).state(xs[-1], float(d)))
    return np.array(xs)


def _certify(prob: _Problem, u_seq: np.ndarray, tau: np.ndarray, nodes: np.ndarray):
    """Costate of the maximum principle and whether it certifies the control."""
    n = prob.n
    A, B = prob.ss.A, prob.ss.B
    bounds = np.r_[0.0, np.cumsum(tau)]
    tf = bounds[-1]
    k = len(u_seq) - 1
    if k != n - 1:
        return None, False
    if n == 1:
        eta = np.array([1.0])
    else:
        rows = np.array([B @ scipy.linalg.expm(A.T * (tf - ts)) for ts in bounds[1:-1]])
        _, _, vt = np.linalg.svd(rows)
        eta = vt[-1]
    xdot_end = A @ nodes[-1] + B * u_seq[-1]
    if eta @ xdot_end < 0:
        eta = -eta
    ok = eta @ xdot_end > 0
    if ok:
        for i, u in enumerate(u_seq):
            # lambda(s) = exp(A' s) eta on s = tf - t over the interval, sigma = lambda' B
            s0, s1 = tf - bounds[i + 1], tf - bounds[i]
            lam0 = scipy.linalg.expm(A.T * s0) @ eta
            lam = _march(A.T, np.zeros(n), lam0, (s1 - s0) / 65, 66)[1:-1]
            sig = lam @ B
            if not np.all(np.sign(sig) == np.sign(u)):
                ok = False
                break
    return eta, bool(ok)


def _make_result(
    prob: _Problem, u_seq: np.ndarray, tau: np.ndarray, method: str
) -> TimeOptimalResult:
    nodes = _node_states(prob, u_seq, tau)
    residual = float(np.max(np.abs(nodes[-1] - prob.x_target)))
    eta, ok = _certify(prob, u_seq, tau, nodes)
    bounds = np.cumsum(tau)
    return TimeOptimalResult(
        switch_times=bounds[:-1].copy(),
        final_time=float(bounds[-1]),
        u_sequence=np.asarray(u_seq, dtype=float),
        r=prob.r,
        umax=prob.umax,
        u_hold=prob.u_hold,
        x0=prob.x0.copy(),
        x_target=prob.x_target.copy(),
        residual=residual,
        costate=eta,
        certified=ok,
        method=method,
        plant=prob.ss,
        node_states=nodes,
    )


# --------------------------------------------------------------------------------------------
# Newton iteration on the terminal conditions
# --------------------------------------------------------------------------------------------
def _residual_and_jacobian(prob: _Problem, u_seq: np.ndarray, tau: np.ndarray):
    nodes = _node_states(prob, u_seq, tau)
    A, B = prob.ss.A, prob.ss.B
    F = nodes[-1] - prob.x_target
    ends = np.cumsum(tau)
    tf = ends[-1]
    # d x(t_f) / d tau_k = exp(A (t_f - t_{k+1})) (A x_{k+1} + B u_k)
    E = scipy.linalg.expm((tf - ends)[:, None, None] * A[None])
    vel = nodes[1:] @ A.T + np.outer(u_seq, B)
    J = np.einsum("kij,kj->ik", E, vel)
    return F, J


def _newton(
    prob: _Problem, u_seq: np.ndarray, tau0: np.ndarray, maxiter: int = 100
) -> tuple[np.ndarray, float] | None:
    scale = prob.scale
    z = np.log(np.maximum(tau0, 1e-300))
    F, J = _residual_and_jacobian(prob, u_seq, np.exp(z))
    fn = float(np.linalg.norm(F)) / scale
    for _ in range(maxiter):
        if fn <= _NEWTON_RTOL:
            break
        tau = np.exp(z)
        step = np.linalg.lstsq(J * tau[None, :], -F, rcond=None)[0]
        big = float(np.max(np.abs(step)))
        if big > 2.0:  # at most a factor e**2 change of an interval per iteration
            step *= 2.0 / big
        lam = 1.0
        while lam > 1e-8:
            z_new = z + lam * step
            F_new, J_new = _residual_and_jacobian(prob, u_seq, np.exp(z_new))
            fn_new = float(np.linalg.norm(F_new)) / scale
            if fn_new < (1 - 1e-4 * lam) * fn or fn_new <= _NEWTON_RTOL:
                break
            lam /= 2
        else:
            return None
        z, F, J, fn = z_new, F_new, J_new, fn_new
    if not np.isfinite(fn) or fn > _ACCEPT_RTOL:
        return None
    return np.exp(z), fn


# --------------------------------------------------------------------------------------------
# starting points
# --------------------------------------------------------------------------------------------
def _lp_guess(prob: _Problem, nsteps: int = 240) -> tuple[np.ndarray, np.ndarray] | None:
    """Minimum time of the problem discretised on ``nsteps`` equal steps (a linear
    programme in the step values), bisected in the horizon; returns (u_sequence, durations)
    read off its bang-bang solution."""
    A, B = prob.ss.A, prob.ss.B
    n = prob.n
    umax = prob.umax

    def solve(T: float):
        h = T / nsteps
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = A
        aug[:n, n] = B
        E = scipy.linalg.expm(aug * h)
        Ad, Bd = E[:n, :n], E[:n, n]
        cols = np.empty((n, nsteps))
        v = Bd.copy()
        for j in range(nsteps - 1, -1, -1):
            cols[:, j] = v
            v = Ad @ v
        rhs = prob.x_target - np.linalg.matrix_power(Ad, nsteps) @ prob.x0
        rs = np.maximum(np.max(np.abs(cols), axis=1), 1e-300)
        res = scipy.optimize.linprog(
            np.zeros(nsteps),
            A_eq=cols / rs[:, None],
            b_eq=rhs / rs,
            bounds=[(-umax, umax)] * nsteps,
            method="highs",
        )
        return res.x if res.status == 0 else None

    slow = min((abs(p) for p in prob.poles if abs(p) > 1e-9), default=1.0)
    T_hi = max(1.0, 1.0 / slow)
    x_hi = solve(T_hi)
    T_lo = 0.0
    for _ in range(40):
        if x_hi is not None:
            break
        T_lo, T_hi = T_hi, 2 * T_hi
        x_hi = solve(T_hi)
    if x_hi is None:
        return None
    for _ in range(30):
        if T_hi - T_lo <= 1e-4 * T_hi:
            break
        T_mid = 0.5 * (T_lo + T_hi)
        x_mid = solve(T_mid)
        if x_mid is None:
            T_lo = T_mid
        else:
            T_hi, x_hi = T_mid, x_mid
    h = T_hi / nsteps
    s = x_hi / umax
    big = np.nonzero(np.abs(s) > 0.5)[0]
    if big.size == 0:
        return None
    sign = float(np.sign(s[big[0]]))
    first = sign
    switches: list[float] = []
    for j, sj in enumerate(s):
        if sj * sign >= 1 - 1e-7:
            continue
        if sj * sign <= -(1 - 1e-7):
            switches.append(j * h)
        else:  # fractional cell: the equivalent switch inside it
            switches.append(j * h + h * (1 + sign * sj) / 2)
        sign = -sign
    # merge switches that cancel within one cell (a fractional cell next to a full flip)
    times = np.array(switches)
    keep: list[float] = []
    for ts in times:
        if keep and ts - keep[-1] < 0.5 * h:
            keep.pop()
        else:
            keep.append(ts)
    bounds = np.r_[0.0, keep, T_hi]
    tau = list(np.diff(bounds))
    u_list = list(first * umax * (-1.0) ** np.arange(len(tau)))
    # at most n intervals (Pontryagin): fold the shortest inner interval into its neighbours
    while len(tau) > n:
        inner = range(1, len(tau) - 1)
        i = min(inner, key=lambda j: tau[j]) if len(tau) > 2 else int(np.argmin(tau))
        if 0 < i < len(tau) - 1:
            tau[i - 1] += tau[i] + tau[i + 1]
            del tau[i : i + 2]
            del u_list[i : i + 2]
        else:
            del tau[i]
            del u_list[i]
    tau_a = np.array(tau)
    if np.any(tau_a <= 0):
        tau_a = np.maximum(tau_a, 1e-3 * T_hi)
    return np.array(u_list), tau_a


def _drop_short(u_seq: np.ndarray, tau: np.ndarray, tf: float):
    """Remove collapsed intervals (a switching that is not needed), merging neighbours."""
    u = list(u_seq)
    d = list(tau)
    changed = True
    while changed:
        changed = False
        for i, di in enumerate(d):
            if di < 1e-9 * tf and len(d) > 1:
                if 0 < i < len(d) - 1:
                    d[i - 1] += d[i + 1]
                    del u[i : i + 2]
                    del d[i : i + 2]
                else:
                    del u[i]
                    del d[i]
                changed = True
                break
    return np.array(u), np.array(d)


def _solve(prob: _Problem, starts) -> TimeOptimalResult | None:
    best = None
    for u_seq, tau in starts:
        if u_seq is None:
            continue
        for _ in range(prob.n):
            sol = _newton(prob, u_seq, tau)
            if sol is None:
                break
            tau_s, _ = sol
            u2, tau2 = _drop_short(u_seq, tau_s, float(np.sum(tau_s)))
            if len(u2) == len(u_seq):
                res = _make_result(prob, u_seq, tau_s, "newton")
                if res.certified:
                    return res
                if len(u_seq) < prob.n:  # fewer switchings: no unique costate to check
                    best = best or res
                break
            u_seq, tau = u2, tau2
    return best


# --------------------------------------------------------------------------------------------
# public: open-loop minimum-time control
# --------------------------------------------------------------------------------------------
@renamed_keywords(umax="level")
def time_optimal(
    plant: Plant,
    level: float,
    r: float,
    *,
    x0: Sequence[float] | None = None,
    guess: TimeOptimalResult | None = None,
) -> TimeOptimalResult:
    """Minimum-time bang-bang control from rest to rest at the output ``r``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO continuous-time plant with real poles ``<= 0`` (integrators
        allowed, repeated poles allowed). Its state basis is python-control's
        (``nlservo._lti.as_state_space``).
    level : float
        Control bound, ``|u| <= umax`` (> 0). Hopkins' relay controller has 0.5.
    r : float
        Target output. "Rest at the target" is the equilibrium ``A x + B u_hold = 0``,
        ``C x = r``: ``u_hold = 0`` for a plant with an integrator, ``r / G(0)`` for a type-0
        plant, which must satisfy ``|r / G(0)| < umax``.
    x0 : array_like, optional
        Initial state (default: rest at the origin). From a state that is not at rest the
        control may need fewer than ``n - 1`` switchings; collapsed intervals are removed.
    guess : TimeOptimalResult, optional
        A nearby solution (e.g. for a slightly different ``r``) to start the iteration from.

    Returns
    -------
    TimeOptimalResult
        Switching times, final time, control sequence, exact trajectory, and the
        maximum-principle certificate (``certified``).

    Raises
    ------
    ValueError
        For a non-LTI, improper, non-SISO or discrete plant; complex or positive poles;
        an uncontrollable realisation; a plant with a zero at ``s = 0``; ``umax <= 0``;
        a target the bounded control cannot hold (``|r / G(0)| >= umax``).
    RuntimeError
        If the iteration fails to find a certified solution (please report the case).

    Notes
    -----
    With ``n`` intervals of lengths ``tau_k`` and controls ``u_k = +-umax`` alternating,
    ``x(t_f) = x_target`` is solved by Newton's method in ``log tau_k`` with the closed-form
    Jacobian ``d x(t_f) / d tau_k = exp(A (t_f - t_{k+1})) (A x(t_{k+1}) + B u_k)``, and the
    result is certified by the switching function ``sigma(t) = eta' exp(A (t_f - t)) B``
    (Pontryagin): ``eta`` is orthogonal to ``exp(A (t_f - t_k)) B`` at every switching,
    ``eta' x'(t_f) > 0``, and ``sign sigma = sign u`` on each interval.

    References
    ----------
    Hopkins 1964, Section III (Figs. 27b, 28, 30; Eqs. 6 and 7) and Section IV.B (n - 1
    switching boundaries for an n-th order plant with real roots, after Bogner and Kazda).

    Examples
    --------
    The double integrator: ``t_f = 2 sqrt(r / umax)`` with one switch at ``t_f / 2``.

    >>> import control
    >>> res = time_optimal(control.tf([1], [1, 0, 0]), 0.5, 2.0)
    >>> round(res.final_time, 12), res.switch_times.round(12).tolist(), res.certified
    (4.0, [2.0], True)

    Hopkins' third-order plant behind a 0.5 relay: two switchings.

    >>> G = control.tf([0.56], [1, 3.3, 2.52, 0])
    >>> res = time_optimal(G, 0.5, 1.0)
    >>> len(res.switch_times), res.u_sequence.tolist(), res.residual < 1e-12
    (2, [0.5, -0.5, 0.5], True)
    """
    umax = level  # the control bound (the amplifier's saturation level)
    prob = _setup(plant, umax, r, x0)
    if np.max(np.abs(prob.x0 - prob.x_target)) == 0.0:
        return _trivial_result(prob, "newton")
    starts = []
    if guess is not None:
        if not isinstance(guess, TimeOptimalResult):
            raise ValueError(f"guess must be a TimeOptimalResult, got {type(guess).__name__}")
        if guess.order != prob.n:
            raise ValueError(f"guess must be for a plant of order {prob.n}, got {guess.order}")
        if guess.u_sequence.size:
            g_u = np.sign(guess.u_sequence) * prob.umax
            starts.append((g_u, guess.durations.copy()))
    if prob.n == 2 and abs(prob.ss.C @ prob.ss.B) == 0.0:
        try:
            fb = _feedback_solution(prob)
            starts.append((fb.u_sequence, fb.durations))
        except (ValueError, RuntimeError):
            pass
    res = _solve(prob, starts)
    if res is not None and res.certified:
        return res
    lp = _lp_guess(prob)
    if lp is not None:
        res2 = _solve(prob, [lp])
        if res2 is not None and (res2.certified or res is None):
            res = res2
    if res is None:
        raise RuntimeError(
            "time_optimal: no bang-bang control with at most n - 1 switchings satisfying the "
            f"terminal conditions was found (order {prob.n}, r = {prob.r}, umax = {prob.umax})"
        )
    return res


# --------------------------------------------------------------------------------------------
# second order: the switching curve and the feedback law (Hopkins Fig. 27b)
# --------------------------------------------------------------------------------------------
def _require_phase_plane(prob: _Problem, what: str) -> None:
    if prob.n != 2:
        raise ValueError(f"{what} needs a second-order plant (n = 2), got order {prob.n}")
    if abs(float(prob.ss.C @ prob.ss.B)) > 1e-14 * max(1.0, float(np.max(np.abs(prob.ss.B)))):
        raise ValueError(
            f"{what} needs a plant without finite zeros (relative degree 2), so that (e, e') is "
            "a state of the loop; this plant has a zero"
        )


def _p_minus_log1p(p: np.ndarray) -> np.ndarray:
    """``p - log(1 + p)`` without cancellation for small ``p`` (series below 0.05)."""
    p = np.asarray(p, dtype=float)
    out = p - np.log1p(p)
    small = np.abs(p) < 0.05
    if np.any(small):
        ps = p[small]
        acc = np.zeros_like(ps)
        for k in range(17, 1, -1):  # sum_{k>=2} (-1)^k p^k / k, Horner in p
            acc = acc * ps + (-1.0) ** k / k
        out[small] = acc * ps * ps
    return out


def _pplus(delta: np.ndarray) -> np.ndarray:
    """Solve ``p - log(1 + p) = delta`` for ``p >= 0`` (Lambert W_{-1}, Newton-polished).

    ``1 + p = -W_{-1}(-exp(-1 - delta))``; near ``delta = 0`` (the branch point) the series
    ``p = sqrt(2 delta) (1 + sqrt(2 delta) / 3)`` and for large ``delta`` (where ``exp``
    underflows) the fixed point ``p = delta + log(1 + p)`` start the Newton iteration."""
    delta = np.atleast_1d(np.asarray(delta, dtype=float))
    p = np.empty_like(delta)
    small, large = delta < 1e-6, delta > 20.0
    mid = ~small & ~large
    p[small] = np.sqrt(2 * delta[small]) * (1 + np.sqrt(2 * delta[small]) / 3)
    d = delta[large]
    p[large] = d + np.log1p(d + np.log1p(d))
    p[mid] = -scipy.special.lambertw(-np.exp(-1.0 - delta[mid]), -1).real - 1.0
    p = np.maximum(p, 0.0)
    for _ in range(4):
        f = _p_minus_log1p(p) - delta
        fp = p / (1 + p)
        ok = fp > 0
        p = np.where(ok, p - f / np.where(ok, fp, 1.0), p)
        p = np.maximum(p, 0.0)
    return p


@dataclass(frozen=True, eq=False)
class SwitchingCurve:
    """The time-optimal switching curve of a second-order plant in the (e, e') plane.

    It is the union of the two trajectories that reach the target (the origin of the error
    plane) under a constant control ``+-umax``, run backwards from the origin: the branch in
    ``e > 0`` is travelled with ``u_below``, the branch in ``e < 0`` with ``u_above``. The
    time-optimal feedback law is ``u = u_above`` above the curve (``e' > e'_s(e)``) and
    ``u = u_below`` below it.

    Attributes
    ----------
    e, edot : ndarray
        The curve sampled over the requested range of ``e``.
    u_above, u_below : float
        The controls above and below the curve.
    method : str
        ``"closed"`` (Lambert-W closed form, plants ``k / (s (s + a))``) or ``"parametric"``
        (closed-form backward flow, inverted by Brent's method).
    """

    e: np.ndarray
    edot: np.ndarray
    umax: float
    r: float
    u_hold: float
    u_above: float
    u_below: float
    method: str
    plant: StateSpaceData = field(repr=False)
    x_target: np.ndarray = field(repr=False)
    _type1: tuple[float, float] | None = field(repr=False, default=None)  # (a, U')

    # --- the two branches as backward flows -------------------------------------------------
    def _branch_u(self, sign: float) -> float:
        return self.u_below if sign > 0 else self.u_above

    def _back_flow(self, sign: int) -> AffineFlow:
        flows = self.__dict__.setdefault("_back_flows", {})  # built once per branch
        back = flows.get(sign)
        if back is None:
            u = self._branch_u(sign)
            back = flows[sign] = _shared_flow(-self.plant.A, -self.plant.B * u)
        return back

    def branch_states(self, sign: int, tau: np.ndarray) -> np.ndarray:
        """Plant states on a branch (``sign`` +1: e > 0, -1: e < 0) at backward times ``tau``."""
        back = self._back_flow(sign)
        return back.states(self.x_target, np.atleast_1d(np.asarray(tau, dtype=float)))

    def _branch_e_edot(self, sign: int, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = self.branch_states(sign, tau)
        return self.r - x @ self.plant.C, -(x @ self.plant.A.T) @ self.plant.C

    def _tau_of_e(self, e: float) -> float:
        if e == 0.0:
            return 0.0
        sign = 1 if e > 0 else -1

        back, x_target, C = self._back_flow(sign), self.x_target, self.plant.C

        def g(t: float) -> float:
            # the error of _branch_e_edot(sign, [t]) by the same arithmetic: the flow's
            # one-offset state is its batched one's (same bits), kept as a row for the product
            x = back.state(x_target, float(t))[None, :]
            return float((self.r - x @ C)[0]) - e

        hi = 1.0
        while g(hi) * sign < 0:
            hi *= 2.0
            if hi > 1e8:
                raise ValueError(f"the switching curve does not reach e = {e}")
        return scipy.optimize.brentq(g, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)

    # --- public evaluation ------------------------------------------------------------------
    def time_to_go(self, e: float | np.ndarray) -> np.ndarray:
        """Time along the curve from the point at ``e`` to the origin."""
        ea = np.atleast_1d(np.asarray(e, dtype=float))
        if self._type1 is not None:
            a, Up = self._type1
            if a == 0.0:
                return np.sqrt(2 * np.abs(ea) / Up)
            p = _pplus(a * a * np.abs(ea) / Up)
            return np.log1p(p) / a
        return np.array([self._tau_of_e(float(x)) for x in ea])

    def edot_at(self, e: float | np.ndarray) -> np.ndarray:
        """``e'_s(e)``: the curve's error rate at ``e`` (negative for ``e > 0``)."""
        ea = np.atleast_1d(np.asarray(e, dtype=float))
        if self._type1 is not None:
            a, Up = self._type1
            if a == 0.0:
                return -np.sign(ea) * np.sqrt(2 * Up * np.abs(ea))
            p = _pplus(a * a * np.abs(ea) / Up)
            return -np.sign(ea) * Up * p / a
        out = np.zeros(ea.size)
        for i, x in enumerate(ea):
            if x != 0.0:
                sign = 1 if x > 0 else -1
                out[i] = self._branch_e_edot(sign, np.array([self._tau_of_e(float(x))]))[1][0]
        return out

    def side(self, e: float | np.ndarray, edot: float | np.ndarray) -> np.ndarray:
        """``sign(e' - e'_s(e))``: +1 above the curve, -1 below, 0 on it."""
        return np.sign(np.asarray(edot, dtype=float) - self.edot_at(e))

    def control(self, e: float | np.ndarray, edot: float | np.ndarray) -> np.ndarray:
        """The time-optimal feedback law (Hopkins Fig. 27b) at the points ``(e, e')``."""
        ea = np.atleast_1d(np.asarray(e, dtype=float))
        s = np.atleast_1d(self.side(ea, edot))
        on_curve = np.where(ea > 0, self.u_below, np.where(ea < 0, self.u_above, self.u_hold))
        return np.where(s > 0, self.u_above, np.where(s < 0, self.u_below, on_curve))


def _curve(prob: _Problem, method: str = "auto") -> SwitchingCurve:
    _require_phase_plane(prob, "the switching curve")
    A, B, C = prob.ss.A, prob.ss.B, prob.ss.C
    cab = float(C @ A @ B)
    u_above = math.copysign(prob.umax, cab)  # makes e'' = -C A (A x + B u) smallest
    type1 = None
    if method not in ("auto", "closed", "parametric"):
        raise ValueError(f"method must be 'auto', 'closed' or 'parametric', got {method!r}")
    has_integrator = abs(prob.poles[-1]) <= 1e-12 * max(1.0, abs(prob.poles[0]))
    if method in ("auto", "closed"):
        if has_integrator:
            type1 = (float(-prob.poles[0]), abs(cab) * prob.umax)
            if type1[0] < 1e-12:
                type1 = (0.0, type1[1])
        elif method == "closed":
            raise ValueError(
                "method='closed' needs a plant k / (s (s + a)) (one pole at s = 0); use "
                "'parametric' or 'auto'"
            )
    return SwitchingCurve(
        e=np.zeros(0),
        edot=np.zeros(0),
        umax=prob.umax,
        r=prob.r,
        u_hold=prob.u_hold,
        u_above=u_above,
        u_below=-u_above,
        method="closed" if type1 is not None else "parametric",
        plant=prob.ss,
        x_target=prob.x_target,
        _type1=type1,
    )


@renamed_keywords(umax="level")
def switching_curve(
    plant: Plant,
    level: float,
    e_range: tuple[float, float] = (-1.0, 1.0),
    *,
    r: float = 0.0,
    num: int = 201,
    method: str = "auto",
) -> SwitchingCurve:
    """The time-optimal switching curve of a second-order plant in the error phase plane.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Second-order plant without finite zeros, real poles ``<= 0``.
    level : float
        Control bound (> 0).
    e_range : (float, float)
        Range of the error over which the curve is sampled (``e_min < e_max``).
    r : float
        Target output; it matters only for a type-0 plant (through ``u_hold = r / G(0)``).
    num : int
        Number of samples (>= 2).
    method : {"auto", "closed", "parametric"}
        ``"closed"``: the Lambert-W closed form for ``k / (s (s + a))`` (``"auto"`` uses it
        when it applies); ``"parametric"``: the backward flow inverted numerically.

    Returns
    -------
    SwitchingCurve

    Raises
    ------
    ValueError
        If the plant is not second order, has a zero, has complex or positive poles, or the
        arguments are out of range.

    Notes
    -----
    For Hopkins' normalised plant ``1 / (s (s + 2 zeta))`` with ``|u| <= U`` the deceleration
    trajectory ``e'' + 2 zeta e' = U`` (Eq. 7, with the sign of Eq. 6 reversed) through the
    origin is, with ``v = e' < 0``,

    ``e = -v / (2 zeta) - (U / (4 zeta^2)) ln(1 - 2 zeta v / U)``,

    which inverts in closed form: ``e' = -U p / (2 zeta)`` with ``p - ln(1 + p) = 4 zeta^2 e / U``,
    i.e. ``1 + p = -W_{-1}(-exp(-1 - 4 zeta^2 e / U))``. The time to go is ``ln(1 + p) / (2 zeta)``.
    For ``zeta = 0`` it is the parabola ``e = v^2 / (2 U)``.

    References
    ----------
    Hopkins 1964, Section III, Eq. 7 and Fig. 28 (the deceleration trajectory "plotted
    backwards starting at the origin").

    Examples
    --------
    The double integrator with ``|u| <= 1``: ``e' = -sqrt(2 e)`` for ``e > 0``.

    >>> import control
    >>> sc = switching_curve(control.tf([1], [1, 0, 0]), 1.0, (0.0, 2.0), num=3)
    >>> sc.edot.round(12).tolist()
    [-0.0, -1.414213562373, -2.0]

    Hopkins' plant with zeta = 1 and U = 0.5: the curve meets the velocity limit
    ``-U / (2 zeta) = -0.25`` at ``e = U (1 - ln 2) / (4 zeta^2)``.

    >>> import math
    >>> sc = switching_curve(control.tf([1], [1, 2.0, 0]), 0.5, (0.0, 1.0))
    >>> round(float(sc.edot_at(0.125 * (1 - math.log(2)))[0]), 12)
    -0.25
    """
    umax = level  # the control bound (the amplifier's saturation level)
    prob = _setup(plant, umax, r, None)
    lo, hi = (_finite("e_range[0]", e_range[0]), _finite("e_range[1]", e_range[1]))
    if not lo < hi:
        raise ValueError(f"e_range must be (e_min, e_max) with e_min < e_max, got {e_range!r}")
    if int(num) < 2:
        raise ValueError(f"num must be an integer >= 2, got {num!r}")
    return _sampled_curve(_curve(prob, method), lo, hi, int(num))


def _sampled_curve(base: SwitchingCurve, lo: float, hi: float, num: int) -> SwitchingCurve:
    """``base`` (an unsampled curve) with ``e`` and ``e'`` on ``num`` points of ``[lo, hi]``."""
    e = np.linspace(lo, hi, num)
    return SwitchingCurve(
        e=e,
        edot=base.edot_at(e),
        umax=base.umax,
        r=base.r,
        u_hold=base.u_hold,
        u_above=base.u_above,
        u_below=base.u_below,
        method=base.method,
        plant=base.plant,
        x_target=base.x_target,
        _type1=base._type1,
    )


def _refine_root(f, a: float, b: float) -> float:
    """Brent's method on a bracket found on a grid; if the exact evaluation puts both ends on
    the same side (a sign change at rounding level), the end closer to zero."""
    if a == b:
        return a
    fa, fb = f(a), f(b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if fa * fb > 0:
        return a if abs(fa) <= abs(fb) else b
    return scipy.optimize.brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def _feedback_solution(prob: _Problem, method: str = "auto") -> TimeOptimalResult:
    """Run the switching-curve feedback law exactly: constant control until the state meets
    the curve (bracketed root of ``e' - e'_s(e)``), then along the curve to the origin."""
    curve = _curve(prob, method)
    C, A = prob.ss.C, prob.ss.A

    def ez(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.atleast_2d(x)
        return prob.r - x @ C, -(x @ A.T) @ C

    e0, v0 = (float(a[0]) for a in ez(prob.x0))
    if np.max(np.abs(prob.x0 - prob.x_target)) == 0.0:
        return _trivial_result(prob, "feedback")
    s0 = float(curve.side(e0, v0)[0])
    if s0 == 0.0:  # already on the curve: one interval
        u = curve.u_below if e0 > 0 else curve.u_above
        tau = curve.time_to_go(e0)
        return _make_result(prob, np.array([u]), tau, "feedback")
    u1 = curve.u_above if s0 > 0 else curve.u_below
    flow = prob.flow(u1)

    def psi(t: np.ndarray) -> np.ndarray:
        e, v = ez(flow.states(prob.x0, t))
        return v - curve.edot_at(e)

    def psi_grid(t0: float, dt: float, m: int) -> np.ndarray:
        e, v = ez(_march(A, prob.ss.B * u1, flow.state(prob.x0, t0), dt, m))
        return v - curve.edot_at(e)

    k_hf = abs(float(C @ A @ prob.ss.B)) * prob.umax
    span = math.sqrt(max(abs(e0), 1e-300) / k_hf) + abs(v0) / k_hf
    start, length = 0.0, max(span, 1e-12)
    found = None
    while start < 1e6 * span:
        tt = np.linspace(start, start + length, 65)
        g = psi_grid(start, length / 64, 65) * s0
        hit = np.nonzero(g <= 0)[0]
        if hit.size:
            i = int(hit[0])
            found = (tt[i - 1], tt[i]) if i > 0 else (tt[0], tt[0])
            break
        start, length = start + length, 2 * length
    if found is None:
        raise RuntimeError("the trajectory never meets the switching curve")
    a, b = found
    t1 = _refine_root(lambda t: float(psi(np.array([t]))[0]), a, b)
    e1 = float(ez(flow.state(prob.x0, t1))[0][0])
    t2 = float(curve.time_to_go(e1)[0])
    u2 = curve.u_below if e1 > 0 else curve.u_above
    if u2 == u1:  # met the curve on the branch travelled with u1 itself
        return _make_result(prob, np.array([u1]), np.array([t1 + t2]), "feedback")
    return _make_result(prob, np.array([u1, u2]), np.array([t1, t2]), "feedback")


@renamed_keywords(umax="level")
def time_optimal_feedback(
    plant: Plant,
    level: float,
    r: float,
    *,
    x0: Sequence[float] | None = None,
    method: str = "auto",
) -> TimeOptimalResult:
    """The time-optimal relay controller of Hopkins' Fig. 27b, simulated exactly.

    The controller switches on the switching curve (:func:`switching_curve`): ``u_above``
    above it, ``u_below`` below it, and along it once the state reaches it. The loop is run in
    closed form: a constant control until the state meets the curve (a bracketed root of
    ``e' - e'_s(e)`` along the exact trajectory), then the curve's own time to go.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Second-order plant without finite zeros, real poles ``<= 0``.
    level : float
        Relay output level (> 0).
    r : float
        Step size (target output).
    x0 : array_like, optional
        Initial plant state (default rest at the origin); any state is allowed.
    method : {"auto", "closed", "parametric"}
        How the switching curve is evaluated (see :func:`switching_curve`).

    Returns
    -------
    TimeOptimalResult
        With ``method == "feedback"``; it agrees with :func:`time_optimal` to ~1e-12.

    Raises
    ------
    ValueError
        As for :func:`switching_curve` and :func:`time_optimal`.

    References
    ----------
    Hopkins 1964, Section III, Fig. 27b and Eq. 7.

    Examples
    --------
    >>> import control
    >>> G = control.tf([1], [1, 2.0, 0])
    >>> fb, ol = time_optimal_feedback(G, 0.5, 1.0), time_optimal(G, 0.5, 1.0)
    >>> abs(fb.final_time - ol.final_time) < 1e-11, fb.residual < 1e-12
    (True, True)
    """
    umax = level  # the control bound (the amplifier's saturation level)
    prob = _setup(plant, umax, r, x0)
    _require_phase_plane(prob, "time_optimal_feedback")
    return _feedback_solution(prob, method)
