"""The composed loop: a run's stages written as one compiled function, and the driver that runs it.

A run whose every stage has a compiled kernel runs as ONE compiled call a chunk of steps. Each
stage (:class:`Stage`) is a few lines of source calling its kernel, the kernels it imports and the
named arguments it reads; :func:`loop_source` writes the stages of a run, in order, into the body of
one function::

    run(k_start, k_stop, progress, Q, V, H, HD, P, <the stages' named arrays and scalars>)
        for k in k_start … k_stop − 1, on q = Q[k]:
            state check     configuration_error(q)              finite, unit [cos, sin] pairs
            kinematics      frames_into(q, table)               p_tools (2, 3), R_tools (2, 3, 3),
                                                                J_tools (2, 6, nv) LOCAL_WORLD_ALIGNED
            relative pose   P[k] = T1⁻¹T2                       [t, quaternion] (7,)
            formation task  h = H[k], J_task (6, nv)            Eq. (4), (6)
            law             b = (wrap(hd(k+1) − h) − W wrap(hd(k) − h)) / T0      Eq. (10)
            solver          v = V[k] = M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹ b        Eq. (11), σ_min certified
            plant           Q[k+1] = Q[k] ⊕ T0 v                 ideal; or the actuated plant's
                                                                saturation, v ← applied, VC[k] the command
            progress[0] = k + 1
        returns (k reached, code, detail, value)

written into a module keyed by its content and its kernels' sources, cached by numba across
processes (:mod:`dualmm.loop.generated`). :class:`ComposedSteps` drives it in chunks (the
simulation's driver sizes them: about 0.1 s, or one step when a callback watches every step), turns
its codes into the errors the loop of seams raises, and keeps every row done.

Covered today: the formation task, a solver with a minimum-(M-)norm right inverse (min_norm,
weighted), the ideal or the actuated plant (Lie or Euler), either angle convention, no refinement,
no perturbation, no limits, and kinematics the compiled table computes
(:func:`dualmm.kinematics.compiled.compiled_kinematics_supports`), checked against Pinocchio at the
run's first state. Every other run takes the loop of seams (:class:`dualmm.loop.steps.SeamSteps`).
"""

from __future__ import annotations

import textwrap
import warnings
import weakref
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
import numpy.typing as npt

from ..control.controller import Controller, NumericalMethodsController
from ..core.lie import UNIT_COMPLEX_TOLERANCE
from ..errors import InvalidParameterError, KinematicsMismatchError
from ..kinematics.compiled import (
    KinematicsTable,
    check_against_pinocchio,
    compiled_kinematics_supports,
    kinematics_table,
)
from ..model.robot import Robot
from ..plants import ActuatedPlant, IdealPlant, Plant
from ..solvers.base import singular_task_error
from ..tasks import FormationTask, Task
from ..tasks._formation_kernels import convention_code, raise_if_singular
from . import generated
from .steps import NonFinite, paper_loop

__all__ = [
    "CODES",
    "KINEMATICS",
    "ComposedSteps",
    "KinematicsChoice",
    "Stage",
    "compose",
    "loop_source",
]

FloatArray = npt.NDArray[np.float64]

KinematicsChoice = Literal["auto", "compiled", "pinocchio"]
KINEMATICS: tuple[KinematicsChoice, ...] = ("auto", "compiled", "pinocchio")
"""``simulate(kinematics=…)``: the compiled table where it applies (``"auto"``), required
(``"compiled"``), or Pinocchio's kinematics through the loop of seams (``"pinocchio"``)."""

OK, SINGULAR_FORMATION, SINGULAR_JACOBIAN, NOT_FINITE_COMMAND, NOT_FINITE_STATE = range(5)
CODES = {
    "OK": OK,
    "SINGULAR_FORMATION": SINGULAR_FORMATION,
    "SINGULAR_JACOBIAN": SINGULAR_JACOBIAN,
    "NOT_FINITE_COMMAND": NOT_FINITE_COMMAND,
    "NOT_FINITE_STATE": NOT_FINITE_STATE,
}
"""The codes ``run`` returns (module globals of the generated source: compile-time constants)."""

SERIES = ("progress", "Q", "V", "H", "HD", "P")
"""The arguments every loop takes after (k_start, k_stop): the (1,) int64 count of steps done and
the run's records Q (K, nq), V (K, nv), H (K, dim), HD (K + 1, dim), P (K, 7)."""


