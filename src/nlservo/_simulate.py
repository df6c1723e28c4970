"""Exact simulation of a unity-feedback loop with a piecewise-linear element.

The loop is ``e = r - c``, ``u = N(e)``, ``c = G u`` with a proper LTI plant
``x' = A x + B u``, ``c = C x + D u`` and a constant reference ``r``. On a branch of the element,
``u = k e + u0``, the algebraic loop solves to ``e = a (r - D u0 - C x)`` with
``a = 1 / (1 + D k)`` (``a = 1`` for a strictly proper plant), and the loop is the affine system

    x' = (A - a k B C) x + a B (k r + u0),

solved in closed form (``AffineFlow``). The switching instants, where ``e`` crosses a threshold
of the current branch in the given direction, are bracketed on a grid fine compared with the
branch's fastest mode and refined with Brent's method to about 1e-15 absolute; a threshold
touched tangentially (a grazing contact) is found through the extremum of ``e`` between grid
points. A sliding mode (the element would switch back at once, for ever) or a Zeno
accumulation of switchings is detected and reported by :class:`ChatteringError`.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ._elements import Element
from ._lti import AffineFlow, StateSpaceData, as_state_space
from ._metrics import ResponseBase, SteadyOscillation, detect_oscillation
from ._response import merge_times
from ._segment_form import (
    SegmentForm,
    TaylorForm,
    agrees_with_flow,
    closed_form,
    first_nonnegative,
    piece_guess,
)
from ._types import Plant
from ._validate import finite

__all__ = [
    "ChatteringError",
    "DivergenceError",
    "Event",
    "Segment",
    "Response",
    "simulate",
    "SwitchLimitError",
]

_CHUNK = 32  # grid points evaluated per batch while searching for a switching instant
_XTOL = 1e-15
_EPS = float(np.finfo(float).eps)


class ChatteringError(RuntimeError):
    """The loop enters a sliding mode or a Zeno accumulation of switchings."""


class SwitchLimitError(RuntimeError):
    """A run reached its ``max_switches`` safety limit before ``t_end``.

    Not a :class:`ChatteringError` (deliberately not a subclass): a long run of a steady limit
    cycle is legitimate, and code that reads ``ChatteringError`` as "the ideal loop slides or
    accumulates switchings" must not take this for it. Raise ``max_switches`` or shorten
    ``t_end``.
    """


class DivergenceError(RuntimeError):
    """The loop's response grows without bound (an unstable mode on the branch it ends on).

    ``branch`` and ``eigenvalue`` name the branch and its unstable closed-loop mode; ``time`` is
    where the growth was detected.
    """

    def __init__(self, message: str, *, branch: str, eigenvalue: complex, time: float) -> None:
        super().__init__(message)
        self.branch = branch
        self.eigenvalue = eigenvalue
        self.time = time


@dataclass(frozen=True)
class Event:
    """A switching of the element: at ``time`` it leaves ``source`` for ``target``."""

    time: float
    x: np.ndarray
    e: float
    edot: float
    kind: str
    source: str
    target: str


@dataclass(frozen=True)
class Segment:
    """A time interval ``[t0, t1]`` spent on one branch, with its exact flow."""

    t0: float
    t1: float
    x0: np.ndarray
    branch: str
    flow: AffineFlow
    gain: float
    offset: float
    # the segment's closed form (second order), when the switching search used one
    _form: SegmentForm | None = field(default=None, repr=False, compare=False)

    def states(self, t: np.ndarray) -> np.ndarray:
        return self.flow.states(self.x0, np.asarray(t, dtype=float) - self.t0)


# Flows depend only on (M, b); loops that share a branch (the saturated branches of the
# compensated and the uncompensated servo, the runs of a design search) share its flow.
_FLOW_CACHE: dict[tuple[int, bytes, bytes], AffineFlow] = {}


class _Loop:
    """The closed loop on each branch of the element."""

    def __init__(self, ss: StateSpaceData, element: Element, r: float) -> None:
        self.ss = ss
        self.element = element
        self.r = r
        self._flows: dict[str, AffineFlow] = {}
        self._outputs: dict[str, tuple[float, np.ndarray]] = {}

    def _alpha(self, branch: str) -> float:
        """``1 / (1 + D k)``: the algebraic loop through a feedthrough D on gain k."""
        D = self.ss.D
        if D == 0.0:
            return 1.0
        k = self.element.branches[branch].gain
        den = 1.0 + D * k
        if abs(den) < 1e-12 * max(1.0, abs(D * k)):
            raise ValueError(
                f"the loop has no solution on branch {branch!r}: 1 + D*gain = 0 for the plant's "
                f"feedthrough D = {D:.6g} and the branch gain {k:.6g} (the algebraic loop "
                "e = r - C x - D u is singular); the plant needs 1 + D*gain != 0 on every branch"
            )
        return 1.0 / den

    def output(self, branch: str) -> tuple[float, np.ndarray]:
        """``(e0, c)`` with ``e = e0 - c @ x`` on ``branch`` (the solved algebraic loop)."""
        if branch not in self._outputs:
            a = self._alpha(branch)
            u0 = self.element.branches[branch].offset
            self._outputs[branch] = (a * (self.r - self.ss.D * u0), a * self.ss.C)
        return self._outputs[branch]

    def flow(self, branch: str) -> AffineFlow:
        if branch not in self._flows:
            br = self.element.branches[branch]
            a = self._alpha(branch)
            # the flow depends on the plant and on the products below only: remembered per
            # plant (its StateSpaceData, cached per plant object), the matrices built once
            memo = self.ss.__dict__.get("_flow_memo")
            if memo is None:
                memo = {}
                object.__setattr__(self.ss, "_flow_memo", memo)
            mkey = (a * br.gain, a * (br.gain * self.r + br.offset))
            hit = memo.get(mkey)
            if hit is not None:
                self._flows[branch] = hit
                return hit
            A, B, C = self.ss.A, self.ss.B, self.ss.C
            M = A - (a * br.gain) * np.outer(B, C)
            b = B * (a * (br.gain * self.r + br.offset))
            key = (M.shape[0], M.tobytes(), b.tobytes())
            flow = _FLOW_CACHE.get(key)
            if flow is None:
                if len(_FLOW_CACHE) > 512:
                    _FLOW_CACHE.clear()
                flow = _FLOW_CACHE[key] = AffineFlow(M, b)
            if len(memo) > 64:
                memo.clear()
            memo[mkey] = self._flows[branch] = flow
        return self._flows[branch]

    def e(self, x: np.ndarray, branch: str) -> np.ndarray:
        e0, c = self.output(branch)
        return e0 - x @ c

    def edot(self, flow: AffineFlow, x: np.ndarray, branch: str) -> np.ndarray:
        return -(flow.derivative(x) @ self.output(branch)[1])

    def scan_step(self, flow: AffineFlow, span: float, tau0: float = 0.0) -> float:
        """Grid step for the crossing search from offset ``tau0`` on: fine compared with the
        fastest mode that is still alive there. A mode with ``Re(lambda) tau0 < -50`` has
        decayed by e^-50 (2e-22) since the segment began and cannot shape ``e`` any more,
        so a stiff plant (poles spread over decades) is scanned finely only at the start of
        each segment."""
        lam = flow.eigenvalues
        if tau0 > 0 and lam.size:
            live = lam[lam.real * tau0 > -50.0]
            rho = float(np.max(np.abs(live))) if live.size else 0.0
        else:
            rho = flow.spectral_radius
        h = span / 8 if rho == 0 else min(0.5 / rho, span / 8)
        return max(h, span * 1e-9, 1e-300)


def _first_crossing(
    g: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    tau_max: float,
    h: float,
    *,
    immediate_ok: bool,
    restart: bool = False,
    t_start: float = 0.0,
    g_scalar: Callable[[float], tuple[float, float]] | None = None,
    start_derivs: Iterable[tuple[float, float]] | None = None,
    start_tol: float | None = None,
) -> float | None:
    """First ``tau`` in [0, tau_max] where ``s(tau)`` crosses from negative to >= 0.

    ``g(tau_array)`` returns ``(s, s_dot, s_ddot)`` on a batch of offsets. A start on the threshold
    (``|s(0)|`` at rounding level, or ``restart``) counts as the positive side: the function
    must first go negative. With ``immediate_ok`` a start on the threshold moving into the
    crossing returns 0.0 (the caller switches at once). A crossing between grid points that
    returns before the next point is found through the extremum of ``s`` (a root of
    ``s_dot``): grazing contacts are not missed. ``g_scalar(tau) -> (s, s_dot)``, if given,
    is a faster evaluation at one offset for the root refinement.

    ``start_derivs``, if given, are ``(s^(k)(0), scale_k)`` for k = 1, 2, ...: on the threshold
    at the start, the first derivative that is non-zero (beyond 1e-12 of its scale) decides
    the direction (the Taylor expansion of ``s`` at a contact of any order), not ``s_dot``
    alone: a relay starting on its threshold on a plant of relative degree three has
    ``s' = s'' = 0`` there. ``start_tol`` replaces the rounding tolerance that decides whether
    ``s(0)`` is on the threshold.
    """

    one = getattr(g, "one", None)  # g at one offset, without the batch (the same values)

    def at(tau: float, first: int) -> tuple[float, float]:
        if one is not None:
            v = one(tau)
            return float(v[first]), float(v[first + 1])
        v = g(np.array([tau]))
        return float(v[first][0]), float(v[first + 1][0])

    scalar = g_scalar if g_scalar is not None else (lambda tau: at(tau, 0))

    def s_only(tau: float) -> float:
        return scalar(tau)[0]

    def root(a: float, b: float) -> float:  # s from negative to >= 0
        return _newton_bracketed(scalar, a, b)

    def rate_root(a: float, b: float, sign: float) -> float:  # sign * s' from - to +
        return _newton_bracketed(lambda t: tuple(sign * v for v in at(t, 1)), a, b)

    # A search resumed at t_start > 0 continues one that found s < 0 up to there.
    t_lo = t_start
    first = t_start == 0.0
    while t_lo < tau_max:
        taus = t_lo + h * np.arange(_CHUNK + 1)
        if taus[-1] >= tau_max:
            taus = np.append(taus[taus < tau_max], tau_max)
        s, sd, _ = g(taus)
        if first:
            first = False
            tol = 1e-12 * max(1.0, float(np.max(np.abs(s)))) if start_tol is None else start_tol
            on_threshold = restart or abs(s[0]) <= tol
            if on_threshold:
                if start_derivs is not None:
                    lead = next((d for d, sc in start_derivs if abs(d) > 1e-12 * sc), 0.0)
                    if immediate_ok and lead > 0.0:
                        return 0.0
                elif immediate_ok and sd[0] > 1e-12 * max(1.0, float(np.max(np.abs(sd)))):
                    return 0.0
                s = s.copy()
                s[0] = max(s[0], 0.0)
        tau = _scan_cells(taus, s, sd, root, rate_root, s_only)
        if tau is not None:
            return tau
        t_lo = float(taus[-1])
    return None


def _scan_cells(
    taus: np.ndarray,
    s: np.ndarray,
    sd: np.ndarray,
    root: Callable[[float, float], float],
    rate_root: Callable[[float, float, float], float],
    s_only: Callable[[float], float],
) -> float | None:
    """The first crossing of ``s`` from negative to >= 0 between the grid points ``taus``.

    Cell by cell, as :func:`_first_crossing` describes; the cells that cannot hold a crossing
    are ruled out by array tests, and only the rest (a sign change, a rise from the
    threshold through a minimum, an interior maximum whose tangent lines reach the threshold)
    are examined in order, so the answer is the one of the cell-by-cell loop.
    """
    s0, s1, d0, d1 = s[:-1], s[1:], sd[:-1], sd[1:]
    neg0, pos1 = ~(s0 >= 0.0), s1 >= 0.0  # (a NaN reads as negative, as in the loop)
    dip = ~neg0 & pos1 & (d0 < 0.0) & (d1 > 0.0)  # on the threshold, dipping below it
    cross = neg0 & pos1
    hump = neg0 & ~pos1 & (d0 > 0.0) & (d1 < 0.0)
    if np.any(hump):
        # An interior maximum can reach the threshold only if the tangent lines at the two
        # ends (an upper bound near a maximum, where s is concave) do.
        a, b = taus[:-1], taus[1:]
        with np.errstate(divide="ignore", invalid="ignore"):
            tau_x = (s1 - s0 + d0 * a - d1 * b) / (d0 - d1)
            hump &= ~(s0 + d0 * (tau_x - a) < 0.0)
    cand = np.flatnonzero(dip | cross | hump)
    for k in cand.tolist():
        a, b = float(taus[k]), float(taus[k + 1])
        if dip[k]:
            m = rate_root(a, b, 1.0)
            if s_only(m) < 0.0:
                return root(m, b)
        elif cross[k]:
            return root(a, b)
        else:
            m = rate_root(a, b, -1.0)
            if s_only(m) >= 0.0:
                return root(a, m)
    return None


_MODAL_BLOCK = 512  # grid points per first block of the modal search (then growing fourfold)


def _modal_search(
    loop: _Loop,
    flow: AffineFlow,
    branch: str,
    x0: np.ndarray,
    trs,
    gs,
    modal: tuple[np.ndarray, np.ndarray, float],
    w0: float,
    span: float,
):
    """The first switching in ``[w0, span]`` on a stable branch with a well-conditioned modal
    form, found as :func:`_first_crossing` finds it, window by window, but with ``e``, ``e'``
    and ``e''`` on the branch's cached grid (:meth:`AffineFlow.modal_grid`) from one product
    per block: ``e(tau) = e_inf + Re(sum_i gamma_i exp(lambda_i tau))``. Each crossing is
    located by Newton's method on the modal form and then refined on the exact flow
    (``output_at``) inside a bracket a few ulps wide, verified by the exact signs; the
    switching instant is that of the exact flow to rounding. Returns ``(tau, transition)``
    or None."""
    taus_all, E_all, t_dead = modal
    lam = flow._modal()[0]
    e0, c = loop.output(branch)
    y_inf, beta = flow.modal_output(x0, c)
    e_inf = e0 - y_inf
    gam = -beta
    coef = np.stack([gam, lam * gam, lam * lam * gam], axis=1)  # e, e', e'' per mode

    def rows(t: np.ndarray) -> np.ndarray:
        with np.errstate(under="ignore"):
            return np.exp(np.outer(t, lam))

    def modal_at(t: float, first: int) -> tuple[float, float]:
        with np.errstate(under="ignore"):
            v = (np.exp(lam * t) @ coef[:, first : first + 2]).real
        return (e_inf + float(v[0]) if first == 0 else float(v[0])), float(v[1])

    best = None
    j = int(np.searchsorted(taus_all, w0, side="right"))
    t_lo, size = w0, _MODAL_BLOCK
    n_all = taus_all.size
    while t_lo < span:
        limit = span if best is None else best[0]
        if t_lo >= limit:
            break
        if j < n_all:
            stop = min(n_all, j + size)
            taus = np.concatenate([[t_lo], taus_all[j:stop]])
            E = np.concatenate([rows(np.array([t_lo])), E_all[j:stop]])
            j, size = stop, 4 * size
        else:  # every mode has decayed by e^-50: e is constant to rounding, a coarse grid
            h = max(span / 8, t_dead / 8)
            taus = t_lo + h * np.arange(9)
            E = rows(taus)
        if taus[-1] >= limit:
            keep = taus < limit
            taus = np.append(taus[keep], limit)
            E = np.concatenate([E[keep], rows(np.array([limit]))])
        if taus.size < 2:
            break
        vals = (E @ coef).real
        e_grid, ed_grid = e_inf + vals[:, 0], vals[:, 1]
        for tr, (_g, g1) in zip(trs, gs, strict=True):
            limit = taus[-1] if best is None else best[0]
            if limit <= t_lo:
                continue
            d, thr = float(tr.direction), tr.threshold
            sel = taus <= limit
            s_grid, sd_grid = d * (e_grid[sel] - thr), d * ed_grid[sel]

            def f_modal(t, _d=d, _thr=thr):
                e, ed = modal_at(t, 0)
                return _d * (e - _thr), _d * ed

            def root(a, b, _f=f_modal, _g1=g1):
                return _refine_root(_f, _g1, a, b)

            def rate_root(a, b, sign, _d=d):
                return _newton_bracketed(
                    lambda t: tuple(sign * _d * v for v in modal_at(t, 1)), a, b
                )

            def s_only(t, _g1=g1):
                return _g1(t)[0]

            tau = _scan_cells(taus[sel], s_grid, sd_grid, root, rate_root, s_only)
            if tau is not None and (best is None or tau < best[0]):
                best = (tau, tr)
        if best is not None:
            break
        t_lo = float(taus[-1])
    return best


def _closed_form_search(
    loop: _Loop,
    flow: AffineFlow,
    branch: str,
    x0: np.ndarray,
    trs: Sequence,
    span: float,
    strict: bool,
    derivs: Callable[[], list[tuple[float, float]]],
) -> tuple[tuple[float, object] | None, SegmentForm | None] | None:
    """The first switching of a second-order segment from its closed form, or None to leave
    the search to the general one (:func:`_first_crossing` window by window).

    The error on the segment is ``e(tau)`` in closed form (:func:`closed_form`), and its
    turning points cut ``[0, span]`` into monotone pieces: a threshold is crossed on a piece
    exactly when the piece's end values straddle it, so the first crossing of each transition
    is bracketed in advance and found by Newton's method on the closed form, in Python
    floats. That root is then refined on the exact (Taylor) flow inside a bracket a few ulps
    wide whose end signs the flow confirms, as :func:`_refine_root` does: the switching
    instant is the general search's to rounding. The closed form is checked against the flow
    at the end of the stretch it decides (the switching, or ``span``), as
    :func:`closed_form` checks it at a segment's end.

    The start follows :func:`_first_crossing`'s rules: on the threshold (``|s(0)|`` within
    the rounding tolerance) the first non-zero derivative decides whether the element
    switches at once (offset 0) or the error leaves the threshold first. Left to the general
    search: plants not of second order, unstable branches, transitions on the input's rate,
    a start whose threshold test depends on the general search's grid (``|s(0)|`` between
    1e-12 and 1e-12 of its largest value), a start on a threshold with every derivative zero,
    a turning point within 1e-9 of a threshold (a near-grazing contact), a closed form that
    fails its check and a root the exact flow does not confirm.

    Returns ``(best, form)``: ``best`` is ``(tau, transition)`` or None (no switching up to
    ``span``), ``form`` the closed form on the segment's span (None for an immediate switch).
    """
    if flow.n != 2 or any(tr.on_rate for tr in trs):
        return None
    if flow.max_real > 0.0:
        return None
    e_b, c = loop.output(branch)
    form = closed_form(flow, e_b, c, x0, span, False)
    if form is None:
        return None
    cuts = [0.0, *form.turning_points(), span]
    e_cut = [form.e(t) for t in cuts[1:]]
    e_start = float(loop.e(x0, branch))
    output = flow.output_fn(x0, c)
    # the general search's first window and grid (its roots are refined on those cells)
    h = loop.scan_step(flow, span)
    w_first = min(span, _CHUNK * h)
    best: tuple[float, object] | None = None
    for tr in trs:
        d, thr = float(tr.direction), tr.threshold
        s0 = d * (e_start - thr)
        vals = [d * (v - thr) for v in e_cut]
        s_max = max(abs(s0), *(abs(v) for v in vals))
        if any(abs(v) <= 1e-9 * max(1.0, s_max) for v in vals[:-1]):
            return None  # a turning point (nearly) on the threshold: a grazing contact
        if strict:
            on_threshold = abs(s0) <= _start_tol(loop, branch, x0, thr)
        elif abs(s0) <= 1e-12:
            on_threshold = True
        elif abs(s0) <= 1e-12 * max(1.0, s_max):
            return None  # on the threshold or not depends on the general search's grid
        else:
            on_threshold = False
        if on_threshold:
            lead = next((v for v, sc in _scaled_derivs(derivs, d, 0) if abs(v) > 1e-12 * sc), 0.0)
            if lead > 0.0:
                if best is None or 0.0 < best[0]:
                    best = (0.0, tr)
                continue
            if lead == 0.0:
                return None
            s0 = max(s0, 0.0)
        vals.insert(0, s0)
        for i in range(len(cuts) - 1):
            a, b = cuts[i], cuts[i + 1]
            if best is not None and a >= best[0]:
                break
            s_a, s_b = vals[i], vals[i + 1]
            if not (s_a < 0.0 <= s_b):
                continue

            def f_form(t: float, _d=d, _thr=thr) -> tuple[float, float, float]:
                e, ed, edd = form.e_derivs(t)  # type: ignore[attr-defined]
                return _d * (e - _thr), _d * ed, _d * edd

            def f_exact(t: float, _d=d, _thr=thr) -> tuple[float, float]:
                y, yd = output(t)
                return _d * (e_b - y - _thr), -_d * yd

            guess = piece_guess(a, b, s_a, s_b, i > 0, i < len(cuts) - 2)
            t_m = first_nonnegative(f_form, a, b, guess)
            limit = w_first if best is None else min(w_first, float(best[0]))
            tau = _cell_root(f_exact, t_m, h, limit, s_max)
            if tau is None:
                tau = _confirmed_root(f_exact, t_m, a, b)
            if tau is None:
                return None
            if best is None or tau < best[0]:
                best = (tau, tr)
            break
    tau_end = span if best is None else float(best[0])
    if tau_end == 0.0:
        return best, None
    if not agrees_with_flow(form, flow, e_b, c, x0, tau_end, output):
        return None
    return best, form.with_span(tau_end)


def _cell_root(
    f_exact: Callable[[float], tuple[float, float]],
    t_m: float,
    h: float,
    limit: float,
    scale: float,
) -> float | None:
    """The root of the exact ``s`` next to ``t_m`` as the general search finds it in its
    first window, or None: there it scans the offsets ``k h`` up to ``limit`` and refines a
    root by :func:`_newton_bracketed` on the grid cell whose end signs straddle it, so the
    same cell gives the same root to the last bit. Only a plain sign change of ``s`` across
    the cell, with neither end within 1e-12 of ``scale`` of the threshold (where the
    general search's batched evaluation could read the sign otherwise) and ``t_m`` away from
    the grid points and from 0 (a start on the threshold)."""
    if not 0.0 < t_m < limit:
        return None
    k = math.floor(t_m / h)
    a, b = h * k, h * (k + 1)
    if b >= limit:
        b = limit
    if not a < t_m < b or a <= 0.0:
        return None
    s_a, s_b = f_exact(a)[0], f_exact(b)[0]
    tiny = 1e-12 * max(1.0, scale)
    if not (s_a < -tiny and s_b > tiny):
        return None
    return _newton_bracketed(f_exact, a, b)


def _confirmed_bracket(
    f_exact: Callable[[float], tuple[float, float]], t_m: float, a: float, b: float
) -> tuple[float, bool, float, bool]:
    """``(lo, lo_ok, hi, hi_ok)``: the ends of a bracket around ``t_m`` (a root of an
    approximation of the exact ``s`` in ``[a, b]``), a few ulps wide and widened up to
    1e12-fold until ``f_exact`` confirms each end's sign (``s(lo) < 0 <= s(hi)``); an end that
    reaches ``a`` or ``b`` counts as confirmed, one never confirmed is returned with False."""
    lo_ok = hi_ok = False
    lo, hi = a, b
    delta = 64 * _EPS * max(1.0, abs(t_m))
    for _ in range(4):
        if not lo_ok:
            cand = t_m - delta
            if cand <= a:
                lo, lo_ok = a, True
            elif f_exact(cand)[0] < 0.0:
                lo, lo_ok = cand, True
        if not hi_ok:
            cand = t_m + delta
            if cand >= b:
                hi, hi_ok = b, True
            elif f_exact(cand)[0] >= 0.0:
                hi, hi_ok = cand, True
        if lo_ok and hi_ok:
            break
        delta *= 1000.0
    return lo, lo_ok, hi, hi_ok


def _confirmed_root(
    f_exact: Callable[[float], tuple[float, float]], t_m: float, a: float, b: float
) -> float | None:
    """The root of the exact ``s`` next to ``t_m`` (a root of an approximation of it in
    ``[a, b]``), by :func:`_newton_bracketed` inside :func:`_confirmed_bracket`; None if the
    bracket's signs are never confirmed."""
    lo, lo_ok, hi, hi_ok = _confirmed_bracket(f_exact, t_m, a, b)
    return _newton_bracketed(f_exact, lo, hi) if lo_ok and hi_ok else None


def _refine_root(
    f_modal: Callable[[float], tuple[float, float]],
    f_exact: Callable[[float], tuple[float, float]],
    a: float,
    b: float,
) -> float:
    """Root of the exact ``s`` in ``[a, b]``: Newton's method on the modal form first (cheap,
    accurate to ``cond(V) eps``), then on the exact flow inside a bracket around that root
    whose end signs the exact flow confirms (:func:`_confirmed_bracket`); an end never
    confirmed falls back to the cell's own end."""
    lo, lo_ok, hi, hi_ok = _confirmed_bracket(f_exact, _newton_bracketed(f_modal, a, b), a, b)
    return _newton_bracketed(f_exact, lo if lo_ok else a, hi if hi_ok else b)


def _newton_bracketed(f: Callable[[float], tuple[float, float]], a: float, b: float) -> float:
    """Root of ``s`` in ``[a, b]`` (``s(a) < 0 <= s(b)``) by Newton's method on the exact
    derivative, safeguarded by bisection; converges to the last representable digits in a
    handful of evaluations. Returns the root to rounding (at worst the smallest bracket end
    with ``s >= 0``)."""
    lo, hi = float(a), float(b)
    t = hi
    s_t, sd_t = f(t)
    eps = _EPS
    for _ in range(200):
        if s_t >= 0.0:
            hi = t
        else:
            lo = t
        if hi - lo <= 4 * eps * max(1.0, abs(hi)):
            break
        t_new = t - s_t / sd_t if sd_t != 0.0 else 0.5 * (lo + hi)
        if abs(t_new - t) <= 4 * eps * max(1.0, abs(t)):
            # Converged: s is at rounding level. Return the first float with s >= 0 if it is
            # t or its successor, else t itself (the root to the last digit).
            if s_t >= 0.0:
                return t
            t_up = math.nextafter(t, math.inf)
            return t_up if f(t_up)[0] >= 0.0 else t
        if not (lo < t_new < hi):
            t_new = 0.5 * (lo + hi)
        t = t_new
        s_t, sd_t = f(t)
        if s_t == 0.0:
            return t
    return hi


_GRIDS: dict[float, np.ndarray] = {}


def _grid_default(t_end: float) -> np.ndarray:
    """1001 points on ``[0, t_end]`` (a fresh copy of a grid kept per ``t_end``)."""
    grid = _GRIDS.get(t_end)
    if grid is None:
        if len(_GRIDS) > 64:
            _GRIDS.clear()
        grid = _GRIDS[t_end] = np.linspace(0.0, t_end, 1001)
    return grid.copy()


def _with_times(grid: np.ndarray, times: Sequence[float]) -> np.ndarray:
    """``np.union1d(grid, times)`` for a strictly increasing finite ``grid`` and a few
    ``times``: the times inserted where they belong, those already on the grid once."""
    if not times:
        return grid
    new = np.array(sorted(set(times)), dtype=float)
    at = np.searchsorted(grid, new)
    on = np.zeros(new.size, dtype=bool)
    inside = at < grid.size
    on[inside] = grid[at[inside]] == new[inside]
    return np.insert(grid, at[~on], new[~on])


class _Pieces:
    """A response cut at its switchings and at the turning points of ``e``.

    Each segment's error in closed form (:mod:`nlservo._segment_form`); between consecutive
    cuts ``e`` is monotone, so a level is crossed on a piece exactly when the piece's end
    values straddle it, and the crossing is refined inside that piece alone.

    Built segment by segment on first use: a question about a time window (the turning points
    of the last period, for :func:`nlservo.detect_oscillation`) reads only the segments in it.
    Each segment's form and pieces depend on that segment alone, so they are the same however
    many of the others have been built.
    """

    def __init__(self, resp: Response) -> None:
        self._resp = resp
        self.starts = [seg.t0 for seg in resp.segments]
        n = len(resp.segments)
        self._forms: list[SegmentForm | None] = [None] * n
        self._edot0: list[float | None] = [None] * n  # e' at each segment's start
        # per segment: its pieces (offsets [a, b], e at both ends, first of its segment) and
        # its turning points of e (absolute times)
        self._rows: list[list[tuple[float, float, float, float, bool, bool]] | None] = [None] * n
        self._turns: list[list[float] | None] = [None] * n

    def form(self, k: int) -> SegmentForm:
        """The closed form of segment ``k`` (or its Taylor flow, turning points on demand)."""
        form = self._forms[k]
        if form is None:
            resp = self._resp
            seg = resp.segments[k]
            span = seg.t1 - seg.t0
            e_b, c = resp._loop.output(seg.branch)
            form = seg._form  # checked by the switching search, on this segment's span
            if form is None and span > 0:
                form = closed_form(seg.flow, e_b, c, seg.x0, span)
            if form is None:  # not second order, or no well-conditioned closed form
                # its turning points are searched for by _cut, when asked for
                form = TaylorForm(seg.flow, e_b, c, seg.x0, max(span, 0.0), None)
            self._forms[k] = form
        return form

    def edot0(self, k: int) -> float:
        """``e'`` at the start of segment ``k`` (after the switching that began it)."""
        v = self._edot0[k]
        if v is None:
            v = self._edot0[k] = self.form(k).e_rate(0.0)[1]
        return v

    def _cut(self, k: int) -> None:
        """The monotone pieces and turning points of segment ``k``."""
        if self._rows[k] is not None:
            return
        resp = self._resp
        seg = resp.segments[k]
        span = seg.t1 - seg.t0
        form = self.form(k)
        if span <= 0:
            self._rows[k], self._turns[k] = [], []
            return
        if isinstance(form, TaylorForm):
            hits = [
                t - seg.t0 for d in (1, -1) for t in resp._segment_crossings(seg, 0.0, d, rate=True)
            ]
            turning = [t for t in merge_times(hits).tolist() if 0.0 < t < span]
            form = self._forms[k] = TaylorForm(form.flow, form.e_b, form.c, form.x0, span, turning)
        e_a = form.e_rate(0.0)[0]
        cuts = [0.0, *form.turning_points(), span]
        values = [e_a] + [form.e(tau) for tau in cuts[1:]]
        last = len(cuts) - 2
        self._rows[k] = [
            (cuts[i], cuts[i + 1], values[i], values[i + 1], i == 0, i == last)
            for i in range(len(cuts) - 1)
        ]
        self._turns[k] = [seg.t0 + tau for tau in cuts[1:-1]]

    def turns(self, after: float, before: float) -> list[float]:
        """The turning points of ``e`` of every segment that can hold one in ``(after, before]``
        (a superset: the caller filters by time)."""
        margin = 1e-9 * max(1.0, abs(after))
        k_lo = max(bisect_left(self.starts, after - margin) - 1, 0)
        k_hi = self.segment(before)
        out: list[float] = []
        for k in range(k_lo, k_hi + 1):
            self._cut(k)
            out.extend(self._turns[k])  # type: ignore[arg-type]
        return out

    def segment(self, t: float) -> int:
        """Index of the segment that holds ``t`` (the later one at a switching instant)."""
        return min(max(bisect_right(self.starts, t) - 1, 0), len(self.starts) - 1)

    def crossings(self, resp: Response, level: float, d: int, first: bool = False) -> list[float]:
        """Times where ``d (e - level)`` goes from negative to non-negative, increasing (with
        ``first``, only the first of them)."""
        out: list[float] = []
        for k in range(len(self.starts)):
            if first and out:
                break
            self._cut(k)
            for a, b, e_a, e_b, at_start, last in self._rows[k]:  # type: ignore[union-attr]
                s_a, s_b = d * (e_a - level), d * (e_b - level)
                if at_start and abs(s_a) <= 1e-12 * max(1.0, abs(s_a), abs(s_b)):
                    # Starting on the level (a crossing exactly at the switching that began
                    # the segment): it counts if e moves through the level there; else the
                    # start is the non-negative side. Duplicates from the previous segment
                    # are merged.
                    sd = d * self.edot0(k)
                    if sd > 1e-12 * max(1.0, abs(sd)):
                        out.append(resp.segments[k].t0)
                        if first:
                            break
                    continue
                if not (s_a < 0.0 <= s_b):
                    continue
                form = self.form(k)
                derivs = getattr(form, "e_derivs", None)
                if derivs is not None:  # Halley's method on (e, e', e'')

                    def s(tau: float, _f=derivs, _d=float(d)) -> tuple[float, ...]:
                        e, ed, edd = _f(tau)
                        return _d * (e - level), _d * ed, _d * edd
                else:

                    def s(tau: float, _f=form, _d=float(d)) -> tuple[float, ...]:
                        e, ed = _f.e_rate(tau)
                        return _d * (e - level), _d * ed

                guess = piece_guess(a, b, s_a, s_b, not at_start, not last)
                out.append(resp.segments[k].t0 + first_nonnegative(s, a, b, guess))
                if first:
                    break
        return out


@dataclass
class Response(ResponseBase):
    """Exact response of a switching feedback loop.

    Attributes
    ----------
    t, e, edot, u, c : ndarray
        The response on the output grid (the requested grid, or 1001 points plus the switching
        instants); on a second-order segment from the closed form of the state, elsewhere
        from the Taylor flow that ``x_at``, ``e_at`` and friends evaluate (the two agree to
        rounding).
    x : ndarray, shape (len(t), n)
        Plant states on the grid.
    events : tuple of Event
        The switchings in time order.
    segments : tuple of Segment
        The branch intervals with their exact flows; ``e_at`` and friends evaluate them.

    Examples
    --------
    The compensated servo of Hopkins II (zeta = 0.8, dropout 0.15): it saturates at once,
    stays saturated through e = 0.5 and drops out at e = 0.15.

    >>> import control
    >>> from nlservo import HysteresisLimiter, simulate
    >>> resp = simulate(control.tf([1], [1, 1.6, 0]), HysteresisLimiter(0.5, 0.15), r=1.0,
    ...                 t_end=15.0)
    >>> [(ev.kind, round(ev.e, 12)) for ev in resp.events]
    [('dropout', 0.15)]
    >>> float(resp.u_at(0.0)), round(float(resp.e_at(resp.events[0].time)), 12)
    (0.5, 0.15)
    >>> m = resp.metrics()
    >>> bool(0 < m.overshoot < 0.06)
    True
    """

    plant: Plant
    element: Element
    r: float
    t_end: float
    segments: tuple[Segment, ...]
    events: tuple[Event, ...]
    t: np.ndarray
    x: np.ndarray = field(repr=False)
    e: np.ndarray = field(repr=False)
    edot: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    c: np.ndarray = field(repr=False)
    _loop: _Loop = field(repr=False, default=None)  # type: ignore[assignment]

    # --- exact evaluation ---------------------------------------------------------------------
    def _locate(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if np.any(t < 0) or np.any(t > self.t_end * (1 + 1e-12)):
            raise ValueError(f"t must lie in [0, t_end] = [0, {self.t_end}]")
        starts = np.array([s.t0 for s in self.segments])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)

    def _evaluate(
        self, t: np.ndarray, closed: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(x, e, edot, u)`` at the times ``t``: on the Taylor flow of each segment, or,
        with ``closed`` (the output grid of :func:`simulate`), from the closed form of the
        state where the switching search left one (second order; the same to rounding)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = self.segments[0].x0.size
        x = np.empty((t.size, n))
        e = np.empty(t.size)
        edot = np.empty(t.size)
        u = np.empty(t.size)
        sels: Iterable
        if t.ndim == 1 and t.size and bool((t[1:] >= t[:-1]).all()):
            # a sorted grid (the default one, or any non-decreasing t): each segment's points
            # are one run, taken as a slice; the runs start where the segments do (the later
            # segment at a switching instant, as _locate assigns it)
            if t[0] < 0 or t[-1] > self.t_end * (1 + 1e-12):
                raise ValueError(f"t must lie in [0, t_end] = [0, {self.t_end}]")
            starts = [seg.t0 for seg in self.segments[1:]]
            cut = [0, *np.searchsorted(t, starts, side="left").tolist(), t.size]
            runs = enumerate(zip(cut[:-1], cut[1:], strict=True))
            sels = ((k, slice(a, b)) for k, (a, b) in runs if b > a)
        else:
            idx = self._locate(t)
            sels = ((k, idx == k) for k in np.unique(idx))
        for k, sel in sels:
            seg = self.segments[k]
            if closed and seg._form is not None:  # the second-order closed form of the state
                xs, xd = seg._form.states(t[sel] - seg.t0)  # type: ignore[attr-defined]
                e0, c = self._loop.output(seg.branch)
                x[sel] = xs
                e[sel] = e0 - xs @ c
                edot[sel] = -(xd @ c)
            else:
                xs = seg.states(t[sel])
                x[sel] = xs
                e[sel] = self._loop.e(xs, seg.branch)
                edot[sel] = self._loop.edot(seg.flow, xs, seg.branch)
            u[sel] = seg.gain * e[sel] + seg.offset
        return x, e, edot, u

    def _pieces(self) -> _Pieces:
        """The closed forms and monotone pieces, built on first use (segments never change)."""
        pieces = self.__dict__.get("_pieces_cache")
        if pieces is None:
            pieces = self.__dict__["_pieces_cache"] = _Pieces(self)
        return pieces

    def _scalar(self, t: float) -> tuple[float, float]:
        """``(e, e')`` at one instant from the segment's closed form."""
        t = float(t)
        if not 0.0 <= t <= self.t_end * (1 + 1e-12):
            raise ValueError(f"t must lie in [0, t_end] = [0, {self.t_end}]")
        pieces = self._pieces()
        k = pieces.segment(t)
        return pieces.form(k).e_rate(t - self.segments[k].t0)

    def x_at(self, t: float | np.ndarray) -> np.ndarray:
        """Plant state at time(s) ``t`` (exact)."""
        x = self._evaluate(t)[0]
        return x if np.ndim(t) else x[0]

    def e_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Error ``e = r - c`` at time(s) ``t`` (exact; one instant from the closed form)."""
        if np.ndim(t) == 0:
            return self._scalar(t)[0]
        e = self._evaluate(t)[1]
        return e if np.ndim(t) else float(e[0])

    def edot_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Error rate at time(s) ``t`` (exact; one instant from the closed form)."""
        if np.ndim(t) == 0:
            return self._scalar(t)[1]
        ed = self._evaluate(t)[2]
        return ed if np.ndim(t) else float(ed[0])

    def u_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Element output at time(s) ``t``; at a switching instant, the value after it."""
        u = self._evaluate(t)[3]
        return u if np.ndim(t) else float(u[0])

    def crossings(self, level: float, direction: int = 0) -> np.ndarray:
        """Exact times where ``e`` crosses ``level`` (``direction`` +1 rising, -1 falling, 0 both).

        A tangential touch of the level counts as a crossing; a start exactly on the level
        does not. Each crossing is bracketed by the monotone piece of ``e`` it lies on
        (between switchings and turning points, known in closed form) and refined by Newton's
        method to rounding.
        """
        if direction not in (-1, 0, 1):
            raise ValueError(f"direction must be -1, 0 or +1, got {direction!r}")
        level = finite("level", level)
        pieces = self._pieces()
        out: list[float] = []
        for d in (1, -1) if direction == 0 else (direction,):
            out.extend(pieces.crossings(self, level, d))
        return merge_times(out)

    def first_crossing(self, level: float, direction: int) -> float | None:
        """The first time where ``e`` crosses ``level`` in ``direction`` (+1 rising, -1
        falling), or None: ``crossings(level, direction)[0]`` without the later crossings."""
        if direction not in (-1, 1):
            raise ValueError(f"direction must be -1 or +1, got {direction!r}")
        level = finite("level", level)
        hits = self._pieces().crossings(self, level, direction, first=True)
        return float(hits[0]) if hits else None

    def crossings_of_rate(
        self, level: float = 0.0, *, after: float = 0.0, before: float | None = None
    ) -> np.ndarray:
        """Exact times in ``(after, before]`` where the error rate ``de/dt`` crosses ``level``.

        With ``level = 0`` these are the turning points (extrema) of ``e``, in closed form.
        Where the rate jumps across the level at a switching instant (a plant with relative
        degree one), that instant is included.
        """
        level = finite("level", level)
        before = self.t_end if before is None else float(before)
        pieces = self._pieces()
        out: list[float] = []
        if level == 0.0:
            out.extend(pieces.turns(after, before))
        else:
            for d in (1, -1):
                for seg in self.segments:
                    if seg.t1 <= after or seg.t0 > before:
                        continue
                    out.extend(self._segment_crossings(seg, level, d, rate=True))
        for ev in self.events:
            if not after < ev.time <= before:
                continue
            left = ev.edot - level
            right = pieces.edot0(pieces.segment(ev.time)) - level
            if left * right < 0:
                out.append(ev.time)
        return merge_times(t for t in out if after < t <= before)

    def _segment_crossings(
        self, seg: Segment, level: float, d: int, rate: bool = False
    ) -> list[float]:
        span = seg.t1 - seg.t0
        if span <= 0:
            return []
        h = self._loop.scan_step(seg.flow, span)
        hits: list[float] = []
        tau0, restart = 0.0, False
        e0, C = self._loop.output(seg.branch)
        M = seg.flow.M
        output = seg.flow.output_fn(seg.x0, C)
        while tau0 <= span:

            def from_states(xs):
                xd = seg.flow.derivative(xs)
                e1, e2 = -(xd @ C), -(xd @ M.T @ C)
                if rate:
                    return d * (e1 - level), d * e2, d * -(xd @ M.T @ M.T @ C)
                return d * (self._loop.e(xs, seg.branch) - level), d * e1, d * e2

            def g(tau, _tau0=tau0, _f=from_states):
                return _f(seg.flow.states(seg.x0, _tau0 + tau))

            def g_one(tau, _tau0=tau0, _f=from_states):  # g(array([tau])), element 0
                return tuple(v[0] for v in _f(seg.flow.state(seg.x0, _tau0 + tau)[None, :]))

            g.one = g_one  # type: ignore[attr-defined]

            def g1(tau, _tau0=tau0):
                y, yd = output(_tau0 + tau)
                return d * (e0 - y - level), -d * yd

            # At the segment start a crossing may sit exactly on the switching instant that
            # began the segment (e.g. the delay-time level equal to a saturation corner):
            # count it if e is moving through the level there; duplicates from the previous
            # segment's end are merged by the caller.
            tau = _first_crossing(
                g,
                span - tau0,
                h,
                immediate_ok=not restart,
                restart=restart,
                g_scalar=None if rate else g1,
            )
            if tau is None:
                break
            hits.append(seg.t0 + tau0 + tau)
            tau0, restart = tau0 + tau, True
            if tau0 >= span:
                break
        return hits

    # --- metrics and oscillations ---------------------------------------------------------------
    def final_error(self) -> float:
        """The error the loop settles to (the equilibrium of the last branch).

        Raises ``ValueError`` if the last branch has no stable equilibrium (e.g. a relay loop
        that oscillates, or an unstable loop).
        """
        cached = self.__dict__.get("_final_error_cache")
        if cached is None:
            cached = self.__dict__["_final_error_cache"] = self._final_error()
        return cached

    def _final_error(self) -> float:
        seg = self.segments[-1]
        xe = seg.flow.equilibrium()
        if xe is None or seg.flow.max_real >= 0:
            raise ValueError(
                f"the loop has no stable equilibrium on its final branch {seg.branch!r}: "
                "step metrics need a response that settles"
            )
        e_eq = float(self._loop.e(xe, seg.branch))
        try:  # the equilibrium must lie where the element stays on this branch
            self.element.check_branch(seg.branch, e_eq)
        except ValueError:
            raise ValueError(
                f"the loop has no stable equilibrium: on the final branch {seg.branch!r} it "
                f"would settle at e = {e_eq:.6g}, beyond a switching level, so it keeps "
                "switching; step metrics need a response that settles"
            ) from None
        return e_eq

    def oscillation(self, **kwargs) -> SteadyOscillation:
        """The steady oscillation reached by a switching loop; see :func:`nlservo.detect_oscillation`.

        Keyword arguments (``rtol``, ``min_periods``) are passed on. Returns a
        :class:`nlservo.SteadyOscillation`; raises ``ValueError`` if the response does not end
        in a steady periodic switching.
        """
        return detect_oscillation(self, **kwargs)


def _horizon(loop: _Loop, element: Element, ss: StateSpaceData) -> float:
    """A default simulation length: many time constants of the slowest branch mode."""
    rates = []
    for br in element.branches:
        lam = loop.flow(br).eigenvalues
        neg = -np.real(lam[np.real(lam) < -1e-12])
        if neg.size:
            rates.append(float(np.min(neg)))
    slow = min(rates) if rates else 1.0
    return 20.0 / slow


def _error_evaluator(loop: _Loop, flow: AffineFlow, branch: str, x0: np.ndarray):
    """``tau -> (e, e', e'')`` along ``flow`` from ``x0``, remembering the last batch.

    The transitions of a branch are searched on the same offsets, so they share one
    evaluation of the flow.
    """
    e0, c = loop.output(branch)
    cm = flow.M.T @ c
    last: list = [None, None]

    def evaluate(tau: np.ndarray):
        key = tau.tobytes()
        if last[0] != key:
            xs = flow.search_states(x0, tau)
            xs[tau == 0.0] = x0  # the start is x0 exactly: a threshold test at 0 reads no rounding
            xd = flow.derivative(xs)
            last[0], last[1] = key, (e0 - xs @ c, -(xd @ c), -(xd @ cm))
        return last[1]

    near = flow._MAX_ANCHORS * flow.H  # where search_states uses the series

    def one(tau: float):
        """``evaluate(array([tau]))`` element 0, by the same arithmetic. It forgets the last
        batch as that call did: the next batch is evaluated afresh, through the same path of
        :meth:`AffineFlow.search_states` (and its window table) as before."""
        last[0] = None
        if tau == 0.0:
            xs = x0[None, :].copy()
        elif tau <= near:
            xs = flow.state(x0, tau)[None, :]
        else:
            xs = flow.search_states(x0, np.array([tau]))
        xd = flow.derivative(xs)
        return (e0 - xs @ c)[0], -(xd @ c)[0], -(xd @ cm)[0]

    output = flow.output_fn(x0, c)

    def scalar(tau: float) -> tuple[float, float]:
        y, yd = output(tau)
        return e0 - y, -yd

    evaluate.scalar = scalar  # type: ignore[attr-defined]
    evaluate.one = one  # type: ignore[attr-defined]
    return evaluate


_HUGE = 1e100  # a state this large has left any physical range; beyond it products overflow


def _rate_evaluator(loop: _Loop, flow: AffineFlow, branch: str, x0: np.ndarray):
    """``tau -> (de/dt, d2e/dt2, d3e/dt3)`` along ``flow`` from ``x0``: the crossing function
    of a transition on the input's rate (``Transition.on_rate``), with a scalar form."""
    c = loop.output(branch)[1]
    cm = flow.M.T @ c
    cmm = flow.M.T @ cm
    cb = float(c @ flow.b)

    def evaluate(tau: np.ndarray):
        xs = flow.states(x0, tau)
        xs[tau == 0.0] = x0  # the start is x0 exactly
        xd = flow.derivative(xs)
        return -(xd @ c), -(xd @ cm), -(xd @ cmm)

    def one(tau: float):
        """``evaluate(array([tau]))`` element 0, by the same arithmetic."""
        xs = x0[None, :].copy() if tau == 0.0 else flow.state(x0, tau)[None, :]
        xd = flow.derivative(xs)
        return -(xd @ c)[0], -(xd @ cm)[0], -(xd @ cmm)[0]

    output = flow.output_fn(x0, cm)

    def scalar(tau: float) -> tuple[float, float]:
        y, yd = output(tau)  # de/dt = -(c M x + c b), d2e/dt2 = -c M dx/dt
        return -y - cb, -yd

    evaluate.scalar = scalar  # type: ignore[attr-defined]
    evaluate.one = one  # type: ignore[attr-defined]
    return evaluate


def _error_derivatives(
    loop: _Loop, flow: AffineFlow, branch: str, x: np.ndarray
) -> list[tuple[float, float]]:
    """``(e^(k)(0), scale_k)``, k = 1..n, along ``flow`` from ``x``: ``e^(k) = -c M^(k-1) f``.

    ``scale_k = |c| |M|^(k-1) |f|`` bounds the rounding of ``e^(k)``. Beyond k = n the
    derivatives are combinations of these (Cayley-Hamilton): if all n vanish, e is constant.
    """
    c = loop.output(branch)[1]
    if flow.n == 2:  # the same sums in Python floats (a switching of a second-order loop)
        return _error_derivatives_2(c, flow.M, flow.b, x)
    w = flow.derivative(x)
    absM, absc = np.abs(flow.M), np.abs(c)
    # The rounding of M x + b is that of a state computed to rounding of its norm, not of the
    # (possibly cancelling, possibly zero) terms: at a turning point of e (a backlash reversal)
    # e' is zero only to rounding, and must read as zero.
    v = absM.sum(axis=1) * float(np.max(np.abs(x), initial=0.0)) + np.abs(flow.b)
    out = []
    for _ in range(flow.n):
        out.append((-float(c @ w), float(absc @ v)))
        w, v = flow.M @ w, absM @ v
    return out


def _error_derivatives_2(
    c: np.ndarray, M: np.ndarray, b: np.ndarray, x: np.ndarray
) -> list[tuple[float, float]]:
    """:func:`_error_derivatives` for a second-order flow, in Python floats."""
    (m00, m01), (m10, m11) = M.tolist()
    c0, c1 = c.tolist()
    b0, b1 = b.tolist()
    x0, x1 = x.tolist()
    w0, w1 = (x0 * m00 + x1 * m01) + b0, (x0 * m10 + x1 * m11) + b1
    a00, a01, a10, a11 = abs(m00), abs(m01), abs(m10), abs(m11)
    size = max(abs(x0), abs(x1), 0.0)
    v0, v1 = (a00 + a01) * size + abs(b0), (a10 + a11) * size + abs(b1)
    ac0, ac1 = abs(c0), abs(c1)
    out = [(-(c0 * w0 + c1 * w1), ac0 * v0 + ac1 * v1)]
    w0, w1 = m00 * w0 + m01 * w1, m10 * w0 + m11 * w1
    v0, v1 = a00 * v0 + a01 * v1, a10 * v0 + a11 * v1
    out.append((-(c0 * w0 + c1 * w1), ac0 * v0 + ac1 * v1))
    return out


def _scaled_derivs(derivs: Callable[[], list[tuple[float, float]]], d: float, skip: int):
    """``(d s^(k), scale_k)`` from ``derivs()[skip:]``, computed only when iterated."""
    for v, sc in derivs()[skip:]:
        yield d * v, sc


def _start_tol(loop: _Loop, branch: str, x: np.ndarray, threshold: float) -> float:
    """Rounding level of ``e - threshold`` for a state given by the caller."""
    e0, c = loop.output(branch)
    return 8 * np.finfo(float).eps * (abs(e0) + float(np.abs(c) @ np.abs(x)) + abs(threshold))


def _check_bounded(
    loop: _Loop, flow: AffineFlow, branch: str, x0: np.ndarray, t0: float, t1: float, t_end: float
) -> None:
    """Raise :class:`DivergenceError` if the segment from ``x0`` at ``t0`` to ``t1`` on ``branch``
    grows past ``_HUGE`` (or overflows): an unstable closed-loop mode that no switching stops."""
    if flow.max_real <= 0.0:  # (-inf without modes)
        return
    lam = flow.eigenvalues
    with np.errstate(over="ignore", invalid="ignore"):
        x1 = flow.state(x0, t1 - t0)
    if np.all(np.isfinite(x1)) and float(np.max(np.abs(x1))) <= _HUGE:
        return
    mode = complex(lam[int(np.argmax(lam.real))])
    size = max(float(np.max(np.abs(x0))), 1e-300)
    t_huge = t0 + max(0.0, math.log(_HUGE / size)) / mode.real
    raise DivergenceError(
        f"the response grows without bound: from t = {t0:.6g} the loop stays on branch "
        f"{branch!r}, whose closed loop has the unstable mode s = {mode:.6g}, and the state "
        f"passes {_HUGE:.0e} near t = {t_huge:.6g} (the run asks for t_end = {t_end:.6g}; "
        "the state would overflow); no switching of the element stops the growth. Shorten t_end to see the "
        "response up to there",
        branch=branch,
        eigenvalue=mode,
        time=t_huge,
    )


def _initial_branch(loop: _Loop, element: Element, x: np.ndarray, branch0: str | None) -> str:
    """The branch at t = 0: ``branch0`` (checked) or the element's rest branch for e(0).

    With a feedthrough the error depends on the branch (the algebraic loop), so the rest
    branch is the one that reproduces itself: ``initial_branch(e_b) == b``.
    """
    if branch0 is not None:
        if branch0 not in element.branches:
            raise ValueError(f"branch0 must be one of {sorted(element.branches)}, got {branch0!r}")
        e = float(loop.e(x, branch0))
        # a start at a switching state (a cycle's, say) is on the level only to rounding
        element.check_branch(branch0, e, tol=1e-12 * max(1.0, abs(e)))
        return branch0
    if loop.ss.D == 0.0:
        return element.initial_branch(float(loop.e(x, next(iter(element.branches)))))
    errors = {b: float(loop.e(x, b)) for b in element.branches}
    fixed = [b for b, e in errors.items() if element.initial_branch(e) == b]
    if not fixed:  # no rest branch reproduces itself: any branch the error does not leave
        fixed = [b for b, e in errors.items() if _consistent(element, b, e)]
    where = f"with the plant's feedthrough D = {loop.ss.D:.6g}, the algebraic loop at t = 0"
    if not fixed:
        raise ValueError(f"{where} has no solution: no branch of the element is consistent")
    if len(fixed) > 1:
        raise ValueError(f"{where} has several solutions (branches {fixed}); pass branch0")
    return fixed[0]


def _consistent(element: Element, branch: str, e: float) -> bool:
    try:
        element.check_branch(branch, e)
    except ValueError:
        return False
    return True


def _check_after_switch(loop: _Loop, element: Element, x: np.ndarray, tr, t: float) -> None:
    """With a feedthrough, the error jumps at a switching: the new branch must accept it."""
    e_new = float(loop.e(x, tr.target))
    scale = max(1.0, abs(e_new), abs(tr.threshold))
    try:
        element.check_branch(tr.target, e_new, tol=1e-12 * scale)
    except ValueError as exc:
        raise ChatteringError(
            f"no consistent solution after the switching at t = {t:.12g}: through the plant's "
            f"feedthrough D = {loop.ss.D:.6g} the switch moves the error to e = {e_new:.6g} "
            f"({exc}); the ideal loop chatters infinitely fast here"
        ) from None


def simulate(
    plant: Plant,
    element: Element,
    r: float = 1.0,
    t_end: float | None = None,
    x0: Sequence[float] | np.ndarray | None = None,
    t: Sequence[float] | np.ndarray | None = None,
    branch0: str | None = None,
    max_switches: int = 100_000,
) -> Response:
    """Simulate the unity-feedback loop ``e = r - c, u = element(e), c = plant u`` exactly.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Proper, continuous-time SISO plant (any order, with or without integrator). With a
        feedthrough ``D != 0`` the algebraic loop is solved on each branch; it must have a
        solution (``1 + D*gain != 0``) and, after every switching, the new branch must be
        consistent with the error it produces, else ``ChatteringError`` says so.
    element : Element
        A piecewise-linear element (:class:`Saturation`, :class:`HysteresisLimiter`,
        :class:`Relay`, :class:`Linear`, or your own subclass of :class:`Element`).
    r : float
        Constant reference. With ``x0 = None`` (rest) this is a step of size ``r``.
    t_end : float, optional
        Length of the simulation (> 0). Default: 20 time constants of the slowest decaying
        mode over the element's branches, or the last point of ``t``.
    x0 : array_like, optional
        Initial plant state in the basis of ``control.ss(plant)`` (default: rest, zeros).
    t : array_like, optional
        Output grid (non-decreasing, within ``[0, t_end]``). Default: 1001 points on
        ``[0, t_end]`` plus the switching instants.
    branch0 : str, optional
        Initial branch of the element (needed only inside a hysteresis band, where the state
        is not fixed by the input); default ``element.initial_branch(e(0))``.
    max_switches : int
        Safety limit on the number of switchings (> 0).

    Returns
    -------
    Response

    Raises
    ------
    ValueError
        On bad arguments (each names the parameter and its allowed range).
    ChatteringError
        If the loop enters a sliding mode or a Zeno accumulation of switchings.

    References
    ----------
    Hopkins 1964, Eqs. 3-6 (the saturated and linear segments of the error response);
    Ito 1965, Fig. 24 (the loop).

    Examples
    --------
    Hopkins' servo, zeta = 0.8, amplifier saturating at 0.5, a unit step:

    >>> import control
    >>> from nlservo import Saturation, simulate
    >>> resp = simulate(control.tf([1], [1, 1.6, 0]), Saturation(0.5), r=1.0, t_end=10.0)
    >>> [ev.kind for ev in resp.events]
    ['desaturate']
    >>> round(resp.events[0].time, 6)       # e falls to 0.5 while saturated
    2.206698
    """
    if not isinstance(element, Element):
        raise ValueError(
            f"element must be an nlservo Element (Saturation, HysteresisLimiter, Relay, Linear), "
            f"got {type(element).__name__}"
        )
    ss = as_state_space(plant, strictly_proper=False)
    r = finite("r", r)
    n = ss.order
    if x0 is None:
        x_start = np.zeros(n)
    else:
        x_start = np.asarray(x0, dtype=float).reshape(-1)
        if x_start.shape != (n,) or not np.all(np.isfinite(x_start)):
            raise ValueError(f"x0 must be a finite vector of length {n} (the plant order)")
    if (
        isinstance(max_switches, bool)
        or not isinstance(max_switches, int | np.integer)
        or max_switches < 1
    ):
        raise ValueError(f"max_switches must be an integer >= 1, got {max_switches!r}")
    grid = None
    if t is not None:
        grid = np.asarray(t, dtype=float).reshape(-1)
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) < 0):
            raise ValueError("t must be a non-empty, finite, non-decreasing array of times")
        if grid[0] < 0:
            raise ValueError(f"t must start at or after 0, got {grid[0]}")
    loop = _Loop(ss, element, r)
    if t_end is None:
        t_end = (
            float(grid[-1]) if grid is not None and grid[-1] > 0 else _horizon(loop, element, ss)
        )
    t_end = finite("t_end", t_end)
    if t_end <= 0:
        raise ValueError(f"t_end must be > 0, got {t_end}")
    if grid is not None and grid[-1] > t_end * (1 + 1e-12):
        raise ValueError(f"t must lie within [0, t_end] = [0, {t_end}]")

    branch = _initial_branch(loop, element, x_start, branch0)

    segments: list[Segment] = []
    events: list[Event] = []
    t_now, x_now = 0.0, x_start
    immediate = 0
    shrinking, last_tau = 0, math.inf
    decreasing, run_start_tau = 0, math.inf  # a run of strictly shorter intervals
    while True:
        flow = loop.flow(branch)
        span = t_end - t_now
        best: tuple[float, object] | None = None
        seg_form = None
        fast = None
        if span > 0:
            trs = element.transitions(branch)
            # the derivatives at the start decide only a start on a threshold: on demand
            derivs_cache: list = []

            def derivs(_x=x_now, _flow=flow, _branch=branch, _c=derivs_cache):
                if not _c:
                    _c.append(_error_derivatives(loop, _flow, _branch, _x))
                return _c[0]

            # At t = 0 the state is the caller's, not a computed switching state: it is on a
            # threshold only if e equals it to rounding (r = 1e-12 from rest is not r = 0).
            strict = t_now == 0.0 and branch0 is None
            fast = _closed_form_search(loop, flow, branch, x_now, trs, span, strict, derivs)
        if fast is not None:
            best, seg_form = fast
        elif span > 0:
            h = loop.scan_step(flow, span)
            error_on = _error_evaluator(loop, flow, branch, x_now)
            gs = []
            rate_on = None
            for tr in trs:
                # A transition on the input's rate (a backlash reversal) crosses on de/dt
                if tr.on_rate and rate_on is None:
                    rate_on = _rate_evaluator(loop, flow, branch, x_now)
                ev, ev1 = (rate_on, rate_on.scalar) if tr.on_rate else (error_on, error_on.scalar)

                def g(tau, _d=float(tr.direction), _thr=tr.threshold, _ev=ev):
                    e, ed, edd = _ev(tau)
                    return _d * (e - _thr), _d * ed, _d * edd

                def g_one(tau, _d=float(tr.direction), _thr=tr.threshold, _ev=ev.one):
                    e, ed, edd = _ev(tau)
                    return _d * (e - _thr), _d * ed, _d * edd

                g.one = g_one  # type: ignore[attr-defined]

                def g1(tau, _d=float(tr.direction), _thr=tr.threshold, _ev=ev1):
                    e, ed = _ev(tau)
                    return _d * (e - _thr), _d * ed

                gs.append((g, g1))
            # Search all transitions window by window (doubling), so that no branch is
            # evaluated far beyond its first switching: an unstable branch would overflow.
            w0, width = 0.0, _CHUNK * h
            unstable = flow.n > 0 and float(np.max(flow.eigenvalues.real)) > 0.0
            modal = None if unstable or any(tr.on_rate for tr in trs) else flow.modal_grid()
            while best is None and w0 < span:
                if modal is not None and w0 > 0.0:
                    # After the first window (where the exact series decides a start on a
                    # threshold), on a stable branch with a modal form: the rest of the
                    # segment in a few products on the branch's own cached grid.
                    best = _modal_search(loop, flow, branch, x_now, trs, gs, modal, w0, span)
                    break
                if unstable and w0 > 0:  # no switching up to w0: has the state run away?
                    _check_bounded(loop, flow, branch, x_now, t_now, t_now + w0, t_end)
                w1 = min(span, w0 + width)
                if w0 > 0:  # a coarser grid once the fast modes have died out
                    h = max(h, loop.scan_step(flow, span, w0))
                    width = max(width, _CHUNK * h)
                    w1 = min(span, w0 + width)
                for tr, (g, g1) in zip(trs, gs, strict=True):
                    limit = w1 if best is None else best[0]
                    if limit <= w0 and w0 > 0:
                        continue
                    d = float(tr.direction)
                    with np.errstate(over="ignore", invalid="ignore"):
                        tau = _first_crossing(
                            g,
                            limit,
                            h,
                            immediate_ok=True,
                            t_start=w0,
                            g_scalar=g1,
                            start_derivs=_scaled_derivs(derivs, d, int(tr.on_rate)),
                            start_tol=(
                                _start_tol(loop, branch, x_now, tr.threshold)
                                if strict and not tr.on_rate
                                else None
                            ),
                        )
                    if tau is not None and (best is None or tau < best[0]):
                        best = (tau, tr)
                w0, width = w1, 2 * width
        br = element.branches[branch]
        if best is None:
            if span > 0:
                _check_bounded(loop, flow, branch, x_now, t_now, t_end, t_end)
            segments.append(
                Segment(t_now, t_end, x_now, branch, flow, br.gain, br.offset, seg_form)
            )
            break
        tau, tr = float(best[0]), best[1]
        immediate = immediate + 1 if tau == 0.0 else 0
        if immediate > 2 * len(element.branches):
            at_start = (
                " The start is on the switching surface and every branch drives e back across "
                "it at once: the ideal loop has only a Filippov solution there (from rest with "
                "r on the threshold, the Filippov equilibrium with the output between its "
                "levels); give x0 a kick off the surface, r off the threshold, or add "
                "hysteresis."
                if t_now == 0.0
                else ""
            )
            raise ChatteringError(
                f"sliding mode at t = {t_now:.12g}: the element switches back and forth at once "
                f"(e = {float(loop.e(x_now, branch)):.3g}); a relay without hysteresis on this plant "
                f"chatters infinitely fast.{at_start}"
            )
        t_sw = t_now + tau
        x_sw = flow.state(x_now, tau) if tau > 0 else x_now
        if not all(abs(v) <= _HUGE for v in x_sw.tolist()):  # (a NaN fails the test too)
            _check_bounded(loop, flow, branch, x_now, t_now, t_sw, t_end)
        segments.append(Segment(t_now, t_sw, x_now, branch, flow, br.gain, br.offset, seg_form))
        e_sw = float(loop.e(x_sw, branch))
        target = element.target_branch(tr, e_sw)  # a held output is set here, from the state
        if target != tr.target:
            tr = replace(tr, target=target)
        events.append(
            Event(
                time=t_sw,
                x=x_sw,
                e=e_sw,
                edot=float(loop.edot(flow, x_sw, branch)),
                kind=tr.kind,
                source=branch,
                target=tr.target,
            )
        )
        if len(events) > int(max_switches):
            raise SwitchLimitError(
                f"more than max_switches = {max_switches} switchings before t_end = {t_end} "
                f"(at t = {t_sw:.6g}, the last interval {tau:.3g}): the loop switches too often "
                "to simulate switching by switching; raise max_switches or shorten t_end"
            )
        # Zeno: switching intervals that keep shrinking towards an accumulation point (a
        # relay without hysteresis on a plant of relative degree two, for instance). A steady
        # limit cycle has constant intervals and is never flagged, however fast.
        if tau > 0:
            shrinking = shrinking + 1 if 0 < tau < 0.999 * last_tau else 0
            if tau < last_tau < math.inf:
                decreasing += 1
            else:
                decreasing, run_start_tau = 0, tau
            last_tau = tau
            if shrinking >= 20 and tau < 1e-6 * max(1.0, t_sw):
                raise ChatteringError(
                    f"Zeno accumulation of switchings near t = {t_sw:.12g}: 20 successive "
                    f"shrinking intervals, the last {tau:.3g}; the exact solution switches "
                    "infinitely often in finite time"
                )
            # Chattering towards the switching surface without a finite accumulation point
            # (an ideal relay on 1/(s(s + a)): the intervals shrink like 1/k): the number of
            # switchings grows exponentially with time, so say so instead of grinding on.
            if decreasing >= 50 and tau < 1e-3 * run_start_tau:
                raise ChatteringError(
                    f"chattering near t = {t_sw:.12g}: {decreasing} successive switching "
                    f"intervals, each shorter than the last, have shrunk from "
                    f"{run_start_tau:.3g} to {tau:.3g}; the loop is collapsing onto its "
                    "switching surface (an element without hysteresis or dead zone on a plant "
                    "of relative degree two or more does this) and the switchings multiply "
                    "without bound; add hysteresis or a dead zone, or shorten t_end"
                )
            # Intervals shrinking for a long run, too short to reach t_end within the switch
            # budget (an ideal relay on 1/(s(s + 1)) started a hair off its threshold): the
            # loop is chattering towards its surface, not running a long steady cycle.
            if decreasing >= 1000 and (t_end - t_sw) / tau > int(max_switches) - len(events):
                raise ChatteringError(
                    f"chattering near t = {t_sw:.12g}: {decreasing} successive switching "
                    f"intervals, each shorter than the last, have shrunk from "
                    f"{run_start_tau:.3g} to {tau:.3g}; at that rate the switchings to t_end = "
                    f"{t_end:.6g} exceed max_switches = {max_switches}. The loop is collapsing "
                    "onto its switching surface; add hysteresis or a dead zone, or shorten t_end"
                )
        if ss.D != 0.0:
            _check_after_switch(loop, element, x_sw, tr, t_sw)
        t_now, x_now, branch = t_sw, x_sw, tr.target

    if grid is None:
        grid = _with_times(_grid_default(t_end), [ev.time for ev in events])
    resp = Response(
        plant=plant,
        element=element,
        r=r,
        t_end=t_end,
        segments=tuple(segments),
        events=tuple(events),
        t=grid,
        x=np.empty((0, n)),
        e=np.empty(0),
        edot=np.empty(0),
        u=np.empty(0),
        c=np.empty(0),
        _loop=loop,
    )
    x, e, edot, u = resp._evaluate(grid, closed=True)
    resp.x, resp.e, resp.edot, resp.u, resp.c = x, e, edot, u, r - e
    return resp
