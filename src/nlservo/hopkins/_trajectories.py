"""Closed-form trajectories of the normalised servo, forwards and backwards in time (private).

The saturated (Eq. 6) and linear (Eq. 5) flows and the root finders that the Fig. 3 and
scaling constructions and the graphical error models share.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import brentq

from .._lti import AffineFlow


def _sat_flow(zeta: float, level: float) -> AffineFlow:
    return AffineFlow([[0.0, 1.0], [0.0, -2.0 * zeta]], [0.0, -level])


def _lin_flow(zeta: float) -> AffineFlow:
    return AffineFlow([[0.0, 1.0], [-1.0, -2.0 * zeta]], [0.0, 0.0])


class _TwoWayFlow:
    """An affine flow evaluated at offsets of either sign (backwards: the flow of -M, -b)."""

    def __init__(self, flow: AffineFlow) -> None:
        self.fwd = flow
        self.bwd = AffineFlow(-flow.M, -flow.b)
        self.M = flow.M

    def states(self, x0: Sequence[float], t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((t.size, self.fwd.n))
        pos = t >= 0
        if np.any(pos):
            out[pos] = self.fwd.states(x0, t[pos])
        if np.any(~pos):
            out[~pos] = self.bwd.states(x0, -t[~pos])
        return out

    def state(self, x0: Sequence[float], t: float) -> np.ndarray:
        return self.states(x0, np.array([t]))[0]


def _cross2(u: Sequence[float], v: Sequence[float]) -> float:
    """z-component of the cross product of two plane vectors."""
    return float(u[0] * v[1] - u[1] * v[0])


def _root_in(f, lo: float, hi: float, n: int = 400) -> float | None:
    """First root of ``f`` on ``[lo, hi]`` (scan ``n`` points, then Brent); None if none."""
    grid = np.linspace(lo, hi, n + 1)
    vals = np.array([f(x) for x in grid])
    for k in range(n):
        if vals[k] == 0.0:
            return float(grid[k])
        if vals[k] * vals[k + 1] < 0:
            return float(brentq(f, grid[k], grid[k + 1], xtol=1e-15, rtol=1e-15))
    if vals[-1] == 0.0:
        return float(grid[-1])
    return None


def _time_to_level(flow: AffineFlow, x0: np.ndarray, level: float, what: str) -> float:
    """First time the saturated trajectory from ``x0`` falls to ``e = level``."""

    def f(t: float) -> float:
        return float(flow.state(x0, t)[0] - level)

    if f(0.0) <= 0:
        return 0.0
    hi = 1.0
    while f(hi) > 0:
        hi *= 2.0
        if hi > 1e6:  # pragma: no cover - the saturated error falls without bound
            raise ValueError(f"{what} never reaches e = {level}")
    return float(brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-15))