@dataclass(frozen=True)
class Stage:
    """One stage of a composed loop, as source.

    Attributes:
        name: what it computes (a comment in the generated source).
        imports: (module, names) of the kernels it calls.
        arguments: the named arrays and scalars it reads, with their values for this run (the
            values of a name two stages share must be the same object).
        setup: source run once per call before the loop (workspace), at the function's indent.
        body: source run at step k, at the loop's indent. It may read k, q = Q[k], rows, nv, the
            series and the locals of the stages before it, and return (k, code, detail, value).
    """

    name: str
    imports: tuple[tuple[str, tuple[str, ...]], ...]
    arguments: dict[str, Any] = field(default_factory=dict)
    setup: str = ""
    body: str = ""


def state_check(robot: Robot) -> Stage:
    """q(k) finite with unit [cos, sin] pairs (``Robot.check_configuration``'s test)."""
    return Stage(
        "state check",
        (("dualmm.core.lie", ("configuration_error",)),),
        {"unit_pairs": robot.unit_pairs, "unit_tolerance": UNIT_COMPLEX_TOLERANCE},
        body="""
        if configuration_error(q, unit_pairs, unit_tolerance)[0] != 0:
            return k, NOT_FINITE_STATE, 0, 0.0
        """,
    )


def compiled_kinematics(table: KinematicsTable) -> Stage:
    """The tools' world p_tools (k, 3), R_tools (k, 3, 3) and LWA J_tools (k, 6, nv) at q
    (:func:`dualmm.kinematics.compiled.frames_into`; the tools are frames 0 and 1 of ``table``)."""
    joints, geometry, path, frame_joints, frame_geometry = table.arrays
    return Stage(
        "kinematics (compiled)",
        (("dualmm.kinematics.compiled", ("frames_into",)),),
        {
            "joints": joints,
            "geometry": geometry,
            "path": path,
            "frame_joints": frame_joints,
            "frame_geometry": frame_geometry,
        },
        setup="""
        placements = np.zeros((joints.shape[0], 12))
        p_tools = np.empty((frame_joints.shape[0], 3))
        R_tools = np.empty((frame_joints.shape[0], 3, 3))
        J_tools = np.empty((frame_joints.shape[0], 6, nv))
        """,
        body="""
        frames_into(
            q, joints, geometry, path, frame_joints, frame_geometry, placements, p_tools, R_tools, J_tools
        )
        """,
    )


def relative_pose() -> Stage:
    """P[k] = T1⁻¹T2 of the two tools, [t, quaternion] (:mod:`dualmm.kinematics.relative_pose`)."""
    return Stage(
        "the tools' relative pose",
        (("dualmm.kinematics.relative_pose", ("relative_pose_into",)),),
        body="""
        relative_pose_into(p_tools[0], R_tools[0], p_tools[1], R_tools[1], P[k])
        """,
    )


def formation_task(task: FormationTask) -> Stage:
    """h = H[k] (6,) and J_task (6, nv) of the formation (Eq. (4), (6)); stops on its singular set."""
    return Stage(
        "formation task",
        (("dualmm.tasks._formation_kernels", ("formation_into",)),),
        {"convention": convention_code(task.angles)},
        setup="""
        formation_state = np.empty(6)
        formation_grad = np.empty((3, 3))
        J_task = np.empty((6, nv))
        """,
        body="""
        h = H[k]
        code, value = formation_into(p_tools, J_tools, convention, formation_state, formation_grad, h, J_task)
        if code != 0:
            return k, SINGULAR_FORMATION, code, value
        """,
    )


def law(task: Task, controller: NumericalMethodsController, period: float) -> Stage:
    """b (dim,) of Eq. (10), the task's angle rows wrapped
    (:func:`dualmm.control.law.task_velocity_kernel`)."""
    return Stage(
        "Eq. (10)",
        (("dualmm.control.law", ("task_velocity_kernel",)),),
        {
            "angle_rows": np.array(task.angle_rows, dtype=np.int64),
            "period": period,
            "rates": controller.gains_for(task.dim) / period,
        },
        setup="""
        b = np.empty(H.shape[1])
        """,
        body="""
        task_velocity_kernel(h, HD[k], HD[k + 1], angle_rows, period, rates, b)
        """,
    )


