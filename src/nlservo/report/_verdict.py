"""One verdict vocabulary for the book, and the one function that derives a verdict."""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["Comparison", "Verdict", "combine", "compare", "judge_checks"]


class Verdict(enum.StrEnum):
    """The verdict on a thesis claim, on one scale for the whole book.

    ``CONFIRMED``
        The recomputation agrees with the claim as printed, within the stated tolerance.
    ``CORRECTED`` ("confirmed with a correction")
        It agrees once an identified error in the thesis or its OCR (a misprint, a slip, a wrong
        sign, recorded on the errata page) is corrected; the substance of the claim stands.
    ``PARTLY`` ("partly confirmed")
        Some parts of the claim hold and others do not (a claim half refuted is this, never
        "confirmed with a correction").
    ``NOT_CONFIRMED``
        The recomputation contradicts the claim.

    Examples
    --------
    >>> str(Verdict.CORRECTED)
    'confirmed with a correction'
    """

    CONFIRMED = "confirmed"
    CORRECTED = "confirmed with a correction"
    PARTLY = "partly confirmed"
    NOT_CONFIRMED = "not confirmed"

    def __str__(self) -> str:
        return self.value

    @property
    def meaning(self) -> str:
        """What the verdict says, in one sentence (the book's definition of its scale)."""
        return _MEANINGS[self]

    @property
    def holds(self) -> bool:
        """Whether the claim's substance stands (confirmed, or confirmed with a correction)."""
        return self in (Verdict.CONFIRMED, Verdict.CORRECTED)


_MEANINGS = {
    Verdict.CONFIRMED: "The recomputation agrees with the claim as printed, within the stated "
    "tolerance.",
    Verdict.CORRECTED: "The recomputation agrees once an identified error in the thesis or its OCR "
    "(a misprint, a slip, a wrong sign; see the errata) is corrected; the substance stands.",
    Verdict.PARTLY: "Some parts of the claim hold and others do not.",
    Verdict.NOT_CONFIRMED: "The recomputation contradicts the claim.",
}


def _as_array(x: object, name: str) -> np.ndarray:
    if isinstance(x, bool):
        raise ValueError(f"{name} must be a number or an array of numbers, got a bool")
    a = np.atleast_1d(np.asarray(x, dtype=float))
    if a.size == 0:
        raise ValueError(f"{name} must hold at least one value")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return a


@dataclass(frozen=True)
class Comparison:
    """A thesis number (or several) against its recomputation, with the tolerance and verdict.

    Built by :func:`compare`. ``deviation`` is the largest absolute (or, with ``relative``,
    relative) deviation; ``within`` counts the values inside the tolerance.
    """

    thesis: np.ndarray
    recomputed: np.ndarray
    tolerance: float
    relative: bool
    deviation: float
    within: int
    corrected_deviation: float | None
    verdict: Verdict

    @property
    def count(self) -> int:
        """How many values were compared."""
        return int(self.thesis.size)

    @property
    def margin(self) -> float:
        """``(tolerance - deviation) / tolerance``: near 0 the verdict is knife-edge."""
        return (self.tolerance - self.deviation) / self.tolerance


def _deviation(thesis: np.ndarray, recomputed: np.ndarray, relative: bool) -> np.ndarray:
    d = np.abs(recomputed - thesis)
    if relative:
        if np.any(thesis == 0):
            raise ValueError("thesis must be non-zero everywhere for a relative comparison")
        d = d / np.abs(thesis)
    return d


