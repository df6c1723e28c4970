"""Quasi-optimisation with a hysteresis compensator (Hopkins 1964, Sections III and IV).

Tools that compare a saturated (or hysteresis-compensated) servo with the time-optimal one:

* :func:`equivalent_damping`: the damping ratio of the dominant pole pair of a linear loop
  (how "nearly critically damped" a third-order loop is, Section IV.B);
* :func:`velocity_limit` and :func:`approximate_deceleration`: Hopkins' (and Kalman's)
  one-reversal approximation of the optimal deceleration trajectory of Section IV.B: from the
  velocity-limited state (acceleration zero) the reversed saturation is applied, with the
  position chosen so that the (e, e') projection passes through the origin;
* :func:`one_reversal`: the same idea as a control from rest: full effort, one reversal timed
  so that the error and its rate vanish together, then the saturating amplifier (a region of
  linear operation near the origin);
* :func:`phase_curve` and :func:`curve_distance`: a trajectory as a graph ``e'(e)`` on its
  first monotone run, and the vertical distance between two such curves;
* :func:`dropout_scan` and :func:`best_dropout`: the dropout point by optimisation (least
  settling time under an overshoot limit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.optimize

from ._dropout_design import dropout_for_overshoot
from ._elements import Element, HysteresisLimiter, Saturation
from ._lti import AffineFlow, as_state_space
from ._metrics import ResponseBase, StepMetrics, step_metrics
from ._optimal import TimeOptimalResult
from ._phaseplane import run_times
from ._response import merge_times
from ._simulate import Response, simulate
from ._types import Plant
from ._validate import finite as _finite
from ._validate import positive as _positive
from ._validate import renamed_keywords

__all__ = [
    "EquivalentSecondOrder",
    "equivalent_damping",
    "velocity_limit",
    "DecelerationTrajectory",
    "approximate_deceleration",
    "ChainedResponse",
    "OneReversal",
    "one_reversal",
    "phase_curve",
    "curve_distance",
    "DropoutScan",
    "dropout_scan",
    "best_dropout",
]


# --------------------------------------------------------------------------------------------
# the equivalent second-order system of a linear loop (IV.A, IV.B)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EquivalentSecondOrder:
    """The dominant pole pair of a stable linear loop as ``s^2 + 2 zeta wn s + wn^2``.

    Attributes
    ----------
    poles : ndarray
        All poles of the loop, slowest (closest to the imaginary axis) first.
    pair : ndarray
        The two slowest poles: the roots of ``s^2 + 2 zeta wn s + wn^2``.
    zeta, wn : float
        Equivalent damping ratio and natural frequency: ``wn = sqrt(p1 p2)``,
        ``zeta = -(p1 + p2) / (2 wn)``. For a real pair ``zeta >= 1``, with equality exactly
        for a double pole; for a complex pair ``zeta < 1``.
    separation : float
        ``Re(p3) / Re(mean of the pair)``: how many times faster the next pole is (``inf``
        for a second-order loop).
    """

    poles: np.ndarray
    pair: np.ndarray
    zeta: float
    wn: float
    separation: float


def equivalent_damping(system: Plant) -> EquivalentSecondOrder:
    """The equivalent damping ratio of a stable linear loop: that of its dominant pole pair.

    The two poles closest to the imaginary axis are taken as the roots of an equivalent
    second-order characteristic polynomial ``s^2 + 2 zeta wn s + wn^2``; ``zeta`` measures
    how close the loop is to critical damping (``zeta = 1``: a double pole). The measure is
    meaningful when the other poles are much faster (``separation`` large).

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        The (closed) loop, of order >= 2, with all poles in the open left half-plane.

    Returns
    -------
    EquivalentSecondOrder

    Raises
    ------
    ValueError
        If the system is not a python-control LTI object, has fewer than two poles, a pole
        with ``Re >= 0``, or its slowest pole is complex without its conjugate being the
        second slowest, or the slowest is real and the second complex (no dominant pair).

    References
    ----------
    Hopkins 1964, Section IV.A (an "equivalent second-order system", after Truxal (13)) and
    IV.B (Eq. 11: "parameters chosen to give a system very nearly critically damped").

    Examples
    --------
    Hopkins' Eq. 11 behind the unit-slope amplifier, linear region: an equivalent damping
    ratio just above 1.

    >>> import control
    >>> G = control.tf([0.56], [1, 3.3, 2.52, 0])
    >>> eq = equivalent_damping(control.feedback(G, 1))
    >>> eq.poles.round(6).tolist()
    [-0.483485, -0.5, -2.316515]
    >>> round(eq.zeta, 6), round(eq.wn, 6), round(eq.separation, 2)
    (1.000141, 0.491673, 4.71)
    >>> round(equivalent_damping(control.tf([1], [1, 1.0, 1])).zeta, 12)   # s^2 + s + 1
    0.5
    """
    if not isinstance(system, control.LTI):
        raise ValueError(
            f"system must be a python-control TransferFunction or StateSpace, got {system!r}"
        )
    lam = np.asarray(control.poles(system), dtype=complex)
    if lam.size < 2:
        raise ValueError(f"system must have at least two poles, got {lam.size}")
    if not np.all(np.isfinite(lam)) or np.any(lam.real >= 0):
        raise ValueError(
            f"system must be stable (all poles with Re < 0); got poles {np.round(lam, 6).tolist()}"
        )
    scale = float(np.max(np.abs(lam)))
    lam = lam[np.lexsort((lam.imag, -lam.real))]  # slowest first; conjugates together
    tol = 1e-9 * scale
    lam = np.where(np.abs(lam.imag) <= tol, lam.real + 0j, lam)
    p1, p2 = lam[0], lam[1]
    if (p1.imag != 0 or p2.imag != 0) and abs(p1 - np.conj(p2)) > tol:
        raise ValueError(
            "the two slowest poles are neither real nor a conjugate pair: no "
            f"dominant pair; got poles {np.round(lam, 6).tolist()}"
        )
    prod = float((p1 * p2).real)
    wn = math.sqrt(prod)
    zeta = float(-(p1 + p2).real) / (2 * wn)
    sep = float(lam[2].real / (0.5 * (p1 + p2).real)) if lam.size > 2 else math.inf
    pair = np.array([p1.real, p2.real]) if p1.imag == 0 else np.array([p1, p2])
    poles = lam.real.copy() if np.all(lam.imag == 0) else lam
    return EquivalentSecondOrder(poles, pair, zeta, wn, sep)


# --------------------------------------------------------------------------------------------
# the velocity-limited state and the one-reversal deceleration trajectory (IV.B)
# --------------------------------------------------------------------------------------------
def _velocity_state(plant: Plant, u: float) -> tuple[np.ndarray, float]:
    """A state moving at constant velocity under the constant input ``u`` (type-1 plant)."""
    ss = as_state_space(plant)
    A, B, C = ss.A, ss.B, ss.C
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(lam))))
    at_zero = np.abs(lam) <= 1e-9 * scale
    if int(np.sum(at_zero)) != 1 or np.any(lam.real[~at_zero] >= 0):
        raise ValueError(
            "plant must have exactly one pole at s = 0 and all other poles in the open left "
            f"half-plane (a velocity limit exists only then); got poles {np.round(lam, 6).tolist()}"
        )
    # null vector of A: the direction the integrator moves in
    _, _, vt = np.linalg.svd(A)
    nvec = vt[-1]
    # A x - alpha nvec = -B u: a velocity state (x' = alpha nvec, x'' = A x' = 0)
    M = np.column_stack([A, -nvec])
    sol, *_ = np.linalg.lstsq(M, -B * u, rcond=None)
    x, alpha = sol[:-1], float(sol[-1])
    x = x - (x @ nvec) * nvec  # remove the position component
    return x, float(alpha * (C @ nvec))


@renamed_keywords(umax="level")
def velocity_limit(plant: Plant, level: float) -> float:
    """The velocity limit ``|c'|`` of a type-1 plant under the constant input ``umax``.

    For ``G(s) = G1(s) / s`` with ``G1`` stable it is ``|G1(0)| umax``.

    Raises
    ------
    ValueError
        If the plant does not have exactly one integrator with all other poles stable, or
        ``umax <= 0``.

    References
    ----------
    Hopkins 1964, Section IV.B ("If the system under consideration is heavily damped, it
    quickly reaches its velocity limit").

    Examples
    --------
    >>> import control
    >>> round(velocity_limit(control.tf([0.56], [1, 3.3, 2.52, 0]), 0.5), 12)   # 0.56*0.5/2.52
    0.111111111111
    >>> velocity_limit(control.tf([1], [1, 2.0, 0]), 0.5)                      # U / (2 zeta)
    0.25
    """
    umax = level  # the control bound (the amplifier's saturation level)
    umax = _positive("level", umax)
    return abs(_velocity_state(plant, umax)[1])


@dataclass(frozen=True, eq=False)
class DecelerationTrajectory:
    """Hopkins' approximate optimal deceleration trajectory (Section IV.B, Fig. 32).

    Attributes
    ----------
    t, e, edot : ndarray
        The trajectory from the reversal (``t = 0``, ``e = reversal_error``, ``e' = -v_limit``)
        to the origin (``t = duration``, ``e = e' = 0``).
    reversal_error : float
        The error at which the polarity is reversed.
    duration : float
        Time from the reversal to the origin of the (e, e') plane.
    v_limit : float
        The velocity limit the trajectory starts from.
    residual_acceleration : float
        ``e''`` on arrival at the origin with the input removed: 0 for a second-order plant
        (the plant is then at rest and the trajectory is the exact switching curve); not 0 for
        a higher order (the state is not at rest: this is the approximation).
    """

    t: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    reversal_error: float
    duration: float
    v_limit: float
    residual_acceleration: float
    u_reversed: float
    x_start: np.ndarray = field(repr=False)
    plant_C: np.ndarray = field(repr=False)
    flow: AffineFlow = field(repr=False)
    c_end: float = 0.0

    def edot_at(self, e: float | np.ndarray) -> np.ndarray:
        """``e'`` on the trajectory at the errors ``e`` in ``[0, reversal_error]`` (exact)."""
        ea = np.atleast_1d(np.asarray(e, dtype=float))
        if np.any(ea < -1e-15) or np.any(ea > self.reversal_error * (1 + 1e-12)):
            raise ValueError(f"e must lie in [0, reversal_error] = [0, {self.reversal_error}]")
        out = np.empty(ea.size)
        A = self.flow.M
        for i, val in enumerate(ea):

            def g(t: float, val: float = val) -> float:
                return self.c_end - float(self.flow.state(self.x_start, t) @ self.plant_C) - val

            ga, gb = g(0.0), g(self.duration)
            if ga * gb > 0:
                t = 0.0 if abs(ga) < abs(gb) else self.duration
            else:
                t = scipy.optimize.brentq(g, 0.0, self.duration, xtol=1e-15)
            x = self.flow.state(self.x_start, t)
            out[i] = -float((A @ x + self.flow.b) @ self.plant_C)
        return out


def _first_rate_zero(flow: AffineFlow, x0: np.ndarray, C: np.ndarray, t_scale: float) -> float:
    """First ``t > 0`` where ``C (M x + b)`` (the output rate) crosses zero."""

    def rate(t: np.ndarray) -> np.ndarray:
        xs = flow.states(x0, t)
        return flow.derivative(xs) @ C

    r0 = float(rate(np.array([0.0]))[0])
    start, length = 0.0, t_scale
    while start < 1e4 * t_scale:
        tt = np.linspace(start, start + length, 65)
        g = rate(tt) * np.sign(r0)
        hit = np.nonzero(g <= 0)[0]
        hit = hit[tt[hit] > 0]
        if hit.size:
            i = int(hit[0])
            return scipy.optimize.brentq(
                lambda t: float(rate(np.array([t]))[0]), tt[i - 1], tt[i], xtol=1e-15
            )
        start, length = start + length, 2 * length
    raise ValueError("the output rate never returns to zero under the reversed input")


@renamed_keywords(umax="level")
def approximate_deceleration(
    plant: Plant, level: float, *, num: int = 401
) -> DecelerationTrajectory:
    """The one-reversal approximation of the optimal deceleration trajectory (Hopkins IV.B).

    The plant starts velocity-limited (acceleration zero, ``c' = v_limit``) for a positive
    step; the reversed input ``-umax`` is applied until the rate ``c'`` returns to zero, and
    the starting position is chosen so that the error ``e = r - c`` is zero there: the (e, e')
    projection "passes through the origin". The rate condition is a bracketed root of the
    closed-form flow; the position then follows without iteration (the position is the
    integrator state and does not affect the rest of the motion).

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Type-1 plant (one integrator, other poles stable), e.g. Hopkins' Eq. 11.
    level : float
        Saturation level (> 0).
    num : int
        Number of samples of the returned trajectory (>= 2).

    Returns
    -------
    DecelerationTrajectory

    Raises
    ------
    ValueError
        For a plant without exactly one integrator, ``umax <= 0`` or ``num < 2``.

    Notes
    -----
    For a second-order plant ``k / (s (s + a))`` the trajectory is exactly the branch of the
    time-optimal switching curve between the velocity limit and the origin (Eq. 7); for a
    higher order plant the state at the origin of the (e, e') plane still has an acceleration
    (``residual_acceleration``), and the optimal control needs further reversals (n - 1 in
    all), which Kalman expects "in the region of linear operation near the origin".

    References
    ----------
    Hopkins 1964, Section IV.B and Fig. 32; Eq. 11 (the plant).

    Examples
    --------
    >>> import control
    >>> dec = approximate_deceleration(control.tf([0.56], [1, 3.3, 2.52, 0]), 0.5)
    >>> round(dec.reversal_error, 6), round(dec.duration, 6)
    (0.067379, 1.080905)
    """
    umax = level  # the control bound (the amplifier's saturation level)
    umax = _positive("level", umax)
    if int(num) < 2:
        raise ValueError(f"num must be an integer >= 2, got {num!r}")
    ss = as_state_space(plant)
    x_plus, v = _velocity_state(plant, umax)
    u_acc = umax if v > 0 else -umax  # the input that drives c upwards (positive step)
    x_v = x_plus if v > 0 else -x_plus
    v = abs(v)
    flow = AffineFlow(ss.A, -ss.B * u_acc)
    rates = np.abs(np.linalg.eigvals(ss.A))
    t_scale = 1.0 / max(float(np.max(rates)), 1e-12)
    tau = _first_rate_zero(flow, x_v, ss.C, t_scale)
    t = np.linspace(0.0, tau, int(num))
    xs = flow.states(x_v, t)
    c = xs @ ss.C
    c_end = float(c[-1])
    e = c_end - c
    edot = -(flow.derivative(xs) @ ss.C)
    x_end = xs[-1]
    acc = -float(ss.C @ ss.A @ ss.A @ x_end)  # e'' there once the input is removed
    return DecelerationTrajectory(
        t=t,
        e=e,
        edot=edot,
        reversal_error=float(e[0]),
        duration=float(tau),
        v_limit=v,
        residual_acceleration=acc,
        u_reversed=-u_acc,
        x_start=x_v,
        plant_C=ss.C,
        flow=flow,
        c_end=c_end,
    )


# --------------------------------------------------------------------------------------------
# a response made of consecutive parts (open-loop bang-bang, then a closed loop)
# --------------------------------------------------------------------------------------------
class ChainedResponse(ResponseBase):
    """Consecutive response pieces, each valid from its start time on.

    ``parts`` are Response-like objects (``e_at``, ``edot_at``, ``x_at``, ``u_at``,
    ``crossings``, ``crossings_of_rate``) with their own time origin; ``starts`` are their
    start times on the common axis. The last part's ``t_end`` (shifted) ends the chain and its
    ``final_error`` is the chain's. The interface is the simulator's, so
    :func:`nlservo.step_metrics` applies.
    """

    def __init__(self, parts: Sequence[object], starts: Sequence[float], r: float) -> None:
        if len(parts) == 0 or len(parts) != len(starts):
            raise ValueError("parts and starts must be non-empty and of the same length")
        self.parts = list(parts)
        self.starts = np.asarray(starts, dtype=float)
        if self.starts[0] != 0.0 or np.any(np.diff(self.starts) < 0):
            raise ValueError("starts must begin at 0 and be non-decreasing")
        self.r = float(r)
        self.t_end = float(self.starts[-1] + self.parts[-1].t_end)
        self.ends = np.r_[self.starts[1:], self.t_end]

    def _eval(self, name: str, t: float | np.ndarray):
        if np.ndim(t) == 0 and name != "x_at":  # one instant: the part's scalar evaluation
            k = int(np.searchsorted(self.starts, t, side="right")) - 1
            k = min(max(k, 0), len(self.parts) - 1)
            return getattr(self.parts[k], name)(float(t) - self.starts[k])
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.clip(np.searchsorted(self.starts, ta, side="right") - 1, 0, len(self.parts) - 1)
        first = getattr(self.parts[0], name)(np.array([0.0]))
        out = np.empty((ta.size,) + np.shape(first)[1:])
        for k in np.unique(idx):
            sel = idx == k
            out[sel] = getattr(self.parts[k], name)(ta[sel] - self.starts[k])
        return out if np.ndim(t) else (out[0] if out.ndim > 1 else float(out[0]))

    def e_at(self, t):
        """Error at time(s) ``t``."""
        return self._eval("e_at", t)

    def edot_at(self, t):
        """Error rate at time(s) ``t``."""
        return self._eval("edot_at", t)

    def x_at(self, t):
        """Plant state at time(s) ``t``."""
        return self._eval("x_at", t)

    def u_at(self, t):
        """Plant input at time(s) ``t``."""
        return self._eval("u_at", t)

    def final_error(self) -> float:
        """The last part's final error."""
        return self.parts[-1].final_error()

    def crossings(self, level: float, direction: int = 0) -> np.ndarray:
        """Times where ``e`` crosses ``level`` (each part within its own interval)."""
        hits: list[float] = []
        for p, a, b in zip(self.parts, self.starts, self.ends, strict=True):
            tc = np.asarray(p.crossings(level, direction)) + a
            hits.extend(float(x) for x in tc if a <= x <= b)
        return merge_times(hits)

    def crossings_of_rate(
        self, level: float = 0.0, *, after: float = 0.0, before: float | None = None
    ) -> np.ndarray:
        """Times in ``(after, before]`` where ``e'`` crosses ``level``."""
        before = self.t_end if before is None else float(before)
        hits: list[float] = []
        for p, a, b in zip(self.parts, self.starts, self.ends, strict=True):
            lo, hi = max(after, a), min(before, b)
            if hi <= lo:
                continue
            tc = np.asarray(p.crossings_of_rate(level, after=lo - a, before=hi - a)) + a
            hits.extend(float(x) for x in tc if lo < x <= hi)
        return merge_times(hits)


@dataclass(frozen=True, eq=False)
class OneReversal:
    """Full effort, one reversal, then the saturating amplifier (Kalman's approximation).

    Attributes
    ----------
    reversal_time : float
        When the polarity is reversed.
    arrival_time : float
        When ``e`` and ``e'`` vanish together (end of the reversed interval).
    arrival_state : ndarray
        The plant state then (its acceleration is not zero above second order).
    arrival_acceleration : float
        ``e''`` at the arrival with the input removed (0 for a second-order plant).
    bang_bang : TimeOptimalResult
        The open-loop part on ``[0, arrival_time]`` (two intervals; not a minimum-time
        solution, so ``certified`` is False).
    closed_loop : Response
        The loop with the saturating amplifier from ``arrival_state`` on.
    response : ChainedResponse
        The whole time response.
    """

    reversal_time: float
    arrival_time: float
    arrival_state: np.ndarray
    arrival_acceleration: float
    bang_bang: TimeOptimalResult
    closed_loop: Response
    response: ChainedResponse


@renamed_keywords(umax="level")
def one_reversal(
    plant: Plant,
    level: float,
    r: float,
    *,
    element: Element | None = None,
    t_end: float | None = None,
) -> OneReversal:
    """Full effort from rest, one reversal timed so that ``e`` and ``e'`` vanish together,
    then the closed loop with the saturating amplifier ("one reversal of polarity and a
    region of linear operation near the origin", Kalman as quoted by Hopkins IV.B).

    The reversal instant ``t1`` is the root of ``e(t2(t1))`` where ``t2(t1)`` is the first
    zero of ``e'`` after the reversal; both are bracketed roots of the closed-form flows.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Plant with an integrator (a type-1 plant).
    level : float
        Effort level (> 0).
    r : float
        Step (> 0).
    element : Element, optional
        The element of the final closed loop (default ``Saturation(umax)``).
    t_end : float, optional
        Length of the closed-loop part (default: the simulator's).

    Returns
    -------
    OneReversal

    Raises
    ------
    ValueError
        On bad arguments or if no reversal instant brings ``e`` and ``e'`` to zero together.

    References
    ----------
    Hopkins 1964, Section IV.B (Kalman's remark; Fig. 33, the approximate time-optimal
    system).

    Examples
    --------
    >>> import control
    >>> one = one_reversal(control.tf([1], [1, 2.0, 0]), 0.5, 1.0)
    >>> from nlservo import time_optimal
    >>> opt = time_optimal(control.tf([1], [1, 2.0, 0]), 0.5, 1.0)
    >>> bool(abs(one.reversal_time - opt.switch_times[0]) < 1e-9)     # exact for second order
    True
    """
    umax = level  # the control bound (the amplifier's saturation level)
    umax = _positive("level", umax)
    r = _positive("r", r)
    ss = as_state_space(plant)
    _, v = _velocity_state(plant, umax)
    u_acc = umax if v > 0 else -umax
    acc = AffineFlow(ss.A, ss.B * u_acc)
    dec = AffineFlow(ss.A, -ss.B * u_acc)
    rates = np.abs(np.linalg.eigvals(ss.A))
    t_scale = 1.0 / max(float(np.max(rates)), 1e-12)
    x0 = np.zeros(ss.order)

    def arrival(t1: float) -> tuple[float, np.ndarray]:
        x1 = acc.state(x0, t1)
        if float(dec.derivative(x1) @ ss.C) * np.sign(v) <= 0:
            return 0.0, x1  # already not moving towards the target
        tau = _first_rate_zero(dec, x1, ss.C, t_scale)
        return tau, dec.state(x1, tau)

    def miss(t1: float) -> float:
        return r - float(arrival(t1)[1] @ ss.C)

    hi = max(t_scale, 1e-3)
    while miss(hi) > 0:
        hi *= 2
        if hi > 1e6 * t_scale + 1e6:
            raise ValueError("no reversal instant brings the error and its rate to zero together")
    lo = 0.0
    t1 = scipy.optimize.brentq(miss, lo, hi, xtol=1e-14)
    tau, x2 = arrival(t1)
    flows_result = TimeOptimalResult(
        switch_times=np.array([t1]),
        final_time=t1 + tau,
        u_sequence=np.array([u_acc, -u_acc]),
        r=r,
        umax=umax,
        u_hold=0.0,
        x0=x0,
        x_target=x2,
        residual=0.0,
        costate=None,
        certified=False,
        method="one-reversal",
        plant=ss,
        node_states=np.array([x0, acc.state(x0, t1), x2]),
    )
    el = Saturation(umax) if element is None else element
    loop = simulate(plant, el, r=r, x0=x2, t_end=t_end)
    chain = ChainedResponse([flows_result, loop], [0.0, t1 + tau], r)
    return OneReversal(
        reversal_time=float(t1),
        arrival_time=float(t1 + tau),
        arrival_state=x2,
        arrival_acceleration=-float(ss.C @ ss.A @ ss.A @ x2),
        bang_bang=flows_result,
        closed_loop=loop,
        response=chain,
    )


# --------------------------------------------------------------------------------------------
# trajectories as curves e'(e) and their distance
# --------------------------------------------------------------------------------------------
def phase_curve(response: object, e: Sequence[float] | np.ndarray) -> np.ndarray:
    """``e'`` of a trajectory at the errors ``e``, on its first monotone run (exact).

    The run is from ``t = 0`` to the first turning point of ``e`` (a zero of ``e'``), where
    the trajectory is a graph ``e'(e)``. All ``e`` are located at once on the exact response:
    each is bracketed by the smooth piece (between switching instants) that holds it and
    refined by safeguarded Newton steps, vectorised over the points.

    Parameters
    ----------
    response : Response
        Any response of the library (:class:`nlservo.Response`,
        :class:`nlservo.TimeOptimalResult`, :class:`nlservo.ChainedResponse`).
    e : array_like
        Errors on the first monotone run.

    Returns
    -------
    ndarray
        ``e'`` at each ``e``.

    Raises
    ------
    ValueError
        If an ``e`` lies outside the first monotone run.

    References
    ----------
    Hopkins 1964, Fig. 32 (error rate versus error, recorded on an x-y plotter) and Eqs. 8-10.

    Examples
    --------
    >>> import control
    >>> from nlservo import Saturation, simulate
    >>> resp = simulate(control.tf([1], [1, 2.0, 0]), Saturation(0.5), r=1.0)
    >>> abs(float(phase_curve(resp, [1.0])[0]))      # starts at rest
    0.0
    """
    turns = response.crossings_of_rate(0.0, after=1e-12)
    t_b = float(turns[0]) if turns.size else float(response.t_end)
    e_a, e_b = float(response.e_at(0.0)), float(response.e_at(t_b))
    lo, hi = sorted((e_a, e_b))
    ea = np.atleast_1d(np.asarray(e, dtype=float))
    if np.any(ea < lo - 1e-12) or np.any(ea > hi + 1e-12):
        raise ValueError(f"e must lie in the first monotone run [{lo:.6g}, {hi:.6g}]")
    if ea.size == 0:
        return np.zeros(0)
    return np.asarray(response.edot_at(run_times(response, ea, 0.0, t_b)), dtype=float)


def curve_distance(e: np.ndarray, edot_a: np.ndarray, edot_b: np.ndarray) -> dict[str, float]:
    """Vertical distance between two curves ``e'(e)`` sampled on the same uniform ``e`` grid.

    Returns ``{"max": max |a - b|, "rms": sqrt(mean (a - b)^2), "at": e of the max}``.

    Raises
    ------
    ValueError
        If the arrays are not one-dimensional of one common length >= 2.

    References
    ----------
    Hopkins 1964, Section IV.B: the after-dropout trajectory that "most closely approximate[s]
    the optimal trajectory" (Fig. 32), here with a stated measure.

    Examples
    --------
    >>> import numpy as np
    >>> e = np.linspace(0, 1, 5)
    >>> curve_distance(e, e, 0 * e)["max"]
    1.0
    """
    e = np.asarray(e, dtype=float)
    a, b = np.asarray(edot_a, dtype=float), np.asarray(edot_b, dtype=float)
    if not (e.shape == a.shape == b.shape) or e.ndim != 1 or e.size < 2:
        raise ValueError("e, edot_a and edot_b must be arrays of the same length >= 2")
    d = a - b
    i = int(np.argmax(np.abs(d)))
    return {"max": float(abs(d[i])), "rms": float(np.sqrt(np.mean(d * d))), "at": float(e[i])}


def _loop_metrics(
    plant: Plant, element: Element, r: float, t_end: float | None, band: float
) -> StepMetrics:
    """``step_metrics(simulate(plant, element, r, t_end), band)``."""
    return step_metrics(simulate(plant, element, r=r, t_end=t_end), band)


# --------------------------------------------------------------------------------------------
# the dropout point by optimisation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DropoutScan:
    """Settling time and overshoot of the compensated servo against the dropout point."""

    dropout: np.ndarray
    overshoot: np.ndarray
    first_entry_time: np.ndarray
    settling_time: np.ndarray


def dropout_scan(
    plant: Plant,
    level: float,
    r: float,
    dropouts: Sequence[float] | np.ndarray,
    *,
    band: float = 0.05,
    t_end: float | None = None,
) -> DropoutScan:
    """Overshoot and settling times of the compensated servo for each dropout point.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
    level : float
        Saturation level (> 0).
    r : float
        Step.
    dropouts : array_like
        Dropout points, each in ``(0, level)``.
    band : float
        Settling band (> 0).
    t_end : float, optional
        Simulation length (default: the simulator's).

    Returns
    -------
    DropoutScan

    Raises
    ------
    ValueError
        If a dropout lies outside ``(0, level)`` or another argument is out of range.

    References
    ----------
    Hopkins 1964, Section IV.B (Fig. 32, dropout points 0.1, 0.125 and 0.175) and Section II.C
    (conclusions 2, 3 and 5).

    Examples
    --------
    >>> import control
    >>> sc = dropout_scan(control.tf([1], [1, 2.0, 0]), 0.5, 1.0, [0.1, 0.3])
    >>> bool(sc.overshoot[0] > sc.overshoot[1])
    True
    """
    level = _positive("level", level)
    r = _finite("r", r)
    d = np.asarray(dropouts, dtype=float).reshape(-1)
    if d.size == 0 or np.any(d <= 0) or np.any(d >= level):
        raise ValueError(f"dropouts must be a non-empty array in (0, level) = (0, {level})")
    os_, fe, st = (np.empty(d.size) for _ in range(3))
    for k, x in enumerate(d):
        m = _loop_metrics(plant, HysteresisLimiter(level, x), r, t_end, band)
        os_[k], fe[k], st[k] = m.overshoot, m.first_entry_time, m.settling_time
    return DropoutScan(d, os_, fe, st)


def best_dropout(
    plant: Plant,
    level: float,
    r: float,
    overshoot: float,
    *,
    band: float = 0.05,
    settling: str = "first_entry",
    t_end: float | None = None,
    num: int = 41,
) -> tuple[float, float]:
    """The dropout point of least settling time with a first overshoot ``<= overshoot``.

    The admissible dropouts are ``[d_min, level)`` with ``d_min`` the dropout that gives
    exactly the overshoot limit (:func:`nlservo.dropout_for_overshoot`; the overshoot falls as
    the dropout rises). The settling time is scanned on ``num`` points of that interval and the
    best point refined by a bounded scalar minimisation between its neighbours.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
    level : float
        Saturation level (> 0).
    r : float
        Step (!= 0).
    overshoot : float
        Overshoot limit, absolute (> 0).
    band : float
        Settling band (> 0).
    settling : {"first_entry", "settled"}
        Which settling time to minimise.
    num : int
        Scan points (>= 3).

    Returns
    -------
    (dropout, settling_time) : tuple of float

    Raises
    ------
    ValueError
        On bad arguments, or if the uncompensated servo already exceeds the overshoot limit.

    References
    ----------
    Hopkins 1964, Section II.C, conclusion 5 ("setting the dropout point of the compensator
    as low as possible without exceeding the limits on overshoot") and Section IV.B.

    Examples
    --------
    >>> import control
    >>> d, ts = best_dropout(control.tf([1], [1, 2.0, 0]), 0.5, 1.0, 0.05, num=5)
    >>> round(d, 4)
    0.0615
    """
    level = _positive("level", level)
    overshoot = _positive("overshoot", overshoot)
    if settling not in ("first_entry", "settled"):
        raise ValueError(f"settling must be 'first_entry' or 'settled', got {settling!r}")
    if int(num) < 3:
        raise ValueError(f"num must be an integer >= 3, got {num!r}")
    d_min = dropout_for_overshoot(plant, level, r, overshoot, t_end=t_end)

    def ts(d: float) -> float:
        m = _loop_metrics(plant, HysteresisLimiter(level, d), r, t_end, band)
        if m.overshoot > overshoot * (1 + 1e-9):
            return math.inf
        return m.first_entry_time if settling == "first_entry" else m.settling_time

    grid = np.linspace(d_min, level * (1 - 1e-6), int(num))
    vals = np.array([ts(x) for x in grid])
    k = int(np.argmin(vals))
    best_d, best_t = float(grid[k]), float(vals[k])
    if 0 < k < grid.size - 1:
        opt = scipy.optimize.minimize_scalar(
            ts, bounds=(grid[k - 1], grid[k + 1]), method="bounded", options={"xatol": 1e-10}
        )
        if opt.fun < best_t:
            best_d, best_t = float(opt.x), float(opt.fun)
    return best_d, best_t
