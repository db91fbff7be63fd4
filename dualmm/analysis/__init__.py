"""The numbers behind the notebooks' analysis: Jacobian checks, singular sets, the contraction
e(k+1) = W e(k), limit margins and the platform/arm split of the motion.

What the paper does not show but a reader needs to trust it: how well the task Jacobian of
Eq. (6) is computed, where the formation coordinates of Eq. (3) are singular (and why the literal
reading of Eq. (3) is unusable), how the error contracts on the linearised plant of Eq. (8), and
how close a run comes to its limits. Numbers only: :mod:`dualmm.plots` draws them.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.controller import Controller
from ..core.angles import angle_rows_array, wrapped_difference
from ..core.checks import as_array, positive_finite
from ..errors import InvalidArrayError, InvalidParameterError, SimulationError, SingularFormationError
from ..kinematics.configuration import Configuration
from ..model.robot import Robot
from ..plants.linear import LinearPlant
from ..results.result import Result
from ..tasks import (
    FORMATION_ANGLE_ROWS,
    FORMATION_LABELS,
    FORMATION_UNITS,
    AngleConvention,
    FormationTask,
    Task,
    check_angles,
)
from ..tasks.formation import Formation, formation_coordinates, shape_gradient
from ..trajectories import Trajectory
from .analytic import AnalyticModel
from .finite_differences import finite_difference_jacobian

__all__ = [
    "LITERAL",
    "JacobianComparison",
    "LiteralCentroidTask",
    "compare_task_jacobians",
    "contraction_residual",
    "finite_difference_jacobian",
    "limit_ratios",
    "linear_plant_errors",
    "literal_centroid_task",
    "motion_split",
    "path_split",
    "shape_conditioning",
    "shape_conditioning_map",
    "task_sigma_min",
    "task_singular_values",
]

LITERAL = "literal"
"""Name of the paper's Eq. (3) read literally: θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) of the
centroid (not a usable convention: its task Jacobian has rank 4; see :class:`LiteralCentroidTask`)."""

FloatArray = npt.NDArray[np.float64]


# --- the task Jacobian three ways --------------------------------------------------------------


@dataclass(frozen=True)
class JacobianComparison:
    """Largest entry-wise differences between three computations of J at N configurations.

    Attributes:
        angles: the angle convention.
        pinocchio_vs_analytic: (N,) max |J_pinocchio − J_analytic| (Eq. (1)–(3) by hand).
        pinocchio_vs_finite_difference: (N,) max |J_pinocchio − J_fd|.
        analytic_vs_finite_difference: (N,) max |J_analytic − J_fd|.
        jacobian_scale: (N,) max |J_pinocchio|, the scale the errors compare with.
    """

    angles: str
    pinocchio_vs_analytic: FloatArray
    pinocchio_vs_finite_difference: FloatArray
    analytic_vs_finite_difference: FloatArray
    jacobian_scale: FloatArray

    def table(self) -> dict[str, dict[str, float]]:
        """Median and maximum of each comparison: ``{name: {"median": …, "max": …}}``."""
        return {
            name: {"median": float(np.median(values)), "max": float(np.max(values))}
            for name, values in self.series().items()
        }

    def series(self) -> dict[str, FloatArray]:
        """The three comparisons (N,) by name, in the order of the attributes."""
        return {
            "Pinocchio vs analytic": self.pinocchio_vs_analytic,
            "Pinocchio vs finite differences": self.pinocchio_vs_finite_difference,
            "analytic vs finite differences": self.analytic_vs_finite_difference,
        }


def compare_task_jacobians(
    robot: Robot,
    configurations: npt.ArrayLike,
    angles: AngleConvention = "spherical",
    analytic: AnalyticModel | None = None,
    step: float = 1e-6,
) -> JacobianComparison:
    """J (6 × nv) at each configuration from Pinocchio frame Jacobians (:class:`Formation`), from
    Eq. (1)–(3) differentiated by hand (:class:`AnalyticModel`) and by central differences on the
    configuration manifold (:func:`finite_difference_jacobian` of the :class:`FormationTask`).

    Args:
        robot: the robot (the analytic model needs the dual-arm youBot structure).
        configurations: (N, nq) configurations.
        angles: the angle convention.
        analytic: the analytic model; default ``AnalyticModel.from_urdf(robot.urdf_path)``.
        step: finite-difference step ε.

    Raises:
        InvalidArrayError: configurations not (N, nq). InvalidParameterError: bad step.
        URDFError: a robot the analytic model does not describe. SingularFormationError: a
        configuration at a singular formation.
    """
    angles = check_angles(angles)
    Q = as_array("configurations", configurations, (None, robot.nq))
    step = positive_finite("step", step)
    model = AnalyticModel.from_urdf(robot.urdf_path) if analytic is None else analytic
    formation, task = Formation(robot, angles), FormationTask(robot, angles)
    _, J_analytic = model.task_batch(Q, angles)  # (N, 6, nv)
    J_pinocchio = np.array([formation.task(q)[1] for q in Q])
    J_fd = np.array([finite_difference_jacobian(task, Configuration(robot, q), step) for q in Q])

    def largest(A: FloatArray, B: FloatArray) -> FloatArray:
        return np.abs(A - B).max(axis=(1, 2))

    return JacobianComparison(
        angles=angles,
        pinocchio_vs_analytic=largest(J_pinocchio, J_analytic),
        pinocchio_vs_finite_difference=largest(J_pinocchio, J_fd),
        analytic_vs_finite_difference=largest(J_analytic, J_fd),
        jacobian_scale=np.abs(J_pinocchio).max(axis=(1, 2)),
    )


# --- the literal centroid formula -----------------------------------------------------------------


class LiteralCentroidTask(Task):
    """The paper's Eq. (3) read literally, θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) of the centroid.

    h = [c, d, atan2(c_z, c_x), atan2(c_y, c_x)]: the angle rows are functions of the centroid c
    alone, so rows 5–6 of J are combinations of rows 1–3, rank J ≤ 4 and J Jᵀ of Eq. (11) is
    singular at every configuration. (The angles are those of the ``"paper"`` convention applied
    to c instead of the segment r = p2 − p1.) A task for the analysis, not for control.

    Args:
        robot: the robot.
    """

    def __init__(self, robot: Robot) -> None:
        super().__init__(FORMATION_LABELS, FORMATION_UNITS, FORMATION_ANGLE_ROWS)
        self.formation = FormationTask(robot, "spherical")  # rows c and d

    def compute(self, configuration: Configuration) -> tuple[FloatArray, FloatArray]:
        """(h (6,), J (6, nv)) of the literal formula.

        Raises:
            SingularFormationError: c on the world Y or Z axis, or the tools coincide.
        """
        (p1, p2), J_position = configuration.p_tools, configuration.J_tools[:, :3]
        centroid = 0.5 * (p1 + p2)
        J_centroid = 0.5 * (J_position[0] + J_position[1])  # (3, nv)
        h = formation_coordinates(p1, p2, "spherical")
        h[4:] = formation_coordinates(np.zeros(3), centroid, "paper")[4:]
        J_task = self.formation.compute(configuration)[1].copy()
        J_task[4:] = shape_gradient(centroid, "paper")[1:] @ J_centroid
        return h, J_task


def literal_centroid_task(robot: Robot, q: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(h (6,), J (6, nv)) of :class:`LiteralCentroidTask` at the configuration q (nq,).

    Raises:
        InvalidArrayError: bad q. SingularFormationError: c on the world Y or Z axis.
    """
    return LiteralCentroidTask(robot).compute(Configuration(robot, q))


