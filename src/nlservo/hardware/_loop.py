"""Loops with smooth (non-piecewise-linear) hardware elements, integrated with ``solve_ivp``.

The engine (:func:`nlservo.simulate`) solves piecewise-linear loops exactly. A diode limiter's
soft corner or a comparator's finite switching speed is not piecewise linear, so this module
integrates such loops numerically (``solve_ivp``, DOP853 or Radau, ``rtol = 1e-10``), with the
element's latches handled as terminal events. The response offers the same queries as the
engine's (``e_at``, ``crossings``, ``crossings_of_rate``, ``final_error``), so Hopkins' step
metrics are computed by the engine's own :func:`nlservo.step_metrics`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable
from dataclasses import dataclass, field

import control
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline, PchipInterpolator
from scipy.optimize import brentq

from .._metrics import ResponseBase
from .._validate import positive
from ._dop853 import SmallDOP853
from ._drive import integrate
from ._radau import SmallRadau
from ._relay import RegenerativeComparator

#: solve_ivp methods run by this package's float implementations of the same algorithms
_SMALL = {"Radau": SmallRadau, "DOP853": SmallDOP853}

__all__ = [
    "StaticCurve",
    "LatchedCurve",
    "ComparatorElement",
    "CircuitResponse",
    "CircuitOscillation",
    "simulate_circuit",
]


class StaticCurve:
    """A memoryless characteristic, tabulated once and interpolated (cubic spline).

    Parameters
    ----------
    fn : callable
        Vectorised characteristic ``y = fn(x)``.
    x_range : float
        Tabulate on ``[-x_range, x_range]`` (> 0); outside, linear extrapolation with the end
        slopes.
    n : int
        Number of table points (>= 101).
    scale_in, scale_out : float
        Units: the element maps ``e`` to ``fn(e scale_in) / scale_out`` (e.g. machine volts
        per problem unit).
    knots : array_like, optional
        Extra abscissae (problem units, inside ``[-x_range, x_range]``) added to the uniform
        grid, to resolve a steep part such as the high-gain switching of an on-off element.
    monotone : bool
        Interpolate with a shape-preserving PCHIP instead of the cubic spline (no overshoot
        next to a near-jump; use it for a monotone characteristic tabulated with ``knots``).

    References
    ----------
    Ito 1965, Fig. 9; Hopkins 1964, Fig. 6.

    Examples
    --------
    >>> from nlservo.hardware import DiodeLimiter
    >>> soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    >>> round(soft(0.2), 6), round(soft(1.0), 4)
    (0.2, 0.5)
    >>> step = StaticCurve(np.sign, x_range=1.0, n=101, knots=[-1e-6, 0.0, 1e-6], monotone=True)
    >>> step(-0.5), step(1e-6), step(0.5)           # the jump resolved, no overshoot
    (-1.0, 1.0, 1.0)
    >>> bool(max(step(k * 1e-7) for k in range(-20, 21)) <= 1.0)
    True
    """

    n_states = 0

    def __init__(
        self,
        fn: Callable[[np.ndarray], np.ndarray],
        x_range: float,
        n: int = 6001,
        scale_in: float = 1.0,
        scale_out: float = 1.0,
        knots: np.ndarray | list[float] | None = None,
        monotone: bool = False,
    ) -> None:
        self.x_range = positive("x_range", x_range)
        if int(n) < 101:
            raise ValueError(f"n must be >= 101, got {n!r}")
        self.scale_in = positive("scale_in", scale_in)
        self.scale_out = positive("scale_out", scale_out)
        x = np.linspace(-self.x_range, self.x_range, int(n))
        if knots is not None:
            k = np.asarray(knots, dtype=float).reshape(-1)
            if np.any(~np.isfinite(k)) or np.any(np.abs(k) > self.x_range):
                xr = self.x_range
                raise ValueError(f"knots must lie in [-x_range, x_range] = [-{xr}, {xr}]")
            x = np.unique(np.concatenate([x, k]))
        y = np.asarray(fn(x * self.scale_in), dtype=float) / self.scale_out
        self._spline = PchipInterpolator(x, y) if monotone else CubicSpline(x, y)
        self._d = self._spline.derivative()
        self._ends = (float(y[0]), float(y[-1]), float(self._d(x[0])), float(self._d(x[-1])))
        # the integrator calls the curve once per right-hand side: a scalar evaluation in
        # plain floats (the interval search and the power sums of scipy's PPoly evaluator,
        # term by term in the same order, hence bit for bit its value) avoids its array setup
        self._breaks = self._spline.x.tolist()
        self._coef = self._spline.c[::-1].T.tolist()  # per interval, lowest power first
        self._last = len(self._breaks) - 2

    def __call__(self, e: float) -> float:
        xr = self.x_range
        if e > xr:
            return self._ends[1] + self._ends[3] * (e - xr)
        if e < -xr:
            return self._ends[0] + self._ends[2] * (e + xr)
        xs = self._breaks
        i = min(max(bisect_right(xs, e) - 1, 0), self._last)
        s = e - xs[i]
        # the power sum of PPoly for a cubic, term by term: z = 1, s, s s, (s s) s
        c0, c1, c2, c3 = self._coef[i]
        s2 = s * s
        return 0.0 + c0 * 1.0 + c1 * s + c2 * s2 + c3 * (s2 * s)

    # element protocol
    def initial(self, e0: float) -> tuple[list[float], int]:
        return [], 0

    def output(self, e: float, z: np.ndarray, mode: int) -> float:
        return self(e)

    def deriv(self, e: float, z: np.ndarray, mode: int) -> list[float]:
        return []

    def guards(self, mode: int) -> list[tuple[float, int, int]]:
        return []


class LatchedCurve:
    """Hopkins' hysteresis compensator driving a soft limiter (Figs. 5 and 6c).

    Linear mode: ``u = curve(e)``. Once ``|e|`` reaches ``level`` the hysteresis element adds
    ``+-hold`` to the limiter's input, which keeps it saturated, until ``|e|`` falls to
    ``dropout``: ``u = curve(e + mode hold)``, ``mode`` in {-1, 0, +1}. With an ideal curve this
    is :class:`nlservo.HysteresisLimiter`.

    Parameters
    ----------
    curve : StaticCurve
        The limiter.
    level : float
        Switching level S2 (> 0).
    dropout : float
        Dropout point S1, ``0 < dropout < level``.
    hold : float
        Drive added while latched (> 0); default ``2 level``.

    References
    ----------
    Hopkins 1964, Section II.B.1, Figs. 5-6.
    """

    n_states = 0

    def __init__(
        self, curve: StaticCurve, level: float, dropout: float, hold: float | None = None
    ) -> None:
        self.curve = curve
        self.level = positive("level", level)
        if not (0.0 < float(dropout) < self.level):
            raise ValueError(f"dropout must lie in (0, level) = (0, {self.level}), got {dropout!r}")
        self.dropout = float(dropout)
        self.hold = 2.0 * self.level if hold is None else positive("hold", hold)

    def initial(self, e0: float) -> tuple[list[float], int]:
        return [], (1 if e0 > self.level else (-1 if e0 < -self.level else 0))

    def output(self, e: float, z: np.ndarray, mode: int) -> float:
        return self.curve(e + mode * self.hold)

    def deriv(self, e: float, z: np.ndarray, mode: int) -> list[float]:
        return []

    def guards(self, mode: int) -> list[tuple[float, int, int]]:
        if mode == 0:
            return [(self.level, +1, +1), (-self.level, -1, -1)]
        if mode == 1:
            return [(self.dropout, -1, 0)]
        return [(-self.dropout, +1, 0)]


class ComparatorElement:
    """A :class:`RegenerativeComparator` (volts, seconds) as a loop element in problem units.

    ``volts_per_unit`` converts the loop's error to the circuit's input volts and its output
    back; ``time_scale`` is computer seconds per problem time unit.

    Parameters
    ----------
    comparator : RegenerativeComparator
        The circuit.
    volts_per_unit : float
        Machine volts per problem unit (> 0).
    time_scale : float
        Computer seconds per problem time unit (> 0).

    References
    ----------
    Ito 1965, Figs. 10-11.
    """

    n_states = 1

    def __init__(
        self, comparator: RegenerativeComparator, volts_per_unit: float, time_scale: float
    ) -> None:
        self.comparator = comparator
        self.v = positive("volts_per_unit", volts_per_unit)
        self.beta = positive("time_scale", time_scale)
        # RegenerativeComparator.output in scalar floats (the same operations as its np.clip)
        self._h = comparator.h
        self._y_sat = comparator.reshape * comparator.clamp
        # RegenerativeComparator.rhs as a closure (the same value bit for bit)
        self._rhs = comparator._rhs_function()

    def initial(self, e0: float) -> tuple[list[float], int]:
        c = self.comparator
        return [c.clamp if e0 * self.v > c.static_half_width() else -c.clamp], 0

    def output(self, e: float, z: np.ndarray, mode: int) -> float:
        return float(self._h * min(max(z[0] / self._y_sat, -1.0), 1.0)) / self.v

    def deriv(self, e: float, z: np.ndarray, mode: int) -> list[float]:
        return [self.beta * self._rhs(z[0], e * self.v)]

    def guards(self, mode: int) -> list[tuple[float, int, int]]:
        return []


@dataclass(frozen=True)
class CircuitOscillation:
    """A steady oscillation of a smooth loop (from the upward mean crossings of ``e``).

    Attributes
    ----------
    period, frequency : float
        Period and angular frequency ``2 pi / period``.
    amplitude : float
        Half the peak-to-peak swing of ``e`` over the last period.
    dc_input : float
        Mean of ``e`` over the last period.
    """

    period: float
    frequency: float
    amplitude: float
    dc_input: float


@dataclass
class CircuitResponse(ResponseBase):
    """Response of :func:`simulate_circuit`, with the engine's query interface."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    element: object
    r: float
    t_end: float
    pieces: list = field(repr=False)
    # sampled states on the search grids, per (after, before): pure, the pieces never change
    _grid_cache: dict = field(default_factory=dict, repr=False, compare=False)

    def _piece(self, t: float):
        for p in self.pieces:
            if p[0] <= t <= p[1]:
                return p
        return self.pieces[-1]

    def state_at(self, t: float) -> np.ndarray:
        """Full state (plant, element) at time ``t``."""
        p = self._piece(float(t))
        return p[2](float(t))

    def _scalar(self, t: float, what: str) -> float:
        p = self._piece(float(t))
        s = p[2](float(t))
        n = self.A.shape[0]
        x, z = s[:n], s[n:]
        c = self.C.reshape(-1)
        e = self.r - float(c @ x)
        if what == "e":
            return e
        u = self.element.output(e, z, p[3])
        if what == "u":
            return u
        return -float(c @ (self.A @ x + self.B[:, 0] * u))

    def states_at(self, t) -> np.ndarray:
        """Full states at the times ``t`` (1-D array), shape ``(n_states, len(t))``.

        The vectorised :meth:`state_at`: each time goes to the piece :meth:`state_at` would
        pick, and each piece's dense output is called once for all its times.
        """
        return self._states_and_pieces(t)[0]

    def _states_and_pieces(self, t) -> tuple[np.ndarray, np.ndarray]:
        # states_at, with the index of the piece each time went to
        t = np.asarray(t, dtype=float).reshape(-1)
        which = np.full(t.size, len(self.pieces) - 1)
        free = np.ones(t.size, dtype=bool)
        for k, p in enumerate(self.pieces):
            hit = free & (t >= p[0]) & (t <= p[1])
            which[hit] = k
            free &= ~hit
        out = None
        for k in np.unique(which):
            sel = which == k
            s = self.pieces[k][2](t[sel])
            if out is None:
                out = np.empty((s.shape[0], t.size))
            out[:, sel] = s
        return (np.zeros((self.A.shape[0], 0)) if out is None else out), which

    def _vec(self, t, what: str):
        t = np.asarray(t, dtype=float)
        if not t.ndim:
            return self._scalar(float(t), what)
        # one interpolant call per piece for all the times (not one per time); the element
        # is evaluated point by point in its piece's mode, as _scalar does
        n = self.A.shape[0]
        states, which = self._states_and_pieces(t)
        x = states[:n]
        c = self.C.reshape(-1)
        e = self.r - c @ x
        if what == "e":
            return e.reshape(t.shape)
        out = self.element.output
        modes = [p[3] for p in self.pieces]
        u = np.array(
            [
                out(float(ek), states[n:, k], modes[w])
                for k, (ek, w) in enumerate(zip(e, which, strict=True))
            ]
        )
        if what == "u":
            return u.reshape(t.shape)
        return (-(c @ (self.A @ x + self.B[:, :1] * u))).reshape(t.shape)

    def e_at(self, t):
        """Error ``e = r - c`` at ``t``."""
        return self._vec(t, "e")

    def u_at(self, t):
        """Element output at ``t``."""
        return self._vec(t, "u")

    def edot_at(self, t):
        """``de/dt`` at ``t``."""
        return self._vec(t, "edot")

    def _grid(self, after: float, before: float) -> np.ndarray:
        ts = []
        for p in self.pieces:
            lo, hi = max(p[0], after), min(p[1], before)
            if hi <= lo:
                continue
            steps = p[4][(p[4] >= lo) & (p[4] <= hi)]
            pts = np.unique(np.concatenate([[lo, hi], steps]))
            # np.linspace(a, b, 9)[:-1] for every pair of neighbours at once (its arithmetic:
            # start + i * ((b - a) / 8), or start + (i / 8) (b - a) for a zero step)
            a, d = pts[:-1, None], (pts[1:] - pts[:-1])[:, None]
            step = d / 8
            i = np.arange(8.0)
            fine = np.where(step == 0, i / 8 * d, i * step) + a
            ts.append(np.concatenate([fine.reshape(-1), pts[-1:]]))
        return np.unique(np.concatenate(ts)) if ts else np.zeros(0)

    def _grid_e(self, after: float, before: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The search grid of ``[after, before]``, the states and ``e`` on it (computed once:
        :meth:`oscillation`, its crossings and Ito's loop width read the same samples)."""
        key = (float(after), min(float(before), self.t_end))  # no piece ends after t_end
        hit = self._grid_cache.get(key)
        if hit is None:
            t = self._grid(after, before)
            states = self.states_at(t)
            e = self.r - self.C.reshape(-1) @ states[: self.A.shape[0]]
            hit = self._grid_cache[key] = (t, states, e)
        return hit

    def _roots(self, what: str, level: float, direction: int, after: float, before: float):
        if what == "e":
            t, _, e = self._grid_e(after, before)
            g = e - level
        else:
            t = self._grid(after, before)
        if t.size < 2:
            return np.zeros(0)
        if what != "e":
            g = np.asarray(self._vec(t, what)) - level
        out = []
        for k in range(t.size - 1):
            a, b = g[k], g[k + 1]
            if a == 0.0 and k > 0:
                continue
            if a * b < 0 or (b == 0.0):
                d = 1 if b > a else -1
                if direction and d != direction:
                    continue
                if b == 0.0:
                    out.append(t[k + 1])
                else:
                    out.append(
                        brentq(
                            lambda tt: self._scalar(tt, what) - level, t[k], t[k + 1], xtol=1e-13
                        )
                    )
        return np.array(out)

    def crossings(self, level: float, direction: int = 0, after=-math.inf, before=math.inf):
        """Times where ``e`` crosses ``level`` (direction +1 rising, -1 falling, 0 both)."""
        return self._roots("e", float(level), int(direction), after, before)

    def crossings_of_rate(self, level: float = 0.0, after=-math.inf, before=None, direction=0):
        """Times where ``de/dt`` crosses ``level``."""
        before = math.inf if before is None else before
        return self._roots("edot", float(level), int(direction), after, before)

    def final_error(self) -> float:
        """``e(t_end)``; raises ``ValueError`` if the loop is still moving (``|e'| > 1e-7``)."""
        if abs(self.edot_at(self.t_end)) > 1e-7:
            raise ValueError("the loop has not settled by t_end: increase t_end")
        return float(self.e_at(self.t_end))

    def oscillation(self, periods: int = 4, rtol: float = 1e-6) -> CircuitOscillation:
        """Steady oscillation from the last upward crossings of ``e`` through its mean.

        Raises ``ValueError`` if the last ``periods`` periods disagree by more than ``rtol``.
        """
        _, _, e = self._grid_e(0.5 * self.t_end, self.t_end)
        mid = 0.5 * (e.max() + e.min())
        up = self.crossings(mid, direction=+1, after=0.5 * self.t_end)
        if up.size < periods + 1:
            raise ValueError("no steady oscillation found: too few crossings; increase t_end")
        per = np.diff(up[-(periods + 1) :])
        if np.max(np.abs(per - per[-1])) > rtol * per[-1]:
            raise ValueError(f"no steady oscillation: periods {per.tolist()} have not converged")
        p = float(per[-1])
        tt = np.linspace(up[-2], up[-1], 2001)
        ee = np.asarray(self.e_at(tt))
        return CircuitOscillation(
            period=p,
            frequency=2 * math.pi / p,
            amplitude=0.5 * float(ee.max() - ee.min()),
            dc_input=float(np.trapezoid(ee, tt) / p),
        )


def _terms(coef, names: list[str]) -> str:
    terms = [f"{float(a)!r} * {v}" for a, v in zip(coef, names, strict=True) if a != 0.0]
    return "(" + " + ".join(terms) + ")" if terms else "0.0"


def _curve_lines(curve: StaticCurve, arg: str, env: dict) -> list[str] | None:
    """:meth:`StaticCurve.__call__` at ``arg`` as source lines assigning ``u`` (the same
    operations in the same order), its constants put in ``env``; None for a subclass that
    changes the evaluation."""
    if type(curve).__call__ is not StaticCurve.__call__:
        return None
    xr = curve.x_range
    env.update(
        XR=xr, NXR=-xr, E0=curve._ends[0], E1=curve._ends[1], S0=curve._ends[2],
        S1=curve._ends[3], XS=curve._breaks, COEF=curve._coef, LAST=curve._last,
        bisect_right=bisect_right,
    )  # fmt: skip
    return [
        f"if {arg} > XR:",
        f"    u = E1 + S1 * ({arg} - XR)",
        f"elif {arg} < NXR:",
        f"    u = E0 + S0 * ({arg} + XR)",
        "else:",
        f"    i_ = min(max(bisect_right(XS, {arg}) - 1, 0), LAST)",
        f"    q_ = {arg} - XS[i_]",
        "    c0_, c1_, c2_, c3_ = COEF[i_]",
        "    q2_ = q_ * q_",
        "    u = 0.0 + c0_ * 1.0 + c1_ * q_ + c2_ * q2_ + c3_ * (q2_ * q_)",
    ]


def _inline_element(element, n: int, env: dict) -> tuple[list[str], str] | None:
    """The element's output ``u`` (and its state derivative) as source, for the elements of
    this module with their own evaluation: the lines assigning ``u`` and the expression of
    the element's derivative list ("" if memoryless); None if not inlined."""
    kind = type(element)
    if kind is StaticCurve and kind.output is StaticCurve.output:
        lines = _curve_lines(element, "e", env)
        return None if lines is None else (lines, "")
    if kind is LatchedCurve and type(element.curve) is StaticCurve:
        env["HOLD"] = element.hold
        lines = _curve_lines(element.curve, "ee_", env)
        return None if lines is None else (["ee_ = e + mode * HOLD", *lines], "")
    comp = getattr(element, "comparator", None)
    if (
        kind is ComparatorElement
        and type(comp) is RegenerativeComparator
        and not math.isinf(comp.unity_gain)
    ):
        L, wt = comp.clamp, comp.unity_gain
        env.update(
            H=element._h, YSAT=element._y_sat, V=element.v, BT=element.beta, L=L, WT=wt,
            BETA=comp.beta, A0=comp.dc_gain, CS=comp.clamp_stiffness, SR=comp.slew_rate,
            tanh=math.tanh,
        )  # fmt: skip
        drive = "WT * (xin_ + BETA * y_) - y_ * WT / A0 - CS * WT * excess_"
        rate = drive if math.isinf(comp.slew_rate) else f"SR * tanh(({drive}) / SR)"
        lines = [
            f"y_ = s[{n}]",
            "u = float(H * min(max(y_ / YSAT, -1.0), 1.0)) / V",
            "xin_ = e * V",
            "excess_ = y_ - L if y_ > L else (y_ + L if y_ < -L else 0.0)",
        ]
        return lines, f"[BT * ({rate})]"
    return None


def _list_rhs(A: np.ndarray, b: np.ndarray, C: np.ndarray, r: float, element, inline=True):
    """``mode -> rhs(t, s)``: the loop's right-hand side on a list of floats.

    ``dx/dt = A x + b u``, ``u = element.output(r - c x, z, mode)``, ``dz/dt = element.deriv``:
    the plant's part written out as straight-line float arithmetic for its size (source made
    from the matrices' entries, zero entries left out), which costs a fraction of the numpy
    operations on arrays of two or three numbers. With ``inline``, the output and derivative
    of a :class:`StaticCurve`, :class:`LatchedCurve` or :class:`ComparatorElement` are written
    into the same function (their own operations in their order, hence the same values bit
    for bit) instead of called.
    """
    n = A.shape[0]
    memoryless = getattr(element, "n_states", None) == 0
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b)) and np.all(np.isfinite(C))):
        raise ValueError("plant must have finite coefficients")
    x = [f"x_{j}" for j in range(n)]
    unpack = ", ".join(x) + ","
    head = f"{unpack} = s" if memoryless else f"{unpack} = s[:{n}]"
    z = "()" if memoryless else f"s[{n}:]"
    rows = ", ".join(f"{_terms(A[i], x)} + {float(b[i])!r} * u" for i in range(n))
    namespace: dict = {}
    inlined = _inline_element(element, n, namespace) if inline else None
    if inlined is None:
        tail = f"[{rows}]" if memoryless else f"[{rows}] + deriv(e, zz, mode)"
        body = [f"zz = {z}", "u = output(e, zz, mode)", f"return {tail}"]
    else:
        lines, dz = inlined
        body = [*lines, f"return [{rows}]" + (f" + {dz}" if dz else "")]
    src = (
        "def make(r, output, deriv, mode):\n"
        "    def rhs(t, s):\n"
        f"        {head}\n"
        f"        e = r - {_terms(C, x)}\n"
        + "".join(f"        {line}\n" for line in body)
        + "    return rhs\n"
    )
    exec(compile(src, f"<simulate_circuit rhs, {n} states>", "exec"), namespace)  # noqa: S102
    make = namespace["make"]
    return lambda mode: make(float(r), element.output, element.deriv, mode)


