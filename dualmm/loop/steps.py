"""The steps of a run: the loop of seams.

:func:`dualmm.loop.simulation.simulate` picks one per run: the composed loop
(:mod:`dualmm.loop.compose`: the paper's loop — the formation task, a solver with a minimum-norm
right inverse, or the qp solver under the default limits, the ideal or actuated plant, no
perturbation — a whole chunk of steps in one compiled call, a rare step handed to the seams) or
:class:`SeamSteps` (configuration → task → limits → controller.step → plant.step, every other run).
Each records row k of the run's series.
"""

from __future__ import annotations

from collections import deque
from typing import Protocol

import numpy as np
import numpy.typing as npt

from ..control.controller import (
    Controller,
    NumericalMethodsController,
)
from ..core.compile import all_finite
from ..kinematics.configuration import Configuration
from ..kinematics.relative_pose import relative_pose_into
from ..limits import Limit, VelocityBounds
from ..model.robot import Robot
from ..plants import IdealPlant, Integrator, Plant, integrate
from ..tasks import FormationTask, Task
from .per_step import PerStep
from .perturbation import Perturbation

__all__ = [
    "NonFinite",
    "PerStep",
    "SeamSteps",
    "Steps",
    "paper_loop",
]


class NonFinite(Exception):
    """Internal: the loop produced a non-finite value."""


class Steps(Protocol):
    """The periods of a run: each records row k of Q, V, H, P (the tools' relative pose),
    statuses and the next state Q[k + 1].

    ``rows`` is the number of recorded rows (k + 1 once the state of step k is recorded); ``k`` the
    step under way (the one that failed or was interrupted, else the next).
    """

    @property
    def rows(self) -> int: ...

    @property
    def k(self) -> int: ...

    def advance(self, start: int, stop: int) -> None:
        """Steps start … stop − 1, in order. Raises DualmmError or NonFinite when a step fails."""

    def close(self) -> None:
        """After the last step: complete the records."""


