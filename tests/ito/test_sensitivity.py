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
