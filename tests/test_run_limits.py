"""The memory check of a run: the system's figures are read only for a run that could not fit anyway."""

from __future__ import annotations

import math

import pytest

from dualmm import run_limits
from dualmm.core.run_limits import ALWAYS_FITS, check_memory, check_run_size, run_bytes
from dualmm.errors import InvalidParameterError


def test_a_need_below_always_fits_is_not_checked_and_one_above_is(monkeypatch):
    reads = []

    def no_memory_left():
        reads.append(1)
        return 0.0

    monkeypatch.setattr(run_limits, "available_memory", no_memory_left)
    assert run_bytes(601, 13, 11) < ALWAYS_FITS  # the paper scenario: 30 s at 20 Hz
    assert check_run_size(30.0, 0.05, 13, 11) == 601 and not reads
    check_memory(ALWAYS_FITS, "a run", "shorten it")
    assert not reads
    with pytest.raises(InvalidParameterError, match="would need 16 MB of memory; 0 kB available"):
        check_memory(math.nextafter(ALWAYS_FITS, math.inf), "a run", "shorten it")
    assert reads == [1]
    for needed in (math.nan, math.inf):
        with pytest.raises(InvalidParameterError, match="more bytes than can be counted"):
            check_memory(needed, "a run", "shorten it")