def _convention_task(robot: Robot, convention: str) -> Task:
    """The formation task of an angle convention, or :class:`LiteralCentroidTask` for :data:`LITERAL`."""
    if convention == LITERAL:
        return LiteralCentroidTask(robot)
    return FormationTask(robot, check_angles(convention))


def task_singular_values(
    robot: Robot,
    configurations: npt.ArrayLike,
    conventions: Iterable[str] = ("spherical", "paper", LITERAL),
) -> dict[str, FloatArray]:
    """Singular values (N, 6), descending, of the task Jacobian at each configuration.

    Args:
        robot: the robot.
        configurations: (N, nq).
        conventions: ``"spherical"``, ``"paper"`` and/or :data:`LITERAL`.

    Returns:
        ``{convention: (N, 6)}``; rows of configurations where the formation is singular in
        that convention are NaN.

    Raises:
        InvalidArrayError: configurations not (N, nq). InvalidParameterError: unknown convention.
    """
    Q = as_array("configurations", configurations, (None, robot.nq))
    tasks = {convention: _convention_task(robot, convention) for convention in conventions}
    values = {convention: np.full((len(Q), task.dim), np.nan) for convention, task in tasks.items()}
    for n, q in enumerate(Q):
        configuration = Configuration(robot, q)
        for convention, task in tasks.items():
            try:
                values[convention][n] = np.linalg.svd(task.compute(configuration)[1], compute_uv=False)
            except SingularFormationError:
                pass  # NaN: singular in this convention
    return values


