"""Backlash: the play operator, an element whose memory is a held output.

On the two engaged branches the output follows the input at ``slope`` with the play taken up
on one side, ``u = slope (e -+ width/2)``; when the input reverses (``de/dt`` passes through
zero) the output is held at its value, and the held branch ends when the input has crossed the
play, at ``e = u/slope +- width/2``. So a branch carries a state-dependent offset (the held
value, in the branch name ``"held:<value>"``) and a transition fires on the input's *rate*
(``Transition.on_rate``), both found exactly by root finding on the closed-form segments.
"""

from __future__ import annotations

import math

import numpy as np

from ._elements import _NAN_DF, Branch, Element, Transition, _amplitude
from ._validate import finite, nonnegative, positive

__all__ = ["Backlash"]


class _HeldBranches(dict):
    """The element's branches: the two engaged ones, and a held one for any held value."""

    def __missing__(self, name: str) -> Branch:
        if isinstance(name, str) and name.startswith("held:"):
            try:
                z = float(name[5:])
            except ValueError:
                raise KeyError(name) from None
            if math.isfinite(z):
                br = Branch(name, 0.0, z)
                self[name] = br
                return br
        raise KeyError(name)

    def __contains__(self, name: object) -> bool:
        if dict.__contains__(self, name):
            return True
        try:
            self[name]  # type: ignore[index]
        except KeyError:
            return False
        return True


def held(value: float) -> str:
    """The name of the held branch at output ``value``."""
    return f"held:{float(value)!r}"


class Backlash(Element):
    """Backlash (the play operator) of total width ``width`` and slope ``slope``.

    The output follows the input at ``slope`` once the input has taken up the play, and is
    held while the input reverses inside it: ``u = slope (e - width/2)`` while pushing up,
    ``u = slope (e + width/2)`` while pushing down, ``u`` constant in between.

    Parameters
    ----------
    width : float
        Total play (>= 0): the input moves ``width`` between taking up the play on one side
        and on the other. python-control's ``friction_backlash_nonlinearity(b)`` uses the same
        convention (its ``b`` is the total play: it holds while ``|e - center| <= b/2``).
    slope : float
        Gain of the engaged branches (> 0).
    output0 : float
        The held output of the element at rest (default 0: centred play).

    Notes
    -----
    For ``A > width/2``, with ``x = 1 - width/A`` and ``f(x) = (2/pi)(asin x + x sqrt(1 - x^2))``,

    ``N(A) = slope [(1 + f(x))/2 - j (2 width/A - (width/A)^2)/pi]``,

    and ``N = 0`` for ``A <= width/2`` (the output never moves). This is python-control's
    ``friction_backlash_nonlinearity(width).describing_function`` times ``slope``.

    References
    ----------
    Gelb and Vander Velde 1968, sec. 2.5; Slotine and Li 1991, sec. 5.2; Atherton 1975.

    Examples
    --------
    >>> bl = Backlash(0.2)
    >>> u, branch = bl.output([0.0, 0.05, 0.3, 0.25, 0.0])
    >>> [round(float(v), 12) for v in u]
    [0.0, 0.0, 0.2, 0.2, 0.1]
    >>> import control
    >>> abs(bl.describing_function(1.0) - control.friction_backlash_nonlinearity(0.2).describing_function(1.0)) < 1e-15
    True
    """

    def __init__(self, width: float, slope: float = 1.0, *, output0: float = 0.0) -> None:
        super().__init__()
        self.width = nonnegative("width", width)
        self.slope = positive("slope", slope)
        self.output0 = finite("output0", output0)
        self.half = 0.5 * self.width
        self.branches = _HeldBranches(
            up=Branch("up", self.slope, -self.slope * self.half),
            down=Branch("down", self.slope, self.slope * self.half),
        )

    def __repr__(self) -> str:
        return f"Backlash(width={self.width!r}, slope={self.slope!r}, output0={self.output0!r})"

    # --- structure for the simulator ------------------------------------------------------
    def transitions(self, branch: str) -> tuple[Transition, ...]:
        if branch == "up":  # pushing up until the input turns back
            return (Transition(0.0, -1, "held", "reversal", on_rate=True),)
        if branch == "down":
            return (Transition(0.0, +1, "held", "reversal", on_rate=True),)
        z = self._held_value(branch)
        c = z / self.slope
        return (
            Transition(c + self.half, +1, "up", "engage"),
            Transition(c - self.half, -1, "down", "engage"),
        )

    def branch_family(self, branch: str) -> str:
        return "held" if branch.startswith("held:") else branch

    def target_branch(self, tr: Transition, e: float) -> str:
        """At a reversal the output is held at its value on the engaged branch."""
        if tr.kind == "reversal":
            return held(self.branch_output("up" if tr.direction < 0 else "down", e))
        return tr.target

    def initial_branch(self, e: float) -> str:
        # At rest the element holds output0, or (if e lies outside the play around it) the
        # nearer engaged value, so that the held branch is consistent with e.
        c = self.output0 / self.slope
        if e > c + self.half:
            return held(self.slope * (e - self.half))
        if e < c - self.half:
            return held(self.slope * (e + self.half))
        return held(self.output0)

    def _held_value(self, branch: str) -> float:
        if branch not in self.branches or not branch.startswith("held:"):
            raise ValueError(f"branch must be 'up', 'down' or 'held:<value>', got {branch!r}")
        return self.branches[branch].offset

    def check_branch(self, branch: str, e: float, tol: float = 0.0) -> None:
        if branch in ("up", "down"):
            return  # either engaged branch is consistent with any input: it is the motion
        z = self._held_value(branch)
        if abs(e - z / self.slope) > self.half + tol:
            raise ValueError(
                f"branch {branch!r} is inconsistent with input e = {e}: the play would already "
                f"have been taken up at e = {z / self.slope:+.6g} -+ {self.half}"
            )

    # --- sequences and python-control compatibility ---------------------------------------
    def __call__(self, x: float) -> float:
        x = float(np.squeeze(x))
        z = self.output0 if self._state is None else float(self._state)
        z = self._play(z, x)
        self._state = z  # type: ignore[assignment]
        return z

    def _play(self, z: float, x: float) -> float:
        c = z / self.slope
        if x > c + self.half:
            return self.slope * (x - self.half)
        if x < c - self.half:
            return self.slope * (x + self.half)
        return z

    def output(self, e: np.ndarray, branch0: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The play operator on a sampled input; branches ``"up"``, ``"down"`` or held."""
        e = np.asarray(e, dtype=float).reshape(-1)
        if not np.all(np.isfinite(e)):
            raise ValueError("e must contain only finite values")
        z = self.output0 if branch0 is None else self.branches[branch0].offset
        u = np.empty(e.size)
        names = np.empty(e.size, dtype=object)
        for k, x in enumerate(e):
            new = self._play(z, float(x))
            names[k] = ("up" if new > z else "down") if new != z else held(new)
            u[k] = z = new
        return u, names

    def describing_function(self, A: float) -> complex:
        A = _amplitude(A)
        if math.isnan(A):  # python-control's optimiser probes NaN amplitudes: NaN in, NaN out
            return _NAN_DF
        if A <= self.half:
            return 0j
        w = self.width / A
        x = 1.0 - w
        f = (2.0 / math.pi) * (math.asin(x) + x * math.sqrt(max(0.0, 1.0 - x * x)))
        return self.slope * complex(0.5 * (1.0 + f), -(2.0 * w - w * w) / math.pi)
