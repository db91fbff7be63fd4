"""Each compiled limit declares its kernels (dualmm/limits/kernel_limit.py); any list of them packs into
one CompiledLimits (dualmm/limits/compiled_limits.py), whose kernels, run as the composed loop's limits
stage runs them (dualmm/loop/qp_stages.py: from (−inf, inf), each kernel on its slice of the packed
arrays, in order), give the bits of the limits' per-call ``compute`` combined, and whose update
kernels write the states the limits' ``update`` writes."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from dualmm.core.bounds import _bounds_error, intersect_into
from dualmm.errors import InvalidArrayError, InvalidParameterError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import (
    CollisionAvoidanceLimit,
    JointAccelerationLimit,
    JointPositionLimit,
    JointTorqueLimit,
    JointVelocityLimit,
    KernelLimit,
    Limit,
    LimitKernel,
    PlatformVelocityLimit,
    RobotLimits,
    VelocityBounds,
    WheelAccelerationLimit,
    WheelSpeedLimit,
    default_limits,
)
from dualmm.limits.compiled_limits import CompiledLimits
from dualmm.limits.wheel_acceleration import wheel_speeds_into
from dualmm.robots.examples import load_example_robot

CLASSES = (
    JointPositionLimit,
    JointVelocityLimit,
    JointAccelerationLimit,
    PlatformVelocityLimit,
    WheelSpeedLimit,
    WheelAccelerationLimit,
    RobotLimits,
)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)))


def _stage(compiled: CompiledLimits, q, period):
    """The limits stage of the composed loop, stepped here: (ok, lower, upper, A, ll, lu)."""
    nv, m = compiled.nv, compiled.rows
    lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
    A, linear_lower, linear_upper = np.empty((m, nv)), np.empty(m), np.empty(m)
    scratch, layout = np.empty(compiled.scratch), compiled.layout
    for i, kernel in enumerate(compiled.kernels):
        state = compiled.states[i]
        ok = kernel.function(kernel.bounds)(
            q, period, compiled.floats[layout[i, 0] : layout[i + 1, 0]],
            compiled.integers[layout[i, 1] : layout[i + 1, 1]], np.zeros(0) if state is None else state,
            scratch, lower, upper, A, linear_lower, linear_upper, int(layout[i, 2]),
        )  # fmt: skip
        if not ok:
            return False, lower, upper, A, linear_lower, linear_upper
    ok = not _bounds_error(lower, upper, A.reshape(-1), linear_lower, linear_upper)[0]
    return ok, lower, upper, A, linear_lower, linear_upper


def _update(compiled: CompiledLimits, v):
    """The limits' update stage of the composed loop, stepped here."""
    layout = compiled.layout
    for i, kernel in enumerate(compiled.kernels):
        if kernel.update is not None:
            kernel.function(kernel.update)(
                v, compiled.floats[layout[i, 0] : layout[i + 1, 0]],
                compiled.integers[layout[i, 1] : layout[i + 1, 1]], compiled.states[i],
            )  # fmt: skip


def _lists(robot, rng):
    """Lists of limits, built afresh: the default one, each class alone, subsets in random orders,
    repeated classes."""
    lists = [default_limits(robot), *([cls(robot)] for cls in CLASSES)]
    lists.append([JointVelocityLimit(robot), PlatformVelocityLimit(robot)])
    lists.append([cls(robot) for cls in reversed(CLASSES)])
    lists.append([JointVelocityLimit(robot), JointVelocityLimit(robot), RobotLimits(robot)])
    for _ in range(4):
        chosen = rng.choice(len(CLASSES), size=rng.integers(2, 6), replace=True)
        lists.append([CLASSES[i](robot) for i in chosen])
    return lists


