"""The sweep's options are checked in one place (``dualmm.sweep.options``), before the library is
imported: the command line and :class:`SweepGrid` refuse the same values with the same message,
and the table of options stays in step with the grid's fields and the parser's options."""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
import pytest

from dualmm.errors import InvalidParameterError, TrajectoryFileError
from dualmm.sweep import add_arguments, grid_from_args
from dualmm.sweep.grid import SweepGrid
from dualmm.sweep.options import GRID_OPTIONS, check_grid, command_values, grid_values


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="dualmm sweep")
    add_arguments(parser)
    return parser.parse_args(list(argv))


def test_every_grid_field_has_one_option_and_every_option_is_on_the_parser():
    fields = {field.name for field in dataclasses.fields(SweepGrid)}
    assert sorted(option.field for option in GRID_OPTIONS) == sorted(fields)
    parsed = vars(_args())
    for option in GRID_OPTIONS:
        assert option.dest in parsed, option.flag
    for option in GRID_OPTIONS:  # an axis is a tuple field of the grid, a setting is not
        default = next(f for f in dataclasses.fields(SweepGrid) if f.name == option.field)
        assert ("tuple" in str(default.type)) == option.axis, option.field


def test_the_default_command_line_is_the_documented_grid():
    grid = grid_from_args(_args())
    assert grid == SweepGrid(gains=(0.5, 0.7, 0.9), periods=(0.01, 0.02))
    assert grid.size == 6 and len(grid.runs()) == 6


# (command line, the same value as a SweepGrid field, the message both give)
REFUSED = [
    (("--gains", "0.5,1.0"), {"gains": (0.5, 1.0)}, "strictly between 0 and 1; got 1.0"),
    (("--gains", "0,0.5"), {"gains": (0.0, 0.5)}, "strictly between 0 and 1; got 0.0"),
    (("--gains", "0.5,0.5"), {"gains": (0.5, 0.5)}, "--gains repeats 0.5"),
    (("--periods", "0.02,-0.01"), {"periods": (0.02, -0.01)}, "--periods must be a finite number > 0"),
    (("--periods", "1e-320"), {"periods": (1e-320,)}, "--periods must be a period of at least 1e-06 s"),
    (("--solvers", "min_norm,fastest"), {"solvers": ("min_norm", "fastest")}, "unknown solver 'fastest'"),
    (
        ("--trajectories", "paper,spiral"),
        {"trajectories": ("paper", "spiral")},
        "unknown trajectory 'spiral'",
    ),
    (
        ("--trajectories", "missing.csv"),
        {"trajectories": ("missing.csv",)},
        "missing.csv: no such trajectory",
    ),
    (("--trajectories", "/dev/null"), {"trajectories": ("/dev/null",)}, "it is a device, not a regular file"),
    (("--noise=-1e-3",), {"noises": (-1e-3,)}, "--noise must be a finite number ≥ 0 and ≤ 10"),
    (("--noise", "1e300"), {"noises": (1e300,)}, "--noise must be a finite number ≥ 0 and ≤ 10"),
    (("--noise", "0,0"), {"noises": (0.0, 0.0)}, "--noise repeats 0.0"),
    (("--delay", "-1"), {"delays": (-1,)}, "--delay must be an integer ≥ 0 and ≤ 1000000"),
    (("--refines", "21"), {"refines": (21,)}, "--refines must be an integer ≥ 0 and ≤ 20"),
    (("--samples", "0"), {"samples": 0}, "--samples must be an integer ≥ 1"),
    (("--seed", "-1"), {"seed": -1}, "--seed must be an integer ≥ 0"),
    (("--q0-noise=-0.1",), {"q0_noise": -0.1}, "--q0-noise must be a finite number ≥ 0"),
    (("--platform-noise=-1",), {"platform_noise": -1.0}, "--platform-noise must be a finite number ≥ 0"),
    (("--duration", "0"), {"duration": 0.0}, "--duration must be a finite number > 0"),
    (("--tol-position", "0"), {"tol_position": 0.0}, "--tol-position must be a finite number > 0"),
    (("--tol-angle=-1",), {"tol_angle": -1.0}, "--tol-angle must be a finite number > 0"),
    (("--angles", "euler"), {"angles": "euler"}, "--angles must be one of 'spherical', 'paper'; got 'euler'"),
    (("--integrator", "rk4"), {"integrator": "rk4"}, "--integrator must be one of 'lie', 'euler'"),
    (("--plant", "mujoco"), {"plant": "mujoco"}, "--plant must be one of 'actuated', 'ideal'"),
    (
        ("--gains", "0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9", "--periods", "0.01", "--samples", "200000"),
        {"gains": (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9), "samples": 200_000},
        "a sweep may have at most 1,000,000",
    ),
]


