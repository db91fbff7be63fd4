"""The composed loop: a run's stages written as one compiled function, and the driver that runs it.

A run whose every stage has a compiled kernel runs as ONE compiled call a chunk of steps. Each
stage (:class:`dualmm.loop.stages.Stage`) is a few lines of source calling its kernel, the kernels
it imports and the named arguments it reads; :func:`dualmm.loop.stages.loop_source` writes the
stages of a run, in order, into the body of one function::

    run(k_start, k_stop, progress, Q, V, H, HD, P, <the stages' named arrays and scalars>)
        for k in k_start … k_stop − 1, on q = Q[k]:
            state check     configuration_error(q)              finite, unit [cos, sin] pairs
            kinematics      frames_into(q, table)               p_tools (2, 3), R_tools (2, 3, 3),
                                                                J_tools (2, 6, nv) LOCAL_WORLD_ALIGNED
            relative pose   P[k] = T1⁻¹T2                       [t, quaternion] (7,)
            formation task  h = H[k], J_task (6, nv)            Eq. (4), (6); or a stack of the
                                                                formation and the grasp tasks, rows
                                                                concatenated (:mod:`dualmm.loop.task_stages`)
            law             b = (wrap(hd(k+1) − h) − W wrap(hd(k) − h)) / T0      Eq. (10)
            solver          v = V[k] = M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹ b        Eq. (11), σ_min certified; or damped,
                                                                Jᵀ(JJᵀ + λ²I)⁻¹b; or, qp:
              limits        lower ≤ v ≤ upper, ll ≤ A v ≤ lu     the limits' kernels, combined
              qp solve      QPSolver's steps 1–3, daqp inside    (:mod:`dualmm.loop.qp_stages`)
            refinement      v += δ, N times at q⁺ = q ⊕ T0 v      refine=N, not with qp
                                                                (:mod:`dualmm.loop.refine_stages`)
            plant           Q[k+1] = Q[k] ⊕ T0 v                 ideal; or the actuated plant's
                                                                saturation, v ← applied, VC[k] the command
            limits' update  v(k−1), ω_w(k−1) ← v                 qp only
            progress[0] = k + 1
        returns (k reached, code, detail, value)

written into a module keyed by its content and its kernels' sources, cached by numba across
processes (:mod:`dualmm.loop.generated`). :class:`ComposedSteps` drives it in chunks (the
simulation's driver sizes them: about 0.1 s, or one step when a callback watches every step), turns
its codes into the errors the host stages raise, keeps every row done, and runs a step the loop
returns HOST for (a qp, damped or refined step only the per-call seams finish) through the run's
host stages (:mod:`dualmm.loop.host_stages`) before calling the loop again from the next step.

Covered today: the formation task, or a stack of it and the grasp tasks (object twist, relative
orientation, object pose; :mod:`dualmm.loop.task_stages`; not refined, no model error), its
priority levels solved as :mod:`dualmm.solvers.priorities` solves them for min_norm, weighted,
damped and qp (:mod:`dualmm.loop.priority_stages`, Σ m_i ≤ nv); a solver whose compiled stage
(:meth:`~dualmm.solvers.Solver.compiled_stage`) is a minimum-(M-)norm right inverse (min_norm,
weighted) or the damped solver's, without limits, or the qp solver's algorithm under any list of
limits that declare kernels (:meth:`~dualmm.limits.Limit.kernels`, :class:`QPPlan`); the ideal or
the actuated plant (Lie or Euler), either angle convention,
the refinement's N corrections (:mod:`dualmm.loop.refine_stages`; not with qp), noise, a
measurement delay and a stuck joint as the stages of
:mod:`dualmm.loop.perturbation`, and kinematics the compiled table computes
(:func:`dualmm.kinematics.compiled.compiled_kinematics_supports`), checked against Pinocchio at the
run's first state. Every other run runs every step through its host stages, in the same driver
(:class:`dualmm.loop.driver.ComposedSteps`).
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np
import numpy.typing as npt

from ..control.controller import Controller, NumericalMethodsController
from ..errors import InvalidParameterError, KinematicsMismatchError
from ..kinematics.compiled import (
    KinematicsTable,
    check_against_pinocchio,
    compiled_kinematics_supports,
    kinematics_table,
)
from ..limits import Limit
from ..limits.compiled_limits import CompiledLimits
from ..model.robot import Robot
from ..plants import ActuatedPlant, IdealPlant, Plant
from ..solvers.problem import DampedSettings, MinimumNormSettings, QPSettings
from ..tasks import FormationTask, Task
from . import generated
from .driver import ComposedSteps
from .host_stages import HostStages
from .mismatch import Mismatch
from .perturbation import Perturbation, command_stage, measurement_stages, prediction_stage
from .priority_stages import damped_levels, prioritized_qp, priority_levels
from .qp_stages import limit_bounds, limit_update, qp_arrays, qp_solve
from .refine_stages import refinement
from .stages import (
    Stage,
    actuated_plant,
    compiled_kinematics,
    damped_least_squares,
    ideal_plant,
    law,
    loop_source,
    minimum_norm,
    relative_pose,
    state_check,
)
from .steps import paper_loop
from .task_stages import task_stages

__all__ = [
    "KINEMATICS",
    "ComposedSteps",
    "KinematicsChoice",
    "MinimumNormPlan",
    "QPPlan",
    "SolverPlan",
    "composable",
    "compose",
]

FloatArray = npt.NDArray[np.float64]

KinematicsChoice = Literal["auto", "compiled", "pinocchio"]
KINEMATICS: tuple[KinematicsChoice, ...] = ("auto", "compiled", "pinocchio")
"""``simulate(kinematics=…)``: the compiled table where it applies (``"auto"``), required
(``"compiled"``), or Pinocchio's kinematics, every step by the host stages (``"pinocchio"``)."""

