"""The shared argument checks: non-negative numbers and integers, refused with the argument's name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm.core.checks import non_negative, non_negative_int
from dualmm.errors import InvalidParameterError


def test_non_negative_accepts_real_numbers_from_zero_up_to_the_maximum():
    assert non_negative("x", 0) == 0.0
    assert non_negative("x", np.float64(2.5)) == 2.5
    assert non_negative("x", np.array(3)) == 3.0
    assert non_negative("x", 1.0, maximum=1.0) == 1.0


@pytest.mark.parametrize("bad", [-1e-12, math.inf, math.nan, True, "0.5", None, 1 + 2j, 2.0001])
def test_non_negative_refuses_what_is_not_a_finite_number_in_range(bad):
    with pytest.raises(InvalidParameterError, match=r"x must be a finite number ≥ 0 and ≤ 2; got"):
        non_negative("x", bad, maximum=2.0)


def test_non_negative_int_accepts_integers_only():
    assert non_negative_int("n", 0) == 0
    assert non_negative_int("n", np.int64(7)) == 7
    for bad in (-1, 2.0, 0.5, False, "3", 11):
        with pytest.raises(InvalidParameterError, match=r"n must be an integer ≥ 0 and ≤ 10; got"):
            non_negative_int("n", bad, maximum=10)
