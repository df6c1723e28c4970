"""The pieces of the sensitivity studies: max_shifts."""

from __future__ import annotations

import numpy as np
import pytest


def test_max_shifts_arrays_and_missing_fields():
    from nlservo.hardware import max_shifts

    rows = [
        dict(case="a", imperfection="ideal", f=1.0, e=np.array([1.0, 0.5])),
        dict(case="a", imperfection="x", f=1.5, e=np.array([1.0, 0.2]), extra=3.0),
    ]
    assert max_shifts(rows) == {"x": {"f": 0.5, "e": pytest.approx(0.3)}}