_TABLES: weakref.WeakKeyDictionary[Robot, KinematicsTable | None] = weakref.WeakKeyDictionary()


def _table(robot: Robot) -> KinematicsTable | None:
    """The robot's kinematics table of its tools, made once a robot; None when a joint is of a type
    the table does not compute (:func:`~dualmm.kinematics.compiled.compiled_kinematics_supports`)."""
    try:
        return _TABLES[robot]
    except KeyError:
        supported = compiled_kinematics_supports(robot.model)
        table = _TABLES[robot] = kinematics_table(robot.model, robot.tool_frame_ids) if supported else None
        return table


@dataclass(frozen=True)
class QPPlan:
    """What the composed qp loop reads: the qp solver's settings and its limits' kernels, packed."""

    settings: QPSettings
    limits: CompiledLimits


MinimumNormPlan = MinimumNormSettings
"""(M⁻¹ diagonal or None, σ threshold) of a minimum-norm solver (its compiled stage)."""

SolverPlan = MinimumNormSettings | DampedSettings | QPPlan
"""What a composed loop's solver stage reads: a minimum-norm solver's weights and threshold, the
damped solver's settings, or the qp solver's with its limits' kernels."""


def composable(
    task: Task,
    controller: Controller,
    plant: Plant,
    limits: Sequence[Limit] | None = None,
    nv: int | None = None,
) -> SolverPlan | None:
    """The plan of this run's solver stage when its stages all compile: the paper's loop
    (:func:`dualmm.loop.steps.paper_loop`: the formation task or a stack of the compiled tasks
    (:func:`_stack_composes`), Eq. (10)'s controller, refined or not except with qp) on the ideal or
    the actuated plant, and the solver's compiled stage
    (:meth:`~dualmm.solvers.Solver.compiled_stage`): without limits (``limits`` None) a minimum-norm
    or the damped solver's; with the limits the controller uses, the qp solver's under any list of
    limits that declare kernels (:meth:`~dualmm.limits.Limit.kernels`) for a robot of ``nv``
    velocities (:class:`QPPlan`); else None. Perturbations compose whatever the plan, refined or
    not (:mod:`dualmm.loop.perturbation`)."""
    if not paper_loop(task, controller, plant, (IdealPlant, ActuatedPlant)):
        return None
    stage = cast(NumericalMethodsController, controller).solver.compiled_stage()
    if type(task) is not FormationTask and not _stack_composes(task, controller, stage, limits, nv):
        return None
    if limits is None:
        if isinstance(stage, MinimumNormSettings):
            weights_inverse = stage.weights_inverse
            if weights_inverse is not None and nv is not None and weights_inverse.shape != (nv,):
                return None  # the seams refuse it
            return stage
        return stage if isinstance(stage, DampedSettings) else None
    if cast(NumericalMethodsController, controller).refinement.iterations:
        return None  # the qp's corrections (bounds shifted by v) run the seams
    if not isinstance(stage, QPSettings):
        return None
    compiled_limits = CompiledLimits.of(limits)
    if compiled_limits is None or compiled_limits.nv != nv:
        return None
    if stage.weights is not None and stage.weights.shape != (nv,):
        return None  # the seams refuse it
    return QPPlan(stage, compiled_limits)


