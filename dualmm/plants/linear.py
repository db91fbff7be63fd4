"""The linearised plant of Eq. (8) in task space, h(k+1) = h(k) + T0 J(q(k)) v(k), run by the
one closed loop of :func:`dualmm.loop.simulation.simulate`.

The loop measures the task at the plant's configuration and hands the plant the command. On the
linear plant the measured task value is not h(q(k)) but the plant's own state h(k), so the plant
comes with the task that reads it: :attr:`LinearPlant.task`, a :class:`LinearisedTask` whose
value is the plant's h(k) and whose Jacobian is the real task's J(q(k)). The configuration q(k)
that gives J follows the command on the robot, as on the ideal plant. Since J J⁺ = I for the
minimum-norm solvers, Eq. (12)–(14) give e(k+1) = W e(k) exactly whatever J is: a run on this
plant shows the contraction to round-off, with the same controller step as every other run::

    plant = LinearPlant(FormationTask(robot))
    result = simulate(robot, controller, trajectory, task=plant.task, plant=plant)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.lie import check_integrator, integrate
from ..errors import SimulationError
from ..kinematics.configuration import Configuration
from ..tasks.task import Task
from .plant import Plant

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["LinearPlant", "LinearisedTask"]


class LinearPlant(Plant):
    """h(k+1) = h(k) + T0 J(q(k)) v(k) (Eq. (8)) and q(k+1) = q(k) ⊕ T0 v(k), v_applied = v.

    Args:
        task: the real task, whose Jacobian J(q(k)) (dim, nv) drives the linear state h (dim,);
            h(0) is its value at q0.
        integrator: how q follows v, ``"lie"`` or ``"euler"`` (:func:`dualmm.plants.integrate`).

    Attributes:
        task: the :class:`LinearisedTask` to give :func:`~dualmm.loop.simulation.simulate` as ``task``.
        h: (dim,) the linear state h(k), set by :meth:`reset`.

    Raises:
        InvalidParameterError: an unknown integrator.
    """

    def __init__(self, task: Task, integrator: str = "lie") -> None:
        self.real_task = task
        self.integrator = check_integrator("integrator", integrator)
        self.task = LinearisedTask(self)
        self.h: npt.NDArray[np.float64] | None = None

    def reset(self, robot: Robot, q0: npt.NDArray[np.float64], period: float) -> None:
        """h(0) = the real task's value at q0."""
        self.robot = robot
        self.h = self.real_task.compute(Configuration(robot, q0))[0].copy()

    def step(
        self, q: npt.NDArray[np.float64], v_command: npt.NDArray[np.float64], period: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(q ⊕ T0 v_command, v_command), after h ← h + T0 J(q) v_command.

        Raises:
            SingularTaskError: the real task is singular at q.
        """
        _, jacobian = self.real_task.compute(Configuration(self.robot, q))
        self.h = self.state() + period * (jacobian @ v_command)
        return integrate(self.robot.model, q, v_command, period, self.integrator), v_command

    def state(self) -> npt.NDArray[np.float64]:
        """h(k) (dim,).

        Raises:
            SimulationError: before :meth:`reset`.
        """
        if self.h is None:
            raise SimulationError("the linear plant has no state before reset(robot, q0, period)")
        return self.h

    def __repr__(self) -> str:
        return f"LinearPlant({self.real_task!r}, integrator={self.integrator!r})"


class LinearisedTask(Task):
    """The task measured on a :class:`LinearPlant`: value h(k), the plant's state, and Jacobian
    J(q(k)) of the plant's real task at the configuration; its rows, labels and angle rows are the
    real task's.

    Args:
        plant: the linear plant whose state is read.
    """

    def __init__(self, plant: LinearPlant) -> None:
        real = plant.real_task
        super().__init__(real.labels, real.units, real.angle_rows)
        self.plant = plant

    def compute(
        self, configuration: Configuration
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h(k) (dim,), J(q(k)) (dim, nv)).

        Raises:
            SingularTaskError: the real task is singular at ``configuration``.
            SimulationError: the plant was not reset.
        """
        _, jacobian = self.plant.real_task.compute(configuration)
        return self.plant.state().copy(), jacobian

    def __repr__(self) -> str:
        return f"LinearisedTask({self.plant.real_task!r})"
