"""The fast per-call paths give the bits of the slow ones: the tools from data.J, the default limits
as one, the certified minimum-norm velocity, the compiled integration, and the qp runs of before."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidArrayError, InvalidParameterError, SingularFormationError, SingularTaskError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import (
    JointPositionLimit,
    JointVelocityLimit,
    Limit,
    PlatformVelocityLimit,
    RobotLimits,
    VelocityBounds,
    WheelSpeedLimit,
)
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.solvers import MinNormSolver, VelocityProblem, WeightedSolver
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import circle, line

REFERENCE = Path(__file__).parent / "data" / "qp_reference_runs.npz"
"""q, v of two qp runs made with the code before the per-call speed work (commit b4e773d)."""


def test_configuration_tools_are_pinocchios_frame_placements_and_jacobians_bit_for_bit(robot):
    rng = np.random.default_rng(3)
    model, data = robot.model, robot.model.createData()
    for _ in range(200):
        q = robot.random_configuration(rng, position_range=3.0)
        configuration = Configuration(robot, q)
        pin.computeJointJacobians(model, data, q)
        for i, frame in enumerate(robot.tool_frame_ids):
            J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_array_equal(configuration.J_tools[i], J)
            np.testing.assert_array_equal(configuration.p_tools[i], data.oMf[frame].translation)
            np.testing.assert_array_equal(configuration.R_tools[i], data.oMf[frame].rotation)


def test_configuration_of_a_list_is_that_of_the_array(robot):
    from_list, from_array = (
        Configuration(robot, robot.home.tolist()).J_tools,
        Configuration(robot, robot.home).J_tools,
    )
    np.testing.assert_array_equal(from_list, from_array)


def test_robot_limits_are_the_four_limits_combined_bit_for_bit(robot):
    rng = np.random.default_rng(4)
    parts = [JointPositionLimit(robot), JointVelocityLimit(robot), PlatformVelocityLimit(robot)]
    parts.append(WheelSpeedLimit(robot))
    limits = RobotLimits(robot)
    for k in range(200):
        q = robot.random_configuration(rng)
        if k % 4 == 0:  # some joints beyond their limits: they may only move back
            q[robot.joint_q_indices[:3]] += rng.choice([-1.0, 1.0], 3) * 3.0
        configuration, period = Configuration(robot, q), rng.choice([0.01, 0.05, 0.2])
        expected = VelocityBounds.combine([limit.compute(configuration, period) for limit in parts])
        bounds = limits.compute(configuration, period)
        assert bounds is limits.bounds
        for name in ("lower", "upper", "A", "linear_lower", "linear_upper"):
            np.testing.assert_array_equal(getattr(bounds, name), getattr(expected, name))
        assert np.all(bounds.lower <= bounds.upper)
    with pytest.raises(ValueError, match="read-only"):
        limits.bounds.lower[0] = 0.0


def test_velocity_is_the_solvers_v_bit_for_bit_and_refuses_what_solve_refuses():
    rng = np.random.default_rng(5)
    weights = rng.uniform(0.5, 4.0, 11)
    for solver in (MinNormSolver(), WeightedSolver(weights)):
        for k in range(200):
            J = rng.normal(size=(6, 11))
            if k % 10 == 0:  # nearly singular: σ_min near the threshold, the certificate fails
                J[5] = J[4] + rng.choice([1e-9, 1e-6, 1e-5]) * rng.normal(size=11)
            problem = VelocityProblem(J, rng.normal(size=6))
            try:
                expected = solver.solve(problem).v
            except SingularTaskError as error:
                with pytest.raises(SingularTaskError, match=str(error).split(":")[0]):
                    solver.velocity(problem)
                continue
            np.testing.assert_array_equal(solver.velocity(problem), expected)


def test_command_is_solve_of_build_bit_for_bit(robot):
    rng = np.random.default_rng(6)
    formation = Formation(robot)
    for solver in ("min_norm", "weighted", "damped", "qp"):
        controller = NumericalMethodsController(0.05, 0.9, solver=solver)
        for _ in range(20):
            h, J = formation.task(robot.random_configuration(rng))
            hd_now, hd_next = h + rng.normal(scale=0.01, size=6), h + rng.normal(scale=0.02, size=6)
            expected = controller.solve(controller.build(h, J, hd_now, hd_next)).v
            np.testing.assert_array_equal(controller.command(h, J, hd_now, hd_next), expected)


def test_combined_limits_are_the_limits_combined_bit_for_bit_and_update_their_states(robot):
    """CombinedLimits of the default limits (one KernelLimit of every kernel) against
    VelocityBounds.combine of the same limits' computes, each updated with the same random applied
    velocities; a list with a Python limit combines on the host, the same bits again."""
    from dualmm.limits import CombinedLimits, default_limits

    class Box(Limit):  # a user's Python limit: no kernels
        def compute(self, configuration, dt):
            return VelocityBounds.box(np.full(robot.nv, -50.0), np.full(robot.nv, 50.0))

    rng = np.random.default_rng(11)
    for extra in ([], [Box()]):
        parts, reference = default_limits(robot) + extra, default_limits(robot) + extra
        combined = CombinedLimits(parts)
        assert (combined.kernels() is None) == bool(extra)
        combined.reset(np.zeros(robot.nv))
        for limit in reference:
            limit.reset(np.zeros(robot.nv))
        for _ in range(100):
            q = robot.random_configuration(rng)
            configuration, period = Configuration(robot, q), float(rng.choice([0.01, 0.05]))
            expected = VelocityBounds.combine([limit.compute(configuration, period) for limit in reference])
            bounds = combined.compute(configuration, period)
            for name in ("lower", "upper", "A", "linear_lower", "linear_upper"):
                got, want = getattr(bounds, name), getattr(expected, name)
                assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want)), name
            v = rng.normal(scale=0.3, size=robot.nv)
            combined.update(v)
            for limit in reference:
                limit.update(v)
            np.testing.assert_array_equal(parts[1].acceleration, reference[1].acceleration)
    with pytest.raises(InvalidParameterError, match="non-empty sequence of Limit"):
        CombinedLimits([])
    with pytest.raises(InvalidParameterError, match="non-empty sequence of Limit"):
        CombinedLimits([default_limits(robot)[0], "joint_speed"])


def test_qp_command_under_bounds_is_solve_of_build_bit_for_bit_on_free_and_constrained_steps(robot):
    """The qp's compiled first step in ``command`` (the minimum-norm v, kept where it is within the
    bounds) against ``solve(build(...))`` along two closed loops under the default limits: the paper
    path (the bounds hold the min-norm v but in a few steps) and one too fast for the wheels (daqp
    in most steps); and the cases the compiled step leaves to build: bounds of another nv, a
    singular J."""
    from dualmm.limits import CombinedLimits, default_limits
    from dualmm.trajectories import paper

    formation = Formation(robot)
    h0 = formation.coordinates(robot.home)
    for length, constrained_at_least in ((None, 1), (12.0, 300)):
        hd = paper(h0, **({} if length is None else {"duration": 30.0, "length": length})).sample(
            np.arange(601) * 0.05
        )
        fast, slow = (NumericalMethodsController(0.05, 0.9, solver="qp") for _ in range(2))
        limits = CombinedLimits(default_limits(robot))
        limits.reset(np.zeros(robot.nv))
        q, constrained = robot.home, 0
        for k in range(600):
            h, J = formation.task(q)
            bounds = limits.compute(Configuration(robot, q), 0.05)
            v = fast.command(h, J, hd[k], hd[k + 1], bounds)
            solution = slow.solve(slow.build(h, J, hd[k], hd[k + 1], bounds))
            np.testing.assert_array_equal(v, solution.v)
            constrained += solution.status != "ok"
            limits.update(v)
            q = robot.integrate(q, v, 0.05)
        assert constrained >= constrained_at_least
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    h, J = formation.task(robot.home)
    with pytest.raises(InvalidArrayError, match="nv"):
        controller.command(h, J, h, h, VelocityBounds.box(np.full(3, -1.0), np.full(3, 1.0)))
    singular = J.copy()
    singular[5] = singular[4]
    expected = controller.solve(controller.build(h, singular, h, h + 0.01)).v  # regularized, not ok
    np.testing.assert_array_equal(controller.command(h, singular, h, h + 0.01), expected)


def test_command_names_the_non_finite_input(robot):
    h, J = Formation(robot).task(robot.home)
    controller = NumericalMethodsController(0.05, 0.9)
    for name, position in (("h", 0), ("J", 1), ("hd_now", 2), ("hd_next", 3)):
        arguments = [h.copy(), J.copy(), h.copy(), h.copy()]
        arguments[position].flat[4] = np.inf
        with pytest.raises(InvalidArrayError, match=f"^{name} must be finite; got inf"):
            controller.command(*arguments)


def test_integrate_is_pinocchios_bit_for_bit_and_checks_its_inputs(robot):
    rng = np.random.default_rng(7)
    for _ in range(200):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        dt = float(rng.uniform(0.001, 0.2))
        np.testing.assert_array_equal(robot.integrate(q, v, dt), pin.integrate(robot.model, q, v * dt))
    v[4] = np.nan
    with pytest.raises(InvalidArrayError, match="v must be finite"):
        robot.integrate(q, v, 0.05)
    q[0] = np.inf
    with pytest.raises(InvalidArrayError, match="q must be finite"):
        robot.integrate(q, np.zeros(robot.nv), 0.05)


@pytest.mark.parametrize("run", ["fast_line", "circle"])
def test_qp_runs_are_those_of_before_the_speed_work(speed_limited_robot, run):
    robot = speed_limited_robot  # recorded without acceleration limits, on the ideal plant
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    # recorded on Pinocchio's kinematics: the compiled ones differ at round-off, which the QP of an
    # infeasible task amplifies to 7e-8 in v on the fast line (tests/test_composed_qp.py)
    kinematics = "pinocchio"
    if run == "fast_line":  # 1 m/s: the bounds active in 60 of 161 steps
        fast = line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0)
        result = simulate(robot, controller, fast, duration=8.0, plant=IdealPlant(), kinematics=kinematics)
    else:
        trajectory = circle(h0, radius=0.2, period=20.0)
        result = simulate(robot, controller, trajectory, plant=IdealPlant(), kinematics=kinematics)
    reference = np.load(REFERENCE)
    assert result.status == "completed"
    np.testing.assert_allclose(result.q, reference[f"{run}_q"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.v, reference[f"{run}_v"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["youbot", "youbot5", "pr2"])
@pytest.mark.parametrize("angles", ["spherical", "paper"])
def test_formation_task_is_the_configurations_formation_task_bit_for_bit(name, angles):
    from dualmm.robots.bundled import YOUBOT5_URDF
    from dualmm.robots.examples import load_example_robot
    from dualmm.robots.loading import load_robot

    robot = {"youbot": load_robot, "youbot5": lambda: load_robot(YOUBOT5_URDF)}.get(
        name, lambda: load_example_robot("pr2")
    )()
    formation, task = Formation(robot, angles), FormationTask(robot, angles)
    rng = np.random.default_rng(8)
    compared = 0
    for _ in range(100):
        q = robot.random_configuration(rng)
        try:
            expected = task.compute(Configuration(robot, q))
        except SingularFormationError as error:
            with pytest.raises(SingularFormationError, match=str(error).split(":")[0]):
                formation.task(q)
            continue
        h, J = formation.task(q)
        np.testing.assert_array_equal(h, expected[0])
        np.testing.assert_array_equal(J, expected[1])
        compared += 1
    assert compared >= 50


def test_formation_task_refuses_what_a_configuration_refuses(robot):
    formation = Formation(robot)
    for position, value, message in ((3, np.nan, "q must be finite"), (2, 0.5, "unit [cos, sin] pair")):
        q = robot.home.copy()
        q[position] = value
        with pytest.raises(InvalidArrayError) as from_configuration:
            Configuration(robot, q)
        assert message in str(from_configuration.value)
        with pytest.raises(InvalidArrayError, match=re.escape(str(from_configuration.value))):
            formation.task(q)
    with pytest.raises(InvalidArrayError, match="shape"):
        formation.task(robot.home[:-1])
    np.testing.assert_array_equal(formation.task(robot.home.tolist())[1], formation.task(robot.home)[1])


def test_formation_task_far_out_refuses_as_the_configurations_task_does(robot):
    q = robot.home.copy()
    q[0] = 1e308  # the tools' positions round to one point: d = 0
    with pytest.raises(SingularFormationError) as slow:
        FormationTask(robot).compute(Configuration(robot, q))
    with pytest.raises(SingularFormationError, match=re.escape(str(slow.value))):
        Formation(robot).task(q)


def test_weighted_command_is_solve_of_build_bit_for_bit_near_singular_jacobians():
    rng = np.random.default_rng(9)
    weights = rng.uniform(0.5, 4.0, 11)
    for solver, options in (("min_norm", {}), ("weighted", {"weights": weights})):
        controller = NumericalMethodsController(0.05, 0.9, solver=solver, **options)
        for k in range(200):
            J = rng.normal(size=(6, 11))
            if k % 5 == 0:  # σ_min near the threshold: the certificate fails, σ_min is computed
                J[5] = J[4] + rng.choice([1e-9, 1e-6, 1e-5]) * rng.normal(size=11)
            h, hd_now, hd_next = rng.normal(size=(3, 6))
            try:
                expected = controller.solve(controller.build(h, J, hd_now, hd_next)).v
            except SingularTaskError as error:
                with pytest.raises(SingularTaskError, match=str(error).split(":")[0]):
                    controller.command(h, J, hd_now, hd_next)
                continue
            np.testing.assert_array_equal(controller.command(h, J, hd_now, hd_next), expected)
    with pytest.raises(InvalidArrayError, match="weights has 11 entries but J has nv=10"):
        controller.command(h, J[:, :10], hd_now, hd_next)


def test_command_refuses_an_overflowing_task_velocity_as_build_does():
    controller = NumericalMethodsController(0.05, 0.9)
    h, J = np.zeros(6), np.eye(6, 11)
    hd_next = np.full(6, 1.7e308)
    with pytest.raises(InvalidArrayError) as slow:
        controller.solver.velocity(controller.build(-h - 1.7e308, J, h, hd_next))
    with pytest.raises(InvalidArrayError, match=str(slow.value).split(";")[0]):
        controller.command(-h - 1.7e308, J, h, hd_next)