def minimum_norm(weights_inverse: FloatArray | None, threshold: float, nv: int) -> Stage:
    """v = V[k], the minimum-(M-)norm solution of J v = b (Eq. (11), M⁻¹ = diag(weights_inverse)
    or I), when σ_min(J M^(−1/2)) ≥ threshold (:func:`dualmm.solvers._kernels.certified_minimum_norm`);
    stops on a singular J or a non-finite v."""
    return Stage(
        "minimum-norm solve",
        (("dualmm.solvers._kernels", ("certified_minimum_norm",)),),
        {
            # a writable copy either way: one type of argument, one compiled signature
            "weights_inverse": np.zeros(nv)
            if weights_inverse is None
            else np.array(weights_inverse, dtype=np.float64),
            "weighted": weights_inverse is not None,
            "threshold": threshold,
        },
        setup="""
        gram = np.empty((H.shape[1], H.shape[1]))
        factor = np.empty((H.shape[1], H.shape[1]))
        y = np.empty(H.shape[1])
        """,
        body="""
        v = V[k]
        solved, sigma_min = certified_minimum_norm(
            J_task, b, weights_inverse, weighted, weights_inverse, False, threshold, gram, factor, y, v
        )
        if not solved:
            return k, SINGULAR_JACOBIAN, 0, sigma_min
        for i in range(nv):
            if not math.isfinite(v[i]):
                return k, NOT_FINITE_COMMAND, 0, 0.0
        """,
    )


def ideal_plant(robot: Robot, euler: bool, period: float) -> Stage:
    """Q[k + 1] = Q[k] ⊕ T0 v (:func:`dualmm.core.lie.integrate_into`), unless k is the last row."""
    return Stage(
        "ideal plant",
        (("dualmm.core.lie", ("integrate_into",)),),
        {"integration_joints": robot.integration_joints, "euler": euler, "period": period},
        body="""
        if k + 1 < rows:
            integrate_into(q, v, period, euler, integration_joints, Q[k + 1])
        """,
    )


def actuated_plant(
    robot: Robot, plant: ActuatedPlant, euler: bool, period: float, V_command: FloatArray
) -> Stage:
    """Unless k is the last row: the command into V_command[k], v ← the velocity the actuators apply
    after V[k − 1] (0 before the run; :func:`dualmm.plants.actuated.actuate_into`), Q[k + 1] = Q[k] ⊕ T0 v,
    a stopped joint exactly on its limit (:func:`dualmm.plants.actuated.stop_at_limits`)."""
    return Stage(
        "actuated plant",
        (
            ("dualmm.core.lie", ("integrate_into",)),
            ("dualmm.plants.actuated", ("actuate_into", "stop_at_limits")),
        ),
        {
            "integration_joints": robot.integration_joints,
            "euler": euler,
            "period": period,
            "saturation": np.array(plant.saturation, dtype=np.float64),
            "V_command": V_command,
        },
        setup="""
        v_rest = np.zeros(nv)
        stopped = np.zeros(integration_joints.shape[1])
        """,
        body="""
        if k + 1 < rows:
            V_command[k] = v
            stopped[:] = 0.0
            previous = V[k - 1] if k > 0 else v_rest
            actuate_into(q, v, previous, saturation, integration_joints[0], period, stopped)
            integrate_into(q, v, period, euler, integration_joints, Q[k + 1])
            stop_at_limits(Q[k + 1], v, saturation, integration_joints[0], stopped)
        """,
    )


