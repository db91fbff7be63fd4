"""Every run goes through one driver (dualmm.loop.driver.ComposedSteps): its compiled stages where
every stage has a kernel, its host stages (dualmm.loop.host_stages) otherwise. Each combination of
task, limits, solver and plant the command line reaches is assembled by the CLI's own helpers, run by
``simulate``, and compared with a plain Python loop written here from the public per-call API
(Configuration → task.compute → limit.compute → controller.step → plant.step → limit.update) to
1e-12 (tests/by_hand.py) — for a compiled run, the plain loop's Configuration computing the tool
frames with the compiled table (tests/seam_comparison.py: the two kinematics differ at round-off,
1e-15, which a constrained qp amplifies to 1e-11, tests/test_composed_qp.py's docstring). A user's Python Task
and Limit run inside ``simulate`` and give the run of the same formula inside the project."""

from __future__ import annotations

import math

import numpy as np
import pytest
from by_hand import assert_by_hand, by_hand, cli_inputs, kept_drivers, simulate_args
from seam_comparison import assert_close, seams_on_the_compiled_kinematics

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import Limit, RobotLimits, VelocityBounds, default_limits
from dualmm.limits.joint_acceleration import JointAccelerationLimit
from dualmm.limits.wheel_acceleration import WheelAccelerationLimit
from dualmm.loop import simulation
from dualmm.loop.driver import ComposedSteps
from dualmm.tasks import FormationTask, Task
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line, paper

HOST_STAGES = ("measurement (Pinocchio, task.compute)", "controller.step", "command", "plant.step")

# CLI options → whether the run's stages all compile: every task class (formation, the twist stack,
# the object pose stack with priorities), limit class (the default limits, the collision rows, the
# torque rows), solver (min_norm, weighted, damped, qp; refined) and plant (ideal, actuated, MuJoCo)
CASES = {
    "min_norm_actuated": ([], True),
    "weighted_ideal_paper_angles": (["--solver", "weighted", "--plant", "ideal", "--angles", "paper"], True),
    "damped_euler": (["--solver", "damped", "--integrator", "euler"], True),
    "qp_actuated": (["--solver", "qp"], True),
    "qp_ideal_circle": (["--solver", "qp", "--plant", "ideal", "--trajectory", "circle"], True),
    "refine_2": (["--refine", "2"], True),
    "pr2_line": (["--robot", "pr2", "--trajectory", "line"], True),
    "twist_min_norm": (["--task", "formation+twist"], True),
    "twist_qp": (["--task", "formation+twist", "--solver", "qp"], True),
    "object_pose_qp_flat": (
        ["--robot", "youbot5", "--task", "object-pose", "--solver", "qp", "--task-priorities", "flat"],
        True,
    ),
    "object_pose_qp_grasp_first": (["--robot", "youbot5", "--task", "object-pose", "--solver", "qp"], True),
    # the damped levels (tests/test_composed_stacks.py's combination: the same generated loop)
    "object_pose_damped_grasp_first": (
        ["--robot", "youbot5", "--task", "object-pose", "--solver", "damped", "--plant", "ideal"],
        True,
    ),
    "pillar_qp": (["--scene", "pillar", "--solver", "qp"], False),
    "torque_limit_qp": (["--solver", "qp", "--torque-limit"], False),
    "mujoco_weld": (["--plant", "mujoco"], False),
}
DURATION = 1.0  # [s], 21 rows


@pytest.mark.parametrize("name", list(CASES))
def test_every_cli_combination_runs_through_the_one_driver_as_the_plain_python_loop(name, monkeypatch):
    argv, compiled = CASES[name]
    drivers = kept_drivers(monkeypatch)
    robot, controller, trajectory, task, plant, q0, limits, args = cli_inputs(argv, DURATION)
    result = simulate_args(robot, controller, trajectory, task, plant, q0, limits, args)
    (driver,) = drivers
    assert type(driver) is ComposedSteps and driver.compiled is compiled
    stages = result.parameters["stages"]
    assert stages == {part: list(names) for part, names in driver.plan.items()}
    assert result.parameters["kinematics"] == ("compiled" if compiled else "pinocchio")
    if compiled:
        assert "formation task" in stages["compiled"] and stages["compiled"][-1] in (
            "ideal plant", "actuated plant", "the limits' update",
        )  # fmt: skip
    else:
        assert stages["compiled"] == []
    assert set(HOST_STAGES) <= set(stages["host"])
    assert ("limits" in stages["host"]) is bool(controller.uses_limits)
    assert result.status == "completed", result.reason

    robot, controller, trajectory, task, plant, q0, limits, args = cli_inputs(argv, DURATION)
    if compiled:  # the frames as the compiled stages compute them (a qp amplifies their round-off)
        seams_on_the_compiled_kinematics(robot, monkeypatch)
    task = FormationTask(robot, args.angles) if task is None else task
    expected = by_hand(
        robot, controller, trajectory, plant, DURATION, task=task, limits=limits, q0=q0,
        integrator=args.integrator,
    )  # fmt: skip
    assert_by_hand(result, expected, task=task)


