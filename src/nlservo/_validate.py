"""Argument checks shared by the public functions: each raises ``ValueError`` naming the
parameter and the allowed range."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

__all__ = [
    "finite",
    "positive",
    "nonnegative",
    "positive_or_inf",
    "one_of",
    "positive_array",
    "renamed_keywords",
]


def finite(name: str, value: object) -> float:
    """``value`` as a float, or ``ValueError`` if it is not a finite real number.

    Booleans are refused: ``Saturation(True)`` is a mistake, not a level of 1.0.
    """
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be a finite real number, got the boolean {value!r}")
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return out


def positive(name: str, value: object) -> float:
    """``value`` as a float, or ``ValueError`` unless it is finite and > 0."""
    out = finite(name, value)
    if out <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return out


def nonnegative(name: str, value: object) -> float:
    """``value`` as a float, or ``ValueError`` unless it is finite and >= 0."""
    out = finite(name, value)
    if out < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return out


def positive_or_inf(name: str, value: object) -> float:
    """``value`` as a float, or ``ValueError`` unless it is > 0 (``inf`` allowed: an ideal part)."""
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be a number > 0 (inf allowed), got the boolean {value!r}")
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number > 0 (inf allowed), got {value!r}") from None
    if not out > 0:  # NaN fails too
        raise ValueError(f"{name} must be a number > 0 (inf allowed), got {value!r}")
    return out


def one_of(name: str, value: object, choices: tuple[object, ...] | list[object]) -> object:
    """``value`` itself, or ``ValueError`` listing the allowed ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def positive_array(name: str, values: object) -> np.ndarray:
    """``values`` as a non-empty float array, or ``ValueError`` unless every entry is finite, > 0."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        raise ValueError(f"{name} must not be empty")
    ok = np.isfinite(a) & (a > 0.0)
    if not np.all(ok):
        raise ValueError(f"{name} must be finite and > 0, got {float(a[~ok].ravel()[0])!r}")
    return a


_F = TypeVar("_F", bound=Callable[..., Any])


def renamed_keywords(**old_to_new: str) -> Callable[[_F], _F]:
    """Keep an old keyword of a public function working, with a ``DeprecationWarning``.

    ``@renamed_keywords(umax="level")`` makes ``f(umax=1.0)`` call ``f(level=1.0)`` and warn;
    passing both is a ``TypeError``.
    """

    def decorate(func: _F) -> _F:
        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            for old, new in old_to_new.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{func.__name__}() got both {old!r} and {new!r}")
                    warnings.warn(
                        f"{func.__name__}(): the keyword {old!r} is deprecated; use {new!r}",
                        DeprecationWarning,
                        stacklevel=2,
                    )
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate
