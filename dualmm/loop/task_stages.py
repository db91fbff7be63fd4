"""The task stages of a composed loop: the formation, or a stack of the compiled tasks, and the
priority levels' solve.

A :class:`~dualmm.tasks.TaskStack` whose every task has a kernel — the formation
(:mod:`dualmm.tasks._formation_kernels`), the object twist, the relative orientation and the object
pose (:mod:`dualmm.tasks._grasp_kernels`) — is one stage per task, each writing its rows of
h = H[k] and J_task (dim, nv) from the step's p_tools, R_tools, J_tools, in the stack's order (the
order its ``compute`` raises in); a singular task stops the step with :data:`SINGULAR_TASK`, its
place in the stack and its kernel's code in ``detail`` (:func:`raise_task_code` raises what the
task's ``compute`` raises). The law (:func:`dualmm.loop.stages.law`) wraps the stack's angle rows;
a stack with priority levels is solved by the stages of :mod:`dualmm.loop.priority_stages`.
"""

from __future__ import annotations

import textwrap

import numpy as np

from ..tasks import FormationTask, ObjectPoseTask, ObjectTwistTask, RelativeOrientationTask, Task, TaskStack
from ..tasks._formation_kernels import convention_code
from ..tasks._grasp_geometry import check_tool_axis
from .stages import Stage, formation_task

__all__ = ["COMPILED_TASKS", "TASK_PLACE", "compiled_task", "raise_task_code", "task_stages"]

COMPILED_TASKS = (FormationTask, ObjectTwistTask, RelativeOrientationTask, ObjectPoseTask)
"""The task classes with a kernel (each exactly: a subclass may compute something else)."""

TASK_PLACE = 16
"""``detail`` of SINGULAR_TASK = place in the stack · TASK_PLACE + the task kernel's code."""


def compiled_task(task: Task) -> bool:
    """Whether the task's stages compile: a task of :data:`COMPILED_TASKS` itself, or a
    :class:`TaskStack` itself of them."""
    if type(task) is TaskStack:
        return all(type(part) in COMPILED_TASKS for part in task.tasks)
    return type(task) in COMPILED_TASKS


def task_stages(task: Task) -> list[Stage]:
    """The stages of a :func:`compiled_task`: the formation's own stage, or the stack's (module
    docstring; a single grasp task as a stack of one)."""
    if type(task) is FormationTask:
        return [formation_task(task)]
    parts = task.tasks if isinstance(task, TaskStack) else (task,)
    stages = [
        Stage(
            "task stack",
            (),
            setup="""
            J_task = np.empty((H.shape[1], nv))
            """,
            body="""
            h = H[k]
            """,
        )
    ]
    offset = 0
    for place, part in enumerate(parts):
        stages.append(_part(part, place, offset))
        offset += part.dim
    return stages


def _part(task: Task, place: int, offset: int) -> Stage:
    """Task ``task``'s rows [offset, offset + dim) of h and J_task; SINGULAR_TASK where it is singular."""
    rows = f"h[{offset}:{offset + task.dim}], J_task[{offset}:{offset + task.dim}]"
    stop = _dedent(
        f"""
        if code != 0:
            return k, SINGULAR_TASK, {place * TASK_PLACE} + code, value
        """
    )
    if isinstance(task, FormationTask):
        return Stage(
            "formation task",
            (
                ("dualmm.core.compile", ("read_only",)),
                ("dualmm.tasks._formation_kernels", ("formation_into",)),
            ),
            {f"convention_{place}": convention_code(task.angles)},
            setup="""
            formation_state = np.empty(6)
            formation_grad = np.empty((3, 3))
            """,
            body=_dedent(
                f"""
            code, value = formation_into(
                read_only(p_tools), read_only(J_tools), convention_{place}, formation_state, formation_grad,
                {rows},
            )"""
            )
            + stop,
        )
    if isinstance(task, ObjectTwistTask):
        return Stage(
            "object twist task",
            (("dualmm.core.compile", ("read_only",)), ("dualmm.tasks._grasp_kernels", ("twist_into",))),
            {f"twist_axis_{place}": check_tool_axis(task.axis)},
            body=_dedent(
                f"""
            code, value = twist_into(
                read_only(p_tools), read_only(R_tools), read_only(J_tools), twist_axis_{place}, {rows}
            )"""
            )
            + stop,
        )
    if isinstance(task, RelativeOrientationTask):
        return Stage(
            "relative orientation task",
            (
                ("dualmm.core.compile", ("read_only",)),
                ("dualmm.tasks._grasp_kernels", ("relative_orientation_into",)),
            ),
            {f"relative_reference_{place}": np.array(task.reference)},
            body=_dedent(
                f"""
            code, value = relative_orientation_into(
                read_only(R_tools), read_only(J_tools), read_only(relative_reference_{place}), {rows}
            )"""
            )
            + stop,
        )
    pose = task if isinstance(task, ObjectPoseTask) else None
    assert pose is not None  # compiled_task admitted only these classes
    return Stage(
        "object pose task",
        (("dualmm.core.compile", ("read_only",)), ("dualmm.tasks._grasp_kernels", ("object_pose_into",))),
        {
            f"pose_axis_{place}": check_tool_axis(pose.axis),
            f"pose_reference_{place}": np.array(pose.relative_orientation.reference),
            f"pose_direction_{place}": np.array(pose.segment_direction),
            f"pose_across_{place}": np.array(pose.across),
        },
        body=_dedent(
            f"""
        code, value = object_pose_into(
            read_only(p_tools), read_only(R_tools), read_only(J_tools), pose_axis_{place},
            read_only(pose_reference_{place}), read_only(pose_direction_{place}),
            read_only(pose_across_{place}), {rows},
        )"""
        )
        + stop,
    )


def _dedent(source: str) -> str:
    return textwrap.dedent(source).strip("\n") + "\n"


def raise_task_code(task: Task, detail: int, value: float) -> None:
    """Raise the error ``task.compute`` raises for the stack's SINGULAR_TASK ``detail`` and ``value``."""
    parts = task.tasks if isinstance(task, TaskStack) else (task,)
    part = parts[detail // TASK_PLACE]
    if isinstance(part, COMPILED_TASKS):
        part.raise_if_singular(detail % TASK_PLACE, value)
