"""The host stages of a run: each seam's step as a Python callable on the run's named state.

A stage that has no compiled kernel — Pinocchio's kinematics and a task's own ``compute`` (the
grasp tasks, a task stack, a user's Python task), a limit's ``compute`` (the collision rows' coal
distances, a user's Python limit), a controller's ``step`` (a task stack with priorities), a
plant's ``step`` (MuJoCo) — runs on the host, on the same series as the compiled stages (Q (K, nq),
V (K, nv), H (K, dim), HD (K + 1, dim), P (K, 7), the statuses (K,)) and the step's named values
(:class:`StepState`). Step k of the host composition (:class:`HostStages`)::

    measurement       configuration = Configuration(robot, Q[k])      the finite-state check
                      P[k] = T1⁻¹T2, (H[k], J) = task.compute(configuration)   Eq. (4), (6)
    perturbation      (configuration, h, J) seen: of step j = max(0, k − d), h + n(k)
    limits            bounds = ∩ limit.compute(at, T0), ``at`` the configuration seen,
                      predicted by the commands sent since j under a delay
    controller        v, status = controller.step(seen, task, h, J, hd(k), hd(k+1), bounds)   Eq. (10)–(11)
    command           V_sent[k] = v; v_i ← 0 (stuck joint i); v finite; V[k], statuses[k]
    plant             Q[k + 1], V[k] = plant.step(Q[k], V[k], T0); limit.update(V[k])

The driver (:class:`dualmm.loop.driver.ComposedSteps`) runs every step of a run whose stages do not
all compile through these stages, and, in a composed run, a step the compiled stages hand over
(HOST) — the same stages, from the state the compiled steps left (:meth:`HostStages.__call__`
rebuilds the delay's memory from the series when the step before was not its own).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Protocol, cast

import numpy as np
import numpy.typing as npt

from ..control.controller import Controller
from ..core.bounds import VelocityBounds
from ..core.compile import all_finite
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


@dataclass(slots=True)
class StepState:
    """The named state the host stages of step k read and write.

    Attributes:
        Q, V, H, HD, P, statuses: the run's series (the composed loop's arrays, shared).
        k: the step.
        rows: the recorded rows (k + 1 once the state of step k is measured).
        resumed: whether the step before k was taken by another composition (the compiled one):
            a stage with a memory rebuilds it from the series.
        configuration: Configuration(robot, Q[k]).
        h, J: (dim,), (dim, nv) the task at Q[k] (h is H[k]).
        seen, h_seen, J_seen: what the controller sees (a perturbation's measurement, else the above).
        sent: the commands sent since the step seen (a delay), oldest first.
        bounds: the limits' intersection, or None without limits.
        v, status: the controller's command and solver status.
    """

    Q: FloatArray
    V: FloatArray
    H: FloatArray
    HD: FloatArray
    P: FloatArray
    statuses: npt.NDArray[np.str_]
    k: int = 0
    rows: int = 0
    resumed: bool = True
    configuration: Configuration | None = None
    h: FloatArray | None = None
    J: FloatArray | None = None
    seen: Configuration | None = None
    h_seen: FloatArray | None = None
    J_seen: FloatArray | None = None
    sent: deque[FloatArray] = field(default_factory=deque)
    bounds: VelocityBounds | None = None
    v: FloatArray | None = None
    status: str = ""


class HostStage(Protocol):
    """One host stage: ``name`` and a call on the step's state."""

    name: str

    def __call__(self, state: StepState) -> None: ...


class Measurement:
    """Configuration(robot, Q[k]) (the finite-state check), P[k], (H[k], J) = task.compute; seen = true."""

    name = "measurement (Pinocchio, task.compute)"

    def __init__(self, robot: Robot, task: Task) -> None:
        self.robot, self.task = robot, task

    def __call__(self, state: StepState) -> None:
        k = state.k
        configuration = Configuration(self.robot, state.Q[k])
        p_tools, R_tools = configuration.p_tools, configuration.R_tools
        relative_pose_into(p_tools[0], R_tools[0], p_tools[1], R_tools[1], state.P[k])
        h, J = self.task.compute(configuration)
        state.H[k] = h
        state.rows = k + 1  # the state is recorded; v(k) = 0 unless the command succeeds
        state.configuration, state.h, state.J = configuration, h, J
        state.seen, state.h_seen, state.J_seen = configuration, h, J


class PerturbedMeasurement:
    """What the controller sees under noise and a delay of d periods: the configuration, h(j) + n(k)
    and J(j) of step j = max(0, k − d) (:class:`~dualmm.loop.perturbation.Perturbation`)."""

    name = "measurement (noise, delay)"

    def __init__(self, robot: Robot, task: Task, perturbation: Perturbation) -> None:
        self.robot, self.task = robot, task
        self.noise_offsets, self.delay_steps = perturbation.noise_offsets, perturbation.delay_steps
        self.V_sent = perturbation.V_sent
        self.measured: deque[tuple[Configuration, FloatArray, FloatArray]] = deque(
            maxlen=self.delay_steps + 1
        )

    def __call__(self, state: StepState) -> None:
        if state.resumed:
            self._resume(state)
        measured = (
            cast(Configuration, state.configuration),
            cast(FloatArray, state.h),
            cast(FloatArray, state.J),
        )
        self.measured.append(measured)
        seen, h_seen, J_seen = self.measured[0]
        if self.noise_offsets is not None:
            h_seen = h_seen + self.noise_offsets[state.k]
        state.seen, state.h_seen, state.J_seen = seen, h_seen, J_seen

    def _resume(self, state: StepState) -> None:
        """The measurements and commands of the d steps before k, from the series (another
        composition took them): h(j) as recorded, J(j) and the commands sent."""
        k = state.k
        self.measured.clear()
        state.sent = deque(maxlen=self.delay_steps)
        for j in range(max(0, k - self.delay_steps), k):
            configuration = Configuration(self.robot, state.Q[j])
            _, J_j = self.task.compute(configuration)
            self.measured.append((configuration, state.H[j].copy(), J_j))
            if self.V_sent is not None:
                state.sent.append(self.V_sent[j].copy())


class LimitRows:
    """bounds = ∩ limit.compute(at, T0): ``at`` the configuration seen, or, with commands sent since
    (a delay), the one they lead to so that the limits hold at the true state."""

    name = "limits"

    def __init__(self, robot: Robot, limits: list[Limit], period: float, integrator: Integrator) -> None:
        self.robot, self.limits, self.period, self.integrator = robot, limits, period, integrator

    def __call__(self, state: StepState) -> None:
        at = cast(Configuration, state.configuration)
        if state.sent:
            q = cast(Configuration, state.seen).q
            for v in state.sent:
                q = integrate(self.robot.model, q, v, self.period, self.integrator)
            at = Configuration(self.robot, q)
        state.bounds = VelocityBounds.combine([limit.compute(at, self.period) for limit in self.limits])


class ControllerStep:
    """v, status = controller.step(seen, task, h_seen, J_seen, hd(k), hd(k + 1), bounds)."""

    name = "controller.step"

    def __init__(self, controller: Controller, task: Task) -> None:
        self.controller, self.task = controller, task

    def __call__(self, state: StepState) -> None:
        k, seen = state.k, cast(Configuration, state.seen)
        h_seen, J_seen = cast(FloatArray, state.h_seen), cast(FloatArray, state.J_seen)
        solution = self.controller.step(
            seen, self.task, h_seen, J_seen, state.HD[k], state.HD[k + 1], state.bounds
        )
        state.v, state.status = solution.v, solution.status


class Command:
    """The command as sent (V_sent[k], the delay's memory), a stuck joint's v_i ← 0, v finite, then
    V[k] and statuses[k]. Raises NonFinite on a non-finite v."""

    name = "command"

    def __init__(self, perturbation: Perturbation) -> None:
        self.V_sent, self.stuck_index = perturbation.V_sent, perturbation.stuck_index

    def __call__(self, state: StepState) -> None:
        v = cast(FloatArray, state.v)
        if self.V_sent is not None:
            state.sent.append(v)
            self.V_sent[state.k] = v
        if self.stuck_index is not None:
            v = np.array(v, dtype=np.float64)
            v[self.stuck_index] = 0.0
        if not all_finite(np.asarray(v, dtype=np.float64).ravel()):
            raise NonFinite(f"the command v is not finite: {np.asarray(v)!r}")
        state.V[state.k], state.statuses[state.k] = v, state.status


class PlantStep:
    """Unless k is the last row: Q[k + 1], V[k] = plant.step(Q[k], V[k], T0) (the applied v), then
    every limit's ``update`` with it."""

    name = "plant.step"

    def __init__(self, plant: Plant, limits: list[Limit], period: float) -> None:
        self.plant, self.limits, self.period = plant, limits, period

    def __call__(self, state: StepState) -> None:
        k, Q, V = state.k, state.Q, state.V
        if k + 1 < Q.shape[0]:
            Q[k + 1], v_applied = self.plant.step(Q[k].copy(), V[k].copy(), self.period)
            V[k] = v_applied
            for limit in self.limits:
                limit.update(v_applied)


class HostStages:
    """Step k of a run by its host stages, in order, on one :class:`StepState`.

    Attributes:
        stages: the stages.
        names: their names, in order.
        rows: the recorded rows (the driver reads it when a step fails).
    """

    def __init__(self, stages: list[HostStage], state: StepState) -> None:
        self.stages, self.state = tuple(stages), state
        self.names = tuple(stage.name for stage in stages)
        self._last = -1  # the last step these stages took (another composition may have taken those after)

    @property
    def rows(self) -> int:
        return self.state.rows

    @rows.setter
    def rows(self, rows: int) -> None:
        self.state.rows = rows

    def __call__(self, k: int) -> None:
        state = self.state
        state.k, state.resumed, state.bounds = k, self._last != k - 1, None
        self._last = k
        for stage in self.stages:
            stage(state)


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