def test_every_list_of_compiled_limits_gives_the_per_call_bounds_combined_bit_for_bit(robot):
    """Random configurations (some on or past a joint limit: ties at ±0), random applied velocities
    updating the states alternately by the limits' ``update`` and by the update kernels."""
    rng = np.random.default_rng(5)
    lower, upper, _ = robot.joint_limits()
    for limits in _lists(robot, rng):
        compiled = CompiledLimits.of(limits)
        assert compiled is not None and compiled.nv == robot.nv
        for limit in limits:
            limit.reset(np.zeros(robot.nv))
        for trial in range(40):
            q = robot.random_configuration(rng)
            if trial % 3 == 0:  # a joint exactly on a limit, or past it
                j = rng.integers(0, robot.nv - 3)
                if np.isfinite(lower[j]):
                    q[robot.joint_q_indices[j]] = [lower[j], upper[j], lower[j] - 0.1][trial % 9 // 3]
            period = float(rng.choice([0.01, 0.05]))
            configuration = Configuration(robot, q)
            seams = VelocityBounds.combine([limit.compute(configuration, period) for limit in limits])
            ok, *got = _stage(compiled, q, period)
            assert ok, limits
            expected = (seams.lower, seams.upper, seams.A, seams.linear_lower, seams.linear_upper)
            for name, a, b in zip(("lower", "upper", "A", "linear_lower", "linear_upper"), got, expected):
                assert _same_bits(a, b), (name, limits)
            v = rng.normal(scale=0.5, size=robot.nv)
            if trial % 2:
                for limit in limits:
                    limit.update(v)
            else:
                _update(compiled, v)


def test_the_update_kernels_write_the_states_the_limits_update_writes(robot):
    rng = np.random.default_rng(8)
    joint, wheel = JointAccelerationLimit(robot), WheelAccelerationLimit(robot)
    compiled = CompiledLimits.of([wheel, joint])
    for _ in range(20):
        v = rng.normal(size=robot.nv)
        _update(compiled, v)
        np.testing.assert_array_equal(compiled.states[1], v)
        np.testing.assert_allclose(compiled.states[0], robot.base.matrix @ v[:3], rtol=1e-15, atol=1e-15)
    assert compiled.states[1] is joint.kernels()[0].state  # the limit's own state array


def test_the_joint_position_box_is_the_clipped_rate_to_each_bound(robot):
    """The kernel against the formula written here, on many configurations."""
    rng = np.random.default_rng(3)
    lower, upper, speed = robot.joint_limits()
    limit = JointPositionLimit(robot)
    for _ in range(50):
        q = robot.random_configuration(rng)
        period = float(rng.uniform(0.005, 0.1))
        bounds = limit.compute(Configuration(robot, q), period)
        angles = robot.joint_positions(q)
        np.testing.assert_array_equal(bounds.lower[:3], -np.inf)
        np.testing.assert_allclose(
            bounds.lower[3:], np.clip((lower - angles) / period, -speed, speed), rtol=1e-15
        )
        np.testing.assert_allclose(
            bounds.upper[3:], np.clip((upper - angles) / period, -speed, speed), rtol=1e-15
        )


def test_a_robot_without_a_base_compiles_with_no_rows():
    pr2 = load_example_robot("pr2")
    limits = [*default_limits(pr2), JointVelocityLimit(pr2)]
    compiled = CompiledLimits.of(limits)
    assert compiled is not None and compiled.rows == 0
    q = pr2.random_configuration(np.random.default_rng(2))
    seams = VelocityBounds.combine([limit.compute(Configuration(pr2, q), 0.05) for limit in limits])
    ok, lower, upper, *_ = _stage(compiled, q, 0.05)
    assert ok and _same_bits(lower, seams.lower) and _same_bits(upper, seams.upper)


def test_limits_without_kernels_do_not_compile(robot):
    """The torque and collision rows, a user's Python limit, a subclass with its own compute or
    update, limits of two robots: the run's limits stay on the host stages."""

    class OwnJointVelocity(JointVelocityLimit):
        def compute(self, configuration, dt):
            return super().compute(configuration, dt)

    class OwnJointAcceleration(JointAccelerationLimit):
        def update(self, v_applied):
            super().update(v_applied)

    class UsersLimit(Limit):
        def compute(self, configuration, dt):
            return VelocityBounds.box(-np.ones(robot.nv), np.ones(robot.nv))

    assert OwnJointVelocity(robot).kernels() is None and UsersLimit().kernels() is None
    pr2 = load_example_robot("pr2")
    for limits in (
        [],
        [RobotLimits(robot), JointTorqueLimit(robot)],
        [CollisionAvoidanceLimit(robot)],
        [RobotLimits(robot), UsersLimit()],
        [OwnJointVelocity(robot)],
        [RobotLimits(robot), OwnJointAcceleration(robot)],
        [RobotLimits(robot), RobotLimits(pr2)],
    ):
        assert CompiledLimits.of(limits) is None, limits


def test_bounds_the_seams_refuse_are_refused_by_the_kernels(robot):
    """Wheel acceleration rows of a NaN or a negative a_w: the limit's ``compute`` raises (the seams'
    VelocityBounds), its kernel says False (the composed loop hands the step to the host stages,
    whose error it then is)."""
    matrix = np.zeros((4, robot.nv))
    matrix[:, :3] = robot.base.matrix
    for acceleration in (math.nan, -1.0):
        floats = np.concatenate([[acceleration], np.ravel(robot.base.matrix), matrix.ravel()])
        kernel = LimitKernel(
            "dualmm.limits.wheel_acceleration", "wheel_acceleration_bounds_into", robot.nv, 4, floats,
            state=np.zeros(4), update="wheel_acceleration_update_into",
        )  # fmt: skip
        limit = KernelLimit(robot.nv, [kernel])
        with pytest.raises(InvalidArrayError, match="linear"):
            limit.compute(Configuration(robot, robot.home), 0.05)
        compiled = CompiledLimits.of([RobotLimits(robot), limit])
        assert compiled is not None and not _stage(compiled, robot.home, 0.05)[0]


def test_a_kernel_spec_checks_its_parameters():
    with pytest.raises(InvalidParameterError, match="rows"):
        LimitKernel("dualmm.limits.kernel_limit", "constant_bounds_into", 3, -1)
    with pytest.raises(InvalidParameterError, match="floats"):
        LimitKernel("dualmm.limits.kernel_limit", "constant_bounds_into", 3, 0, np.zeros(2, dtype=np.float32))
    with pytest.raises(InvalidParameterError, match="no limit kernel"):
        LimitKernel("dualmm.limits.kernel_limit", "no_such_kernel", 3)


def test_constant_limits_are_their_kernels_bounds_the_same_object_every_period(robot):
    configuration = Configuration(robot, robot.home)
    for limit in (JointVelocityLimit(robot), PlatformVelocityLimit(robot), WheelSpeedLimit(robot)):
        assert limit.compute(configuration, 0.01) is limit.compute(configuration, 0.05)
    speed = JointVelocityLimit(robot).compute(configuration, 0.01)
    np.testing.assert_array_equal(speed.upper[3:], robot.joint_limits()[2])
    np.testing.assert_array_equal(speed.upper[:3], np.inf)


def test_intersection_is_numpys_maximum_and_minimum_ties_included():
    rng = np.random.default_rng(4)
    values = np.array([-0.0, 0.0, 1.0, -1.0, np.inf, -np.inf, 0.5])
    for n in (1, 4, 11, 17):
        for _ in range(200):
            lower, other_lower, upper, other_upper = (rng.choice(values, n) for _ in range(4))
            expected_lower, expected_upper = np.maximum(lower, other_lower), np.minimum(upper, other_upper)
            intersect_into(lower, upper, other_lower, other_upper)
            assert _same_bits(lower, expected_lower) and _same_bits(upper, expected_upper)


def test_wheel_speeds_are_the_mecanum_matrix_times_the_twist(robot):
    rng = np.random.default_rng(9)
    matrix = np.ascontiguousarray(robot.base.matrix)
    wheels = np.empty(4)
    for _ in range(100):
        v = rng.normal(size=robot.nv)
        wheel_speeds_into(matrix, v, wheels)
        np.testing.assert_allclose(wheels, matrix @ v[:3], rtol=1e-15, atol=1e-15)


SIGNATURES_OF_A_QP_RUN = """
import dualmm
from dualmm.core.bounds import _bounds_error
from dualmm.limits.kernel_limit import constant_bounds_into
from dualmm.limits.wheel_acceleration import wheel_acceleration_update_into, wheel_speeds_into

robot = dualmm.load_robot()
controller = dualmm.NumericalMethodsController(period=0.05, gains=0.9, solver="qp")
h0 = dualmm.Formation(robot).coordinates(robot.home)
result = dualmm.simulate(robot, controller, dualmm.paper(h0), duration=1.0)
assert "the limits' bounds" in result.parameters["stages"]["compiled"]  # the composed qp loop
for kernel in (_bounds_error, constant_bounds_into, wheel_acceleration_update_into, wheel_speeds_into):
    print(kernel.__name__, len(kernel.signatures))
"""


def test_a_qp_run_compiles_each_limit_kernel_it_calls_from_python_and_the_loop_once(robot):
    """numba compiles a kernel once a signature, and a read-only array is another type than a
    writable one: the per-call API (the limits' construction and reset, the bounds' check) and the
    composed loop pass the limits' kernels the same types, so each is compiled (or loaded) once in a
    qp run, and the wheel speeds at the reset come from the update kernel the loop calls."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}  # this checkout
    done = subprocess.run(
        [sys.executable, "-c", SIGNATURES_OF_A_QP_RUN], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    counts = dict(line.split() for line in done.stdout.splitlines())
    # the loop's packed parameters have the per-call kernels' types (a warm cache loads the loop
    # whole, so its compilation's signatures cannot be counted here)
    packed = CompiledLimits.of(default_limits(robot))
    assert packed is not None
    for kernel in packed.kernels:
        assert numba.typeof(packed.floats) == numba.typeof(kernel.floats)
        assert numba.typeof(packed.integers) == numba.typeof(kernel.integers)
    assert counts == {
        "_bounds_error": "1",
        "constant_bounds_into": "1",
        "wheel_acceleration_update_into": "1",
        "wheel_speeds_into": "0",  # inlined into the update kernel, never compiled on its own
    }