class SeamSteps(PerStep):
    """The loop of seams: configuration → task → limits (when used) → controller.step → plant.step."""

    def __init__(
        self,
        robot: Robot,
        task: Task,
        controller: Controller,
        limits: list[Limit],
        plant: Plant,
        Q: npt.NDArray[np.float64],
        V: npt.NDArray[np.float64],
        H: npt.NDArray[np.float64],
        hd: npt.NDArray[np.float64],
        P: npt.NDArray[np.float64],
        statuses: npt.NDArray[np.str_],
        period: float,
        integrator: Integrator,
        noise_std: npt.NDArray[np.float64] | None,
        seed: int,
        delay_steps: int,
        stuck_index: int | None,
        *,
        perturbation: Perturbation | None = None,
    ) -> None:
        self.robot, self.task, self.controller, self.limits, self.plant = (
            robot,
            task,
            controller,
            limits,
            plant,
        )
        self.Q, self.V, self.H, self.hd, self.P, self.statuses = Q, V, H, hd, P, statuses
        self.period, self.integrator = period, integrator
        if perturbation is None:
            perturbation = Perturbation.of(
                rows=Q.shape[0], dim=task.dim, nv=robot.nv, noise_std=noise_std, seed=seed,
                delay_steps=delay_steps, stuck_index=stuck_index, predict_euler=integrator == "euler",
            )  # fmt: skip
        self.perturbation = perturbation
        self.noise_offsets, self.delay_steps = perturbation.noise_offsets, perturbation.delay_steps
        self.stuck_index, self.V_sent = perturbation.stuck_index, perturbation.V_sent
        self.uses_limits = bool(controller.uses_limits)
        self.measured: deque[tuple[Configuration, npt.NDArray[np.float64], npt.NDArray[np.float64]]] = deque(
            maxlen=delay_steps + 1
        )
        self.sent: deque[npt.NDArray[np.float64]] = deque(maxlen=delay_steps)  # commands since measured[0]
        self.rows = 0
        self._last = -1  # the last step this loop took (another loop may have taken those after)

    def close(self) -> None:
        """Nothing to complete: every step recorded its row."""

    def __call__(self, k: int) -> None:
        robot, period, Q, V = self.robot, self.period, self.Q, self.V
        configuration = Configuration(robot, Q[k])  # the finite-state check of the step
        p_tools, R_tools = configuration.p_tools, configuration.R_tools
        relative_pose_into(p_tools[0], R_tools[0], p_tools[1], R_tools[1], self.P[k])
        h_k, J_k = self.task.compute(configuration)
        self.H[k] = h_k
        self.rows = k + 1  # the state is recorded; v(k) = 0 unless the command succeeds
        if self._last != k - 1:
            self._resume(k)
        self._last = k
        self.measured.append((configuration, h_k, J_k))
        configuration_seen, h_seen, J_seen = self.measured[0]
        if self.noise_offsets is not None:
            h_seen = h_seen + self.noise_offsets[k]
        bounds = None
        if self.uses_limits:
            at = configuration
            if self.sent:  # a delay: the limits hold at the state the commands sent since lead to
                at = _predicted(robot, configuration_seen, self.sent, period, self.integrator)
            bounds = VelocityBounds.combine([limit.compute(at, period) for limit in self.limits])
        solution = self.controller.step(
            configuration_seen, self.task, h_seen, J_seen, self.hd[k], self.hd[k + 1], bounds
        )
        v_k = solution.v
        if self.V_sent is not None:
            self.sent.append(v_k)
            self.V_sent[k] = v_k
        if self.stuck_index is not None:
            v_k = np.array(v_k, dtype=np.float64)
            v_k[self.stuck_index] = 0.0
        if not all_finite(np.asarray(v_k, dtype=np.float64).ravel()):
            raise NonFinite(f"the command v is not finite: {np.asarray(v_k)!r}")
        V[k], self.statuses[k] = v_k, solution.status
        if k + 1 < Q.shape[0]:
            Q[k + 1], v_applied = self.plant.step(Q[k].copy(), V[k].copy(), period)
            V[k] = v_applied
            for limit in self.limits:
                limit.update(v_applied)

    def _resume(self, k: int) -> None:
        """The measurements and commands of the d steps before k, from the series, when another
        loop (the composed one) took them: h(j) as recorded, J(j) and the commands sent."""
        self.measured.clear()
        self.sent.clear()
        for j in range(max(0, k - self.delay_steps), k):
            configuration = Configuration(self.robot, self.Q[j])
            _, J_j = self.task.compute(configuration)
            self.measured.append((configuration, self.H[j].copy(), J_j))
            if self.V_sent is not None:
                self.sent.append(self.V_sent[j].copy())


def paper_loop(
    task: Task, controller: Controller, plant: Plant, plants: tuple[type[Plant], ...] = (IdealPlant,)
) -> bool:
    """Whether the run is the paper's loop the compiled steps take: the formation task itself, a
    NumericalMethodsController whose ``step`` is not overridden, the plant itself one of ``plants``
    (the ideal plant by default). Its refinement, if any, is the controller's own
    (:class:`~dualmm.control.refinement.Refinement`, whose corrections the composed loop's
    refinement stage runs)."""
    if type(task) is not FormationTask or type(plant) not in plants:
        return False
    if not isinstance(controller, NumericalMethodsController):
        return False
    return type(controller).step is NumericalMethodsController.step


def _predicted(
    robot: Robot,
    measured: Configuration,
    commands: deque[npt.NDArray[np.float64]],
    period: float,
    integrator: Integrator,
) -> Configuration:
    """The configuration reached from a measured one by the commands sent since (one a period)."""
    q = measured.q
    for v in commands:
        q = integrate(robot.model, q, v, period, integrator)
    return Configuration(robot, q)
