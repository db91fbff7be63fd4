"""The one driver of a run: its compiled stages a chunk of steps a call, its host stages a step a call.

Every run of :func:`dualmm.loop.simulation.simulate` is one :class:`ComposedSteps` over the run's
series. Its step is a sequence of stages:

- a run whose every stage has a kernel (:mod:`dualmm.loop.compose`) runs its compiled stages as one
  generated function, a whole chunk of steps per call; a step that function hands back (HOST: a qp,
  damped or refined step only the per-call seams finish) runs through the run's host stages
  (:class:`dualmm.loop.host_stages.HostStages`), and the compiled stages resume at the next step;
- any other run (Pinocchio's kinematics, a refined task stack, a user's Python task or limit,
  the collision rows, the MuJoCo plant, …) runs every step through its host stages: the same
  driver, the same series, a step a call.

The driver turns the compiled stages' codes into the errors the host stages raise, keeps every row
done, and completes the records at :meth:`ComposedSteps.close`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ..model.robot import Robot
from ..plants import ActuatedPlant
from ..solvers.base import singular_task_error
from ..solvers.priorities import singular_level_error
from ..tasks import Task
from ..tasks._formation_kernels import raise_if_singular
from . import generated
from .host_stages import HostStages, NonFinite
from .stages import (
    HOST,
    NOT_FINITE_STATE,
    OK,
    SINGULAR_FORMATION,
    SINGULAR_JACOBIAN,
    SINGULAR_LEVEL,
    SINGULAR_TASK,
    STATUSES,
)
from .task_stages import raise_task_code

__all__ = ["ComposedSteps"]

FloatArray = npt.NDArray[np.float64]


class ComposedSteps:
    """The driver of a run: :meth:`advance` runs steps [start, stop).

    Args:
        loop: the generated loop of the compiled stages, or None when the run's stages are all host
            stages.
        arguments: ``run``'s arguments after (k_start, k_stop), in its order (empty without ``loop``).
        progress: the (1,) count of steps done (the loop updates it; read after an interruption).
        host: the run's host stages: every step without ``loop``, the steps ``loop`` returns HOST for.
        robot, angles, solver_name, threshold: for the errors of a failed compiled step.
        statuses: the run's (K,) solver statuses, "ok" for the compiled solved steps at :meth:`close`.
        actuated: the actuated plant of a compiled loop (handed its commands at :meth:`close`), or None.
        V_command: (K, nv) the commands the compiled actuated plant stage received, or None.
        solver_codes: (K,) the compiled qp or damped stage's code of each step
            (:data:`dualmm.loop.stages.STATUSES`; 0 for a step the host stages took), or None for a
            minimum-norm loop (every solved step "ok").
        names: the names of ``arguments``, in order.
        stages: the names of the compiled stages, in order (empty without ``loop``).
        task: the run's task (the errors of a stack's task stages, :mod:`dualmm.loop.task_stages`).

    Attributes:
        host_steps: how many steps of a compiled run the host stages took.
    """

    def __init__(
        self,
        loop: generated.GeneratedLoop | None,
        arguments: tuple[Any, ...],
        progress: npt.NDArray[np.int64],
        *,
        host: HostStages,
        robot: Robot,
        angles: str = "",
        solver_name: str = "",
        threshold: float = 0.0,
        statuses: npt.NDArray[np.str_],
        actuated: ActuatedPlant | None = None,
        V_command: FloatArray | None = None,
        solver_codes: npt.NDArray[np.int8] | None = None,
        names: tuple[str, ...] = (),
        stages: tuple[str, ...] = (),
        task: Task | None = None,
    ) -> None:
        self.loop, self.arguments, self.progress, self.host = loop, arguments, progress, host
        self.robot, self.angles, self.solver_name, self.threshold = robot, angles, solver_name, threshold
        self.statuses, self.actuated, self.V_command = statuses, actuated, V_command
        self.solver_codes, self.names, self.stages, self.task = solver_codes, names, stages, task
        self.host_steps = 0
        self.Q, self.V = host.state.Q, host.state.V
        self._failed: tuple[int, int] | None = None  # (step, rows kept) of a failed step

    @classmethod
    def hosted(cls, host: HostStages, robot: Robot, statuses: npt.NDArray[np.str_]) -> ComposedSteps:
        """The driver of a run whose every step runs through its host stages."""
        return cls(None, (), np.zeros(1, dtype=np.int64), host=host, robot=robot, statuses=statuses)

    @property
    def compiled(self) -> bool:
        """Whether the run's stages are compiled (a chunk of steps a call), else all host stages."""
        return self.loop is not None

    @property
    def plan(self) -> dict[str, tuple[str, ...]]:
        """The stages of a step: ``"compiled"`` (empty for an all-host run) and ``"host"`` (every
        step of an all-host run; the steps the compiled stages hand over)."""
        return {"compiled": self.stages, "host": self.host.names}

    @property
    def rows(self) -> int:
        """Recorded rows: the steps done, and the failed step's state when it was measured."""
        return int(self.progress[0]) if self._failed is None else self._failed[1]

    @property
    def k(self) -> int:
        """The step under way (the failed one, or the next to run)."""
        return int(self.progress[0]) if self._failed is None else self._failed[0]

    def advance(self, start: int, stop: int) -> None:
        """Steps start … stop − 1 (from the last step done). Raises the host stages' errors:
        InvalidArrayError (a non-finite state), SingularFormationError, SingularTaskError, NonFinite,
        and whatever a host stage raises (DualmmError)."""
        if self.loop is None:  # every step by the host stages
            try:
                self.host.run(start, stop)
            except BaseException:
                self._failed = (self.host.failed, self.host.rows)
                raise
            self.progress[0] = stop
            return
        k = start
        while k < stop:
            arguments = (k, stop, *self.arguments)
            try:
                if self.loop.compiled:
                    reached, code, detail, value = self.loop.run(*arguments)
                else:
                    reached, code, detail, value = generated.first_call(self.loop, arguments)
            except np.linalg.LinAlgError:  # LAPACK refused J M⁻¹Jᵀ (it overflows): the host says so
                reached, code, detail, value = int(self.progress[0]), HOST, 0, 0.0
                self.V[reached] = 0.0  # a stage may have written it (the refinement's corrections)
                if self.solver_codes is not None:
                    self.solver_codes[reached] = 0
            if code == HOST:
                self._host(int(reached))
                k = int(reached) + 1
                continue
            if code != OK:
                self._fail(int(reached), int(code), int(detail), float(value))
            return

    def _host(self, k: int) -> None:
        """Step k by the host stages, from the state the steps before left (after compiled steps:
        the actuated plant told v(k−1), and the command it received recorded)."""
        if self.actuated is not None:
            self.actuated.continue_from(self.V[k - 1] if k > 0 else np.zeros(self.V.shape[1]))
        self.host.rows = k
        try:
            self.host(k)
        except BaseException:
            self._failed = (k, self.host.rows)
            raise
        if self.actuated is not None and self.V_command is not None and k + 1 < self.Q.shape[0]:
            self.V_command[k] = self.actuated.last_command
        self.host_steps += 1
        self.progress[0] = k + 1

    def _fail(self, k: int, code: int, detail: int, value: float) -> None:
        """Raise the error of the compiled stages' failed step k (its state recorded unless it was
        not measured)."""
        self._failed = (k, k)
        if code == NOT_FINITE_STATE:
            self.robot.check_configuration(self.Q[k])  # raises, naming the entry
        if code == SINGULAR_FORMATION:
            raise_if_singular(detail, value, self.angles)
        if code == SINGULAR_TASK and self.task is not None:
            raise_task_code(self.task, detail, value)
        self._failed = (k, k + 1)
        if code == SINGULAR_JACOBIAN:
            raise singular_task_error(value, self.threshold, self.solver_name)
        if code == SINGULAR_LEVEL:
            raise singular_level_error(detail, value, self.threshold, self.solver_name)
        command = self.V[k].copy()
        self.V[k] = 0.0  # as the host stages: a non-finite command is never recorded
        raise NonFinite(f"the command v is not finite: {command!r}")

    def close(self) -> None:
        """After a compiled run: every compiled solved step's status, "ok" (the minimum-norm
        solution) or the qp or damped stage's (a step the host stages took has theirs); the actuated
        plant gets the commands of the periods it applied (every solved step but the last row's).
        An all-host run's stages recorded everything."""
        if self.loop is None:
            return
        solved = int(self.progress[0])
        if self.solver_codes is None:
            self.statuses[:solved] = "ok"
        else:
            codes = self.solver_codes[:solved]
            for code, status in STATUSES.items():
                self.statuses[:solved][codes == code] = status
        if self.actuated is not None and self.V_command is not None:
            self.actuated.record_commands(self.V_command[: min(solved, self.Q.shape[0] - 1)])
