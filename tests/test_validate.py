"""The shared argument checks: each names the parameter and its allowed range."""

import math
import warnings

import numpy as np
import pytest

from nlservo._validate import (
    finite,
    nonnegative,
    one_of,
    positive,
    positive_array,
    positive_or_inf,
    renamed_keywords,
)


def test_numbers_are_checked_and_named():
    assert positive("x", 2) == 2.0 and nonnegative("x", 0) == 0.0 and finite("x", -1) == -1.0
    assert positive_or_inf("x", math.inf) == math.inf
    for check, bad in ((positive, 0.0), (nonnegative, -1.0), (positive_or_inf, float("nan"))):
        with pytest.raises(ValueError, match="^x must be"):
            check("x", bad)
    with pytest.raises(ValueError, match="boolean"):
        positive("x", True)


def test_choices_and_arrays():
    assert one_of("kind", "a", ("a", "b")) == "a"
    with pytest.raises(ValueError, match=r"^kind must be one of \['a', 'b'\], got 'c'"):
        one_of("kind", "c", ("a", "b"))
    np.testing.assert_array_equal(positive_array("sigma", [1, 2]), [1.0, 2.0])
    with pytest.raises(ValueError, match="^sigma must be finite and > 0, got -1.0"):
        positive_array("sigma", [1.0, -1.0])
    with pytest.raises(ValueError, match="^sigma must not be empty"):
        positive_array("sigma", [])


def test_renamed_keyword_warns_and_forwards():
    @renamed_keywords(umax="level")
    def f(x, level=1.0):
        return x * level

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert f(2.0, level=3.0) == 6.0  # the new name: no warning
    with pytest.warns(DeprecationWarning, match="'umax' is deprecated; use 'level'"):
        assert f(2.0, umax=3.0) == 6.0
    with pytest.raises(TypeError, match="both"):
        f(2.0, umax=1.0, level=1.0)