class UserFormation(Task):
    """A user's formation, written in numpy from the tool points: c = (p1 + p2)/2, d = |r|,
    θ = atan2(r_z, ρ), φ = atan2(r_y, r_x), r = p2 − p1, ρ = √(r_x² + r_y²), and its Jacobian by the
    chain rule on the tools' translational Jacobians (the spherical convention of Eq. (4), (6))."""

    def __init__(self) -> None:
        super().__init__(("x", "y", "z", "d", "theta", "phi"), ("m", "m", "m", "m", "rad", "rad"), (4, 5))

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        p1, p2 = configuration.p_tools
        J1, J2 = configuration.J_tools[0, :3], configuration.J_tools[1, :3]
        r, dr = p2 - p1, J2 - J1
        d, rho = float(np.linalg.norm(r)), math.hypot(r[0], r[1])
        h = np.array([*(0.5 * (p1 + p2)), d, math.atan2(r[2], rho), math.atan2(r[1], r[0])])
        drho = (r[0] * dr[0] + r[1] * dr[1]) / rho
        J = np.vstack(
            [
                0.5 * (J1 + J2),
                r @ dr / d,
                (rho * dr[2] - r[2] * drho) / (rho**2 + r[2] ** 2),
                (r[0] * dr[1] - r[1] * dr[0]) / rho**2,
            ]
        )
        return h, J


class UserWheelAcceleration(Limit):
    """A user's wheel acceleration limit in numpy: |M v_p − M v_p(k−1)| ≤ a_w T0 as four rows [M 0]."""

    def __init__(self, matrix: np.ndarray, acceleration: float, nv: int) -> None:
        self.matrix, self.acceleration = matrix, acceleration
        self.rows = np.hstack([matrix, np.zeros((4, nv - 3))])
        self.wheels = np.zeros(4)

    def reset(self, v0: np.ndarray) -> None:
        self.wheels = self.matrix @ v0[:3]

    def update(self, v_applied: np.ndarray) -> None:
        self.wheels = self.matrix @ v_applied[:3]

    def compute(self, configuration: Configuration, dt: float) -> VelocityBounds:
        box = np.full(self.rows.shape[1], np.inf)
        step = self.acceleration * dt
        return VelocityBounds(-box, box, self.rows, self.wheels - step, self.wheels + step)


def test_a_users_python_task_runs_inside_simulate_as_the_formation_task(robot):
    h0 = Formation(robot).coordinates(robot.home)
    runs = {}
    for name, task in (("user", UserFormation()), ("project", None)):
        controller = NumericalMethodsController(0.05, 0.9)
        runs[name] = simulation.simulate(robot, controller, paper(h0), duration=10.0, task=task)
    user, project = runs["user"], runs["project"]
    assert user.parameters["stages"]["compiled"] == [] and user.parameters["kinematics"] == "pinocchio"
    assert "formation task" in project.parameters["stages"]["compiled"]
    assert user.status == project.status == "completed"
    assert_close(user, project)


def test_a_users_python_limit_runs_inside_simulate_as_the_projects_limit(robot):
    """The 1 m/s line from rest under qp: the wheel acceleration rows bind (steps "constrained"); the
    user's rows and the project's WheelAccelerationLimit give the same run."""
    h0 = Formation(robot).coordinates(robot.home)
    trajectory = line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0, duration=3.0)
    acceleration = WheelAccelerationLimit(robot).acceleration
    users = [
        RobotLimits(robot),
        JointAccelerationLimit(robot),
        UserWheelAcceleration(np.array(robot.base.matrix), acceleration, robot.nv),
    ]
    runs = {}
    for name, limits in (("user", users), ("project", default_limits(robot))):
        assert [type(limit) for limit in limits][:2] == [RobotLimits, JointAccelerationLimit]
        controller = NumericalMethodsController(0.05, 0.9, solver="qp")
        runs[name] = simulation.simulate(robot, controller, trajectory, limits=limits)
    user, project = runs["user"], runs["project"]
    assert user.parameters["stages"]["compiled"] == [] and "limits" in user.parameters["stages"]["host"]
    assert "the limits' bounds" in project.parameters["stages"]["compiled"]
    assert np.count_nonzero(project.solver_status == "constrained") > 10
    assert user.status == project.status == "completed"
    assert_close(user, project)