@pytest.mark.parametrize(("argv", "fields", "message"), REFUSED, ids=[" ".join(a) for a, _, _ in REFUSED])
def test_the_command_line_and_the_grid_refuse_the_same_values_with_the_same_message(argv, fields, message):
    with pytest.raises(ValueError) as by_command:  # the parent of both error classes
        grid_values(_args(*argv))
    values = {"gains": (0.5,), "periods": (0.01,), **fields}
    with pytest.raises(ValueError) as by_grid:
        SweepGrid(**values)
    assert message in str(by_command.value)
    assert str(by_grid.value) == str(by_command.value)
    assert isinstance(by_command.value, (InvalidParameterError, TrajectoryFileError))
    assert type(by_grid.value) is type(by_command.value)


TEXT_REFUSED = [
    (("--gains", ""), "--gains is empty"),
    (("--gains", "0.5,,0.7"), "--gains has an empty item"),
    (("--gains", "nan"), "--gains: 'nan' is not a finite number"),
    (("--delay", "1.5"), "--delay: '1.5' is not an integer"),
    (("--delay", "1e20"), "--delay: '1e20' is not an integer"),
    (("--samples", "1,2"), "--samples takes one value"),
    (("--duration", "inf"), "--duration: 'inf' is not a finite number"),
]


@pytest.mark.parametrize(("argv", "message"), TEXT_REFUSED, ids=[" ".join(a) for a, _ in TEXT_REFUSED])
def test_malformed_text_is_refused_naming_the_option(argv, message):
    with pytest.raises(InvalidParameterError) as error:
        grid_values(_args(*argv))
    assert message in str(error.value)


COMMAND_REFUSED = [
    (("--metric", "speed"), "--metric must be one of"),
    (("--reduce", "sum"), "--reduce must be one of 'median', 'mean', 'min', 'max'; got 'sum'"),
    (("--scheduler", "localhost:8786"), "tcp://HOST:PORT"),
    (("--workers", "0"), "--workers must be an integer ≥ 1 and ≤ 256"),
    (("--workers", "100000000"), "--workers must be an integer ≥ 1 and ≤ 256"),
    (("--workers", "abc"), "--workers: 'abc' is not an integer"),
    (("--batch-size", "0"), "--batch-size must be an integer ≥ 1; got '0'"),
    (("--batch-size", "2.5"), "--batch-size: '2.5' is not an integer"),
]


@pytest.mark.parametrize(("argv", "message"), COMMAND_REFUSED, ids=[" ".join(a) for a, _ in COMMAND_REFUSED])
def test_the_command_only_options_are_checked_too(argv, message):
    with pytest.raises(InvalidParameterError) as error:
        command_values(_args(*argv))
    assert message in str(error.value)


def test_an_external_cluster_may_wait_for_more_workers_than_a_local_one_may_start():
    options = command_values(_args("--scheduler", "tcp://127.0.0.1:8786", "--workers", "1000"))
    assert (options["scheduler"], options["workers"]) == ("tcp://127.0.0.1:8786", 1000)


@pytest.mark.parametrize(
    "value", [True, "0.5", None, 1 + 0j, math.nan, math.inf, np.bool_(True), np.float64(1.0)], ids=repr
)
def test_the_grid_refuses_values_that_are_not_gains_without_converting_them(value):
    with pytest.raises(InvalidParameterError, match="--gains must be numbers strictly between 0 and 1"):
        SweepGrid(gains=(value,), periods=(0.01,))


def test_numpy_numbers_are_numbers_to_the_grid():
    grid = SweepGrid(
        gains=(np.float64(0.5),), periods=(np.float32(0.02),), delays=(np.int64(2),), samples=np.int32(2)
    )
    assert [(run.gain, run.delay) for run in grid.runs()] == [(0.5, 2), (0.5, 2)]
    with pytest.raises(InvalidParameterError, match="--delay must be an integer"):
        SweepGrid(gains=(0.5,), periods=(0.01,), delays=(np.float64(2.0),))


def test_check_grid_reads_a_mapping_of_the_fields():
    fields = {
        f.name: f.default for f in dataclasses.fields(SweepGrid) if f.default is not dataclasses.MISSING
    }
    check_grid({**fields, "gains": (0.5,), "periods": (0.01,)})
    with pytest.raises(InvalidParameterError, match="--periods is empty"):
        check_grid({**fields, "gains": (0.5,), "periods": ()})
