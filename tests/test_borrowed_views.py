"""The composed loop's borrowed views (dualmm.core.compile.borrowed, issue 22): the same memory
without its reference count, every array of the generated loop borrowed, its workspace kept alive."""

from __future__ import annotations

import ast

import numba
import numpy as np

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.compile import borrowed, copy_into, copy_matrix_into, keep_alive
from dualmm.kinematics.compiled import kinematics_table
from dualmm.loop import stages
from dualmm.plants import ActuatedPlant
from dualmm.robots.loading import load_robot
from dualmm.tasks import FormationTask


@numba.njit(cache=True)
def _write_through(array, row):
    view = borrowed(array)
    own = np.zeros(array.shape[1])
    own_owned = own
    own = borrowed(own)
    for j in range(own.shape[0]):
        own[j] = 2.0 * j
    copy_into(own, view[row])
    total = 0.0
    for j in range(own.shape[0]):
        total += view[row][j]
    keep_alive(own_owned)
    return total


def test_a_borrowed_view_reads_and_writes_the_callers_memory():
    array = np.ones((3, 4))
    assert _write_through(array, 1) == 0.0 + 2.0 + 4.0 + 6.0
    np.testing.assert_array_equal(array, [[1.0] * 4, [0.0, 2.0, 4.0, 6.0], [1.0] * 4])


def test_the_copies_copy_every_entry():
    source, target = np.arange(5.0), np.zeros(5)
    copy_into(source, target)
    np.testing.assert_array_equal(target, source)
    matrix, copy = np.arange(12.0).reshape(3, 4), np.zeros((3, 4))
    copy_matrix_into(matrix, copy)
    np.testing.assert_array_equal(copy, matrix)


def test_the_generated_loop_borrows_every_array_and_keeps_its_workspace_to_the_end():
    robot = load_robot(visuals=False)
    task = FormationTask(robot)
    controller = NumericalMethodsController(0.05, 0.9)
    plant = ActuatedPlant()
    plant.reset(robot, robot.home, 0.05)
    V = np.zeros((3, robot.nv))
    loop = [
        stages.state_check(robot),
        stages.compiled_kinematics(kinematics_table(robot.model, robot.tool_frame_ids)),
        stages.relative_pose(),
        stages.formation_task(task),
        stages.law(task, controller, 0.05),
        stages.minimum_norm(None, 1e-6, robot.nv),
        stages.actuated_plant(robot, plant, False, 0.05, V),
    ]
    source, _, names = stages.loop_source(loop)
    values = {name: value for stage in loop for name, value in stage.arguments.items()}
    (run,) = [node for node in ast.parse(source).body if isinstance(node, ast.FunctionDef)]
    borrowed_names = [
        statement.targets[0].id
        for statement in run.body
        if isinstance(statement, ast.Assign)
        and isinstance(statement.value, ast.Call)
        and getattr(statement.value.func, "id", None) == "borrowed"
    ]
    arrays = [n for n in names if n in stages.SERIES or isinstance(values[n], np.ndarray)]
    assert set(arrays) <= set(borrowed_names)
    assert not set(borrowed_names) & {n for n in names if n not in arrays}  # no scalar borrowed
    workspace = [n for n in borrowed_names if n not in names]
    assert {"placements", "p_tools", "J_tools", "J_task", "b", "gram", "stopped"} <= set(workspace)
    loop_index = next(i for i, statement in enumerate(run.body) if isinstance(statement, ast.For))
    kept = [
        statement.value.args[0].id
        for statement in run.body[loop_index + 1 :]
        if isinstance(statement, ast.Expr) and getattr(statement.value.func, "id", None) == "keep_alive"
    ]
    assert kept == [f"{name}_owned" for name in workspace]