def loop_source(stages: list[Stage]) -> tuple[str, tuple[str, ...], tuple[str, ...]]:
    """(the module's source, the kernel modules it imports, the names of ``run``'s arguments after
    (k_start, k_stop)) of a loop of ``stages``, in order.

    Raises:
        InvalidParameterError: two stages give one argument name different values.
    """
    names: dict[str, Any] = {}
    for stage in stages:
        for name, value in stage.arguments.items():
            if name in names and names[name] is not value and not _same(names[name], value):
                raise InvalidParameterError(
                    f"stages disagree on the argument {name!r}: {names[name]!r}, {value!r}"
                )
            names.setdefault(name, value)
    modules: dict[str, list[str]] = {}
    for stage in stages:
        for module, functions in stage.imports:
            modules.setdefault(module, [])
            modules[module].extend(f for f in functions if f not in modules[module])
    arguments = (*SERIES, *names)
    imports = "\n".join(
        f"from {module} import {', '.join(sorted(functions))}"
        for module, functions in sorted(modules.items())
    )
    constants = "\n".join(f"{name} = {value}" for name, value in CODES.items())
    setup = "".join(_block(s.name, s.setup, 4) for s in stages if s.setup.strip())
    body = "".join(_block(s.name, s.body, 8) for s in stages if s.body.strip())
    stage_names = ", ".join(stage.name for stage in stages)
    source = f'''"""A composed loop of dualmm (dualmm.loop.compose), generated; do not edit.

Stages: {stage_names}.
"""

import math

import numba
import numpy as np

{imports}

{constants}


@numba.njit(cache=True, error_model="numpy", nogil=True)
def {generated.FUNCTION}(k_start, k_stop, {", ".join(arguments)}):
    """Steps k_start … k_stop − 1: (k reached, code, detail, value), code OK or the failing step's."""
    rows, nv = Q.shape[0], V.shape[1]
{setup}    for k in range(k_start, k_stop):
        q = Q[k]
{body}        progress[0] = k + 1
    return k_stop, OK, 0, 0.0
'''
    return source, tuple(sorted(modules)), arguments


def _block(name: str, source: str, indent: int) -> str:
    """A stage's source under a comment naming it, at ``indent`` spaces."""
    return textwrap.indent(f"# {name}\n" + textwrap.dedent(source).strip("\n") + "\n", " " * indent)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)


_TABLES: weakref.WeakKeyDictionary[Robot, KinematicsTable] = weakref.WeakKeyDictionary()


def _table(robot: Robot) -> KinematicsTable:
    table = _TABLES.get(robot)
    if table is None:
        table = _TABLES[robot] = kinematics_table(robot.model, robot.tool_frame_ids)
    return table


def composable(task: Task, controller: Controller, plant: Plant) -> tuple[FloatArray | None, float] | None:
    """(M⁻¹ diagonal or None, σ threshold) when the stages of this run all compile: the paper's loop
    (:func:`dualmm.loop.steps.paper_loop`: the formation task, Eq. (10)'s controller, no refinement)
    on the ideal or the actuated plant, with a solver that declares a minimum-norm right inverse;
    else None. Perturbations and limits are the caller's test."""
    if not paper_loop(task, controller, plant, (IdealPlant, ActuatedPlant)):
        return None
    return cast(NumericalMethodsController, controller).solver.minimum_norm_weights()


def compose(
    *,
    robot: Robot,
    task: Task,
    controller: Controller,
    plant: Plant,
    options: tuple[FloatArray | None, float],
    series: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    statuses: npt.NDArray[np.str_],
    period: float,
    kinematics: KinematicsChoice,
) -> ComposedSteps | None:
    """The composed loop of a run :func:`composable` let through (``options``), on its series
    (Q, V, H, HD, P) with Q[0] = q0 and the plant reset; None when its kinematics stay Pinocchio's:
    ``kinematics="pinocchio"``, a joint the table does not compute, or (``"auto"``, with a warning)
    the compiled kinematics disagreeing with Pinocchio at q0 beyond 1e-12.

    Raises:
        UnsupportedJointError, KinematicsMismatchError: ``kinematics="compiled"`` on such a robot.
    """
    if kinematics == "pinocchio":
        return None
    if not compiled_kinematics_supports(robot.model):
        if kinematics == "compiled":
            kinematics_table(robot.model, robot.tool_frame_ids)  # raises, naming the joints
        return None
    table = _table(robot)
    Q, V, H, HD, P = series
    try:
        check_against_pinocchio(robot, Q[0], table=table)
    except KinematicsMismatchError as error:
        if kinematics == "compiled":
            raise
        warnings.warn(f"{error}; this run keeps Pinocchio's kinematics", RuntimeWarning, stacklevel=3)
        return None
    task, controller = cast(FormationTask, task), cast(NumericalMethodsController, controller)
    weights_inverse, threshold = options
    euler = cast(IdealPlant | ActuatedPlant, plant).integrator == "euler"
    actuated = plant if isinstance(plant, ActuatedPlant) else None
    V_command = np.zeros_like(V)
    stages = [
        state_check(robot),
        compiled_kinematics(table),
        relative_pose(),
        formation_task(task),
        law(task, controller, period),
        minimum_norm(weights_inverse, threshold, robot.nv),
        ideal_plant(robot, euler, period)
        if actuated is None
        else actuated_plant(robot, actuated, euler, period, V_command),
    ]
    source, modules, names = loop_source(stages)
    values: dict[str, Any] = {}
    for stage in stages:
        values.update(stage.arguments)
    progress = np.zeros(1, dtype=np.int64)
    values.update(progress=progress, Q=Q, V=V, H=H, HD=HD, P=P)
    return ComposedSteps(
        generated.load(source, modules),
        tuple(values[name] for name in names),
        progress,
        robot=robot,
        angles=task.angles,
        solver_name=controller.solver.name,
        threshold=threshold,
        statuses=statuses,
        actuated=actuated,
        V_command=V_command,
    )


