"""Closed-form trajectories of the normalised servo, forwards and backwards in time (private).

The saturated (Eq. 6) and linear (Eq. 5) flows and the root finders that the Fig. 3 and
scaling constructions and the graphical error models share.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.optimize import brentq

from .._lti import AffineFlow


# The flows are cached: a sweep (the design map, the settling comparison) builds the same
# few flows for every cell, and a flow's anchors are deterministic, so sharing it changes no
# value.
@lru_cache(maxsize=128)
def _sat_flow(zeta: float, level: float) -> AffineFlow:
    return AffineFlow([[0.0, 1.0], [0.0, -2.0 * zeta]], [0.0, -level])


@lru_cache(maxsize=128)
def _lin_flow(zeta: float) -> AffineFlow:
    return AffineFlow([[0.0, 1.0], [-1.0, -2.0 * zeta]], [0.0, 0.0])


@lru_cache(maxsize=128)
def _reversed_flow(flow: AffineFlow) -> AffineFlow:
    """The flow backwards in time: that of ``-M, -b``."""
    return AffineFlow(-flow.M, -flow.b)


class _TwoWayFlow:
    """An affine flow evaluated at offsets of either sign (backwards: the flow of -M, -b)."""

    def __init__(self, flow: AffineFlow) -> None:
        self.fwd = flow
        self.bwd = _reversed_flow(flow)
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

    def state(self, x0: Sequence[float], t: float | np.ndarray) -> np.ndarray:
        """The state at one offset ``t``, shape (n,); for a 1-D array of offsets the states
        as columns, shape (n, len(t)), so that ``x[0]`` is the error either way and a scalar
        expression in ``state`` evaluates a whole grid in one call (:func:`_root_in`)."""
        if np.ndim(t) == 0:
            # the same single-offset evaluation as states(), without its sign masks and
            # batching: AffineFlow.state is states() at one offset by the same arithmetic
            if t >= 0:
                return self.fwd.state(x0, t)
            return self.bwd.state(x0, -t)
        return self.states(x0, t).T


def _cross2(u: Sequence[float], v: Sequence[float]) -> float | np.ndarray:
    """z-component of the cross product of two plane vectors (elementwise for columns)."""
    out = u[0] * v[1] - u[1] * v[0]
    return float(out) if np.ndim(out) == 0 else out


# A vectorised grid value whose magnitude is below this fraction of the largest magnitude
# within _SIGN_WINDOW grid points of it is recomputed by the scalar call: there, the two
# evaluations' different rounding (ulps of the states) could decide the sign, and the scan
# must bracket exactly what the point-by-point scan does. The envelope is local, not global,
# so that a decaying tail (an overdamped trajectory) is not mistaken for a near-root.
_SIGN_GUARD = 1e-9
_SIGN_WINDOW = 8


def _vectorised(f, x: np.ndarray) -> np.ndarray | None:
    """``f(x)`` for an array ``x`` if ``f`` maps it elementwise to floats, else None."""
    try:
        with np.errstate(all="ignore"):
            v = f(x)
    except (TypeError, ValueError, IndexError):  # scalar-only: float(), math.*, truth tests
        return None
    if isinstance(v, np.ndarray) and v.shape == x.shape and v.dtype.kind == "f":
        return v.astype(float)
    return None


def _grid_values(f, grid: np.ndarray) -> np.ndarray:
    """``f`` on ``grid``: one vectorised call where ``f`` accepts an array (and gives the
    scalar values up to rounding), else one call per point.

    Where the vectorised values are too small for their sign to be certain (within
    ``_SIGN_GUARD`` of the largest nearby, or not finite), and at both ends as a check that the
    vectorised call means the same function, the scalar values are used, so the signs, and
    the first bracket, are those of the point-by-point scan.
    """
    # a two-point probe first: a scalar-only f costs one cheap failed call, not a grid
    vals = None
    if _vectorised(f, grid[[0, -1]]) is not None:
        vals = _vectorised(f, grid)
    if vals is not None:
        finite = np.isfinite(vals)
        mag = np.where(finite, np.abs(vals), 0.0)
        half = _SIGN_WINDOW
        envelope = sliding_window_view(np.pad(mag, half, mode="edge"), 2 * half + 1).max(axis=1)
        ends = (float(f(grid[0])), float(f(grid[-1])))
        if all(
            v == u or abs(v - u) <= _SIGN_GUARD * env
            for v, u, env in zip(ends, vals[[0, -1]], envelope[[0, -1]], strict=True)
        ):
            vals[0], vals[-1] = ends
            unsure = ~(finite & (mag > _SIGN_GUARD * envelope))
            for k in np.flatnonzero(unsure[1:-1]) + 1:
                vals[k] = f(grid[k])
            return vals
    return np.array([f(x) for x in grid])


def _root_in(f, lo: float, hi: float, n: int = 400) -> float | None:
    """First root of ``f`` on ``[lo, hi]`` (scan ``n`` points, then Brent); None if none.

    The scan evaluates the grid in one call where ``f`` is vectorised (:func:`_grid_values`:
    the same bracket as the point-by-point scan); Brent's method refines the bracketed root
    on the scalar ``f`` to machine precision.
    """
    grid = np.linspace(lo, hi, n + 1)
    vals = _grid_values(f, grid)
    # the first grid point that is a root or starts a sign change
    hit = np.flatnonzero((vals[:-1] == 0.0) | (vals[:-1] * vals[1:] < 0))
    if hit.size:
        k = int(hit[0])
        if vals[k] == 0.0:
            return float(grid[k])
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
