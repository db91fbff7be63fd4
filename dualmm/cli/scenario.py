"""The robot, controller, trajectory, plant and scene that the parsed options describe (imported
once the arguments are valid: this module imports the library)."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ..control.controller import NumericalMethodsController
from ..core.run_limits import MAX_EXTENT
from ..errors import InvalidParameterError
from ..io.rosbag2_cli import xacro_args_from
from ..kinematics.configuration import Configuration
from ..limits import CollisionAvoidanceLimit, Limit, default_limits
from ..limits.joint_torque import JointTorqueLimit, check_payload
from ..loop.held_rows import task_trajectory
from ..model.robot import Robot
from ..results.stress import StressLimits
from ..robots.bundled import BUNDLED_ROBOTS
from ..robots.home import task_home
from ..robots.loading import load_robot
from ..scene.carried_object import DEFAULT_OBJECT_RADIUS, CarriedObject
from ..scene.obstacles import Scene, load_scene
from ..tasks import Task, named_task
from ..tasks.formation import Formation
from ..trajectories import LIBRARY, Trajectory, load_trajectory
from .arguments import UsageError
from .names import EXAMPLE_ROBOT_NAMES

__all__ = [
    "SimulateInputs",
    "collision_setup",
    "payload_setup",
    "plant_from_args",
    "robot_from_args",
    "scenario_from_args",
    "simulate_inputs",
    "start_from_args",
    "task_from_args",
]


def scenario_from_args(args: argparse.Namespace) -> tuple[Robot, NumericalMethodsController, Trajectory]:
    """The robot, controller and trajectory the scenario options describe.

    Raises:
        DualmmError: a robot, trajectory file or parameter that cannot be used.
    """
    robot = robot_from_args(args)
    if getattr(args, "no_acceleration_limits", False):
        robot.actuators = robot.actuators.without_acceleration_limits()
    controller = NumericalMethodsController(args.period, args.gains, solver=args.solver, refine=args.refine)
    if Path(args.trajectory).is_dir():
        raise InvalidParameterError(
            f"--trajectory {args.trajectory!r} is a folder; expected a library trajectory "
            f"({', '.join(LIBRARY)}) or a CSV file"
        )
    start = start_from_args(args, robot)
    h0 = Formation(robot, args.angles).coordinates(start)
    task_name = getattr(args, "task", "formation")  # simulate's --task: rows beyond the formation held
    if task_name == "formation":
        trajectory = load_trajectory(args.trajectory, h0)
    else:
        configuration = Configuration(robot, start)
        task = named_task(task_name, robot, configuration, args.angles)
        trajectory = task_trajectory(args.trajectory, task, configuration)
    duration = trajectory.duration if args.duration is None else args.duration
    if args.period > duration:
        raise InvalidParameterError(
            f"--period {args.period:g} s is longer than the run ({duration:g} s); give a shorter period "
            "or a longer --duration"
        )
    if robot.spec is not None and robot.spec.base.get("kind") == "none" and args.solver != "qp":
        raise InvalidParameterError(
            f"{robot.name} has a fixed base (base kind 'none'): only --solver qp holds the platform still; "
            f"got --solver {args.solver}"
        )
    return robot, controller, trajectory


def robot_from_args(args: argparse.Namespace) -> Robot:
    """The robot of --robot (with --package-dir and --no-visuals for a URDF).

    Raises:
        DualmmError: an unknown name or a file that cannot be loaded.
    """
    spec, xacro_args = args.robot, xacro_args_from(args)
    if spec in BUNDLED_ROBOTS:
        return load_robot(BUNDLED_ROBOTS[spec][0])
    if spec in EXAMPLE_ROBOT_NAMES:
        from ..robots.examples import load_example_robot

        return load_example_robot(spec)
    if spec.lower().endswith(".toml"):
        from ..robots.robot_file import load_robot_file

        return load_robot_file(spec, package_dirs=args.package_dir, xacro_args=xacro_args)
    if not spec.lower().endswith((".urdf", ".xacro")):
        raise InvalidParameterError(
            f"--robot must be {', '.join([*BUNDLED_ROBOTS, *EXAMPLE_ROBOT_NAMES])}, a .toml robot file, a "
            ".urdf or a .xacro file; "
            f"got {spec!r}"
        )
    return load_robot(spec, package_dirs=args.package_dir, visuals=not args.no_visuals, xacro_args=xacro_args)


def start_from_args(args: argparse.Namespace, robot: Robot) -> npt.NDArray[np.float64]:
    """The start configuration q0 (nq,) of --q0, or the robot's home for the run's ``--task``
    (:func:`dualmm.robots.home.task_home`: the 5-DOF youBot's object pose starts away from its
    singular set).

    Raises:
        InvalidParameterError: text that is neither NAME=VALUE pairs nor nq numbers.
        UnknownJointError: a joint name the robot does not have.
    """
    text = getattr(args, "q0", None)
    if text is None:
        return task_home(robot, getattr(args, "task", "formation"))
    parts = [part.strip() for part in text.split(",")]
    if not text.strip() or any(not part for part in parts):
        raise InvalidParameterError(
            f"--q0 must be NAME=VALUE pairs or {robot.nq} numbers, none empty; got {text!r}"
        )
    if all("=" not in part for part in parts):
        try:
            values = [float(part) for part in parts]
        except ValueError:
            raise InvalidParameterError(
                f"--q0 must be NAME=VALUE pairs or {robot.nq} numbers; got {text!r}"
            ) from None
        if len(values) != robot.nq:
            raise InvalidParameterError(f"--q0 must give all {robot.nq} numbers of q; got {len(values)}")
        for index, value in enumerate(values):
            _check_q0_value(value, f"q[{index}] = {parts[index]!r}")
        return robot.check_configuration(values)
    pairs: dict[str, float] = {}
    for part in parts:
        name, _, value = part.partition("=")
        name = name.strip()
        if name in pairs:
            raise InvalidParameterError(f"--q0 gives {name} twice ({text!r}); give each joint once")
        try:
            pairs[name] = float(value)
        except ValueError:
            raise InvalidParameterError(f"--q0: {part!r} is not NAME=VALUE with a number") from None
        _check_q0_value(pairs[name], repr(part))
    home_x, home_y, home_psi, _, _ = robot.split(robot.home)
    return robot.configuration(
        x=pairs.pop("x", home_x), y=pairs.pop("y", home_y), psi=pairs.pop("psi", home_psi), joints=pairs
    )


def _check_q0_value(value: float, given: str) -> None:
    """Refuse a --q0 value that is not finite or beyond :data:`dualmm.core.run_limits.MAX_EXTENT` (m or
    rad); ``given`` quotes it as typed."""
    if not math.isfinite(value) or abs(value) > MAX_EXTENT:
        raise InvalidParameterError(
            f"--q0: {given}: expected a finite value within ±{MAX_EXTENT:g} (m or rad)"
        )


def plant_from_args(args: argparse.Namespace) -> Any:
    """The plant ``--plant`` names.

    Raises:
        UsageError: ``--grasp`` without ``--plant mujoco``.
        MissingDependencyError: ``--plant mujoco`` without the ``mujoco`` package.
    """
    physics = {"grasp": args.grasp, "object_mass": args.object_mass}
    given = {name: value for name, value in physics.items() if value is not None}
    if args.plant != "mujoco":
        if args.grasp is not None:
            raise UsageError(f"--grasp: only for --plant mujoco; got --plant {args.plant}")
        from ..plants import ActuatedPlant, IdealPlant

        return ActuatedPlant(args.integrator) if args.plant == "actuated" else IdealPlant(args.integrator)
    from ..plants.mujoco import MujocoPlant

    return MujocoPlant(**given)


def collision_setup(
    args: argparse.Namespace, robot: Robot, q0: npt.ArrayLike | None
) -> tuple[Scene | None, CarriedObject | None, list[Limit] | None]:
    """(scene, carried object, limits for simulate) of --scene, --object-radius and
    --no-collision-avoidance: the default limits and the collision limit with qp; None limits (the
    defaults) without a scene or with --no-collision-avoidance. The object reaches from tool to
    tool at the start configuration q0 (None: the robot's home).

    Raises:
        InvalidParameterError: --scene with a solver other than qp and no --no-collision-avoidance.
        SceneFileError: an unreadable scene.
    """
    if args.scene is None:
        if args.no_collision_avoidance:
            raise UsageError("--no-collision-avoidance needs --scene")
        if args.object_radius is not None:
            raise UsageError(
                f"--object-radius {args.object_radius:g}: the carried object's radius is used with --scene "
                "only (its distances to the obstacles); add --scene FILE.toml or drop --object-radius"
            )
        return None, None, None
    if args.solver != "qp" and not args.no_collision_avoidance:
        raise InvalidParameterError(
            f"--scene: collision avoidance needs --solver qp (its rows are constraints; got --solver "
            f"{args.solver}); add --solver qp, or --no-collision-avoidance to only measure the distances"
        )
    scene = load_scene(args.scene)
    start = robot.home if q0 is None else q0
    carried = CarriedObject.between_tools(
        Configuration(robot, start).p_tools,
        DEFAULT_OBJECT_RADIUS if args.object_radius is None else args.object_radius,
    )
    if args.no_collision_avoidance:
        return scene, carried, None
    return scene, carried, [*default_limits(robot), CollisionAvoidanceLimit(robot, scene, carried)]


def payload_setup(
    args: argparse.Namespace, robot: Robot, q0: npt.NDArray[np.float64], limits: list[Limit] | None
) -> list[Limit] | None:
    """--object-mass as the robot's payload, the start refused if it cannot hold it, and
    --torque-limit's :class:`~dualmm.limits.JointTorqueLimit` added to the limits (None: the defaults).

    Raises:
        UsageError: --torque-limit without --solver qp.
        PayloadError: a payload the joints cannot hold at q0 (the joint, its torque, its limit).
    """
    if args.object_mass is not None:
        robot.actuators = replace(robot.actuators, payload=args.object_mass)
    if robot.actuators.payload > 0.0:
        check_payload(robot, q0)
    if not args.torque_limit:
        return limits
    if args.solver != "qp":
        raise UsageError(
            f"--torque-limit: its rows are constraints of --solver qp; got --solver {args.solver}"
        )
    return [*(default_limits(robot) if limits is None else limits), JointTorqueLimit(robot)]


def stress_setup(args: argparse.Namespace, robot: Robot) -> StressLimits:
    """The object's stress limits: --max-internal-force, --max-internal-moment, --max-grasp-shear,
    else the robot file's ``[actuators]`` ones (whose internal-wrench limits a kinematic plant, which
    does not measure the internal wrench, leaves out).

    Raises:
        UsageError: an internal-wrench limit given on a plant that does not measure the internal wrench.
    """
    wrench = {
        "--max-internal-force": args.max_internal_force,
        "--max-internal-moment": args.max_internal_moment,
    }
    given = [name for name, value in wrench.items() if value is not None]
    physics = args.plant == "mujoco"
    if given and not physics:
        raise UsageError(
            f"{', '.join(given)}: the internal wrench is measured by --plant mujoco only; got --plant "
            f"{args.plant} (on a kinematic plant, --max-grasp-shear M limits the drift across the object)"
        )
    own = robot.actuators

    def pick(value: float | None, default: float | None) -> float | None:
        return value if value is not None else default

    return StressLimits(
        pick(args.max_internal_force, own.max_internal_force if physics else None),
        pick(args.max_internal_moment, own.max_internal_moment if physics else None),
        pick(args.max_grasp_shear, own.max_grasp_shear),
    )


def task_from_args(args: argparse.Namespace, robot: Robot, q0: npt.NDArray[np.float64]) -> Task | None:
    """``--task``'s task built at the start ``q0`` (None: the default formation task)."""
    if args.task == "formation":
        return None
    return named_task(args.task, robot, Configuration(robot, q0), args.angles, args.task_priorities)


class SimulateInputs(NamedTuple):
    """What ``dualmm simulate`` passes to :func:`dualmm.simulate` (:func:`simulate_inputs`)."""

    robot: Robot
    controller: NumericalMethodsController
    trajectory: Trajectory
    task: Task | None
    plant: Any
    q0: npt.NDArray[np.float64]
    limits: list[Limit] | None


def simulate_inputs(args: argparse.Namespace) -> SimulateInputs:
    """The robot, controller, trajectory, task, plant, start and limits of ``dualmm simulate ARGS``,
    built by the helpers ``dualmm simulate`` builds them with, in its order (benchmarks and tests run
    the CLI's cases through it); the output folder and the run's checks are ``dualmm simulate``'s.

    Raises:
        DualmmError: as ``dualmm simulate`` does for the same arguments.
    """
    plant = plant_from_args(args)
    robot, controller, trajectory = scenario_from_args(args)
    q0 = start_from_args(args, robot)
    task = task_from_args(args, robot, q0)
    _, _, limits = collision_setup(args, robot, q0)
    limits = payload_setup(args, robot, q0, limits)
    return SimulateInputs(robot, controller, trajectory, task, plant, q0, limits)
