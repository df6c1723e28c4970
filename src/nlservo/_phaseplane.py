"""Phase-plane views of a response: (e, de/dt) with timing marks, and Hopkins' Eq. 10.

Hopkins (1964) reads times off phase-plane trajectories in two ways: by timing marks placed
every 0.4 (Fig. 3) or 0.5 (Figs. 18-26) time units along the trajectory, and by the area under
the reciprocal-velocity curve 1/(de/dt) versus e (Eq. 10, Figs. 29 and 31). Both are computed
here from the exact response.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import beta as beta_function
from scipy.special import betainc

from ._optimal import TimeOptimalResult
from ._simulate import Response

__all__ = ["PhasePlane", "phase_plane", "reciprocal_velocity", "traversal_time"]


@dataclass(frozen=True)
class PhasePlane:
    """A trajectory in the (e, de/dt) plane with timing marks.

    Attributes
    ----------
    t, e, edot : ndarray
        The trajectory (on the response's grid).
    mark_times, mark_e, mark_edot : ndarray
        The timing marks, every ``mark_interval`` from t = 0.
    mark_interval : float
    """

    t: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    mark_times: np.ndarray
    mark_e: np.ndarray
    mark_edot: np.ndarray
    mark_interval: float


def phase_plane(response: Response, mark_interval: float = 0.4) -> PhasePlane:
    """The phase-plane trajectory of a response with timing marks every ``mark_interval``.

    Parameters
    ----------
    response : Response
        A simulated response.
    mark_interval : float
        Spacing of the timing marks (> 0); Hopkins uses 0.4 in Fig. 3 and 0.5 in Figs. 18-26.

    References
    ----------
    Hopkins 1964, Fig. 3 and Section II.B.1 (the timing pulses of Fig. 8).

    Examples
    --------
    >>> import control
    >>> from nlservo import Saturation, simulate
    >>> resp = simulate(control.tf([1], [1, 1.6, 0]), Saturation(0.5), r=1.0, t_end=4.0)
    >>> pp = phase_plane(resp, 0.4)
    >>> pp.mark_times[:3].tolist()
    [0.0, 0.4, 0.8]
    """
    mark_interval = float(mark_interval)
    if not math.isfinite(mark_interval) or mark_interval <= 0:
        raise ValueError(f"mark_interval must be a finite number > 0, got {mark_interval!r}")
    n = int(math.floor(response.t_end / mark_interval + 1e-9))
    marks = mark_interval * np.arange(n + 1)
    return PhasePlane(
        t=response.t,
        e=response.e,
        edot=response.edot,
        mark_times=marks,
        mark_e=np.asarray(response.e_at(marks)),
        mark_edot=np.asarray(response.edot_at(marks)),
        mark_interval=mark_interval,
    )


def reciprocal_velocity(
    response: Response, e_from: float | None = None, e_to: float | None = None, num: int = 400
) -> tuple[np.ndarray, np.ndarray]:
    """The reciprocal-velocity curve ``1/(de/dt)`` versus ``e`` (Hopkins Figs. 29 and 31).

    Only the first monotone run of the trajectory (from t = 0 to the first turning point of
    ``e``) is a function of ``e``; the curve is sampled there, between ``e_from`` (default the
    initial error) and ``e_to`` (default the error at the turning point or at ``t_end``).

    Parameters
    ----------
    response : Response
        A simulated step response (:func:`nlservo.simulate`).
    e_from, e_to : float, optional
        The ends of the sampled range of ``e``; both must lie in the first monotone run.
    num : int
        Number of sample points (>= 2), equally spaced in ``e``.

    Returns
    -------
    e, inv_edot : ndarray
        Sample points (excluding the start at rest, where ``1/(de/dt)`` is infinite) and the
        reciprocal velocity there.

    Raises
    ------
    ValueError
        If ``e_from`` or ``e_to`` lies outside the first monotone run, or ``num < 2``.

    References
    ----------
    Hopkins 1964, Eqs. 8-10.

    Examples
    --------
    While saturated from rest the speed approaches 0.5/(2 zeta), so 1/(de/dt) approaches
    -2 zeta/0.5 = -8 for zeta = 2 (the error falls; the amplifier saturates down to e = 0.5):

    >>> import control
    >>> from nlservo import Saturation, simulate
    >>> resp = simulate(control.tf([1], [1, 4.0, 0]), Saturation(0.5), r=3.0, t_end=30.0)
    >>> e, inv = reciprocal_velocity(resp, 2.9, 0.6, num=5)
    >>> [round(float(v), 3) for v in inv]  # slower near the start: |1/(de/dt)| larger
    [-8.124, -8.0, -8.0, -8.0, -8.0]
    """
    t_a, t_b = _monotone_run(response)
    e_a, e_b = float(response.e_at(t_a)), float(response.e_at(t_b))
    e_from = e_a if e_from is None else float(e_from)
    e_to = e_b if e_to is None else float(e_to)
    if int(num) < 2:
        raise ValueError(f"num must be >= 2, got {num!r}")
    lo, hi = sorted((e_a, e_b))
    for name, v in (("e_from", e_from), ("e_to", e_to)):
        if not (lo - 1e-12 <= v <= hi + 1e-12):
            raise ValueError(f"{name} must lie in the first monotone run [{lo}, {hi}], got {v}")
    es = np.linspace(e_from, e_to, int(num))
    ts = np.array([_time_at(response, v, t_a, t_b) for v in es])
    ed = np.asarray(response.edot_at(ts))
    keep = ed != 0
    return es[keep], 1.0 / ed[keep]


def traversal_time(
    response: Response,
    e1: float,
    e2: float,
    *,
    nodes: int = 48,
    method: str = "gauss-legendre",
) -> float:
    """Time to move from ``e1`` to ``e2`` as the integral of ``de / (de/dt)`` (Hopkins Eq. 10).

    The integral is taken in ``e`` along the first monotone run of the trajectory (from
    ``t = 0`` to the first turning point of ``e``); it equals the difference of the crossing
    times, which the tests check to rounding.

    Parameters
    ----------
    response : Response
        A simulated step response (:func:`nlservo.simulate`), or any response of the library
        (:class:`nlservo.TimeOptimalResult`, :class:`nlservo.ChainedResponse`).
    e1, e2 : float
        Start and end of the traversal; both must lie in the first monotone run of ``e``.
    nodes : int, optional
        Gauss-Legendre nodes per smooth piece (>= 2; default 48). Only for
        ``method="gauss-legendre"``.
    method : {"gauss-legendre", "adaptive"}, optional
        ``"gauss-legendre"`` (default): the run is cut at the switching instants into pieces
        on which ``e(t)`` is analytic; on each piece, Gauss-Legendre quadrature in ``e``, the
        nodes' times found all at once by safeguarded Newton steps on the exact ``e(t)``.
        ``"adaptive"``: :func:`scipy.integrate.quad` in ``e``, each node's time by Brent's
        method; it needs no switching instants and serves as an independent check (about ten
        times slower; it assumes ``1/sqrt`` singularities, i.e. ``r = 2`` below).

    Returns
    -------
    float
        The time, positive when ``e`` moves from ``e1`` to ``e2`` forwards in time.

    Raises
    ------
    ValueError
        If ``e1`` or ``e2`` lies outside the first monotone run, ``nodes < 2``, or ``method``
        is unknown.

    Notes
    -----
    The integrand ``1/(de/dt)`` has an integrable ``1/sqrt`` singularity at a start from rest
    and at a turning point. The substitution ``e = e_a + (e_b - e_a)(3 s^2 - 2 s^3)`` on each
    piece ``[e_a, e_b]`` makes ``de = 6 (e_b - e_a) s (1 - s) ds`` vanish at both ends, which
    cancels it; the transformed integrand is analytic on each piece, so the quadrature
    converges exponentially. A plant of relative degree ``r > 2`` starts from rest with
    ``e_a - e ~ t^r`` and ``1/(de/dt) ~ (e_a - e)^(1/r - 1)``; the order is read off the
    response and the piece from rest uses the regularised incomplete beta function
    ``I_s(r, 2)`` instead. A traversal that starts just short of a rest point (or ends just
    short of the turning point) is cut at errors whose distances from it grow geometrically.

    What remains is rounding: near a rest ``e(t)`` is flat, so the nodes' times there carry
    the rounding of ``e`` magnified. On Hopkins' servos (``r = 2``) the area agrees with the
    crossing times to a few 1e-13 and 48 and 96 nodes agree to about 1e-12; from rest with
    ``r = 3`` the agreement is about 1e-10.

    References
    ----------
    Hopkins 1964, Eq. 10 (the time as the area under ``1/(de/dt)`` against ``e``) and Eqs. 8-9;
    Figs. 29 and 31.

    Examples
    --------
    >>> import control
    >>> from nlservo import Saturation, simulate
    >>> resp = simulate(control.tf([1], [1, 2.0, 0]), Saturation(0.5), r=1.0, t_end=15.0)
    >>> T = traversal_time(resp, 1.0, 0.05)
    >>> bool(abs(T - resp.crossings(0.05, -1)[0]) < 1e-12)
    True
    >>> bool(abs(traversal_time(resp, 0.05, 1.0) + T) < 1e-12)  # backwards in time
    True
    >>> bool(abs(traversal_time(resp, 1.0, 0.05, method="adaptive") - T) < 1e-9)
    True
    """
    if method not in ("gauss-legendre", "adaptive"):
        raise ValueError(f"method must be 'gauss-legendre' or 'adaptive', got {method!r}")
    if int(nodes) != nodes or int(nodes) < 2:
        raise ValueError(f"nodes must be an integer >= 2, got {nodes!r}")
    t_a, t_b = _monotone_run(response)
    e_a, e_b = float(response.e_at(t_a)), float(response.e_at(t_b))
    lo, hi = sorted((e_a, e_b))
    for name, v in (("e1", e1), ("e2", e2)):
        if not (lo - 1e-12 <= float(v) <= hi + 1e-12):
            raise ValueError(f"{name} must lie in the first monotone run [{lo}, {hi}], got {v}")
    e1, e2 = float(e1), float(e2)
    if method == "adaptive":
        return _traversal_adaptive(response, e1, e2, t_a, t_b)
    if e1 == e2:
        return 0.0
    direction = 1 if e_b > e_a else -1
    # a turning point, or the arrival at rest of a time-optimal control, ends the run at rest
    at_rest = abs(float(response.edot_at(t_b))) <= 1e-9 * abs(e_b - e_a) / max(t_b - t_a, 1e-300)
    run = _Run(t_a, t_b, e_a, e_b, direction, bool(t_b < response.t_end or at_rest))
    t1 = _crossing_on_run(response, e1, run)
    t2 = _crossing_on_run(response, e2, run)
    if t1 <= t2:
        return _gauss_legendre(response, t1, t2, e1, e2, run, int(nodes))
    return -_gauss_legendre(response, t2, t1, e2, e1, run, int(nodes))


def _gauss_legendre(
    response: Response, t_lo: float, t_hi: float, e_lo: float, e_hi: float, run: _Run, nodes: int
) -> float:
    """Eq. 10 from ``t_lo`` to ``t_hi`` (``e_lo``, ``e_hi`` there) on the smooth pieces.

    A piece that begins close to a start from rest (or ends close to a turning point), but
    not on it, has a nearly singular integrand: it is cut at errors whose distances from the
    rest point grow geometrically (a graded mesh), so that every sub-piece is at least a
    sixty-fourth of its length away from the branch point.
    """
    cuts = _breaks(response)
    cuts = cuts[(cuts > run.t_a) & (cuts < run.t_b)]
    tb = np.r_[t_lo, cuts[(cuts > t_lo) & (cuts < t_hi)], t_hi]
    eb = np.asarray(response.e_at(tb), dtype=float)
    eb[0], eb[-1] = e_lo, e_hi
    s, w = np.polynomial.legendre.leggauss(nodes)
    rule = (0.5 * (s + 1.0), 0.5 * w)
    first_piece = not np.any(cuts <= t_lo)  # t_lo lies on the run's first smooth piece
    last_piece = run.turning and not np.any(cuts >= t_hi)
    order_a = _rest_order(response, run, cuts) if first_piece else 2
    total = 0.0
    for k in range(tb.size - 1):
        u, v, eu, ev = tb[k], tb[k + 1], eb[k], eb[k + 1]
        inner: list[float] = []
        if k == 0 and first_piece and u > run.t_a:
            inner += _graded(run.e_a, eu, ev)
        if k == tb.size - 2 and last_piece and v < run.t_b:
            inner += _graded(run.e_b, ev, eu)
        if not inner:
            order = order_a if u == run.t_a else 2
            total += _piece_area(response, u, v, eu, ev, order, rule, run.direction)
            continue
        e_in = np.unique(inner)[:: run.direction]  # in the order of the motion
        frac = (e_in - eu) / (ev - eu)
        t_in = _newton_times(
            response,
            e_in,
            np.full(e_in.size, u),
            np.full(e_in.size, v),
            u + (v - u) * frac,
            run.direction,
            v,
        )
        ts, es = np.r_[u, t_in, v], np.r_[eu, e_in, ev]
        for j in range(ts.size - 1):
            total += _piece_area(
                response, ts[j], ts[j + 1], es[j], es[j + 1], 2, rule, run.direction
            )
    return total


def _graded(e_rest: float, e_near: float, e_far: float) -> list[float]:
    """Errors between ``e_near`` and ``e_far`` at distances ``64^j d`` from ``e_rest``
    (``d = |e_near - e_rest|``), if ``e_near`` is within 1 % of the piece from the rest."""
    d, length = abs(e_near - e_rest), abs(e_far - e_near)
    if d == 0.0 or d >= 0.01 * length:
        return []
    sign = 1.0 if e_near > e_rest else -1.0
    out, dist = [], 64.0 * d
    while dist < d + length:
        out.append(e_rest + sign * dist)
        dist *= 64.0
    return out


def _piece_area(
    response: Response,
    u: float,
    v: float,
    eu: float,
    ev: float,
    order: int,
    rule: tuple[np.ndarray, np.ndarray],
    direction: int,
) -> float:
    """Gauss-Legendre quadrature of ``de / e'`` on one smooth piece ``[u, v]`` of the run."""
    s, w = rule
    span = ev - eu
    if order == 2:
        # e = e_u + span (3 s^2 - 2 s^3): de vanishes at both ends of the piece, which cancels
        # the 1/sqrt singularity of 1/e' at a start from rest or a turning point
        ramp = 3.0 * s**2 - 2.0 * s**3
        dramp = None
    else:
        # a rest of order r (e - e_u ~ t^r, plant of relative degree r): the regularised
        # incomplete beta function I_s(r, 2) vanishes to order r, and cancels (e - e_u)^(1/r - 1)
        ramp = betainc(order, 2, s)
        dramp = s ** (order - 1) * (1.0 - s) / beta_function(order, 2)
    e = eu + span * ramp
    lo, hi = np.full(s.size, u), np.full(s.size, v)
    t = _newton_times(response, e, lo, hi, lo + (hi - lo) * ramp, direction, v)
    edot = np.asarray(response.edot_at(t))
    if dramp is None:
        return float(np.sum(w * 6.0 * span * s * (1.0 - s) / edot))
    return float(np.sum(w * span * dramp / edot))


def _rest_order(response: Response, run: _Run, cuts: np.ndarray) -> int:
    """Order ``r`` of the zero of ``e - e_a`` at the start of the run (2 if not at rest).

    From rest, a plant of relative degree ``r`` gives ``e - e_a ~ c t^r``, so
    ``t e' / (e - e_a) -> r``; it is read at a thousandth of the first smooth piece.
    """
    end = float(cuts[0]) if cuts.size else run.t_b
    h = run.t_a + 1e-3 * (end - run.t_a)
    de = float(response.e_at(h)) - run.e_a
    if de == 0.0:
        return 2
    r = (h - run.t_a) * float(response.edot_at(h)) / de
    return int(min(max(round(r), 2), 8))


@dataclass(frozen=True)
class _Run:
    """The first monotone run of ``e``: ``[t_a, t_b]``, its ends' errors, its direction, and
    whether it ends at a turning point (else at ``t_end``)."""

    t_a: float
    t_b: float
    e_a: float
    e_b: float
    direction: int
    turning: bool


def _e_and_rate(response: Response, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(e_at(t), edot_at(t))`` for a 1-D array ``t``.

    A simulated :class:`Response` and a :class:`TimeOptimalResult` give both from one
    evaluation of the states (the very arrays, or expressions, of their ``e_at`` and
    ``edot_at``, so the bits are the same); any other response is asked twice.
    """
    if type(response) is Response:
        _, e, edot, _ = response._evaluate(t)
        return np.asarray(e, dtype=float), np.asarray(edot, dtype=float)
    if type(response) is TimeOptimalResult:
        e, edot = response._error_and_rate(t)
        return np.asarray(e, dtype=float), np.asarray(edot, dtype=float)
    return (
        np.asarray(response.e_at(t), dtype=float),
        np.asarray(response.edot_at(t), dtype=float),
    )


def _newton_times(
    response: Response,
    e: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    t: np.ndarray,
    direction: int,
    t_scale: float,
) -> np.ndarray:
    """Times ``t`` in the brackets ``[lo, hi]`` where the exact ``e(t)`` of ``response`` equals
    ``e`` (:func:`_bracketed_newton` on the response's e and e')."""
    if t.size == 0:
        return t
    return _bracketed_newton(lambda tt: _e_and_rate(response, tt), e, lo, hi, t, direction, t_scale)


def _bracketed_newton(
    e_and_rate,
    e: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    t: np.ndarray,
    direction: int,
    t_scale: float,
    iterations: int = 100,
) -> np.ndarray:
    """Times ``t`` in the brackets ``[lo, hi]`` where ``e(t)`` equals ``e``, all at once.

    ``e_and_rate(t)`` gives e and e' at the times ``t``; ``e`` is monotone on each bracket
    (rising for ``direction`` +1, falling for -1). Every node takes a Newton step at once, and a
    step that leaves its bracket is replaced by bisection. Stops when no node moves by more
    than ``1e-15 max(1, t_scale)`` (or after ``iterations`` steps).
    """
    tol = 1e-15 * max(1.0, float(t_scale))
    with np.errstate(divide="ignore", invalid="ignore"):  # e' = 0 at a rest: bisect there
        for _ in range(iterations):
            e_t, edot_t = e_and_rate(t)
            f = e_t - e
            lo = np.where(direction * f < 0, t, lo)
            hi = np.where(direction * f > 0, t, hi)
            tn = t - f / edot_t
            bad = ~((tn > lo) & (tn < hi))
            tn[bad] = 0.5 * (lo[bad] + hi[bad])
            done = np.max(np.abs(tn - t)) < tol
            t = tn
            if done:
                break
    return t


def run_times(response: Response, e: np.ndarray, t_a: float, t_b: float) -> np.ndarray:
    """Times on a monotone run ``[t_a, t_b]`` of ``e(t)`` where ``e`` takes the values ``e``.

    Vectorised and exact: each value is bracketed by the smooth piece (between switching
    instants) that holds it, started by regula falsi and refined by safeguarded Newton steps,
    all values at once. A value beyond an end of the run (by rounding) gets that end.

    Parameters
    ----------
    response : Response
        Any response of the library.
    e : array_like
        The errors, within ``[e(t_a), e(t_b)]``.
    t_a, t_b : float
        The run; ``e(t)`` must be monotone on it.

    Returns
    -------
    ndarray
        The times, one per error.

    References
    ----------
    Hopkins 1964, Eqs. 8-10 (the trajectory as a graph of ``e``).

    Examples
    --------
    >>> import control
    >>> from nlservo import Saturation, simulate
    >>> resp = simulate(control.tf([1], [1, 2.0, 0]), Saturation(0.5), r=1.0, t_end=15.0)
    >>> t = run_times(resp, [1.0, 0.5, 0.05], 0.0, 15.0)
    >>> bool(t[0] == 0.0 and abs(t[2] - resp.crossings(0.05, -1)[0]) < 1e-13)
    True
    """
    ea = np.atleast_1d(np.asarray(e, dtype=float))
    cuts = _breaks(response)
    tb = np.r_[t_a, cuts[(cuts > t_a) & (cuts < t_b)], t_b]
    eb = np.asarray(response.e_at(tb), dtype=float)
    if eb[-1] == eb[0]:
        return np.full(ea.size, float(t_a))
    direction = 1 if eb[-1] > eb[0] else -1
    k = np.clip(np.searchsorted(direction * eb, direction * ea, side="right") - 1, 0, tb.size - 2)
    e_lo, e_hi = eb[k], eb[k + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip(np.where(e_hi != e_lo, (ea - e_lo) / (e_hi - e_lo), 0.0), 0.0, 1.0)
    lo, hi = tb[k], tb[k + 1]
    t = lo + (hi - lo) * frac
    inner = (frac > 0.0) & (frac < 1.0)
    t[inner] = _newton_times(
        response, ea[inner], lo[inner], hi[inner], t[inner], direction, float(t_b)
    )
    return t


def _breaks(response: object) -> np.ndarray:
    """Sorted instants where ``e(t)`` is not analytic: the switchings of the response."""
    events = getattr(response, "events", None)
    if events is not None:  # the simulator's Response
        return np.sort(np.array([ev.time for ev in events], dtype=float))
    switch_times = getattr(response, "switch_times", None)
    if switch_times is not None:  # TimeOptimalResult: the reversals and the arrival
        return np.r_[np.asarray(switch_times, dtype=float), float(response.final_time)]
    parts = getattr(response, "parts", None)
    if parts is not None:  # ChainedResponse: the joints and each part's own switchings
        starts = np.asarray(response.starts, dtype=float)
        inner = [_breaks(p) + a for p, a in zip(parts, starts, strict=True)]
        return np.unique(np.concatenate([starts[1:], *inner]))
    return np.zeros(0)


def _crossing_on_run(response: Response, e: float, run: _Run) -> float:
    """The instant of the first monotone run where ``e(t) = e`` (its ends exactly)."""
    if e == run.e_a:
        return run.t_a
    if e == run.e_b:
        return run.t_b
    hits = np.asarray(response.crossings(e, run.direction), dtype=float)
    hits = hits[(hits > run.t_a) & (hits <= run.t_b)]
    if hits.size:
        return float(hits[0])
    return run.t_a if abs(e - run.e_a) <= abs(e - run.e_b) else run.t_b  # beyond an end


def _traversal_adaptive(response: Response, e1: float, e2: float, t_a: float, t_b: float) -> float:
    """Eq. 10 by adaptive quadrature in ``e``, each node's time by Brent's method."""
    span = e2 - e1

    def integrand(s: float) -> float:
        # e = e1 + span (3 s^2 - 2 s^3): de = 6 span s (1 - s) ds vanishes at both ends, which
        # cancels the 1/sqrt singularity of 1/(de/dt) at a start from rest or a turning point.
        e = e1 + span * (3.0 * s * s - 2.0 * s**3)
        t = _time_at(response, e, t_a, t_b)
        ed = float(response.edot_at(t))
        return 0.0 if ed == 0.0 else 6.0 * span * s * (1.0 - s) / ed

    value, _ = quad(integrand, 0.0, 1.0, limit=200, epsabs=1e-13, epsrel=1e-12)
    return float(value)


def _monotone_run(response: Response) -> tuple[float, float]:
    turns = response.crossings_of_rate(0.0, after=0.0)
    t_b = float(turns[0]) if turns.size else response.t_end
    return 0.0, t_b


def _time_at(response: Response, e: float, t_a: float, t_b: float) -> float:
    fa = float(response.e_at(t_a)) - e
    fb = float(response.e_at(t_b)) - e
    if fa == 0.0:
        return t_a
    if fb == 0.0:
        return t_b
    return brentq(lambda t: float(response.e_at(t)) - e, t_a, t_b, xtol=1e-15)
