"""The truncated-series kernels of the oscillation scans (``_oscillation._SeriesKernels``).

On a scan grid the sums are read from a table of matrix products over the distinct (lam, x)
values; elsewhere they are summed point by point. Both must equal the series summed directly
from python-control's frequency response.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from nlservo._lti import as_state_space
from nlservo._oscillation import _SeriesKernels

PLANT = control.tf([2.0], [1, 3, 3, 1])  # 2/(1+s)^3: no closed form, the series kernels


def _direct(lam: float, x: float, nharm: int) -> tuple[float, float, float]:
    """The three sums term by term, G(jn lam) from control's own evaluation."""
    SR = SI = dSR = 0.0
    for n in range(1, nharm + 1):
        g = complex(PLANT(1j * n * lam))
        SR += g.real * math.sin(n * x) / n
        SI += g.imag * math.cos(n * x) / n
        dSR += g.real * math.cos(n * x)
    return SR, SI, dSR


@pytest.fixture(scope="module")
def kernels():
    return _SeriesKernels(as_state_space(PLANT), nharm=60)


@pytest.fixture(scope="module")
def grid():
    lam = np.geomspace(0.2, 5.0, 40)
    beta = np.linspace(0.02, math.pi - 0.02, 25)
    return np.meshgrid(lam, beta, indexing="ij")


def test_grid_table_equals_point_by_point_sums(kernels, grid, monkeypatch):
    L, B = grid
    xs = (2 * B, np.zeros_like(B), math.pi - B)
    table = kernels.many(L, *xs)
    monkeypatch.setattr(kernels, "table_ratio", 0.0)  # every point summed on its own
    pointwise = kernels.many(L, *xs)
    for a, b in zip(table, pointwise, strict=True):
        for u, v in zip(a, b, strict=True):
            assert u.shape == L.shape
            assert np.max(np.abs(u - v)) <= 1e-13 * max(1.0, float(np.max(np.abs(v))))


@pytest.mark.parametrize("table_ratio", [2.0, 0.0])
def test_sums_equal_the_series_from_controls_frequency_response(kernels, grid, table_ratio):
    L, B = grid
    k = _SeriesKernels(kernels.ss, nharm=kernels.n.size)
    k.table_ratio = table_ratio
    ((SR, SI, dSR),) = k.many(L, 2 * B)
    for i, j in ((0, 0), (7, 3), (39, 24), (20, 12)):
        ref = _direct(float(L[i, j]), float(2 * B[i, j]), kernels.n.size)
        assert (SR[i, j], SI[i, j], dSR[i, j]) == pytest.approx(ref, rel=1e-12, abs=1e-14)


def test_scattered_points_equal_the_series(kernels):
    rng = np.random.default_rng(7)
    lam, x = rng.uniform(0.2, 5.0, 9), rng.uniform(0.0, 2 * math.pi, 9)
    ((SR, SI, dSR),) = kernels.many(lam, x)
    for i in range(lam.size):
        ref = _direct(float(lam[i]), float(x[i]), kernels.n.size)
        assert (SR[i], SI[i], dSR[i]) == pytest.approx(ref, rel=1e-12, abs=1e-14)
