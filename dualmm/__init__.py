"""dualmm — cooperative control of a dual-arm mobile manipulator by numerical methods.

Implements "Numerical Methods for Cooperative Control of Double Mobile Manipulators": a KUKA
youBot platform with two 4-DOF arms (11 DOF) carrying an object, whose point of interest (the
midpoint of the tools) and shape (distance and two angles) track a trajectory under the
discrete-time law v = J⁺ (hd(k+1) − W (hd(k) − h(k)) − h(k)) / T0.

Layers (docs/DESIGN.md §5), bottom to top: errors, core, model, scene, kinematics, tasks | limits |
solvers, plants, robots | trajectories, control, results, loop, analysis | batch, sweep | viewer |
plots | io, cli (the import-linter contract in pyproject.toml).

The public names below are imported on first use (PEP 562): ``import dualmm`` loads no numpy,
numba or Pinocchio, so the command line answers at once.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import (
    ClusterError,
    DualmmError,
    InfeasibleProblemError,
    InvalidArrayError,
    InvalidParameterError,
    MissingDependencyError,
    PayloadError,
    ResultFileError,
    SceneFileError,
    SimulationError,
    SingularFormationError,
    SingularTaskError,
    TrajectoryFileError,
    UnknownFrameError,
    UnknownJointError,
    URDFError,
    ViewerServerError,
)

if TYPE_CHECKING:
    from .analysis.analytic import AnalyticModel
    from .batch import BatchResult, Variations, simulate_batch, simulate_blocks
    from .control.controller import Controller, NumericalMethodsController
    from .core.angles import wrap_angle
    from .core.version import __version__
    from .kinematics.configuration import Configuration
    from .limits import (
        CollisionAvoidanceLimit,
        CombinedLimits,
        JointAccelerationLimit,
        JointPositionLimit,
        JointTorqueLimit,
        JointVelocityLimit,
        Limit,
        PlatformVelocityLimit,
        VelocityBounds,
        WheelAccelerationLimit,
        WheelSpeedLimit,
        default_limits,
    )
    from .loop.simulation import simulate
    from .model.actuators import Actuators
    from .model.mecanum import YOUBOT_BASE, MecanumBase, wheel_speeds
    from .model.model_error import ModelError
    from .model.robot import Robot
    from .model.robot_spec import RobotSpec
    from .plants import ActuatedPlant, IdealPlant, LinearPlant, MujocoPlant, Plant
    from .results.collision_report import collision_report
    from .results.result import Result
    from .results.stress import StressLimits
    from .robots.bundled import DEFAULT_URDF
    from .robots.examples import load_example_robot
    from .robots.loading import load_robot
    from .robots.robot_file import load_robot_file
    from .scene.carried_object import CarriedObject
    from .scene.obstacles import Obstacle, Scene, load_scene
    from .solvers import (
        SOLVERS,
        STATUSES,
        DampedSolver,
        MinNormSolver,
        QPSolver,
        Solver,
        VelocityProblem,
        VelocitySolution,
        WeightedSolver,
        make_solver,
    )
    from .tasks import (
        FORMATION_LABELS,
        FormationTask,
        ObjectPoseTask,
        ObjectTwistTask,
        RelativeOrientationTask,
        Task,
        TaskStack,
    )
    from .tasks.formation import (
        Formation,
        formation_coordinates,
        formation_gradients,
        formation_task,
        task_difference,
    )
    from .trajectories import (
        FunctionTrajectory,
        SampledTrajectory,
        Trajectory,
        circle,
        from_csv,
        lemniscate,
        line,
        load_trajectory,
        paper,
        to_csv,
    )

_LAZY: dict[str, tuple[str, str]] = {
    "__version__": ("dualmm.core.version", "__version__"),
    "AnalyticModel": ("dualmm.analysis.analytic", "AnalyticModel"),
    "CarriedObject": ("dualmm.scene.carried_object", "CarriedObject"),
    "CollisionAvoidanceLimit": ("dualmm.limits", "CollisionAvoidanceLimit"),
    "CombinedLimits": ("dualmm.limits", "CombinedLimits"),
    "Configuration": ("dualmm.kinematics.configuration", "Configuration"),
    "Controller": ("dualmm.control.controller", "Controller"),
    "DEFAULT_URDF": ("dualmm.robots.bundled", "DEFAULT_URDF"),
    "DampedSolver": ("dualmm.solvers", "DampedSolver"),
    "FORMATION_LABELS": ("dualmm.tasks", "FORMATION_LABELS"),
    "Formation": ("dualmm.tasks.formation", "Formation"),
    "FormationTask": ("dualmm.tasks", "FormationTask"),
    "FunctionTrajectory": ("dualmm.trajectories", "FunctionTrajectory"),
    "IdealPlant": ("dualmm.plants", "IdealPlant"),
    "JointPositionLimit": ("dualmm.limits", "JointPositionLimit"),
    "JointTorqueLimit": ("dualmm.limits", "JointTorqueLimit"),
    "JointVelocityLimit": ("dualmm.limits", "JointVelocityLimit"),
    "Limit": ("dualmm.limits", "Limit"),
    "MecanumBase": ("dualmm.model.mecanum", "MecanumBase"),
    "MinNormSolver": ("dualmm.solvers", "MinNormSolver"),
    "NumericalMethodsController": ("dualmm.control.controller", "NumericalMethodsController"),
    "Obstacle": ("dualmm.scene.obstacles", "Obstacle"),
    "Plant": ("dualmm.plants", "Plant"),
    "StressLimits": ("dualmm.results.stress", "StressLimits"),
    "PlatformVelocityLimit": ("dualmm.limits", "PlatformVelocityLimit"),
    "QPSolver": ("dualmm.solvers", "QPSolver"),
    "Result": ("dualmm.results.result", "Result"),
    "Robot": ("dualmm.model.robot", "Robot"),
    "SOLVERS": ("dualmm.solvers", "SOLVERS"),
    "STATUSES": ("dualmm.solvers", "STATUSES"),
    "SampledTrajectory": ("dualmm.trajectories", "SampledTrajectory"),
    "Scene": ("dualmm.scene.obstacles", "Scene"),
    "Solver": ("dualmm.solvers", "Solver"),
    "Task": ("dualmm.tasks", "Task"),
    "TaskStack": ("dualmm.tasks", "TaskStack"),
    "Trajectory": ("dualmm.trajectories", "Trajectory"),
    "VelocityBounds": ("dualmm.limits", "VelocityBounds"),
    "VelocityProblem": ("dualmm.solvers", "VelocityProblem"),
    "VelocitySolution": ("dualmm.solvers", "VelocitySolution"),
    "WeightedSolver": ("dualmm.solvers", "WeightedSolver"),
    "WheelSpeedLimit": ("dualmm.limits", "WheelSpeedLimit"),
    "YOUBOT_BASE": ("dualmm.model.mecanum", "YOUBOT_BASE"),
    "circle": ("dualmm.trajectories", "circle"),
    "collision_report": ("dualmm.results.collision_report", "collision_report"),
    "default_limits": ("dualmm.limits", "default_limits"),
    "formation_coordinates": ("dualmm.tasks.formation", "formation_coordinates"),
    "formation_gradients": ("dualmm.tasks.formation", "formation_gradients"),
    "formation_task": ("dualmm.tasks.formation", "formation_task"),
    "from_csv": ("dualmm.trajectories", "from_csv"),
    "lemniscate": ("dualmm.trajectories", "lemniscate"),
    "line": ("dualmm.trajectories", "line"),
    "load_example_robot": ("dualmm.robots.examples", "load_example_robot"),
    "load_robot": ("dualmm.robots.loading", "load_robot"),
    "load_scene": ("dualmm.scene.obstacles", "load_scene"),
    "load_trajectory": ("dualmm.trajectories", "load_trajectory"),
    "make_solver": ("dualmm.solvers", "make_solver"),
    "paper": ("dualmm.trajectories", "paper"),
    "simulate": ("dualmm.loop.simulation", "simulate"),
    "simulate_batch": ("dualmm.batch.engine", "simulate_batch"),
    "simulate_blocks": ("dualmm.batch.blocks", "simulate_blocks"),
    "BatchResult": ("dualmm.batch.result", "BatchResult"),
    "Variations": ("dualmm.batch.variations", "Variations"),
    "task_difference": ("dualmm.tasks.formation", "task_difference"),
    "to_csv": ("dualmm.trajectories", "to_csv"),
    "wheel_speeds": ("dualmm.model.mecanum", "wheel_speeds"),
    "wrap_angle": ("dualmm.core.angles", "wrap_angle"),
    "TASK_LABELS": ("dualmm.tasks", "FORMATION_LABELS"),
    "Visualizer": ("dualmm.viewer", "Visualizer"),
    "ActuatedPlant": ("dualmm.plants", "ActuatedPlant"),
    "Actuators": ("dualmm.model.actuators", "Actuators"),
    "JointAccelerationLimit": ("dualmm.limits", "JointAccelerationLimit"),
    "LinearPlant": ("dualmm.plants", "LinearPlant"),
    "ModelError": ("dualmm.model.model_error", "ModelError"),
    "MujocoPlant": ("dualmm.plants", "MujocoPlant"),
    "ObjectPoseTask": ("dualmm.tasks", "ObjectPoseTask"),
    "ObjectTwistTask": ("dualmm.tasks", "ObjectTwistTask"),
    "RelativeOrientationTask": ("dualmm.tasks", "RelativeOrientationTask"),
    "RobotSpec": ("dualmm.model.robot_spec", "RobotSpec"),
    "WheelAccelerationLimit": ("dualmm.limits", "WheelAccelerationLimit"),
    "load_robot_file": ("dualmm.robots.robot_file", "load_robot_file"),
}
"""Public name → (module, attribute), imported on first access by :func:`__getattr__`."""


def __getattr__(name: str) -> Any:
    """A public name of :data:`_LAZY`, imported on first use and cached in the module."""
    try:
        module, attribute = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'dualmm' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__all__ = [
    "DEFAULT_URDF",
    "FORMATION_LABELS",
    "SOLVERS",
    "STATUSES",
    "TASK_LABELS",
    "YOUBOT_BASE",
    "ActuatedPlant",
    "Actuators",
    "AnalyticModel",
    "BatchResult",
    "CarriedObject",
    "ClusterError",
    "CollisionAvoidanceLimit",
    "CombinedLimits",
    "Configuration",
    "Controller",
    "DampedSolver",
    "DualmmError",
    "Formation",
    "FormationTask",
    "FunctionTrajectory",
    "IdealPlant",
    "InfeasibleProblemError",
    "InvalidArrayError",
    "InvalidParameterError",
    "JointAccelerationLimit",
    "JointPositionLimit",
    "JointTorqueLimit",
    "JointVelocityLimit",
    "Limit",
    "LinearPlant",
    "MecanumBase",
    "MinNormSolver",
    "MissingDependencyError",
    "ModelError",
    "MujocoPlant",
    "NumericalMethodsController",
    "ObjectPoseTask",
    "ObjectTwistTask",
    "Obstacle",
    "PayloadError",
    "Plant",
    "PlatformVelocityLimit",
    "QPSolver",
    "RelativeOrientationTask",
    "Result",
    "ResultFileError",
    "Robot",
    "RobotSpec",
    "SampledTrajectory",
    "Scene",
    "SceneFileError",
    "SimulationError",
    "SingularFormationError",
    "SingularTaskError",
    "Solver",
    "StressLimits",
    "Task",
    "TaskStack",
    "Trajectory",
    "TrajectoryFileError",
    "URDFError",
    "UnknownFrameError",
    "UnknownJointError",
    "Variations",
    "VelocityBounds",
    "VelocityProblem",
    "VelocitySolution",
    "ViewerServerError",
    "Visualizer",
    "WeightedSolver",
    "WheelAccelerationLimit",
    "WheelSpeedLimit",
    "__version__",
    "circle",
    "collision_report",
    "default_limits",
    "formation_coordinates",
    "formation_gradients",
    "formation_task",
    "from_csv",
    "lemniscate",
    "line",
    "load_example_robot",
    "load_robot",
    "load_robot_file",
    "load_scene",
    "load_trajectory",
    "make_solver",
    "paper",
    "simulate",
    "simulate_batch",
    "simulate_blocks",
    "task_difference",
    "to_csv",
    "wheel_speeds",
    "wrap_angle",
]
