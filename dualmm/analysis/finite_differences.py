"""Central finite differences of a task on the configuration manifold: the reference its analytic
Jacobian is checked against (the pink pattern)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import positive_finite
from ..kinematics.configuration import Configuration
from ..tasks.task import Task

__all__ = ["finite_difference_jacobian"]


def finite_difference_jacobian(
    task: Task, configuration: Configuration, step: float = 1e-6
) -> npt.NDArray[np.float64]:
    """(dim, nv) J_fd[:, i] = (h(q ⊕ ε e_i) ⊖ h(q ⊖ ε e_i)) / 2ε.

    ⊕ is ``pinocchio.integrate`` (exact on the planar base's SE(2), so the columns are with respect
    to v, as :meth:`Task.compute`'s J), and the difference of the two values is the task's own
    (:meth:`Task.difference`, angle rows wrapped). The truncation error is O(ε²).

    Args:
        task: any task.
        configuration: where to differentiate.
        step: ε [rad or m of the velocity coordinates].

    Raises:
        InvalidParameterError: ``step`` not finite and > 0.
        SingularTaskError: the task is singular at a perturbed configuration.
    """
    step = positive_finite("step", step)
    robot = configuration.robot
    q = configuration.q
    jacobian = np.empty((task.dim, robot.nv))
    for i in range(robot.nv):
        dv = np.zeros(robot.nv)
        dv[i] = step
        h_plus, _ = task.compute(Configuration(robot, pin.integrate(robot.model, q, dv)))
        h_minus, _ = task.compute(Configuration(robot, pin.integrate(robot.model, q, -dv)))
        jacobian[:, i] = task.difference(h_plus, h_minus) / (2.0 * step)
    return jacobian
