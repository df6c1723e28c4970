"""Piecewise-linear nonlinear elements: saturation, Hopkins' hysteresis limiter, Ito's relays.

Every element is described by its *branches* (on each branch the output is affine in the input,
``u = gain * e + offset``) and by the *transitions* between branches (the input crosses a
threshold in a given direction). The exact simulator needs nothing else. Each element also has

* a closed-form ``describing_function(A)`` for a sinusoidal input ``A sin(wt)``, which
  python-control's :func:`control.describing_function` and
  :func:`control.describing_function_response` use in place of their numerical fallback;
* ``critical_locus(A) = -1 / N(A)`` (Ito, Appendix I);
* a stateful scalar ``__call__`` (what python-control's numerical describing function calls);
* a vectorised stateful ``output(e)`` for sampled input sequences (Monte-Carlo work).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from ._validate import finite, nonnegative
from ._validate import positive as _positive

__all__ = [
    "Branch",
    "Transition",
    "Element",
    "Linear",
    "Saturation",
    "HysteresisLimiter",
    "Relay",
]


@dataclass(frozen=True)
class Branch:
    """One linear piece of an element: ``u = gain * e + offset``."""

    name: str
    gain: float
    offset: float


@dataclass(frozen=True)
class Transition:
    """Leave the current branch for ``target`` when the input ``e`` crosses ``threshold``.

    ``direction`` is +1 for a crossing with ``e`` rising, -1 for ``e`` falling. ``kind`` names
    the event (``"saturate"``, ``"desaturate"``, ``"dropout"``, ``"switch"``, ``"on"``,
    ``"off"``, ``"reversal"``, ...). With ``on_rate`` the transition fires when the input's
    *rate* ``de/dt`` crosses ``threshold`` in ``direction`` (a reversal of the input, for
    backlash), not the input itself. The branch entered is ``Element.target_branch(tr, e)``
    (``target`` unless the element computes it from the state, as a held output).
    """

    threshold: float
    direction: int
    target: str
    kind: str
    on_rate: bool = False


def _amplitude(A: float) -> float:
    """The amplitude as a float: NaN passes through (see :meth:`Element.describing_function`)."""
    if not isinstance(A, bool | np.bool_):
        try:
            if math.isnan(float(A)):  # type: ignore[arg-type]
                return math.nan
        except (TypeError, ValueError):
            pass
    return nonnegative("amplitude A", A)


_NAN_DF = complex(math.nan, math.nan)


def _ffill(events: np.ndarray, initial: float) -> np.ndarray:
    """Forward-fill a state sequence: NaN means "hold the previous state"."""
    n = events.size
    idx = np.where(np.isnan(events), -1, np.arange(n))
    np.maximum.accumulate(idx, out=idx)
    return np.where(idx >= 0, events[np.maximum(idx, 0)], initial)


class Element(control.DescribingFunctionNonlinearity):
    """Base class of the piecewise-linear elements.

    Subclasses define ``branches``, :meth:`transitions`, :meth:`initial_branch`,
    :meth:`describing_function` and ``_state_sequence``.
    """

    branches: dict[str, Branch]

    def __init__(self) -> None:
        super().__init__()
        self._state: str | None = None
        self._call_table: dict[str, tuple[float, float, tuple[tuple[float, int, str], ...]]] = {}

    # --- structure used by the simulator ---------------------------------------------------
    def transitions(self, branch: str) -> tuple[Transition, ...]:
        """The transitions out of ``branch``."""
        raise NotImplementedError

    def initial_branch(self, e: float) -> str:
        """The branch an element at rest (never switched) is on for the input ``e``."""
        raise NotImplementedError

    def branch_output(self, branch: str, e: float | np.ndarray) -> float | np.ndarray:
        """Output on ``branch`` for input ``e``."""
        b = self.branches[branch]
        return b.gain * np.asarray(e, dtype=float) + b.offset

    def branch_family(self, branch: str) -> str:
        """The name under which ``branch`` recurs from one cycle to the next (itself here; the
        held branches of backlash, named by their held value, are one family)."""
        return branch

    def target_branch(self, tr: Transition, e: float) -> str:
        """The branch entered by the transition ``tr`` at input ``e`` (``tr.target`` here;
        an element with a state-dependent branch, such as a held output, overrides it)."""
        return tr.target

    def check_branch(self, branch: str, e: float, tol: float = 0.0) -> None:
        """Raise ``ValueError`` if ``branch`` is not a consistent state for the input ``e``.

        ``tol`` (>= 0) accepts an input that is past a switching level by at most that much:
        a state taken at a switching instant sits on the level only to rounding.
        """
        if branch not in self.branches:
            raise ValueError(f"branch must be one of {sorted(self.branches)}, got {branch!r}")
        for tr in self.transitions(branch):
            if tr.on_rate:  # fires on the input's rate: no input level is inconsistent
                continue
            past = (e - tr.threshold) * tr.direction
            if past > tol:
                raise ValueError(
                    f"branch {branch!r} is inconsistent with input e = {e}: the element would "
                    f"already have switched to {tr.target!r} at e = {tr.threshold}"
                )

    # --- python-control compatibility -------------------------------------------------------
    def reset(self) -> None:
        """Forget the state used by the scalar ``__call__`` (and its table of branches)."""
        self._state = None
        self._call_table = {}

    def __call__(self, x: float) -> float:
        """Stateful scalar evaluation (python-control's numerical describing function).

        The same steps as :meth:`_advance` (strict crossings, a jump may cross several
        thresholds), read from a table of each branch's gain, offset and transitions built on
        first use (python-control calls this once per sample of its sinusoid).
        """
        x = float(x) if isinstance(x, float) else float(np.squeeze(x))
        state = self.initial_branch(x) if self._state is None else self._state
        table = getattr(self, "_call_table", None)
        if table is None:  # a subclass that did not run Element.__init__
            table = self._call_table = {}
        for _ in range(len(self.branches) + 1):
            row = table.get(state)
            if row is None:
                b = self.branches[state]
                trs = tuple(
                    (tr.threshold, tr.direction, tr.target) for tr in self.transitions(state)
                )
                row = table[state] = (b.gain, b.offset, trs)
            for threshold, direction, target in row[2]:
                if (x - threshold) * direction > 0:
                    state = target
                    break
            else:
                break
        else:
            row = table.get(state)
            if row is None:
                b = self.branches[state]
                row = (b.gain, b.offset, ())
        self._state = state
        return row[0] * x + row[1]

    def _advance(self, state: str, x: float) -> str:
        """The branch after the input sample ``x``, from ``state`` (strict crossings)."""
        for _ in range(len(self.branches) + 1):  # a jump may cross several thresholds
            for tr in self.transitions(state):
                if (x - tr.threshold) * tr.direction > 0:
                    state = tr.target
                    break
            else:
                return state
        return state

    def _isstatic(self) -> bool:
        return False

    def describing_function(self, A: float) -> complex:  # pragma: no cover - abstract
        """``N(A)`` for the input ``A sin(wt)``, ``A >= 0``.

        A NaN amplitude gives ``nan + nan j`` instead of an error, as python-control's own
        elements do: :func:`control.describing_function_response` refines its intersections
        with an optimiser that probes NaN amplitudes once an amplitude grid reaches below the
        first switching level (where ``N = 0`` and ``-1/N`` is not finite). Negative or infinite
        amplitudes, and booleans, raise ``ValueError``.
        """
        raise NotImplementedError

    def critical_locus(self, A: float | np.ndarray) -> complex | np.ndarray:
        """Critical locus ``C(A) = -1 / N(A)`` (Ito 1965, Appendix I).

        Raises ``ValueError`` where ``N(A) = 0`` (the input never reaches a switching level,
        so there is no finite critical point).
        """
        A_arr = np.atleast_1d(np.asarray(A, dtype=float))
        if np.any(np.isnan(A_arr)):
            raise ValueError("amplitude A must be a finite real number, got nan")
        N = np.array([self.describing_function(a) for a in A_arr], dtype=complex)
        if np.any(N == 0):
            bad = A_arr[N == 0]
            raise ValueError(
                f"critical locus undefined for amplitude A = {bad[0]}: N(A) = 0 there "
                "(the input does not reach a switching level)"
            )
        C = -1.0 / N
        return C if np.ndim(A) else complex(C[0])

    # --- sequences ---------------------------------------------------------------------------
    def output(self, e: np.ndarray, branch0: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pass a sampled input sequence through the element, keeping its state.

        Parameters
        ----------
        e : array_like
            Input samples, in time order.
        branch0 : str, optional
            Branch before the first sample (default: as :meth:`initial_branch` of ``e[0]``).

        Returns
        -------
        u : ndarray
            Output samples.
        branch : ndarray of str
            Branch after each sample.
        """
        e = np.asarray(e, dtype=float).reshape(-1)
        if e.size == 0:
            return np.zeros(0), np.zeros(0, dtype=object)
        if not np.all(np.isfinite(e)):
            raise ValueError("e must contain only finite values")
        names = list(self.branches)
        if branch0 is None:
            branch0 = self.initial_branch(float(e[0]))
        elif branch0 not in self.branches:
            raise ValueError(f"branch0 must be one of {names}, got {branch0!r}")
        code = self._state_sequence(e, names.index(branch0))
        gains = np.array([self.branches[n].gain for n in names])
        offsets = np.array([self.branches[n].offset for n in names])
        u = gains[code] * e + offsets[code]
        return u, np.array(names, dtype=object)[code]

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        """Branch index after each sample (vectorised where possible)."""
        raise NotImplementedError

    def _state_sequence_loop(self, e: np.ndarray, code0: int) -> np.ndarray:
        """Reference implementation: a plain loop over the samples."""
        names = list(self.branches)
        state = names[code0]
        out = np.empty(e.size, dtype=int)
        for k, x in enumerate(e):
            state = self._advance(state, float(x))
            out[k] = names.index(state)
        return out


class Linear(Element):
    """A linear gain ``u = gain * e`` (one branch, no switching).

    Examples
    --------
    >>> Linear(2.0).describing_function(1.0)
    (2+0j)
    """

    def __init__(self, gain: float = 1.0) -> None:
        super().__init__()
        self.gain = gain = finite("gain", gain)
        self.branches = {"linear": Branch("linear", gain, 0.0)}

    def __repr__(self) -> str:
        return f"Linear(gain={self.gain!r})"

    def transitions(self, branch: str) -> tuple[Transition, ...]:
        return ()

    def initial_branch(self, e: float) -> str:
        return "linear"

    def describing_function(self, A: float) -> complex:
        if math.isnan(_amplitude(A)):
            return _NAN_DF
        return complex(self.gain)

    def _isstatic(self) -> bool:
        return True

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        return np.zeros(e.size, dtype=int)


def _saturation_df(a_over_A: float) -> float:
    """(2/pi)(asin x + x sqrt(1 - x^2)) for x = a/A <= 1."""
    x = a_over_A
    return (2.0 / math.pi) * (math.asin(x) + x * math.sqrt(max(0.0, 1.0 - x * x)))


class Saturation(Element):
    """Hard saturation: ``u = slope * e`` clipped to ``[-level, level]``.

    Parameters
    ----------
    level : float
        Output limit (> 0). Hopkins' amplifier saturates at 0.5.
    slope : float
        Gain of the linear part (> 0).

    Notes
    -----
    Describing function, for ``a = level / slope`` and ``A > a``,
    ``N(A) = (2 slope / pi) [asin(a/A) + (a/A) sqrt(1 - (a/A)^2)]``; ``N = slope`` for ``A <= a``.

    References
    ----------
    Hopkins 1964, Eqs. 3-6 (the saturated amplifier); Ito 1965, Appendix I(4) and Eq. 195.

    Examples
    --------
    >>> sat = Saturation(0.5)
    >>> float(sat.branch_output(sat.initial_branch(0.3), 0.3))
    0.3
    >>> round(abs(sat.describing_function(1.0)), 6)
    0.608998
    """

    def __init__(self, level: float, slope: float = 1.0) -> None:
        super().__init__()
        self.level = _positive("level", level)
        self.slope = _positive("slope", slope)
        self.corner = self.level / self.slope
        self.branches = {
            "linear": Branch("linear", self.slope, 0.0),
            "upper": Branch("upper", 0.0, self.level),
            "lower": Branch("lower", 0.0, -self.level),
        }

    def __repr__(self) -> str:
        return f"Saturation(level={self.level!r}, slope={self.slope!r})"

    def transitions(self, branch: str) -> tuple[Transition, ...]:
        a = self.corner
        if branch == "linear":
            return (
                Transition(a, +1, "upper", "saturate"),
                Transition(-a, -1, "lower", "saturate"),
            )
        if branch == "upper":
            return (Transition(a, -1, "linear", "desaturate"),)
        if branch == "lower":
            return (Transition(-a, +1, "linear", "desaturate"),)
        raise ValueError(f"branch must be one of {sorted(self.branches)}, got {branch!r}")

    def initial_branch(self, e: float) -> str:
        if e > self.corner:
            return "upper"
        if e < -self.corner:
            return "lower"
        return "linear"

    def describing_function(self, A: float) -> complex:
        A = _amplitude(A)
        if math.isnan(A):  # python-control's optimiser probes NaN amplitudes: NaN in, NaN out
            return _NAN_DF
        if A <= self.corner:
            return complex(self.slope)
        return complex(self.slope * _saturation_df(self.corner / A))

    def _isstatic(self) -> bool:
        return True

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        return np.where(e > self.corner, 1, np.where(e < -self.corner, 2, 0))


# HysteresisLimiter's branch on a run of samples in region [run], after a run in [before]
_HL_CODE = np.array([[2, 2, 0, 0, 1]] + [[2, 0, 0, 0, 1]] * 3 + [[2, 0, 0, 1, 1]], dtype=int)


class HysteresisLimiter(Element):
    """Hopkins' hysteresis-compensated limiter (Figs. 6c and 34).

    On the lower (linear) branch ``u = e`` until ``|e|`` reaches ``level``; the element then
    stays saturated at ``level * sign(e)`` until ``|e|`` falls to ``dropout``, where the output
    drops to the linear value ``e`` (crossings are strict: at ``|e| = dropout`` exactly the
    element is still saturated). In Hopkins' Section V notation ``dropout = S1`` and
    ``level = S2``.

    Parameters
    ----------
    level : float
        Saturation level S2 (> 0); the linear part has unit slope.
    dropout : float
        Dropout point S1, ``0 < dropout < level``.

    Notes
    -----
    For a sinusoid of amplitude ``A > level``, with ``sin(t1) = level/A`` and
    ``sin(t2) = dropout/A`` (``t2`` in the second quadrant of the half-wave),

    ``N(A) = (2/(pi A)) [A(t1 - sin(2 t1)/2)/2 + level(cos t1 + cos t2) + A(t2 - sin(2 t2)/2)/2]
    - j (level - dropout)^2 / (pi A^2)``

    with ``t2 = asin(dropout/A)``: the holding adds in-phase gain and a phase *lag* (negative
    hysteresis). For ``A <= level`` the element is linear, ``N = 1``.

    References
    ----------
    Hopkins 1964, Sections II.A.2 and V.A (Figs. 6c, 34-36).

    Examples
    --------
    >>> hl = HysteresisLimiter(0.5, 0.14)
    >>> u, branch = hl.output([0.0, 0.6, 0.3, 0.1])
    >>> u.tolist(), branch.tolist()
    ([0.0, 0.5, 0.5, 0.1], ['linear', 'upper', 'upper', 'linear'])
    """

    def __init__(self, level: float, dropout: float) -> None:
        super().__init__()
        self.level = _positive("level", level)
        dropout = finite("dropout", dropout)
        if not (0.0 < dropout < self.level):
            raise ValueError(f"dropout must lie in (0, level) = (0, {self.level}), got {dropout!r}")
        self.dropout = dropout
        self.branches = {
            "linear": Branch("linear", 1.0, 0.0),
            "upper": Branch("upper", 0.0, self.level),
            "lower": Branch("lower", 0.0, -self.level),
        }

    def __repr__(self) -> str:
        return f"HysteresisLimiter(level={self.level!r}, dropout={self.dropout!r})"

    def transitions(self, branch: str) -> tuple[Transition, ...]:
        if branch == "linear":
            return (
                Transition(self.level, +1, "upper", "saturate"),
                Transition(-self.level, -1, "lower", "saturate"),
            )
        if branch == "upper":
            return (Transition(self.dropout, -1, "linear", "dropout"),)
        if branch == "lower":
            return (Transition(-self.dropout, +1, "linear", "dropout"),)
        raise ValueError(f"branch must be one of {sorted(self.branches)}, got {branch!r}")

    def initial_branch(self, e: float) -> str:
        # From rest the element has never saturated: it is on the lower (linear) branch,
        # and saturates at once if |e| already exceeds the level.
        if e > self.level:
            return "upper"
        if e < -self.level:
            return "lower"
        return "linear"

    def describing_function(self, A: float) -> complex:
        A = _amplitude(A)
        if math.isnan(A):  # python-control's optimiser probes NaN amplitudes: NaN in, NaN out
            return _NAN_DF
        L, d = self.level, self.dropout
        if A <= L:
            return complex(1.0)
        t1 = math.asin(L / A)
        t2 = math.asin(d / A)  # measured back from pi: the hold ends at pi - t2
        # b1 = (2/pi) [A int_0^t1 sin^2 + L int_t1^(pi-t2) sin + A int_(pi-t2)^pi sin^2]
        b1 = (2.0 / math.pi) * (
            A * (t1 / 2 - math.sin(2 * t1) / 4)
            + L * (math.cos(t1) + math.cos(t2))
            + A * (t2 / 2 - math.sin(2 * t2) / 4)
        )
        a1 = -((L - d) ** 2) / (math.pi * A)
        return complex(b1 / A, a1 / A)

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        # 1 = upper, 2 = lower, 0 = linear; saturate beyond the level, drop out inside the
        # dropout band, hold in between (strict crossings, as the simulator's transitions).
        # A sampled input can jump across the dropout band (e.g. from 0.3 to -0.3): a
        # continuous one would have dropped out on the way, so does the element. Hence the
        # state depends only on the input's region (0: e < -L, 1: -L <= e <= -d, 2: |e| < d,
        # 3: d <= e <= L, 4: e > L) and on the region of the run of samples before: a hold
        # region keeps a saturated branch only if the run before it saturated on its side.
        e = np.asarray(e, dtype=float)
        if e.size == 0:
            return np.zeros(0, dtype=int)
        L, d = self.level, self.dropout
        reg = np.add(e >= -L, e > -d, dtype=np.int8)
        reg += e >= d
        reg += e > L
        starts = np.flatnonzero(reg[1:] != reg[:-1]) + 1
        run = reg[np.concatenate(([0], starts))]
        before = np.empty_like(run)
        before[0] = (2, 4, 0)[code0]  # the initial branch as the region that puts it there
        before[1:] = run[:-1]
        code = _HL_CODE[before, run]
        return np.repeat(code, np.diff(np.concatenate(([0], starts, [e.size]))))


class Relay(Element):
    """Ito's on-off family: pure on-off, with hysteresis, with a dead zone, or with both.

    The output is ``+h``, ``-h`` or (with a dead zone) ``0``. With ``deadzone = d`` and
    ``hysteresis = D`` the relay switches on (to ``+h``) when ``e`` rises through ``d + D`` and
    off (to 0) when it falls through ``d - D``; symmetrically for negative ``e``. With no dead
    zone it switches between ``+h`` and ``-h`` at ``e = +D`` (rising) and ``e = -D`` (falling):
    Ito's delta is ``hysteresis`` for the on-off with hysteresis and ``deadzone`` for the on-off
    with dead zone.

    Parameters
    ----------
    h : float
        Output level (> 0).
    hysteresis : float
        Half-width of the hysteresis (>= 0; with a dead zone, ``hysteresis <= deadzone``).
    deadzone : float
        Half-width of the dead zone (>= 0).

    Notes
    -----
    With ``on = d + D`` and ``off = d - D``, for ``A >= on``,
    ``N(A) = (2h/(pi A)) [sqrt(1 - (on/A)^2) + sqrt(1 - (off/A)^2)] - j 4 h D / (pi A^2)``,
    and ``N = 0`` for ``A < on`` (no switching, no fundamental).

    References
    ----------
    Ito 1965, Fig. 25, Eqs. 112-116 and Appendix I(1)-(3).

    Examples
    --------
    >>> relay = Relay(1.0, hysteresis=0.5)
    >>> C = relay.critical_locus(1.0)       # Ito App. I(1a): -(pi/4h)(sqrt(A^2-d^2) + j d)
    >>> round(C.real, 6), round(C.imag, 6)
    (-0.680175, -0.392699)
    """

    def __init__(self, h: float, hysteresis: float = 0.0, deadzone: float = 0.0) -> None:
        super().__init__()
        self.h = _positive("h", h)
        self.hysteresis = nonnegative("hysteresis", hysteresis)
        self.deadzone = nonnegative("deadzone", deadzone)
        if self.deadzone > 0 and self.hysteresis > self.deadzone:
            raise ValueError(
                f"hysteresis must lie in [0, deadzone] = [0, {self.deadzone}] when a dead zone "
                f"is present, got {self.hysteresis!r}"
            )
        self.on = self.deadzone + self.hysteresis
        self.off = self.deadzone - self.hysteresis
        self.branches = {
            "plus": Branch("plus", 0.0, self.h),
            "minus": Branch("minus", 0.0, -self.h),
        }
        if self.deadzone > 0:
            self.branches["off"] = Branch("off", 0.0, 0.0)

    def __repr__(self) -> str:
        return f"Relay(h={self.h!r}, hysteresis={self.hysteresis!r}, deadzone={self.deadzone!r})"

    @property
    def has_deadzone(self) -> bool:
        return self.deadzone > 0

    def transitions(self, branch: str) -> tuple[Transition, ...]:
        if branch not in self.branches:
            raise ValueError(f"branch must be one of {sorted(self.branches)}, got {branch!r}")
        if not self.has_deadzone:
            if branch == "plus":
                return (Transition(-self.hysteresis, -1, "minus", "switch"),)
            return (Transition(self.hysteresis, +1, "plus", "switch"),)
        if branch == "off":
            return (
                Transition(self.on, +1, "plus", "on"),
                Transition(-self.on, -1, "minus", "on"),
            )
        if branch == "plus":
            return (Transition(self.off, -1, "off", "off"),)
        return (Transition(-self.off, +1, "off", "off"),)

    def initial_branch(self, e: float) -> str:
        if self.has_deadzone:
            if e > self.on:
                return "plus"
            if e < -self.on:
                return "minus"
            return "off"
        # Inside the hysteresis band a relay at rest has no preferred state: take the sign
        # of the input (plus at e = 0).
        return "plus" if e >= 0 else "minus"

    def describing_function(self, A: float) -> complex:
        A = _amplitude(A)
        if math.isnan(A):  # python-control's optimiser probes NaN amplitudes: NaN in, NaN out
            return _NAN_DF
        if A < self.on or A == 0.0:
            return 0j
        on, off = self.on / A, self.off / A
        re = (2 * self.h / (math.pi * A)) * (
            math.sqrt(max(0.0, 1 - on * on)) + math.sqrt(max(0.0, 1 - off * off))
        )
        im = -4 * self.h * self.hysteresis / (math.pi * A * A)
        return complex(re, im)

    def _state_sequence(self, e: np.ndarray, code0: int) -> np.ndarray:
        names = list(self.branches)
        plus, minus = names.index("plus"), names.index("minus")
        if not self.has_deadzone:
            ev = np.full(e.size, np.nan)
            ev[e > self.hysteresis] = plus
            ev[e < -self.hysteresis] = minus
            return _ffill(ev, code0).astype(int)
        off = names.index("off")
        ev = np.full(e.size, np.nan)
        ev[np.abs(e) < self.off] = off
        ev[e > self.on] = plus
        ev[e < -self.on] = minus
        code = _ffill(ev, code0).astype(int)
        # A state can also be left inside the band it does not own (e.g. "minus" with e above
        # -off): mark those samples as switching off and fill again until consistent.
        for _ in range(e.size + 1):
            wrong = ((code == minus) & (e > -self.off)) | ((code == plus) & (e < self.off))
            if not np.any(wrong):
                break
            ev[wrong] = off
            code = _ffill(ev, code0).astype(int)
        return code
