"""The host stages of a run: each seam's step as a Python callable on the run's named state.

A stage that has no compiled kernel — Pinocchio's kinematics and a task's own ``compute`` (a
user's Python task), a limit's ``compute`` (the collision rows' coal distances, a user's Python
limit), a controller's ``step`` (a refined task stack, a user's controller or solver), a
plant's ``step`` (MuJoCo) — runs on the host, on the same series as the compiled stages (Q (K, nq),
V (K, nv), H (K, dim), HD (K + 1, dim), P (K, 7), the statuses (K,)) and the step's named values
(:class:`StepState`). Step k of the host composition (:class:`HostStages`)::

    measurement       configuration = Configuration(robot, Q[k])      the finite-state check
                      P[k] = T1⁻¹T2, (H[k], J) = task.compute(configuration)   Eq. (4), (6)
    perturbation      (configuration, h, J) seen: of step j = max(0, k − d), h + n(k)
    limits            bounds = ∩ limit.compute(at, T0), ``at`` the configuration (under a delay:
                      q(j) ⊕ T0 v_sent(j) ⊕ … ⊕ T0 v_sent(k − 1), the state the commands sent lead to)
    controller        v, status = controller.step(seen, task, h, J, hd(k), hd(k+1), bounds)   Eq. (10)–(11)
    command           V_sent[k] = v; v_i ← 0 (stuck joint i); v finite; V[k], statuses[k]
    plant             Q[k + 1], V[k] = plant.step(Q[k], V[k], T0); limit.update(V[k])

The driver (:class:`dualmm.loop.driver.ComposedSteps`) runs every step of a run whose stages do not
all compile through these stages (:meth:`HostStages.run`), and, in a composed run, a step the
compiled stages hand over (HOST) — the same stages, from the state the compiled steps left (the
perturbed measurement rebuilds the delay's memory from the series when the step before was not its
own). Each stage is called as ``stage(state, k)``: the step index is an argument, the rest named
state.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from ..control.controller import Controller
from ..core.bounds import VelocityBounds
from ..core.compile import all_finite, compiled
from ..kinematics.configuration import Configuration
from ..kinematics.relative_pose import relative_pose_into
from ..limits import Limit
from ..model.robot import Robot
from ..plants import Integrator, Plant, integrate
from ..tasks import Task
from .perturbation import Perturbation

__all__ = [
    "HostStage",
    "HostStages",
    "NonFinite",
    "StepState",
    "host_stages",
]

FloatArray = npt.NDArray[np.float64]


class NonFinite(Exception):
    """Internal: the loop produced a non-finite value."""


@compiled
def relative_pose_row_into(p_tools: FloatArray, R_tools: FloatArray, P: FloatArray, k: int) -> None:
    """P[k] (7,) = T1⁻¹T2 of the tools' p_tools (2, 3) [m], R_tools (2, 3, 3)
    (:func:`dualmm.kinematics.relative_pose.relative_pose_into` on tools 0 and 1), one compiled call:
    the host step's row of the series without four slices on the host."""
    relative_pose_into(p_tools[0], R_tools[0], p_tools[1], R_tools[1], P[k])


@dataclass(slots=True)
class StepState:
    """The named state the host stages of a step read and write.

    Attributes:
        Q, V, H, HD, P, statuses: the run's series (the composed loop's arrays, shared).
        rows: the recorded rows (k + 1 once the state of step k is measured).
        sent: the commands sent since the step seen (a delay), oldest first.
        configuration: Configuration(robot, Q[k]) (set by the measurement, as every field below).
        h, J: (dim,), (dim, nv) the task at Q[k] (h is H[k]).
        seen, h_seen, J_seen: what the controller sees (a perturbation's measurement, else the above).
        bounds: the limits' intersection (a run whose controller uses limits).
        v, status: the controller's command and solver status.
    """

    Q: FloatArray
    V: FloatArray
    H: FloatArray
    HD: FloatArray
    P: FloatArray
    statuses: npt.NDArray[np.str_]
    rows: int = 0
    sent: deque[FloatArray] = field(default_factory=deque)
    configuration: Configuration = field(init=False)
    h: FloatArray = field(init=False)
    J: FloatArray = field(init=False)
    seen: Configuration = field(init=False)
    h_seen: FloatArray = field(init=False)
    J_seen: FloatArray = field(init=False)
    bounds: VelocityBounds | None = None
    v: FloatArray = field(init=False)
    status: str = ""