def simulate_circuit(
    plant: control.TransferFunction | control.StateSpace,
    element,
    r: float = 1.0,
    t_end: float = 30.0,
    x0: np.ndarray | list[float] | None = None,
    *,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_step: float = np.inf,
    max_events: int = 10_000,
) -> CircuitResponse:
    """Integrate the loop ``e = r - c, u = element(e), c = plant u`` with a smooth element.

    This is the non-piecewise-linear route: ``solve_ivp`` with tight tolerances, the element's
    latches (``guards``) as terminal events. Use :func:`nlservo.simulate` for piecewise-linear
    elements.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO plant.
    element : StaticCurve, LatchedCurve or ComparatorElement
        The hardware element.
    r : float
        Constant reference (a step from rest).
    t_end : float
        Length (> 0).
    x0 : array_like, optional
        Initial plant state (basis of ``control.ss(plant)``).
    method : str
        ``solve_ivp`` method ("DOP853"; "Radau" for stiff comparator dynamics). These two run
        as ``SmallDOP853`` and ``SmallRadau`` (``nlservo.hardware._dop853``, ``_radau``):
        scipy's algorithms, step for step, in Python floats.
    rtol, atol : float
        Tolerances.
    max_step : float
        Largest step.
    max_events : int
        Safety limit on latch switchings.

    Returns
    -------
    CircuitResponse

    References
    ----------
    Hopkins 1964, Section II.B (analog simulation); Ito 1965, Fig. 24.

    Examples
    --------
    >>> import control
    >>> from nlservo.hardware import DiodeLimiter
    >>> soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    >>> resp = simulate_circuit(control.tf([1], [1, 1.6, 0]), soft, r=1.0, t_end=30.0)
    >>> m = resp.metrics()
    >>> round(m.delay_time, 3)                # ideal saturation: 2.207 (engine)
    2.212
    """
    ss = control.ss(plant)
    A = np.asarray(ss.A, dtype=float)
    B = np.asarray(ss.B, dtype=float)
    C = np.asarray(ss.C, dtype=float).reshape(-1)
    if ss.ninputs != 1 or ss.noutputs != 1:
        raise ValueError("plant must be SISO")
    if np.any(np.asarray(ss.D) != 0):
        raise ValueError("plant must be strictly proper")
    t_end = positive("t_end", t_end)
    r = float(r)
    n = A.shape[0]
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x.size != n:
        raise ValueError(f"x0 must hold {n} values, got {x.size}")
    e0 = r - float(C @ x)
    z0, mode = element.initial(e0)
    state = np.concatenate([x, np.asarray(z0, dtype=float)])

    b = B[:, 0].copy()
    if getattr(element, "n_states", None) == 0:  # memoryless: the plant's derivative is the rhs
        no_z = np.zeros(0)

        def rhs(t, s, mode):
            return A @ s + b * element.output(r - float(C @ s), no_z, mode)

    else:

        def rhs(t, s, mode):
            xx, zz = s[:n], s[n:]
            e = r - float(C @ xx)
            out = np.empty(s.size)
            out[:n] = A @ xx + b * element.output(e, zz, mode)
            out[n:] = element.deriv(e, zz, mode)
            return out

    # the same right-hand side on lists of floats, for the float solvers (no array round trips)
    rhs_list_for = _list_rhs(A, b, C, r, element)

    pieces = []
    t = 0.0
    for _ in range(max_events):
        guards = element.guards(mode)
        evs = []
        for thr, direction, _new in guards:

            def ev(tt, s, *_args, thr=thr):
                return r - float(C @ s[:n]) - thr

            ev.terminal = True
            ev.direction = direction
            evs.append(ev)
        extra = {}
        solver = _SMALL.get(method, method) if isinstance(method, str) else method
        if solver is not method:  # scipy's algorithm, in floats
            extra["list_fun"] = rhs_list_for(mode)
        # this package's solvers run in solve_ivp's loop without its per-step numpy work
        ours = isinstance(solver, type) and issubclass(solver, (SmallRadau, SmallDOP853))
        run = integrate if ours else solve_ivp
        with np.errstate(divide="ignore"):
            sol = run(
                rhs,
                (t, t_end),
                state,
                method=solver,
                rtol=rtol,
                atol=atol,
                dense_output=True,
                events=evs or None,
                args=(mode,),
                max_step=max_step,
                **extra,
            )
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        t1 = float(sol.t[-1])
        pieces.append((t, t1, sol.sol, mode, np.asarray(sol.t)))
        if sol.status == 1:
            hit = [k for k, te in enumerate(sol.t_events) if te.size]
            k = hit[0]
            mode = guards[k][2]
            state = sol.y_events[k][0]
            t = float(sol.t_events[k][0])
            if t >= t_end:
                break
            continue
        break
    else:
        raise RuntimeError(f"more than max_events = {max_events} latch switchings")
    return CircuitResponse(
        A=A, B=B, C=C.reshape(1, -1), element=element, r=r, t_end=t_end, pieces=pieces
    )