def _stack_composes(
    task: Task,
    controller: Controller,
    stage: object,
    limits: Sequence[Limit] | None,
    nv: int | None,
) -> bool:
    """Whether a stack of the compiled tasks (:mod:`dualmm.loop.task_stages`) composes with this
    controller and its solver's compiled ``stage``: not refined (the refinement's corrections
    evaluate the formation alone) and, with priority levels of Σ m_i ≤ nv rows, a minimum-norm or the
    damped solver without limits or the qp solver's algorithm with them
    (:mod:`dualmm.loop.priority_stages`)."""
    controller = cast(NumericalMethodsController, controller)
    if controller.refinement.iterations:
        return False
    if task.levels is None:
        return True
    if nv is None or sum(level.shape[0] for level in task.levels) > nv:
        return False
    if limits is None:
        return isinstance(stage, (MinimumNormSettings, DampedSettings))
    return isinstance(stage, QPSettings)


def compose(
    *,
    robot: Robot,
    task: Task,
    controller: Controller,
    plant: Plant,
    options: SolverPlan | None,
    series: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    statuses: npt.NDArray[np.str_],
    period: float,
    kinematics: KinematicsChoice,
    host: HostStages,
    perturbation: Perturbation | None = None,
    mismatch: Mismatch | None = None,
) -> ComposedSteps:
    """The driver of a run (:class:`~dualmm.loop.driver.ComposedSteps`) on its series (Q, V, H, HD,
    P) with Q[0] = q0 and the plant reset: its compiled stages when :func:`composable` let the run
    through (``options``) and its kinematics compile, else its host stages ``host`` alone
    (``options`` None, ``kinematics="pinocchio"``, a joint the table does not compute, or
    (``"auto"``, with a warning) the compiled kinematics disagreeing with Pinocchio at q0 beyond
    1e-12). ``host``: the run's host stages
    (:func:`dualmm.loop.host_stages.host_stages`), which also take the steps the compiled qp, damped or
    refined stages hand over. ``perturbation``: the run's noise, delay and stuck joint, read by the
    stages of :mod:`dualmm.loop.perturbation` (the same arrays the host stages read).
    ``mismatch``: the plant's robot differs from the controller's (:mod:`dualmm.loop.mismatch`, its
    stages added; the run checked by :func:`~dualmm.loop.mismatch.check_mismatch`: compiled only).

    Raises:
        UnsupportedJointError, KinematicsMismatchError: ``kinematics="compiled"`` on such a robot.
    """
    hosted = ComposedSteps.hosted(host, robot, statuses)
    if options is None or kinematics == "pinocchio":
        return _hosted(hosted, mismatch)
    table = _table(robot)
    if table is None:
        if kinematics == "compiled":
            kinematics_table(robot.model, robot.tool_frame_ids)  # raises, naming the joints
        return _hosted(hosted, mismatch)
    Q, V, H, HD, P = series
    try:
        check_against_pinocchio(robot, Q[0], table=table)
    except KinematicsMismatchError as error:
        if kinematics == "compiled":
            raise
        warnings.warn(f"{error}; this run keeps Pinocchio's kinematics", RuntimeWarning, stacklevel=3)
        return _hosted(hosted, mismatch)
    controller = cast(NumericalMethodsController, controller)
    if mismatch is not None and type(task) is not FormationTask:
        return _hosted(hosted, mismatch)  # the mismatch stages model the formation alone
    euler = cast(IdealPlant | ActuatedPlant, plant).integrator == "euler"
    actuated = plant if isinstance(plant, ActuatedPlant) else None
    V_command = np.zeros_like(V)
    tasks = task_stages(task)
    stages = [state_check(robot), compiled_kinematics(table), relative_pose(), *tasks]
    perturbation = perturbation if perturbation is not None and perturbation.active else None
    if perturbation is not None:
        before_task, after_task = measurement_stages(perturbation, task.dim, robot.nv)
        first = len(stages) - len(tasks)  # before every task stage: they write J(k) into the delay's ring
        stages[first:first] = before_task
        stages += after_task
    stages.append(law(task, controller, period))
    solver_codes = None
    if isinstance(options, QPPlan):
        arrays = qp_arrays(robot.nv, options.limits.rows)
        solver_codes = np.zeros(Q.shape[0], dtype=np.int8)
        if perturbation is not None:
            stages += _present(prediction_stage(perturbation, robot, period))
        stages.append(limit_bounds(options.limits, arrays))
        stages.append(
            qp_solve(options.settings, arrays, solver_codes)
            if task.levels is None
            else prioritized_qp(task, options.settings, robot.nv, options.limits.rows, solver_codes)
        )
        threshold = options.settings.singular_threshold
    elif isinstance(options, DampedSettings):
        solver_codes = np.zeros(Q.shape[0], dtype=np.int8)
        stages.append(
            damped_least_squares(options, solver_codes)
            if task.levels is None
            else damped_levels(task, options, robot.nv, solver_codes)
        )
        threshold = options.threshold
    else:
        weights_inverse, threshold = options
        stages.append(
            minimum_norm(weights_inverse, threshold, robot.nv)
            if task.levels is None
            else priority_levels(task, weights_inverse, threshold, robot.nv)
        )
    iterations = controller.refinement.iterations
    if iterations:  # the corrections of v(k) on the discrete law, before the plant applies it
        weights_inverse, max_damping = None, None
        if isinstance(options, DampedSettings):
            max_damping = options.max_damping
        elif not isinstance(options, QPPlan):
            weights_inverse = options[0]
        prediction = controller.settings(task)["refinement"]["prediction"]
        stages.append(
            refinement(
                robot, iterations=iterations, tolerance=controller.refinement.tolerance,
                euler=prediction == "euler", weights_inverse=weights_inverse, threshold=threshold,
                max_damping=max_damping, solver_codes=solver_codes,
                delayed=perturbation is not None and perturbation.delay_steps > 0,
            )
        )  # fmt: skip
    if perturbation is not None:
        stages += _present(command_stage(perturbation, predicted=isinstance(options, QPPlan)))
    stages.append(
        ideal_plant(robot, euler, period)
        if actuated is None
        else actuated_plant(robot, actuated, euler, period, V_command)
    )
    if isinstance(options, QPPlan):
        stages += _present(limit_update(options.limits))
    if mismatch is not None:
        stages = mismatch.stages(stages)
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
        angles=getattr(task, "angles", ""),
        solver_name=controller.solver.name,
        threshold=threshold,
        statuses=statuses,
        actuated=actuated,
        V_command=V_command,
        solver_codes=solver_codes,
        host=host,
        names=names,
        stages=tuple(stage.name for stage in stages),
        task=task,
    )


def _hosted(hosted: ComposedSteps, mismatch: Mismatch | None) -> ComposedSteps:
    """The run's host stages alone; refused with a model error, which only compiled stages model
    (the host stages step one robot)."""
    if mismatch is not None:
        raise InvalidParameterError(
            "a model error runs on the compiled stages only; this run's kinematics stay Pinocchio's "
            "(kinematics='pinocchio', or a joint the compiled table does not cover)"
        )
    return hosted


def _present(stage: Stage | None) -> list[Stage]:
    return [] if stage is None else [stage]
