"""A well-conditioned default home for a robot that comes without one.

The mid-range of every joint (or Pinocchio's neutral configuration) is often singular for the
formation task: on the real youBot dual-arm URDF it stretches both arms straight up, where
σ_min(J) = 0.0037. This module chooses instead the configuration, within the joint limits, that
maximises the smallest singular value of the 6 × nv task Jacobian J of Eq. (6),

    q_home = argmax σ_min(J(q))    over   q_lower + m ≤ q ≤ q_upper − m,   m = 10 % of each range,

with the joints the user fixed held at their values and the platform at the origin (σ(J) does
not depend on the platform pose: a yaw rotates the c_x, c_y rows and leaves d, θ, φ alone). It
runs bounded L-BFGS-B (finite-difference gradients) from the mid-range and from
:data:`RANDOM_STARTS` seeded uniform starts, and keeps the best — deterministic and about a second
for two 5-DOF arms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from ..errors import SingularFormationError
from ..kinematics.configuration import Configuration
from ..model.robot import Robot
from ..tasks.formation import Formation
from ..tasks.formation_task import FormationTask
from .bundled import TASK_HOMES

__all__ = ["LIMIT_MARGIN", "RANDOM_STARTS", "task_home", "task_sigma_min", "well_conditioned_home"]

LIMIT_MARGIN = 0.1
"""Fraction of each joint's range kept free on both sides of the chosen home."""

RANDOM_STARTS = 3
"""Seeded random starts of the search, besides the mid-range."""

SEED = 0

SEARCH_RANGE = 1.0e6
"""Joints with a limit beyond ±1e6 (rad or m) are searched over [−π, π] as continuous ones are: their
range is none in practice, and its midpoint and margins would overflow."""


def task_sigma_min(robot: Robot, q: npt.ArrayLike) -> float | None:
    """σ_min of the formation task Jacobian (6, nv) at q (``spherical`` angles); None where the
    formation is singular (tools coincide, object vertical)."""
    try:  # through a Configuration, whose kernel the run compiles anyway (Formation.task has its own)
        _, jacobian = FormationTask(robot).compute(Configuration(robot, q))
    except SingularFormationError:
        return None
    return float(np.linalg.svd(jacobian, compute_uv=False)[-1])


def well_conditioned_home(
    robot: Robot, fixed: Mapping[str, float] | None = None, seed: int = SEED
) -> npt.NDArray[np.float64]:
    """The configuration (nq,) of largest σ_min(J) within the joint limits (see the module).

    Args:
        robot: the robot.
        fixed: joint values [rad or m] to keep as given.
        seed: seed of the random starts.

    Raises:
        UnknownJointError: a fixed joint the robot does not have.
    """
    fixed = dict(fixed or {})
    joints = [joint for joint in robot._joints if joint.name not in fixed]
    base = robot.configuration(joints=fixed)
    if not joints:
        return base
    continuous = np.array([joint.continuous for joint in joints])
    # a range too wide to split (limits such as ±1e308 that mean "none") is searched as a turn
    wide = ~(np.abs([[joint.lower, joint.upper] for joint in joints]).max(axis=1) <= SEARCH_RANGE)
    lower = np.where(continuous | wide, -math.pi, [joint.lower for joint in joints])
    upper = np.where(continuous | wide, math.pi, [joint.upper for joint in joints])
    margin = LIMIT_MARGIN * (upper - lower)
    low, high = lower + margin, upper - margin
    idx_q = np.array([joint.idx_q for joint in joints])
    formation = Formation(robot)

    def configuration(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        q = base.copy()
        x = np.clip(x, low, high)
        q[idx_q[~continuous]] = x[~continuous]
        q[idx_q[continuous]], q[idx_q[continuous] + 1] = np.cos(x[continuous]), np.sin(x[continuous])
        return q

    def cost(x: npt.NDArray[np.float64]) -> float:
        try:
            _, jacobian = formation.task(configuration(x))
        except SingularFormationError:
            return 1.0  # worse than any σ ≥ 0
        return -float(np.linalg.svd(jacobian, compute_uv=False)[-1])

    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    starts = [0.5 * (low + high)] + [rng.uniform(low, high) for _ in range(RANDOM_STARTS)]
    best_x, best_cost = starts[0], cost(starts[0])
    for start in starts:
        solution = minimize(
            cost, start, method="L-BFGS-B", bounds=list(zip(low, high)), options={"maxiter": 100}
        )
        if solution.fun < best_cost:
            best_x, best_cost = solution.x, float(solution.fun)
    return configuration(best_x)


def task_home(robot: Robot, task: str) -> npt.NDArray[np.float64]:
    """The start (nq,) of the named task ``task`` (:data:`dualmm.tasks.NAMED_TASKS`): a bundled
    robot's home for that task where it has one (:data:`dualmm.robots.bundled.TASK_HOMES`: the 5-DOF
    youBot's object pose) and its home is the bundled one, else ``robot.home``."""
    spec = getattr(robot, "spec", None)
    joints = TASK_HOMES.get(getattr(spec, "source", ""), {}).get(task)
    if joints is None or spec is None or spec.home.get("method") != spec.source:
        return robot.home
    names = set(robot.joint_names)
    values = {f"{arm}_joint{i + 1}": v for arm, angles in joints.items() for i, v in enumerate(angles)}
    x, y, psi, _, _ = robot.split(robot.home)
    start = dict(zip(robot.joint_names, robot.joint_positions(robot.home).tolist()))
    start.update({name: value for name, value in values.items() if name in names})
    return robot.configuration(x=x, y=y, psi=psi, joints=start)