class ComposedSteps:
    """The driver of a composed loop: :meth:`advance` runs steps [start, stop) in one compiled call.

    Args:
        loop: the generated loop.
        arguments: ``run``'s arguments after (k_start, k_stop), in its order.
        progress: the (1,) count of steps done the loop updates (read after an interruption).
        robot, angles, solver_name, threshold: for the errors of a failed step.
        statuses: the run's (K,) solver statuses, "ok" for the solved steps at :meth:`close`.
        actuated: the actuated plant (handed its commands at :meth:`close`), or None.
        V_command: (K, nv) the commands the actuated plant received.
    """

    def __init__(
        self,
        loop: generated.GeneratedLoop,
        arguments: tuple[Any, ...],
        progress: npt.NDArray[np.int64],
        *,
        robot: Robot,
        angles: str,
        solver_name: str,
        threshold: float,
        statuses: npt.NDArray[np.str_],
        actuated: ActuatedPlant | None,
        V_command: FloatArray,
    ) -> None:
        self.loop, self.arguments, self.progress = loop, arguments, progress
        self.robot, self.angles, self.solver_name, self.threshold = robot, angles, solver_name, threshold
        self.statuses, self.actuated, self.V_command = statuses, actuated, V_command
        self.Q, self.V = arguments[SERIES.index("Q")], arguments[SERIES.index("V")]
        self._failed: tuple[int, int] | None = None  # (step, rows kept) of a failed step

    @property
    def rows(self) -> int:
        """Recorded rows: the steps done, and the failed step's state when it was measured."""
        return int(self.progress[0]) if self._failed is None else self._failed[1]

    @property
    def k(self) -> int:
        """The step under way (the failed one, or the next to run)."""
        return int(self.progress[0]) if self._failed is None else self._failed[0]

    def advance(self, start: int, stop: int) -> None:
        """Steps start … stop − 1 (from the last step done). Raises the loop of seams' errors:
        InvalidArrayError (a non-finite state), SingularFormationError, SingularTaskError, NonFinite."""
        arguments = (start, stop, *self.arguments)
        if self.loop.compiled:
            k, code, detail, value = self.loop.run(*arguments)
        else:
            k, code, detail, value = generated.first_call(self.loop, arguments)
        if code != OK:
            self._fail(int(k), int(code), int(detail), float(value))

    def _fail(self, k: int, code: int, detail: int, value: float) -> None:
        """Raise the error of the failed step k (its state recorded unless it was not measured)."""
        self._failed = (k, k)
        if code == NOT_FINITE_STATE:
            self.robot.check_configuration(self.Q[k])  # raises, naming the entry
        if code == SINGULAR_FORMATION:
            raise_if_singular(detail, value, self.angles)
        self._failed = (k, k + 1)
        if code == SINGULAR_JACOBIAN:
            raise singular_task_error(value, self.threshold, self.solver_name)
        command = self.V[k].copy()
        self.V[k] = 0.0  # as the loop of seams: a non-finite command is never recorded
        raise NonFinite(f"the command v is not finite: {command!r}")

    def close(self) -> None:
        """Every solved step's status is "ok" (the minimum-norm solution); the actuated plant gets
        the commands of the periods it applied (every solved step but the last row's)."""
        solved = int(self.progress[0])
        self.statuses[:solved] = "ok"
        if self.actuated is not None:
            self.actuated.record_commands(self.V_command[: min(solved, self.Q.shape[0] - 1)])
