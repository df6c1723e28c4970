"""Elements a user draws with straight lines: any single-valued piecewise-linear characteristic,
and a hysteresis composed of two of them.

Both fit the engine's element model as they are (affine branches, threshold transitions), so
:func:`simulate`, :func:`oscillation` and the metrics take them unchanged. Their describing
functions are closed forms: a single-valued characteristic is a sum of ramps and steps, whose
first harmonics are elementary (:func:`_ramp_df`, :func:`_step_df`); a hysteresis is traced arc
by arc over one period of the sinusoid, each arc of an affine branch integrated in closed form
(:func:`traced_describing_function`, which holds for every element with branches and threshold
transitions, and checks the hand-derived forms of the other elements).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ._elements import _NAN_DF, Branch, Element, Transition, _amplitude, _ffill
from ._validate import finite, positive

__all__ = ["Hysteresis", "PiecewiseLinear", "traced_describing_function"]


def _ramp_df(x: float) -> float:
    """First-harmonic gain of ``max(e - b, 0)`` for ``e = A sin(theta)``, ``x = b / A``."""
    if x >= 1.0:
        return 0.0
    if x <= -1.0:
        return 1.0
    return (0.5 * math.pi - math.asin(x) - x * math.sqrt(1.0 - x * x)) / math.pi


def _step_df(x: float, A: float) -> float:
    """First-harmonic gain of the unit step ``1(e > b)`` for ``e = A sin(theta)``, ``x = b/A``."""
    if abs(x) >= 1.0:
        return 0.0
    return 2.0 * math.sqrt(1.0 - x * x) / (math.pi * A)


def _gauss_moments(lo: float, hi: float, s: float) -> tuple[float, float, float]:
    """``E[1], E[e], E[e^2]`` of ``e ~ N(0, s^2)`` restricted to ``(lo, hi)`` (unnormalised)."""

    def parts(x: float) -> tuple[float, float, float]:
        # Phi, phi and x*phi at x = bound/s, with the infinite limits taken exactly
        if math.isinf(x):
            return (1.0 if x > 0 else 0.0), 0.0, 0.0
        phi = math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)
        return 0.5 * math.erfc(-x / math.sqrt(2.0)), phi, x * phi

    P_lo, p_lo, xp_lo = parts(lo / s)
    P_hi, p_hi, xp_hi = parts(hi / s)
    m0 = P_hi - P_lo
    m1 = s * (p_lo - p_hi)
    m2 = s * s * (m0 + xp_lo - xp_hi)
    return m0, m1, m2


class PiecewiseLinear(Element):
    """A single-valued characteristic drawn with straight lines through given points.

    The output interpolates linearly between the points ``(breakpoints[i], values[i])``; beyond
    the first and the last point it continues with ``outer_slopes`` (default 0: the end values
    are held). A breakpoint given twice is a jump: the first value holds to its left, the second
    to its right (a relay, a preload).

    Parameters
    ----------
    breakpoints : sequence of float
        Input levels, non-decreasing; each level at most twice.
    values : sequence of float
        Output at each breakpoint (same length).
    outer_slopes : (float, float)
        Slopes left of the first and right of the last breakpoint.

    Notes
    -----
    Written as ``f(e) = f_0 + s_left e + sum_i ds_i max(e - b_i, 0) + sum_j J_j 1(e > b_j)``,
    the describing function for ``A sin(wt)`` is, with ``x = b / A``,

    ``N(A) = s_left + sum_i ds_i [pi/2 - asin x_i - x_i sqrt(1 - x_i^2)] / pi
    + sum_j J_j 2 sqrt(1 - x_j^2) / (pi A)``

    (each term clipped to its limits for ``|x| >= 1``). It is real: a single-valued element
    has no phase shift. Its Gaussian equivalent gain :meth:`keq` is the rms ratio
    ``sqrt(E f(e)^2) / sigma`` of Hopkins' Section V, in closed form from the truncated
    moments of the normal distribution.

    References
    ----------
    Gelb and Vander Velde 1968, ch. 2 (describing functions of piecewise-linear elements);
    Atherton 1975, ch. 3.

    Examples
    --------
    Saturation with a dead zone, drawn by its corners:

    >>> el = PiecewiseLinear([-1.0, -0.2, 0.2, 1.0], [-0.8, 0.0, 0.0, 0.8])
    >>> [round(float(el.static_output(x)), 12) for x in (-2.0, 0.1, 0.6)]
    [-0.8, 0.0, 0.4]
    >>> round(el.describing_function(2.0).real, 6)
    0.481886

    A preloaded spring, ``u = e + 0.5 sign(e)``:

    >>> spring = PiecewiseLinear([0.0, 0.0], [-0.5, 0.5], outer_slopes=(1.0, 1.0))
    >>> float(spring.static_output(-1.0)), float(spring.static_output(1.0))
    (-1.5, 1.5)
    """

    def __init__(
        self,
        breakpoints: Sequence[float],
        values: Sequence[float],
        *,
        outer_slopes: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        super().__init__()
        b = [
            finite(f"breakpoints[{i}]", v)
            for i, v in enumerate(_sequence("breakpoints", breakpoints))
        ]
        v = [finite(f"values[{i}]", x) for i, x in enumerate(_sequence("values", values))]
        if len(b) != len(v):
            raise ValueError(f"values must have one entry per breakpoint ({len(b)}), got {len(v)}")
        if any(b2 < b1 for b1, b2 in zip(b, b[1:], strict=False)):
            raise ValueError(f"breakpoints must be non-decreasing, got {b}")
        for i in range(len(b) - 2):
            if b[i] == b[i + 2]:
                raise ValueError(
                    f"breakpoints may repeat a level at most twice (a jump), got {b[i]} three times"
                )
        if len(outer_slopes) != 2:
            raise ValueError(f"outer_slopes must be a pair (left, right), got {outer_slopes!r}")
        sl, sr = (
            finite("outer_slopes[0]", outer_slopes[0]),
            finite("outer_slopes[1]", outer_slopes[1]),
        )
        self.breakpoints, self.values, self.outer_slopes = tuple(b), tuple(v), (sl, sr)
        # segments: (lo, hi, gain, offset) on lo < e < hi
        segs: list[tuple[float, float, float, float]] = [(-math.inf, b[0], sl, v[0] - sl * b[0])]
        for i in range(len(b) - 1):
            if b[i + 1] > b[i]:
                g = (v[i + 1] - v[i]) / (b[i + 1] - b[i])
                segs.append((b[i], b[i + 1], g, v[i] - g * b[i]))
        segs.append((b[-1], math.inf, sr, v[-1] - sr * b[-1]))
        # a breakpoint where nothing changes is no switching level: merge its two segments
        merged = [segs[0]]
        for lo, hi, g, c in segs[1:]:
            plo, _, pg, pc = merged[-1]
            if g == pg and c == pc:
                merged[-1] = (plo, hi, g, c)
            else:
                merged.append((lo, hi, g, c))
        self._segments = segs = merged
        self.branches = {f"s{k}": Branch(f"s{k}", g, c) for k, (_, _, g, c) in enumerate(segs)}
        # jumps at repeated breakpoints: (level, size)
        self._jumps = [(b[i], v[i + 1] - v[i]) for i in range(len(b) - 1) if b[i + 1] == b[i]]

    def __repr__(self) -> str:
        return (
            f"PiecewiseLinear(breakpoints={list(self.breakpoints)!r}, values={list(self.values)!r}, "
            f"outer_slopes={self.outer_slopes!r})"
        )

    # --- structure for the simulator ------------------------------------------------------
    def transitions(self, branch: str) -> tuple[Transition, ...]:
        k = self._index(branch)
        lo, hi, _, _ = self._segments[k]
        out = []
        if k + 1 < len(self._segments):
            kind = "jump" if self._is_jump(hi) else "breakpoint"
            out.append(Transition(hi, +1, f"s{k + 1}", kind))
        if k > 0:
            kind = "jump" if self._is_jump(lo) else "breakpoint"
            out.append(Transition(lo, -1, f"s{k - 1}", kind))
        return tuple(out)

    def initial_branch(self, e: float) -> str:
        # The segment holding e; at a breakpoint, the one to its right (at a jump this is a
        # documented choice, like Relay's +h at e = 0).
        for k, (lo, hi, _, _) in enumerate(self._segments):
            if lo <= e < hi:
                return f"s{k}"
        return f"s{len(self._segments) - 1}"

    def _index(self, branch: str) -> int:
        if branch not in self.branches:
            raise ValueError(f"branch must be one of {sorted(self.branches)}, got {branch!r}")
        return int(branch[1:])

    def switching_levels(self) -> tuple[float, ...]:
        """The input levels at which the element changes branch (its breakpoints)."""
        return tuple(s[1] for s in self._segments[:-1])

    def _is_jump(self, level: float) -> bool:
        return any(level == j for j, _ in self._jumps)

    def _isstatic(self) -> bool:
        return True

    def static_output(self, e: float | np.ndarray) -> float | np.ndarray:
        """The characteristic ``f(e)`` (at a jump, the value to its right)."""
        x = np.asarray(e, dtype=float)
        out = np.empty_like(x)
        for lo, hi, g, c in self._segments:
            m = (x >= lo) & (x < hi) if math.isfinite(lo) else (x < hi)
            out[m] = g * x[m] + c
        last = self._segments[-1]
        m = x >= last[0]
        out[m] = last[2] * x[m] + last[3]
        return out if out.ndim else float(out)

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        edges = np.array([s[1] for s in self._segments[:-1]])
        return np.searchsorted(edges, e, side="right").astype(int)

    # --- describing functions -------------------------------------------------------------
    def describing_function(self, A: float) -> complex:
        A = _amplitude(A)
        if math.isnan(A):  # python-control's optimiser probes NaN amplitudes: NaN in, NaN out
            return _NAN_DF
        if A == 0.0:
            if any(j == 0.0 for j, _ in self._jumps):
                return complex(math.inf)  # a jump at e = 0: N grows without bound as A -> 0
            at_kink = [g for lo, hi, g, _ in self._segments if 0.0 in (lo, hi)]
            if at_kink:  # a kink at e = 0: the limit is the mean of the two slopes
                return complex(0.5 * sum(at_kink))
            return complex(next(g for lo, hi, g, _ in self._segments if lo < 0.0 < hi))
        n = self._segments[0][2]
        for k in range(1, len(self._segments)):
            lo = self._segments[k][0]
            n += (self._segments[k][2] - self._segments[k - 1][2]) * _ramp_df(lo / A)
        for level, size in self._jumps:
            n += size * _step_df(level / A, A)
        return complex(n)

    def keq(self, sigma: float) -> float:
        """Gaussian equivalent gain ``sqrt(E f(e)^2) / sigma`` for ``e ~ N(0, sigma^2)``.

        The rms ratio of Hopkins' Section V (his ``K_eq = sigma_z / sigma``), in closed form:
        on each segment ``f = g e + c`` and ``E (g e + c)^2`` over the segment is
        ``c^2 M0 + 2 g c M1 + g^2 M2`` with the truncated normal moments ``M0, M1, M2``.

        Examples
        --------
        >>> round(PiecewiseLinear([-0.5, 0.5], [-0.5, 0.5]).keq(1.0), 4)   # = Saturation(0.5)
        0.4303
        """
        s = positive("sigma", sigma)
        total = 0.0
        for lo, hi, g, c in self._segments:
            m0, m1, m2 = _gauss_moments(lo, hi, s)
            total += c * c * m0 + 2.0 * g * c * m1 + g * g * m2
        return math.sqrt(max(total, 0.0)) / s


def _sequence(name: str, x: object) -> list[float]:
    if isinstance(x, str) or not hasattr(x, "__len__"):
        raise ValueError(f"{name} must be a sequence of numbers, got {x!r}")
    out = list(np.asarray(x, dtype=object).ravel())
    if not out:
        raise ValueError(f"{name} must hold at least one value")
    return out


class Hysteresis(Element):
    """A hysteresis composed of two single-valued characteristics.

    The element follows ``lower`` until its input rises through ``rise``, then ``upper`` until
    its input falls through ``fall`` (``fall < rise``), then ``lower`` again. A relay with
    hysteresis is two constants, ``Hysteresis(PiecewiseLinear([0], [-h]),
    PiecewiseLinear([0], [h]), rise=d, fall=-d)``; a backlash-free gear with a preload,
    a Schmitt trigger with sloped outputs, ... are drawn the same way.

    Parameters
    ----------
    lower, upper : PiecewiseLinear
        The characteristics before the rising switch and after it.
    rise, fall : float
        Switching levels, ``fall < rise``.
    initial : {"lower", "upper"}
        The branch of an element at rest whose input lies between ``fall`` and ``rise``.

    Notes
    -----
    The describing function is computed by :func:`traced_describing_function`: exact, arc by
    arc in closed form.

    Examples
    --------
    >>> el = Hysteresis(PiecewiseLinear([0], [-1.0]), PiecewiseLinear([0], [1.0]), rise=0.5, fall=-0.5)
    >>> from nlservo import Relay
    >>> abs(el.describing_function(1.0) - Relay(1.0, hysteresis=0.5).describing_function(1.0)) < 1e-15
    True
    """

    def __init__(
        self,
        lower: PiecewiseLinear,
        upper: PiecewiseLinear,
        rise: float,
        fall: float,
        *,
        initial: str = "lower",
    ) -> None:
        super().__init__()
        for name, el in (("lower", lower), ("upper", upper)):
            if not isinstance(el, PiecewiseLinear):
                raise ValueError(f"{name} must be a PiecewiseLinear, got {type(el).__name__}")
        self.rise, self.fall = finite("rise", rise), finite("fall", fall)
        if not self.fall < self.rise:
            raise ValueError(f"fall must be < rise = {self.rise}, got {self.fall!r}")
        if initial not in ("lower", "upper"):
            raise ValueError(f"initial must be 'lower' or 'upper', got {initial!r}")
        self.lower, self.upper, self.initial = lower, upper, initial
        self.branches = {}
        for side, el in (("lower", lower), ("upper", upper)):
            for name, br in el.branches.items():
                self.branches[f"{side}:{name}"] = Branch(f"{side}:{name}", br.gain, br.offset)

    def __repr__(self) -> str:
        return (
            f"Hysteresis({self.lower!r}, {self.upper!r}, rise={self.rise!r}, fall={self.fall!r}, "
            f"initial={self.initial!r})"
        )

    def _split(self, branch: str) -> tuple[str, PiecewiseLinear, str]:
        if branch not in self.branches:
            raise ValueError(f"branch must be one of {sorted(self.branches)}, got {branch!r}")
        side, name = branch.split(":")
        return side, (self.lower if side == "lower" else self.upper), name

    def transitions(self, branch: str) -> tuple[Transition, ...]:
        side, el, name = self._split(branch)
        lo, hi, _, _ = el._segments[el._index(name)]
        out = []
        if side == "lower" and lo < self.rise <= hi:
            # rising through `rise` switches to the upper characteristic (this takes the place
            # of a breakpoint at the same level)
            target = self.upper.initial_branch(self.rise)
            out.append(Transition(self.rise, +1, f"upper:{target}", "rise"))
        if side == "upper" and lo <= self.fall < hi:
            k = next(i for i, (a, b, _, _) in enumerate(self.lower._segments) if a < self.fall <= b)
            out.append(Transition(self.fall, -1, f"lower:s{k}", "fall"))
        for tr in el.transitions(name):
            if side == "lower" and tr.direction > 0 and tr.threshold >= self.rise:
                continue
            if side == "upper" and tr.direction < 0 and tr.threshold <= self.fall:
                continue
            out.append(Transition(tr.threshold, tr.direction, f"{side}:{tr.target}", tr.kind))
        return tuple(out)

    def initial_branch(self, e: float) -> str:
        if e >= self.rise or (e > self.fall and self.initial == "upper"):
            return f"upper:{self.upper.initial_branch(e)}"
        return f"lower:{self.lower.initial_branch(e)}"

    def switching_levels(self) -> tuple[float, ...]:
        """The input levels at which the element changes branch."""
        return tuple(
            sorted(
                {
                    self.rise,
                    self.fall,
                    *self.lower.switching_levels(),
                    *self.upper.switching_levels(),
                }
            )
        )

    def describing_function(self, A: float) -> complex:
        return traced_describing_function(self, A)

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        """Branch index after each sample, vectorised (the same states as the loop).

        The side (lower or upper characteristic) switches to upper where ``e > rise`` and to
        lower where ``e < fall`` and holds in between: a forward fill. On a side, the segment
        after a sample is the previous one clipped to ``[left, right]``, the numbers of that
        side's edges below and at most ``e`` (strict crossings): set by ``e`` alone except on an
        edge exactly, where the previous segment holds. Entering upper (``e > rise``) lands on
        ``left``, entering lower (``e < fall``) on ``right``: the segments the loop reaches by
        stepping from the switch's target. A state the loop can get stuck in (a lower segment
        entirely above ``rise``, an upper one entirely below ``fall``: never entered from
        rest) falls back to the loop.
        """
        e = np.asarray(e, dtype=float)
        n_low = len(self.lower._segments)
        lo_edges = np.array([s[1] for s in self.lower._segments[:-1]])
        up_edges = np.array([s[1] for s in self.upper._segments[:-1]])
        upper0 = code0 >= n_low
        k0 = code0 - n_low if upper0 else code0
        if upper0:
            lo, hi = self.upper._segments[k0][:2]
            regular = hi > self.fall
        else:
            lo, hi = self.lower._segments[k0][:2]
            regular = lo < self.rise
        if not regular or e.size == 0:
            return self._state_sequence_loop(e, code0)
        ev = np.full(e.size, np.nan)
        ev[e < self.fall] = 0.0
        ev[e > self.rise] = 1.0
        upper = _ffill(ev, float(upper0)).astype(bool)
        left = np.where(
            upper,
            np.searchsorted(up_edges, e, side="left"),
            np.searchsorted(lo_edges, e, side="left"),
        )
        right = np.where(
            upper,
            np.searchsorted(up_edges, e, side="right"),
            np.searchsorted(lo_edges, e, side="right"),
        )
        before = np.concatenate(([upper0], upper[:-1]))
        entered = upper != before
        right[entered & upper] = left[entered & upper]
        left[entered & ~upper] = right[entered & ~upper]
        k = left  # where left == right the segment is set by the sample alone
        for i in np.flatnonzero(left != right):  # samples exactly on an edge: rare
            prev = k0 if i == 0 else k[i - 1]
            k[i] = min(max(prev, left[i]), right[i])
        return np.where(upper, k + n_low, k)


def _arc(g: float, c: float, A: float, t0: float, t1: float) -> complex:
    """``int_t0^t1 (g A sin t + c)(sin t + j cos t) dt`` in closed form."""

    def F(t: float) -> complex:
        s, co = math.sin(t), math.cos(t)
        re = g * A * (t / 2 - s * co / 2) - c * co
        im = g * A * s * s / 2 + c * s
        return complex(re, im)

    return F(t1) - F(t0)


def traced_describing_function(element: Element, A: float) -> complex:
    """Exact describing function of any element with branches and threshold transitions.

    The input ``A sin(theta)`` is followed over two periods from ``theta = -pi/2`` (the first
    brings a hysteretic element to its periodic state); on the second, every arc spent on a
    branch ``u = g e + c`` contributes ``int (g A sin t + c)(sin t + j cos t) dt`` in closed
    form, between switching angles ``asin(threshold / A)`` (rising) or
    ``pi - asin(threshold / A)`` (falling). ``N(A) = (b_1 + j a_1) / A``.

    Parameters
    ----------
    element : Element
        Any element whose transitions fire on thresholds of its input.
    A : float
        Amplitude, >= 0 (NaN gives NaN, as for python-control's own elements).

    Returns
    -------
    complex

    References
    ----------
    Gelb and Vander Velde 1968, Eq. (2.3-9) (the describing function as a Fourier integral).

    Examples
    --------
    >>> from nlservo import HysteresisLimiter
    >>> hl = HysteresisLimiter(0.5, 0.14)
    >>> abs(traced_describing_function(hl, 1.0) - hl.describing_function(1.0)) < 1e-14
    True
    """
    A = _amplitude(A)
    if math.isnan(A):
        return _NAN_DF
    if A == 0.0:
        return complex(element.branches[element.initial_branch(0.0)].gain)
    branch = element.initial_branch(-A)
    total = 0j
    for period in range(2):
        for t0, t1, direction in (
            (-0.5 * math.pi, 0.5 * math.pi, +1),
            (0.5 * math.pi, 1.5 * math.pi, -1),
        ):
            t = t0
            for _ in range(4 * len(element.branches) + 4):
                e_now = A * math.sin(t)
                best = None
                for tr in element.transitions(branch):
                    if tr.direction != direction:
                        continue
                    past = (tr.threshold - e_now) * direction
                    # strictly inside (-A, A): an input that only touches a level grazes it
                    reach = (A - tr.threshold * direction) > 0.0
                    if (
                        past > 0.0
                        and reach
                        and (best is None or (tr.threshold - best.threshold) * direction < 0)
                    ):
                        best = tr
                if best is None:
                    break
                x = max(-1.0, min(1.0, best.threshold / A))
                ts = math.asin(x) if direction > 0 else math.pi - math.asin(x)
                if period:
                    b = element.branches[branch]
                    total += _arc(b.gain, b.offset, A, t, ts)
                t, branch = ts, best.target
            if period:
                b = element.branches[branch]
                total += _arc(b.gain, b.offset, A, t, t1)
    return total / (math.pi * A)
