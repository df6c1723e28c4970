"""Hopkins' results against the analog computer's imperfections: argument checks."""

import pytest

from nlservo.hopkins import hopkins_sensitivity


@pytest.mark.parametrize("kwargs", [{"volts_per_unit": -1.0}, {"time_scale": 0.0}, {"t_end": -1.0}])
def test_sensitivity_rejects_bad_values_by_name(kwargs):
    with pytest.raises(
        ValueError, match="^(volts_per_unit|time_scale|t_end) must be a finite number > 0"
    ):
        hopkins_sensitivity(**kwargs)
