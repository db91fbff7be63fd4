"""The stages of a composed loop as source, and the generator that writes them into one function.

A :class:`Stage` is its kernels' imports, the named arguments it reads (packed at composition from
the validated run) and a few lines of source: ``setup`` (workspace, once per call) and ``body``
(step k). :func:`loop_source` writes stages, in order, into the module of one
``@numba.njit(cache=True)`` function ``run`` (:mod:`dualmm.loop.compose` describes the loop it
makes; :mod:`dualmm.loop.generated` caches it).
"""

from __future__ import annotations

import ast
import functools
import textwrap
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.controller import NumericalMethodsController
from ..core.lie import UNIT_COMPLEX_TOLERANCE
from ..errors import InvalidParameterError
from ..kinematics.compiled import KinematicsTable
from ..model.robot import Robot
from ..plants import ActuatedPlant
from ..solvers.problem import DampedSettings
from ..tasks import FormationTask, Task
from ..tasks._formation_kernels import convention_code
from .generated import FUNCTION

__all__ = [
    "CODES",
    "CONSTRAINED",
    "DAMPED",
    "HOST",
    "NOT_FINITE_COMMAND",
    "NOT_FINITE_STATE",
    "OK",
    "RELAXED",
    "SERIES",
    "SINGULAR_FORMATION",
    "SINGULAR_JACOBIAN",
    "SINGULAR_LEVEL",
    "SINGULAR_TASK",
    "SOLVED",
    "STATUSES",
    "Stage",
    "actuated_plant",
    "compiled_kinematics",
    "damped_least_squares",
    "formation_task",
    "ideal_plant",
    "law",
    "loop_source",
    "minimum_norm",
    "relative_pose",
    "state_check",
]

FloatArray = npt.NDArray[np.float64]

OK, SINGULAR_FORMATION, SINGULAR_JACOBIAN, NOT_FINITE_COMMAND, NOT_FINITE_STATE, HOST = range(6)
SINGULAR_TASK, SINGULAR_LEVEL = 6, 7
CODES = {
    "OK": OK,
    "SINGULAR_FORMATION": SINGULAR_FORMATION,
    "SINGULAR_JACOBIAN": SINGULAR_JACOBIAN,
    "NOT_FINITE_COMMAND": NOT_FINITE_COMMAND,
    "NOT_FINITE_STATE": NOT_FINITE_STATE,
    "HOST": HOST,
    "SINGULAR_TASK": SINGULAR_TASK,
    "SINGULAR_LEVEL": SINGULAR_LEVEL,
}
"""The codes ``run`` returns (module globals of the generated source: compile-time constants);
HOST: step k is for the seams (the driver runs it on the host and resumes at k + 1); SINGULAR_TASK:
a task of a stack is singular (:mod:`dualmm.loop.task_stages`); SINGULAR_LEVEL: a priority level is
rank-deficient (detail the level, value σ_i)."""