def task_sigma_min(
    robot: Robot, configurations: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> FloatArray:
    """Smallest singular value of the task Jacobian J (6 × nv) at each configuration (N,).

    NaN where the :class:`~dualmm.tasks.FormationTask` refuses the configuration as singular.

    Raises:
        InvalidArrayError: configurations not (N, nq). InvalidParameterError: unknown convention.
    """
    return task_singular_values(robot, configurations, (check_angles(angles),))[angles][:, -1]


# --- where each angle convention is singular ---------------------------------------------------


def shape_conditioning(r: npt.ArrayLike, angles: AngleConvention = "spherical") -> FloatArray:
    """Inverse condition number σ_min/σ_max of diag(1, d, d)·∂(d, θ, φ)/∂r, for r (..., 3) [m].

    The factor d makes the angle rows dimensionless, so the number depends on the direction of r
    only: 1 where a small change of r moves (d, θ, φ) equally in every direction, 0 on the
    convention's singular set — where ∂(d, θ, φ)/∂r loses rank or one of its rows blows up.
    Spherical: cos(elevation) (0 only for a vertical object). Paper: 0 on the whole great
    circle r_x = 0, where θ = ±90° and φ = ±90° both hold whatever r_y/r_z is.

    Returns:
        (...,) values in [0, 1]; 0 where :func:`~dualmm.tasks.formation.shape_gradient` refuses r.

    Raises:
        InvalidArrayError: r not (..., 3) or not finite.
    """
    angles = check_angles(angles)
    r = np.asarray(r, dtype=np.float64)
    if r.shape[-1:] != (3,) or not np.all(np.isfinite(r)):
        raise InvalidArrayError(f"r must be a finite array of shape (..., 3); got shape {r.shape}")
    flat = r.reshape(-1, 3)
    values = np.zeros(len(flat))
    for n, direction in enumerate(flat):
        try:
            gradient = shape_gradient(direction, angles)
        except SingularFormationError:
            continue
        gradient[1:] *= np.linalg.norm(direction)
        sigma = np.linalg.svd(gradient, compute_uv=False)
        values[n] = sigma[-1] / sigma[0]
    return values.reshape(r.shape[:-1])


def shape_conditioning_map(
    angles: AngleConvention = "spherical", n_azimuth: int = 144, n_elevation: int = 72
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`shape_conditioning` over the sphere of directions of r.

    The grid holds cell centres: azimuth atan2(r_y, r_x) in (−180°, 180°), elevation
    atan2(r_z, √(r_x² + r_y²)) in (−90°, 90°) [deg], so no sample sits exactly on a singular set.

    Returns:
        (azimuth (n_azimuth,), elevation (n_elevation,), values (n_elevation, n_azimuth)).

    Raises:
        InvalidParameterError: a grid size < 2 or an unknown convention.
    """
    n_azimuth, n_elevation = _grid_size("n_azimuth", n_azimuth), _grid_size("n_elevation", n_elevation)
    azimuth = -180.0 + (np.arange(n_azimuth) + 0.5) * 360.0 / n_azimuth
    elevation = -90.0 + (np.arange(n_elevation) + 0.5) * 180.0 / n_elevation
    az, el = np.meshgrid(np.radians(azimuth), np.radians(elevation))
    directions = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    return azimuth, elevation, shape_conditioning(directions, angles)


# --- the contraction e(k+1) = W e(k) ----------------------------------------------------------------


def linear_plant_errors(
    robot: Robot,
    controller: Controller,
    trajectory: Trajectory,
    q0: npt.ArrayLike | None = None,
    duration: float | None = None,
    angles: AngleConvention = "spherical",
) -> tuple[FloatArray, FloatArray]:
    """Errors of the controller on the linearised plant of Eq. (8), h(k+1) = h(k) + T0 J(q(k)) v(k).

    One :func:`~dualmm.loop.simulation.simulate` run on a :class:`~dualmm.plants.LinearPlant` of the
    formation task: the controller sees h(k) of the linear plant, and the configuration q(k) that
    gives J follows the commanded v on the robot. Since J J⁺ = I, Eq. (12)–(14) give
    e(k+1) = W e(k) exactly, whatever J is: this run shows it to round-off.

    Args:
        robot: the robot.
        controller: the controller, e.g. a :class:`~dualmm.control.controller.NumericalMethodsController`.
        trajectory: the desired formation hd(t) (:class:`~dualmm.trajectories.Trajectory`).
        q0: (nq,) start configuration (default ``robot.home``); h(0) is its formation.
        duration: simulated time [s] (default ``trajectory.duration``).
        angles: formation angle convention.

    Returns:
        (t (K,) [s], e (K, 6) = wrap(hd(k) − h(k))).

    Raises:
        InvalidArrayError: bad q0. InvalidParameterError: bad duration or convention.
        SimulationError: the run stopped (a singular formation or J); the message gives the reason.
    """
    from ..loop.simulation import simulate  # simulation imports the plants and tasks this module uses

    plant = LinearPlant(FormationTask(robot, check_angles(angles)))
    result = simulate(robot, controller, trajectory, q0, duration, task=plant.task, plant=plant)
    if result.status != "completed":
        raise SimulationError(f"the linear-plant run {result.status}: {result.reason}")
    return result.t, result.e


def contraction_residual(
    e: npt.ArrayLike, gains: npt.ArrayLike, angle_rows: Iterable[int] = FORMATION_ANGLE_ROWS
) -> FloatArray:
    """max_i |e_i(k+1) − w_i e_i(k)| (K − 1,), angle rows wrapped: 0 when e(k+1) = W e(k) holds.

    Args:
        e: (K, m) errors. gains: W's diagonal, a scalar or (m,).
        angle_rows: the rows of e that are angles; default the formation's θ, φ.

    Raises:
        InvalidArrayError: e not (K, m) or not finite.
    """
    e = as_array("e", e, (None, None))
    w = np.broadcast_to(np.asarray(gains, dtype=np.float64), (e.shape[1],))
    difference = wrapped_difference(e[1:], w * e[:-1], angle_rows_array(tuple(angle_rows)))
    return np.abs(difference).max(axis=1)


# --- limits and the split of the motion -------------------------------------------------------------


def limit_ratios(result: Result) -> dict[str, FloatArray]:
    """How close a run came to its limits, at each instant (K,).

    Returns:
        ``joint_speed``: max_i |q̇_i| / q̇_max,i (1 = at the limit); ``wheel_speed``:
        max |wheel speed| / limit (NaN without a mecanum base); ``joint_position_margin``:
        min_i distance of joint i to its nearer limit [rad] (negative = outside).
    """
    limits = result.limits
    lower = np.array([-np.inf if x is None else x for x in limits["lower"]], dtype=np.float64)
    upper = np.array([np.inf if x is None else x for x in limits["upper"]], dtype=np.float64)
    max_speed = np.array([np.inf if x is None else x for x in limits["max_speed"]], dtype=np.float64)
    v_joints = np.asarray(result.v, dtype=np.float64)[:, 3:]
    joints = np.asarray(result.joints, dtype=np.float64)
    wheel_limit = limits.get("max_wheel_speed")
    wheels = np.abs(np.asarray(result.wheels, dtype=np.float64)).max(axis=1)
    return {
        "joint_speed": (np.abs(v_joints) / max_speed).max(axis=1),
        "wheel_speed": wheels / wheel_limit if wheel_limit else np.full(len(wheels), np.nan),
        "joint_position_margin": np.minimum(joints - lower, upper - joints).min(axis=1),
    }


def motion_split(
    robot: Robot, result: Result, angles: AngleConvention | None = None
) -> tuple[FloatArray, FloatArray]:
    """What the platform and the arms each contribute to the point of interest's velocity.

    ċ = J_c v = J_c[:, platform] v_platform + J_c[:, arms] v_arms, J_c the first three rows of the
    task Jacobian (Eq. (6)) at each recorded q(k).

    Args:
        robot: the robot that was simulated.
        result: its :class:`~dualmm.results.result.Result` (uses ``q``, ``v``).
        angles: the convention (the centroid rows do not depend on it); default the run's.

    Returns:
        (ċ from the platform (K, 3), ċ from the arms (K, 3)) [m/s].
    """
    convention = angles or result.parameters.get("angles") or "spherical"
    task = FormationTask(robot, check_angles(convention))
    platform = np.asarray(robot.platform_velocity_indices)
    arms = np.concatenate(robot.arm_velocity_indices)
    from_platform = np.empty((len(result.t), 3))
    from_arms = np.empty((len(result.t), 3))
    for k, (q, v) in enumerate(zip(result.q, result.v)):
        J_centroid = task.compute(Configuration(robot, q))[1][:3]  # (3, nv)
        from_platform[k] = J_centroid[:, platform] @ v[platform]
        from_arms[k] = J_centroid[:, arms] @ v[arms]
    return from_platform, from_arms


def path_split(robot: Robot, result: Result) -> tuple[float, float]:
    """Path lengths [m] of the point of interest delivered by the platform and by the arms:
    Σ_k ‖ċ_platform(k)‖ T0 and Σ_k ‖ċ_arms(k)‖ T0 over the applied velocities (see :func:`motion_split`)."""
    from_platform, from_arms = motion_split(robot, result)
    dt = np.diff(np.asarray(result.t, dtype=np.float64))  # v(k) is applied from t_k to t_k+1
    return (
        float(np.linalg.norm(from_platform, axis=1)[:-1] @ dt),
        float(np.linalg.norm(from_arms, axis=1)[:-1] @ dt),
    )


def _grid_size(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 2:
        raise InvalidParameterError(f"{name} must be an integer ≥ 2; got {value!r}")
    return int(value)
