"""Ito's four relay oscillations against the analog computer's imperfections: argument checks."""

import pytest

from nlservo.ito import ito_sensitivity


@pytest.mark.parametrize(
    "kwargs", [{"volts_per_unit": -1.0}, {"time_scale": -1.0}, {"zener_mismatch": 1.5}]
)
def test_sensitivity_rejects_bad_values_by_name(kwargs):
    with pytest.raises(
        ValueError,
        match="^(volts_per_unit|time_scale) must be a finite number > 0|^zener_mismatch must lie",
    ):
        ito_sensitivity(**kwargs)


def test_loop_half_width_reads_the_shared_samples_as_the_point_by_point_reading():
    # the width Ito would read on the oscilloscope, from the grid samples oscillation() shares
    import control
    import numpy as np

    from nlservo.hardware import ComparatorElement, RegenerativeComparator, simulate_circuit
    from nlservo.ito._sensitivity import _loop_half_width

    comp = RegenerativeComparator.schmitt(10.0, 3.0)
    resp = simulate_circuit(
        control.tf([1.0], [1.0, 1.0]),
        ComparatorElement(comp, 10.0, 1e-3),
        r=0.0,
        t_end=8.0,
        method="Radau",
        rtol=1e-7,
        atol=1e-9,
    )
    width = _loop_half_width(resp, comp, 10.0)
    # reference: the states sampled one time at a time, the same interpolation
    grid = resp._grid(0.5 * resp.t_end, resp.t_end)
    y = np.array([resp.state_at(tk)[1] for tk in grid])
    idx = np.nonzero(np.sign(y[:-1]) != np.sign(y[1:]))[0][-4:]
    assert idx.size == 4
    tks = [grid[k] + y[k] / (y[k] - y[k + 1]) * (grid[k + 1] - grid[k]) for k in idx]
    ref = float(np.mean([abs(float(resp.e_at(tk))) for tk in tks]))
    assert width == pytest.approx(ref, rel=1e-14, abs=0)
    assert 0.25 < width < 0.35  # near the design half-width delta = 0.3 units, a little wider