SOLVED, CONSTRAINED, DAMPED, RELAXED = 1, 2, 3, 4
"""The per-step codes a solver stage records in ``solver_codes``: the exact solution (step 1 of the
qp, or the undamped right inverse), daqp's optimum, a damped solution, a priority stack's level 0
not met within the bounds (:mod:`dualmm.loop.priority_stages`); 0 marks a step the seams
took (they write its status themselves)."""
STATUSES = {SOLVED: "ok", CONSTRAINED: "constrained", DAMPED: "damped", RELAXED: "relaxed"}
"""The seams' ``solver_status`` of each code."""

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
        (("dualmm.core.compile", ("read_only",)), ("dualmm.tasks._formation_kernels", ("formation_into",))),
        {"convention": convention_code(task.angles)},
        setup="""
        formation_state = np.empty(6)
        formation_grad = np.empty((3, 3))
        J_task = np.empty((6, nv))
        """,
        body="""
        h = H[k]
        code, value = formation_into(
            read_only(p_tools), read_only(J_tools), convention, formation_state, formation_grad, h, J_task
        )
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


def damped_least_squares(settings: DampedSettings, solver_codes: npt.NDArray[np.int8]) -> Stage:
    """v = V[k] = Jᵀ(JJᵀ + λ²I)⁻¹b, λ the variable damping of σ_min(J) (ε, λ_max of ``settings``;
    :func:`dualmm.solvers.damped.damped_least_squares_into`, certified: σ_min computed only where the
    Cholesky factor does not prove σ_min ≥ ε), its code (SOLVED, DAMPED) into solver_codes[k]; HOST
    (V[k] left 0) where the seams raise: JJᵀ + λ²I not positive definite, a non-finite v."""
    return Stage(
        "damped least squares",
        (
            ("dualmm.core.compile", ("all_finite",)),
            ("dualmm.solvers.damped", ("damped_least_squares_into",)),
        ),
        {
            "damped_threshold": settings.threshold,
            "damped_max_damping": settings.max_damping,
            "solver_codes": solver_codes,
        },
        setup="""
        gram = np.empty((H.shape[1], H.shape[1]))
        factor = np.empty((H.shape[1], H.shape[1]))
        y = np.empty(H.shape[1])
        no_secondary = np.zeros(0)
        """,
        body=f"""
        v = V[k]
        solved, _, damping = damped_least_squares_into(
            J_task, b, no_secondary, False, damped_threshold, damped_max_damping, True, gram, factor, y, v
        )
        if not (solved and all_finite(v)):
            v[:] = 0.0
            return k, HOST, 0, 0.0
        solver_codes[k] = {DAMPED} if damping > 0.0 else {SOLVED}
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
    after V[k − 1] (0 before the run), Q[k + 1] = Q[k] ⊕ T0 v, a stopped joint exactly on its limit:
    one :func:`dualmm.plants.actuated.actuated_step_into`."""
    return Stage(
        "actuated plant",
        (("dualmm.core.compile", ("copy_into",)), ("dualmm.plants.actuated", ("actuated_step_into",))),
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
            copy_into(v, V_command[k])
            previous = V[k - 1] if k > 0 else v_rest
            actuated_step_into(
                q, v, previous, saturation, integration_joints, period, euler, Q[k + 1], stopped
            )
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
    parts = tuple((stage.name, stage.imports, stage.setup, stage.body) for stage in stages)
    return _loop_text(parts, tuple((name, isinstance(value, np.ndarray)) for name, value in names.items()))


@functools.lru_cache(maxsize=256)
def _loop_text(
    parts: tuple[tuple[str, tuple[tuple[str, tuple[str, ...]], ...], str, str], ...],
    named: tuple[tuple[str, bool], ...],
) -> tuple[str, tuple[str, ...], tuple[str, ...]]:
    """:func:`loop_source`'s result from the stages' (name, imports, setup, body) and the
    arguments' (name, is an array), in order: the source text depends on nothing else, so it is
    written once a combination (a run composes its loop each time; writing it took ~25 µs)."""
    modules: dict[str, list[str]] = {}
    for _, stage_imports, _, _ in parts:
        for module, functions in stage_imports:
            modules.setdefault(module, [])
            modules[module].extend(f for f in functions if f not in modules[module])
    arrays = dict(named)
    arguments = (*SERIES, *arrays)
    own = modules.setdefault("dualmm.core.compile", [])  # the borrowed views (run's docstring)
    own.extend(f for f in ("borrowed", "keep_alive") if f not in own)
    imports = "\n".join(
        f"from {module} import {', '.join(sorted(functions))}"
        for module, functions in sorted(modules.items())
    )
    constants = "\n".join(f"{name} = {value}" for name, value in CODES.items())
    setup = "".join(_block(name, code, 4) for name, _, code, _ in parts if code.strip())
    workspace = _allocated(setup)
    borrow_arguments = "".join(
        f"    {name} = borrowed({name})\n" for name in arguments if name in SERIES or arrays[name]
    )
    borrow_workspace = "".join(
        f"    {name}_owned = {name}\n    {name} = borrowed({name})\n" for name in workspace
    )
    keep = "".join(f"    keep_alive({name}_owned)\n" for name in workspace)
    body = "".join(_block(name, code, 8) for name, _, _, code in parts if code.strip())
    stage_names = ", ".join(name for name, _, _, _ in parts)
    source = f'''"""A composed loop of dualmm (dualmm.loop.compose), generated; do not edit.

Stages: {stage_names}.
"""

import math

import numba
import numpy as np

{imports}

{constants}


@numba.njit(cache=True, error_model="numpy", nogil=True)
def {FUNCTION}(k_start, k_stop, {", ".join(arguments)}):
    """Steps k_start … k_stop − 1: (k reached, code, detail, value), code OK or the failing step's.
    Every array is read through a borrowed view (dualmm.core.compile.borrowed): the arguments are the
    caller's, the workspace is kept alive to the end."""
    # the arguments, borrowed
{borrow_arguments}    rows, nv = Q.shape[0], V.shape[1]
{setup}    # the workspace, borrowed
{borrow_workspace}    for k in range(k_start, k_stop):
        q = Q[k]
{body}        progress[0] = k + 1
{keep}    return k_stop, OK, 0, 0.0
'''
    return source, tuple(sorted(modules)), arguments


@functools.lru_cache(maxsize=256)
def _allocated(setup: str) -> tuple[str, ...]:
    """The names a loop's setup binds to a new array (``name = np.empty(...)``, ``np.zeros``,
    ``np.ones``, ``np.full``), in order (parsed once a setup: a run composes its loop each time)."""
    allocated = []
    for statement in ast.parse(textwrap.dedent(setup)).body:
        if (
            isinstance(statement, ast.Assign)
            and len(statement.targets) == 1
            and isinstance(statement.targets[0], ast.Name)
            and isinstance(statement.value, ast.Call)
            and isinstance(statement.value.func, ast.Attribute)
            and isinstance(statement.value.func.value, ast.Name)
            and statement.value.func.value.id == "np"
            and statement.value.func.attr in ("empty", "zeros", "ones", "full")
        ):
            allocated.append(statement.targets[0].id)
    return tuple(allocated)


@functools.lru_cache(maxsize=1024)
def _block(name: str, source: str, indent: int) -> str:
    """A stage's source under a comment naming it, at ``indent`` spaces (formatted once a source: a
    run composes its loop each time, and textwrap's regular expressions cost ~10 µs a stage)."""
    return textwrap.indent(f"# {name}\n" + textwrap.dedent(source).strip("\n") + "\n", " " * indent)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)
