"""Type aliases of the public API."""

from __future__ import annotations

from typing import TypeAlias

import control

__all__ = ["Plant"]

#: A SISO linear time-invariant plant, continuous time: what every function that takes
#: ``plant`` accepts (it is converted with :func:`control.ss` and checked to be proper).
Plant: TypeAlias = control.TransferFunction | control.StateSpace
