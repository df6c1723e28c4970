"""The error on one linear segment in closed form: its values, turning points and crossings.

On a segment the loop is ``x' = M x + b`` and the error ``e = e_b - c x``. For a second-order
loop the error rate ``w = e'`` obeys ``w'' = T w' - D w`` (``T``, ``D`` the trace and
determinant of ``M``), so with ``sigma = T / 2`` and ``kappa^2 = sigma^2 - D``

    e'(tau) = exp(sigma tau) (alpha C(tau) + beta S(tau)),

with ``C = cosh(kappa tau)``, ``S = sinh(kappa tau) / kappa`` (``cos``, ``sin / omega`` for
complex poles, ``1``, ``tau`` for a double pole): one formula, continuous through critical
damping. Its zeros, the turning points of ``e``, follow in closed form (``tanh(kappa tau) =
-alpha kappa / beta``, or ``tau_k = (k pi - psi) / omega``), and between consecutive turning
points ``e`` is monotone: every crossing of a level is bracketed in advance by the piece it lies
in, and is refined by Newton's method on the closed form to the last digits. ``e`` itself is
``e_eq + exp(sigma tau)(p C + q S)`` about the equilibrium, or, for a loop with a (near-)zero
pole such as a saturated servo with an integrator, ``e(0) + sum_i a_i (exp(lambda_i tau) - 1) /
lambda_i`` (``expm1``: exact through ``lambda = 0``).

Every closed form is checked against the engine's Taylor flow at the segment's end; a loop of
another order, or a closed form that fails the check (a badly conditioned pole pair), falls back
to the Taylor flow with a grid search for the turning points.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    "SegmentForm",
    "TaylorForm",
    "agrees_with_flow",
    "closed_form",
    "first_nonnegative",
    "piece_guess",
    "sign_change_root",
]

_EPS = float(np.finfo(float).eps)
_CHECK_RTOL = 1e-11  # closed form against the Taylor flow, relative to the error's scale


class SegmentForm:
    """``e`` on ``[0, span]`` of one segment, as pure-Python float functions of the offset."""

    span: float

    def e(self, tau: float) -> float:
        """The error at offset ``tau``."""
        raise NotImplementedError

    def e_rate(self, tau: float) -> tuple[float, float]:
        """``(e, e')`` at offset ``tau``."""
        raise NotImplementedError

    def rate_accel(self, tau: float) -> tuple[float, float]:
        """``(e', e'')`` at offset ``tau``."""
        raise NotImplementedError

    def turning_points(self) -> list[float]:
        """Offsets in ``(0, span)`` where ``e'`` changes sign, increasing."""
        raise NotImplementedError


class TaylorForm(SegmentForm):
    """The engine's Taylor flow (any order), with turning points found by the caller.

    ``turning=None`` leaves them unknown (the values are still available): asking for them
    then is an error, not an empty list.
    """

    def __init__(
        self,
        flow,
        e_b: float,
        c: np.ndarray,
        x0: np.ndarray,
        span: float,
        turning: Sequence[float] | None,
    ) -> None:
        self.flow, self.e_b, self.c, self.x0, self.span = flow, float(e_b), c, x0, float(span)
        self._turning = None if turning is None else [float(t) for t in turning]
        self._output = flow.output_fn(x0, c)

    def e(self, tau: float) -> float:
        return self.e_b - self._output(tau)[0]

    def e_rate(self, tau: float) -> tuple[float, float]:
        y, yd = self._output(tau)
        return self.e_b - y, -yd

    def rate_accel(self, tau: float) -> tuple[float, float]:  # pragma: no cover - unused
        raise NotImplementedError

    def turning_points(self) -> list[float]:
        if self._turning is None:
            raise RuntimeError("the turning points of this TaylorForm were not given")
        return list(self._turning)


class _Second(SegmentForm):
    """Common part of the second-order closed forms: ``e' = E (alpha C + beta S)``."""

    sigma: float
    k2: float  # kappa^2 (< 0 for complex poles)
    alpha: float
    beta: float

    def _ecs(self, tau: float) -> tuple[float, float]:
        """``(exp(sigma tau) C(tau), exp(sigma tau) S(tau))``, without overflow or cancellation."""
        k2, s = self.k2, self.sigma
        if k2 < 0.0:
            w = self._omega
            ex = math.exp(s * tau)
            return ex * math.cos(w * tau), ex * math.sin(w * tau) / w
        if k2 == 0.0:
            ex = math.exp(s * tau)
            return ex, ex * tau
        k = self._kappa
        if k * tau <= 1.0:
            ex = math.exp(s * tau)
            return ex * math.cosh(k * tau), ex * math.sinh(k * tau) / k
        hp, hm = 0.5 * math.exp((s + k) * tau), 0.5 * math.exp((s - k) * tau)
        return hp + hm, (hp - hm) / k

    def _ecs_array(self, tau: np.ndarray) -> np.ndarray:
        """:meth:`_ecs` on an array of offsets (numpy's exponentials, the same formulas), as
        the rows of one (2, len(tau)) array."""
        k2, s = self.k2, self.sigma
        out = np.empty((2, tau.size))
        ec, es = out[0], out[1]
        with np.errstate(under="ignore"):
            if k2 < 0.0:
                w = self._omega
                wt = w * tau
                ex = np.exp(s * tau)
                np.multiply(ex, np.cos(wt), out=ec)
                np.multiply(ex, np.sin(wt), out=es)
                es /= w
                return out
            if k2 == 0.0:
                np.exp(s * tau, out=ec)
                np.multiply(ec, tau, out=es)
                return out
            k = self._kappa
            near = k * tau <= 1.0
            if near.all():
                ex = np.exp(s * tau)
                np.multiply(ex, np.cosh(k * tau), out=ec)
                np.multiply(ex, np.sinh(k * tau), out=es)
                es /= k
                return out
            tn = np.where(near, tau, 0.0)
            ex = np.exp(s * tn)
            hp, hm = 0.5 * np.exp((s + k) * tau), 0.5 * np.exp((s - k) * tau)
            ec[:] = np.where(near, ex * np.cosh(k * tn), hp + hm)
            es[:] = np.where(near, ex * np.sinh(k * tn) / k, (hp - hm) / k)
            return out

    def with_span(self, span: float) -> _Second:
        """The same closed form on ``[0, span]`` (``span`` at most the current one: a segment
        cut short by its switching)."""
        out = object.__new__(type(self))  # a shallow copy (copy.copy, without its protocol)
        out.__dict__.update(self.__dict__)
        out.span = float(span)
        # the turning points are the zeros of e' in (0, span): those of the longer span
        # before the new end (a zero found there is one to rounding, whatever the bracket)
        out._turning = [t for t in self.turning_points() if t < out.span]
        return out

    def states(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The states ``x`` and their rates ``x'`` at the offsets ``tau``, shapes (len, 2).

        ``x' = exp(M tau) f0 = E (C f0 + S (M - sigma) f0)`` and ``x`` from it (about the
        equilibrium, or by the ``phi`` integrals of the two exponentials): the closed form of
        the whole state, vectorised, for the response's output grid.
        """
        raise NotImplementedError

    def _init_modes(self, sigma: float, k2: float) -> None:
        self.sigma, self.k2 = sigma, k2
        self._omega = math.sqrt(-k2) if k2 < 0 else 0.0
        self._kappa = math.sqrt(k2) if k2 > 0 else 0.0

    def rate_accel(self, tau: float) -> tuple[float, float]:
        ec, es = self._ecs(tau)
        a, b, s = self.alpha, self.beta, self.sigma
        return a * ec + b * es, (s * a + b) * ec + (s * b + self.k2 * a) * es

    def _candidates(self) -> list[tuple[float, float, float]]:
        """Zeros of ``alpha C + beta S`` in ``(0, span)`` as ``(guess, lo, hi)`` brackets."""
        a, b, span = self.alpha, self.beta, self.span
        if a == 0.0 and b == 0.0:
            return []
        if self.k2 < 0.0:
            w = self._omega
            psi = math.atan2(a * w, b)  # a cos(w t) + (b / w) sin(w t) = R sin(w t + psi)
            half = 0.5 * math.pi / w
            out = []
            k = math.floor(psi / math.pi)
            while True:
                t = (k * math.pi - psi) / w
                if t >= span + half:
                    break
                if t > -half:
                    out.append((t, max(0.0, t - half), min(span, t + half)))
                k += 1
            return out
        if b == 0.0:
            return []
        if self.k2 == 0.0:
            t = -a / b
        else:
            q = -a * self._kappa / b
            if not 0.0 < q < 1.0:
                return []
            t = math.atanh(q) / self._kappa
        return [(t, 0.0, span)] if 0.0 < t < span * (1 + 1e-9) + 1e-300 else []

    def _oriented(self) -> dict[float, float]:
        """For complex poles, ``e' = R E sin(w t + psi)`` (``E = exp(sigma t)``): at the ends
        of a candidate's full bracket ``t_k -+ pi / (2 w)`` the sine is ``-+(-1)^k``, so
        ``e'`` there is ``-+(-1)^k R E``, of a sign rounding cannot flip while ``R E`` is a
        normal number. ``{guess: orientation}`` of the candidates whose bracket lies inside
        ``[0, span]`` (the others are checked by evaluation)."""
        a, b, span = self.alpha, self.beta, self.span
        w = self._omega
        psi = math.atan2(a * w, b)
        half = 0.5 * math.pi / w
        amp = math.hypot(a, b / w)
        out = {}
        k = math.floor(psi / math.pi)
        while True:
            t = (k * math.pi - psi) / w
            if t >= span + half:
                break
            lo, hi = t - half, t + half
            expo = min(self.sigma * lo, self.sigma * hi)
            if lo >= 0.0 and hi <= span and expo < 700.0 and amp * math.exp(expo) > 1e-290:
                out[t] = 1.0 if k % 2 == 0 else -1.0
            k += 1
        return out

    def turning_points(self) -> list[float]:
        cached = self.__dict__.get("_turning")
        if cached is None:
            cached = self._turning = self._find_turning_points()
        return list(cached)

    def _find_turning_points(self) -> list[float]:
        out = []
        oriented = self._oriented() if self.k2 < 0.0 else {}
        for guess, lo, hi in self._candidates():
            if hi <= lo:
                continue
            sgn = oriented.get(guess)
            if sgn is not None:  # the bracket's end signs are known: e' = +-R E there

                def f(t: float, _s: float = sgn) -> tuple[float, float]:
                    v, vd = self.rate_accel(t)
                    return _s * v, _s * vd

                t = first_nonnegative(f, lo, hi, guess)
            else:
                t = sign_change_root(self.rate_accel, lo, hi, guess)
            if t is not None and 0.0 < t < self.span and (not out or t > out[-1]):
                out.append(t)
        return out


class _AboutEquilibrium(_Second):
    """``e = e_eq + E (p C + q S)``: poles bounded away from zero."""

    def __init__(self, span, sigma, k2, e_eq, p, q) -> None:
        self.span = span
        self._init_modes(sigma, k2)
        self.e_eq, self.p, self.q = e_eq, p, q
        self.alpha = sigma * p + q
        self.beta = sigma * q + k2 * p

    def e(self, tau: float) -> float:
        ec, es = self._ecs(tau)
        return self.e_eq + (self.p * ec + self.q * es)

    def e_rate(self, tau: float) -> tuple[float, float]:
        ec, es = self._ecs(tau)
        return self.e_eq + (self.p * ec + self.q * es), self.alpha * ec + self.beta * es

    def e_derivs(self, tau: float) -> tuple[float, float, float]:
        """``(e, e', e'')`` at offset ``tau`` (one evaluation of the modes)."""
        ec, es = self._ecs(tau)
        a, b, s = self.alpha, self.beta, self.sigma
        return (
            self.e_eq + (self.p * ec + self.q * es),
            a * ec + b * es,
            (s * a + b) * ec + (s * b + self.k2 * a) * es,
        )

    def states(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        E = self._ecs_array(np.asarray(tau, dtype=float)).T  # columns E C, E S
        xe0, xe1, p0, p1, q0, q1, f0, f1, g0, g1 = self._state
        x = E @ np.array([[p0, p1], [q0, q1]])
        x += (xe0, xe1)
        return x, E @ np.array([[f0, f1], [g0, g1]])


class _TwoExponentials(_Second):
    """``e = e(0) + a_s phi(lambda_s) + a_b phi(lambda_b)``, ``phi = (exp(lambda tau) - 1) /
    lambda``: real poles of very different size (one at or near zero, an integrator)."""

    def __init__(self, span, sigma, k2, e0, lam_s, lam_b, y0, y1) -> None:
        self.span = span
        self._init_modes(sigma, k2)
        self.e0, self.lam_s, self.lam_b = e0, lam_s, lam_b
        self.a_b = (y1 - lam_s * y0) / (lam_b - lam_s)
        self.a_s = y0 - self.a_b
        self.alpha, self.beta = y0, y1 - sigma * y0

    def _phi(self, lam: float, tau: float) -> float:
        return tau if lam == 0.0 else math.expm1(lam * tau) / lam

    def e(self, tau: float) -> float:
        return self.e0 + (
            self.a_s * self._phi(self.lam_s, tau) + self.a_b * self._phi(self.lam_b, tau)
        )

    def e_rate(self, tau: float) -> tuple[float, float]:
        es, eb = math.exp(self.lam_s * tau), math.exp(self.lam_b * tau)
        e = self.e0 + (
            self.a_s * self._phi(self.lam_s, tau) + self.a_b * self._phi(self.lam_b, tau)
        )
        return e, self.a_s * es + self.a_b * eb

    def e_derivs(self, tau: float) -> tuple[float, float, float]:
        """``(e, e', e'')`` at offset ``tau``."""
        a_s, a_b = self.a_s, self.a_b
        es, eb = math.exp(self.lam_s * tau), math.exp(self.lam_b * tau)
        e = self.e0 + (a_s * self._phi(self.lam_s, tau) + a_b * self._phi(self.lam_b, tau))
        return e, a_s * es + a_b * eb, a_s * self.lam_s * es + a_b * self.lam_b * eb

    def rate_accel(self, tau: float) -> tuple[float, float]:
        es, eb = math.exp(self.lam_s * tau), math.exp(self.lam_b * tau)
        return (
            self.a_s * es + self.a_b * eb,
            self.a_s * self.lam_s * es + self.a_b * self.lam_b * eb,
        )

    def states(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tau = np.asarray(tau, dtype=float)
        x00, x01, ps0, ps1, pb0, pb1 = self._state
        lam_s, lam_b = self.lam_s, self.lam_b
        phi = np.empty((2, tau.size))  # rows phi_s, phi_b
        ex = np.empty((2, tau.size))  # rows exp(lam_s tau), exp(lam_b tau)
        with np.errstate(under="ignore"):
            # exp = expm1 + 1 (one rounding from the accurate expm1): one pass per mode
            for i, lam in enumerate((lam_s, lam_b)):
                if lam == 0.0:  # an integrator: phi = tau, exp(0) = 1
                    phi[i] = tau
                    ex[i] = 1.0
                else:
                    np.expm1(lam * tau, out=ex[i])
                    np.divide(ex[i], lam, out=phi[i])
                    ex[i] += 1.0
        P = np.array([[ps0, ps1], [pb0, pb1]])
        x = phi.T @ P
        x += (x00, x01)
        return x, ex.T @ P

    def _candidates(self) -> list[tuple[float, float, float]]:
        if self.a_b == 0.0 or self.a_s == 0.0:
            return []
        ratio = -self.a_s / self.a_b  # exp((lam_b - lam_s) tau) = ratio
        if not ratio > 0.0:
            return []
        t = math.log(ratio) / (self.lam_b - self.lam_s)
        return [(t, 0.0, self.span)] if 0.0 < t < self.span * (1 + 1e-9) + 1e-300 else []


def closed_form(
    flow, e_b: float, c: np.ndarray, x0: np.ndarray, span: float, check: bool = True
) -> SegmentForm | None:
    """The closed form of ``e = e_b - c x`` along ``flow`` from ``x0`` over ``[0, span]``.

    None for a loop that is not of second order, or where the closed form does not reproduce
    the Taylor flow at the segment's end to ``1e-11`` of the error's scale. With ``check``
    False that test is left to the caller (:func:`agrees_with_flow`, at the offset where the
    caller stops using the form: the simulator's switching search checks at the switching
    instant it finds).
    """
    if flow.n != 2 or not span > 0:
        return None
    (m00, m01), (m10, m11) = flow.M.tolist()
    b0, b1 = flow.b.tolist()
    c0, c1 = c.tolist()
    x00, x01 = x0.tolist()
    T, D = m00 + m11, m00 * m11 - m01 * m10
    sigma = 0.5 * T
    k2 = sigma * sigma - D
    v0, v1 = m00 * x00 + m01 * x01 + b0, m10 * x00 + m11 * x01 + b1  # x'(0)
    e0 = e_b - (c0 * x00 + c1 * x01)
    y0 = -(c0 * v0 + c1 * v1)  # e'(0)
    form: _Second | None = None
    if k2 > 0.0:
        kappa = math.sqrt(k2)
        lam_b = sigma + math.copysign(kappa, sigma)
        lam_s = D / lam_b if lam_b != 0.0 else 0.0
        if lam_b != 0.0 and abs(lam_s) < abs(lam_b) / 16:
            w0, w1 = m00 * v0 + m01 * v1, m10 * v0 + m11 * v1  # x''(0) = M x'(0)
            y1 = -(c0 * w0 + c1 * w1)  # e''(0)
            form = _TwoExponentials(span, sigma, k2, e0, lam_s, lam_b, y0, y1)
            # the state: x = x0 + phi_s P_s f0 + phi_b P_b f0, P_b = (M - lam_s) / (lam_b - lam_s)
            pb0, pb1 = (w0 - lam_s * v0) / (lam_b - lam_s), (w1 - lam_s * v1) / (lam_b - lam_s)
            form._state = (x00, x01, v0 - pb0, v1 - pb1, pb0, pb1)
    if (
        form is None
        and D != 0.0
        and (k2 <= 0.0 or abs(D) >= (abs(sigma) + math.sqrt(k2)) ** 2 / 16)
    ):
        # x_eq = -M^{-1} b by the adjugate
        xe0 = -(m11 * b0 - m01 * b1) / D
        xe1 = -(-m10 * b0 + m00 * b1) / D
        e_eq = e_b - (c0 * xe0 + c1 * xe1)
        p = e0 - e_eq
        form = _AboutEquilibrium(span, sigma, k2, e_eq, p, y0 - sigma * p)
        # the state: x = x_eq + E (C P + S N P), P = x0 - x_eq, N = M - sigma (N^2 = k2),
        # and its rate x' = E (C f + S N f), f = M x0 + b = M P
        p0, p1 = x00 - xe0, x01 - xe1
        q0, q1 = (m00 - sigma) * p0 + m01 * p1, m10 * p0 + (m11 - sigma) * p1
        g0, g1 = (m00 - sigma) * v0 + m01 * v1, m10 * v0 + (m11 - sigma) * v1
        form._state = (xe0, xe1, p0, p1, q0, q1, v0, v1, g0, g1)
    if form is None:
        return None
    form._start = (e0, y0)
    if check and not agrees_with_flow(form, flow, e_b, c, x0, span):
        return None
    return form


def agrees_with_flow(
    form: SegmentForm,
    flow,
    e_b: float,
    c: np.ndarray,
    x0: np.ndarray,
    tau: float,
    output: Callable[[float], tuple[float, float]] | None = None,
) -> bool:
    """Whether ``form`` reproduces the Taylor flow's ``e`` and ``e'`` at offset ``tau`` to
    ``1e-11`` of their scales (the check :func:`closed_form` makes at the segment's end).

    ``output``, if given, is ``flow.output_fn(x0, c)`` (the same values as
    ``flow.output_at(x0, c, .)``, with its anchors already computed).
    """
    y, yd = output(tau) if output is not None else flow.output_at(x0, c, tau)
    e_end, ed_end = e_b - y, -yd
    e0, y0 = form._start  # type: ignore[attr-defined]
    got_e, got_ed = form.e_rate(tau)
    scale = max(1.0, abs(e0), abs(e_end), abs(e_b))
    rate_scale = max(1.0, abs(y0), abs(ed_end))
    return (
        abs(got_e - e_end) <= _CHECK_RTOL * scale
        and abs(got_ed - ed_end) <= _CHECK_RTOL * rate_scale
    )


def piece_guess(a: float, b: float, s_a: float, s_b: float, turn_a: bool, turn_b: bool) -> float:
    """A starting point for the root of ``s`` on a monotone piece ``[a, b]`` with
    ``s(a) < 0 <= s(b)``, from the shape the piece's ends imply: between two turning points
    (``s' = 0`` at both ends) a half cosine, ``s = m - h cos(pi u)``; with one turning point
    a parabola with its vertex there; else a straight line (regula falsi). Only a guess: the
    root is refined on ``s`` itself."""
    span, f = b - a, -s_a / (s_b - s_a)  # f in (0, 1]
    if turn_a and turn_b:
        u = math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * f))) / math.pi
    elif turn_b:
        u = 1.0 - math.sqrt(1.0 - f)
    elif turn_a:
        u = math.sqrt(f)
    else:
        u = f
    return a + span * u


def sign_change_root(
    f: Callable[[float], tuple[float, float]], lo: float, hi: float, guess: float
) -> float | None:
    """The zero of ``f`` in ``[lo, hi]`` where it changes sign, to rounding; None if the ends
    do not bracket one. ``f(t) -> (value, derivative)``; Newton from ``guess``, kept inside
    the bracket by bisection."""
    f_lo, f_hi = f(lo)[0], f(hi)[0]
    if f_lo == 0.0 or f_hi == 0.0 or (f_lo > 0) == (f_hi > 0):
        return None
    sgn = 1.0 if f_hi > 0 else -1.0  # orient: negative below the zero, positive above
    return first_nonnegative(lambda t: tuple(sgn * v for v in f(t)), lo, hi, guess)


def first_nonnegative(
    f: Callable[[float], tuple[float, float]], lo: float, hi: float, guess: float | None = None
) -> float:
    """Root of ``s`` in ``[lo, hi]`` with ``s(lo) < 0 <= s(hi)``, to rounding: the float where
    ``s`` turns non-negative (or its predecessor if ``s`` is at rounding level there).

    ``f(t) -> (s, s')``, or ``(s, s', s'')``; safeguarded Newton's method (Halley's, cubically
    convergent, given ``s''``) from ``guess`` (default: the middle of the bracket, which for
    a monotone piece ending at a turning point, where ``s' = 0``, is safer than an end),
    kept inside the bracket by bisection.
    """
    lo, hi = float(lo), float(hi)
    t = 0.5 * (lo + hi) if guess is None or not lo <= guess <= hi else float(guess)
    v = f(t)
    halley = len(v) == 3
    s_t, sd_t = v[0], v[1]
    for _ in range(200):
        if s_t >= 0.0:
            hi = t
        else:
            lo = t
        if hi - lo <= 4 * _EPS * max(1.0, abs(hi)):
            break
        if sd_t == 0.0:
            t_new = 0.5 * (lo + hi)
        elif halley:
            den = 2.0 * sd_t * sd_t - s_t * v[2]
            t_new = t - 2.0 * s_t * sd_t / den if den != 0.0 else t - s_t / sd_t
        else:
            t_new = t - s_t / sd_t
        if abs(t_new - t) <= 4 * _EPS * max(1.0, abs(t)):
            if s_t >= 0.0:
                return t
            t_up = math.nextafter(t, math.inf)
            return t_up if f(t_up)[0] >= 0.0 else t
        if not (lo < t_new < hi):
            t_new = 0.5 * (lo + hi)
        t = t_new
        v = f(t)
        s_t, sd_t = v[0], v[1]
        if s_t == 0.0:
            return t
    return hi