class HostStage(Protocol):
    """One host stage: ``name`` and a call on the state at step k."""

    name: str

    def __call__(self, state: StepState, k: int) -> None: ...


class Measurement:
    """Configuration(robot, Q[k]) (the finite-state check), P[k], (H[k], J) = task.compute; seen = true."""

    name = "measurement (Pinocchio, task.compute)"

    def __init__(self, robot: Robot, task: Task) -> None:
        self.robot, self.task = robot, task

    def __call__(self, state: StepState, k: int) -> None:
        configuration = Configuration(self.robot, state.Q[k])
        relative_pose_row_into(configuration.p_tools, configuration.R_tools, state.P, k)
        h, J = self.task.compute(configuration)
        state.H[k] = h
        state.rows = k + 1  # the state is recorded; v(k) = 0 unless the command succeeds
        state.configuration = state.seen = configuration
        state.h = state.h_seen = h
        state.J = state.J_seen = J


class PerturbedMeasurement:
    """What the controller sees under noise and a delay of d periods: the configuration, h(j) + n(k)
    and J(j) of step j = max(0, k − d) (:class:`~dualmm.loop.perturbation.Perturbation`). When the
    step before k was not its own (the compiled stages took it), it first rebuilds the last d
    measurements and commands from the series."""

    name = "measurement (noise, delay)"

    def __init__(self, robot: Robot, task: Task, perturbation: Perturbation) -> None:
        self.robot, self.task = robot, task
        self.noise_offsets, self.delay_steps = perturbation.noise_offsets, perturbation.delay_steps
        self.V_sent = perturbation.V_sent
        self.measured: deque[tuple[Configuration, FloatArray, FloatArray]]
        self.measured = deque(maxlen=self.delay_steps + 1)
        self._last = -1  # the last step this stage took

    def __call__(self, state: StepState, k: int) -> None:
        if self._last != k - 1:
            self._resume(state, k)
        self._last = k
        self.measured.append((state.configuration, state.h, state.J))
        seen, h_seen, J_seen = self.measured[0]
        if self.noise_offsets is not None:
            h_seen = h_seen + self.noise_offsets[k]
        state.seen, state.h_seen, state.J_seen = seen, h_seen, J_seen

    def _resume(self, state: StepState, k: int) -> None:
        """The measurements and commands of the d steps before k, from the series: h(j) as
        recorded, J(j) and the commands sent."""
        self.measured.clear()
        state.sent = deque(maxlen=self.delay_steps)
        for j in range(max(0, k - self.delay_steps), k):
            configuration = Configuration(self.robot, state.Q[j])
            _, J_j = self.task.compute(configuration)
            self.measured.append((configuration, state.H[j].copy(), J_j))
            if self.V_sent is not None:
                state.sent.append(self.V_sent[j].copy())


class LimitRows:
    """bounds = ∩ limit.compute(at, T0): ``at`` the configuration, or, with commands sent since the
    step seen (a delay), the one they lead to from it, so that the limits hold at the true state."""

    name = "limits"

    def __init__(self, robot: Robot, limits: list[Limit], period: float, integrator: Integrator) -> None:
        self.robot, self.limits, self.period, self.integrator = robot, limits, period, integrator

    def __call__(self, state: StepState, k: int) -> None:
        at = state.configuration
        if state.sent:
            q = state.seen.q
            for v in state.sent:
                q = integrate(self.robot.model, q, v, self.period, self.integrator)
            at = Configuration(self.robot, q)
        state.bounds = VelocityBounds.combine([limit.compute(at, self.period) for limit in self.limits])


class ControllerStep:
    """v, status = controller.step(seen, task, h_seen, J_seen, hd(k), hd(k + 1), bounds)."""

    name = "controller.step"

    def __init__(self, controller: Controller, task: Task) -> None:
        self.controller, self.task = controller, task

    def __call__(self, state: StepState, k: int) -> None:
        solution = self.controller.step(
            state.seen, self.task, state.h_seen, state.J_seen, state.HD[k], state.HD[k + 1], state.bounds
        )
        state.v, state.status = solution.v, solution.status


