"""dualmm — cooperative control of a dual-arm mobile manipulator by numerical methods.

Implements "Numerical Methods for Cooperative Control of Double Mobile Manipulators": a KUKA
youBot platform with two 4-DOF arms (11 DOF) carrying an object, whose point of interest (the
midpoint of the tools) and shape (distance and two angles) track a trajectory under the
discrete-time law v = J⁺ (hd(k+1) − W (hd(k) − h(k)) − h(k)) / T0.

Layers (DESIGN.md §5): robot → configuration → tasks (the formation), limits → controller and
solvers → plants → simulation → results, plots, viewer, CLI, sweeps.
"""

from __future__ import annotations

from .analysis.analytic import AnalyticModel
from .control.controller import Controller, NumericalMethodsController
from .core import numba_cache as _numba_cache  # noqa: F401  first: sets numba's cache folder before any kernel loads
from .core.angles import wrap_angle
from .errors import (
    ClusterError,
    DualmmError,
    InfeasibleProblemError,
    InvalidArrayError,
    InvalidParameterError,
    MissingDependencyError,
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
from .kinematics.configuration import Configuration
from .limits import (
    CollisionAvoidanceLimit,
    JointPositionLimit,
    JointVelocityLimit,
    Limit,
    PlatformVelocityLimit,
    VelocityBounds,
    WheelSpeedLimit,
    default_limits,
)
from .loop.simulation import simulate
from .model.mecanum import YOUBOT_BASE, MecanumBase, wheel_speeds
from .model.robot import Robot
from .plants import IdealPlant, Plant
from .results.collision_report import collision_report
from .results.result import Result
from .robots.bundled import DEFAULT_URDF
from .robots.examples import load_example_robot
from .robots.loading import load_robot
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
from .tasks import FORMATION_LABELS, FormationTask, Task, TaskStack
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

__version__ = "0.1.0"

TASK_LABELS = FORMATION_LABELS
"""The formation task's row names (kept for compatibility: ``FormationTask(robot).labels``)."""


def __getattr__(name: str) -> object:
    """``dualmm.Visualizer``, imported on first use (meshcat is not loaded by ``import dualmm``)."""
    if name == "Visualizer":
        from .viewer import Visualizer

        return Visualizer
    raise AttributeError(f"module 'dualmm' has no attribute {name!r}")


__all__ = [
    "DEFAULT_URDF",
    "FORMATION_LABELS",
    "SOLVERS",
    "STATUSES",
    "TASK_LABELS",
    "YOUBOT_BASE",
    "AnalyticModel",
    "CarriedObject",
    "ClusterError",
    "CollisionAvoidanceLimit",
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
    "JointPositionLimit",
    "JointVelocityLimit",
    "Limit",
    "MecanumBase",
    "MinNormSolver",
    "MissingDependencyError",
    "NumericalMethodsController",
    "Obstacle",
    "Plant",
    "PlatformVelocityLimit",
    "QPSolver",
    "Result",
    "ResultFileError",
    "Robot",
    "SampledTrajectory",
    "Scene",
    "SceneFileError",
    "SimulationError",
    "SingularFormationError",
    "SingularTaskError",
    "Solver",
    "Task",
    "TaskStack",
    "Trajectory",
    "TrajectoryFileError",
    "URDFError",
    "UnknownFrameError",
    "UnknownJointError",
    "VelocityBounds",
    "VelocityProblem",
    "VelocitySolution",
    "ViewerServerError",
    "Visualizer",
    "WeightedSolver",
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
    "load_scene",
    "load_trajectory",
    "make_solver",
    "paper",
    "simulate",
    "task_difference",
    "to_csv",
    "wheel_speeds",
    "wrap_angle",
]