def compare(
    thesis: object,
    recomputed: object,
    tolerance: float,
    *,
    relative: bool = False,
    corrected: object | None = None,
) -> Comparison:
    """Compare thesis values with their recomputation and derive the verdict.

    The verdict is ``CONFIRMED`` if every deviation is within ``tolerance``; otherwise
    ``CORRECTED`` if the ``corrected`` thesis values (after an identified misprint or OCR slip)
    are all within it; otherwise ``PARTLY`` if some of several values are within it, else
    ``NOT_CONFIRMED``. The tolerance must be the one stated in the book for this comparison
    (a reading accuracy, a graphical accuracy, a rounding half-unit); it is never widened to
    make a mismatch disappear.

    Parameters
    ----------
    thesis, recomputed : float or array_like
        The printed values and the recomputed ones (same shape).
    tolerance : float
        Largest deviation that counts as agreement, > 0 (relative if ``relative``).
    relative : bool
        Compare ``|recomputed - thesis| / |thesis|``.
    corrected : float or array_like, optional
        The thesis values with the identified corrections applied.

    Returns
    -------
    Comparison

    Raises
    ------
    ValueError
        If a value is not finite, the shapes differ, or ``tolerance`` is not > 0.

    Examples
    --------
    >>> c = compare(0.14, 0.1494, 0.01)
    >>> c.verdict, round(c.deviation, 4)
    (<Verdict.CONFIRMED: 'confirmed'>, 0.0094)
    >>> compare([1.0, 2.0], [1.0, 2.5], 0.1).verdict
    <Verdict.PARTLY: 'partly confirmed'>
    >>> compare(0.659, 0.680, 0.005, corrected=0.680).verdict
    <Verdict.CORRECTED: 'confirmed with a correction'>
    """
    t = _as_array(thesis, "thesis")
    r = _as_array(recomputed, "recomputed")
    if t.shape != r.shape:
        raise ValueError(f"thesis and recomputed must have one shape, got {t.shape} and {r.shape}")
    if isinstance(tolerance, bool) or not np.isfinite(tolerance) or tolerance <= 0:
        raise ValueError(f"tolerance must be a finite number > 0, got {tolerance!r}")
    d = _deviation(t, r, relative)
    dev = float(d.max())
    within = int(np.count_nonzero(d <= tolerance))
    cdev = None
    if corrected is not None:
        c = _as_array(corrected, "corrected")
        if c.shape != t.shape:
            raise ValueError(f"corrected must have the shape of thesis {t.shape}, got {c.shape}")
        cdev = float(_deviation(c, r, relative).max())
    if dev <= tolerance:
        v = Verdict.CONFIRMED
    elif cdev is not None and cdev <= tolerance:
        v = Verdict.CORRECTED
    elif within > 0:
        v = Verdict.PARTLY
    else:
        v = Verdict.NOT_CONFIRMED
    return Comparison(t, r, float(tolerance), relative, dev, within, cdev, v)


def judge_checks(checks: Mapping[str, bool] | Iterable[bool]) -> Verdict:
    """The verdict on a claim made of yes/no parts: all hold, some hold, or none.

    Parameters
    ----------
    checks : mapping of str to bool, or iterable of bool
        One entry per part of the claim: whether the recomputation bears it out.

    Returns
    -------
    Verdict
        ``CONFIRMED`` (all), ``PARTLY`` (some), ``NOT_CONFIRMED`` (none).

    Examples
    --------
    >>> judge_checks({"increases settling time": False, "keeps overshoot": True})
    <Verdict.PARTLY: 'partly confirmed'>
    """
    values = list(checks.values()) if isinstance(checks, Mapping) else list(checks)
    if not values:
        raise ValueError("checks must hold at least one part")
    if not all(isinstance(v, (bool, np.bool_)) for v in values):
        raise ValueError(f"checks must be booleans, got {values!r}")
    n = sum(bool(v) for v in values)
    if n == len(values):
        return Verdict.CONFIRMED
    return Verdict.PARTLY if n else Verdict.NOT_CONFIRMED


def combine(verdicts: Iterable[Verdict | Comparison]) -> Verdict:
    """The verdict on a claim from the verdicts on its parts.

    All confirmed: confirmed; all holding, some only with a correction: confirmed with a
    correction; none holding: not confirmed; anything else: partly confirmed.

    Examples
    --------
    >>> combine([Verdict.CONFIRMED, Verdict.CORRECTED])
    <Verdict.CORRECTED: 'confirmed with a correction'>
    >>> combine([Verdict.CONFIRMED, Verdict.NOT_CONFIRMED])
    <Verdict.PARTLY: 'partly confirmed'>
    """
    vs = [v.verdict if isinstance(v, Comparison) else Verdict(v) for v in verdicts]
    if not vs:
        raise ValueError("verdicts must hold at least one verdict")
    if all(v is Verdict.CONFIRMED for v in vs):
        return Verdict.CONFIRMED
    if all(v.holds for v in vs):
        return Verdict.CORRECTED
    if all(v is Verdict.NOT_CONFIRMED for v in vs):
        return Verdict.NOT_CONFIRMED
    return Verdict.PARTLY