class Command:
    """The command as sent (V_sent[k], the delay's memory), a stuck joint's v_i ← 0, v finite, then
    V[k] and statuses[k]. Raises NonFinite on a non-finite v."""

    name = "command"

    def __init__(self, perturbation: Perturbation) -> None:
        self.V_sent, self.stuck_index = perturbation.V_sent, perturbation.stuck_index

    def __call__(self, state: StepState, k: int) -> None:
        v = state.v
        if self.V_sent is not None:
            state.sent.append(v)
            self.V_sent[k] = v
        if self.stuck_index is not None:
            v = np.array(v, dtype=np.float64)
            v[self.stuck_index] = 0.0
        if not all_finite(np.asarray(v, dtype=np.float64).ravel()):
            raise NonFinite(f"the command v is not finite: {np.asarray(v)!r}")
        state.V[k], state.statuses[k] = v, state.status


class PlantStep:
    """Unless k is the last row: Q[k + 1], V[k] = plant.step(Q[k], V[k], T0) (the applied v), then
    every limit's ``update`` with it."""

    name = "plant.step"

    def __init__(self, plant: Plant, limits: list[Limit], period: float) -> None:
        self.plant, self.limits, self.period = plant, limits, period

    def __call__(self, state: StepState, k: int) -> None:
        Q, V = state.Q, state.V
        if k + 1 < Q.shape[0]:
            Q[k + 1], v_applied = self.plant.step(Q[k].copy(), V[k].copy(), self.period)
            V[k] = v_applied
            for limit in self.limits:
                limit.update(v_applied)


class HostStages:
    """Steps of a run by its host stages, in order, on one :class:`StepState`.

    Attributes:
        stages: the stages.
        names: their names, in order.
        state: the state they share.
    """

    def __init__(self, stages: list[HostStage], state: StepState) -> None:
        self.stages, self.state = tuple(stages), state
        self.names = tuple(stage.name for stage in stages)
        self._calls = tuple(stage.__call__ for stage in stages)
        self.failed = -1  # the step that raised, after :meth:`run` raised

    @property
    def rows(self) -> int:
        """The recorded rows (k + 1 once the state of step k is measured)."""
        return self.state.rows

    @rows.setter
    def rows(self, rows: int) -> None:
        self.state.rows = rows

    def __call__(self, k: int) -> None:
        """Step k."""
        state = self.state
        for call in self._calls:
            call(state, k)

    def run(self, start: int, stop: int) -> None:
        """Steps start … stop − 1, in order; a step that raises leaves its k in ``failed``."""
        state, calls, k = self.state, self._calls, start
        try:
            for k in range(start, stop):
                for call in calls:
                    call(state, k)
        except BaseException:
            self.failed = k
            raise


def host_stages(
    robot: Robot,
    task: Task,
    controller: Controller,
    limits: list[Limit],
    plant: Plant,
    *,
    series: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    statuses: npt.NDArray[np.str_],
    period: float,
    integrator: Integrator,
    perturbation: Perturbation,
) -> HostStages:
    """The host stages of a run (the module docstring): the limits' stage only for a controller that
    uses limits, the perturbed measurement only with noise or a delay; on the series (Q, V, H, HD, P)
    and ``statuses``; ``integrator`` the model the limits' prediction under a delay integrates with."""
    Q, V, H, HD, P = series
    stages: list[HostStage] = [Measurement(robot, task)]
    if perturbation.noise_offsets is not None or perturbation.delay_steps:
        stages.append(PerturbedMeasurement(robot, task, perturbation))
    if controller.uses_limits:
        stages.append(LimitRows(robot, limits, period, integrator))
    stages += [ControllerStep(controller, task), Command(perturbation), PlantStep(plant, limits, period)]
    state = StepState(Q, V, H, HD, P, statuses, sent=deque(maxlen=perturbation.delay_steps))
    return HostStages(stages, state)
