"""The response protocol: what every response object of the library offers.

A response (:class:`nlservo.Response` of the exact simulator, the time-optimal
:class:`nlservo.TimeOptimalResult`, a :class:`nlservo.ChainedResponse`, the circuit model's
:class:`nlservo.hardware.CircuitResponse`) is evaluated at any instant and answers two questions exactly:
when does the error cross a level (:meth:`ResponseLike.crossings`), and where does it turn
(:meth:`ResponseLike.extrema`). The figures of merit (:func:`nlservo.step_metrics`) are
computed from those answers only, so they apply to every response alike.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ResponseLike", "merge_times"]


@runtime_checkable
class ResponseLike(Protocol):
    """The interface :func:`nlservo.step_metrics` reads.

    Attributes
    ----------
    t_end : float
        The end of the response.
    """

    t_end: float

    def e_at(self, t):
        """The error ``e`` at time(s) ``t`` (a float for a scalar ``t``)."""
        ...

    def edot_at(self, t):
        """The error rate ``de/dt`` at time(s) ``t``."""
        ...

    def final_error(self) -> float:
        """The error the response settles to; ``ValueError`` if it does not settle."""
        ...

    def crossings(self, level: float, direction: int = 0) -> np.ndarray:
        """Increasing times where ``e`` crosses ``level`` (``direction`` +1 rising, -1
        falling, 0 both)."""
        ...

    def extrema(self, after: float = 0.0, before: float | None = None) -> np.ndarray:
        """Increasing times in ``(after, before]`` where ``e`` turns (``de/dt`` changes
        sign)."""
        ...


def merge_times(times: Iterable[float], rtol: float = 1e-12) -> np.ndarray:
    """Sorted times with near-duplicates merged (closer than ``rtol * max(1, t)``).

    A crossing at a segment boundary is seen from both segments; the two sightings agree to
    rounding, and count once.
    """
    merged: list[float] = []
    for t in sorted(times):
        if not merged or t - merged[-1] > rtol * max(1.0, t):
            merged.append(float(t))
    return np.array(merged)
