"""Tasks: the formation task against the per-call API and the analytic model, and the stack of
tasks (every task's Jacobian against central differences: test_task_jacobians.py)."""

from __future__ import annotations

import numpy as np
import pytest
from example_tasks import HeadingTask, ToolPositionTask

from dualmm.analysis.analytic import AnalyticModel
from dualmm.errors import InvalidArrayError, InvalidParameterError, SingularTaskError
from dualmm.kinematics.configuration import Configuration
from dualmm.tasks import FormationTask, Task, TaskStack
from dualmm.tasks.formation import Formation


def test_formation_task_is_the_per_call_formation_and_the_analytic_model(robot):
    rng = np.random.default_rng(1)
    analytic = AnalyticModel.from_urdf()
    for angles in ("spherical", "paper"):
        task, formation = FormationTask(robot, angles), Formation(robot, angles)
        for _ in range(20):
            q = robot.random_configuration(rng)
            try:
                h, J = task.compute(Configuration(robot, q))
            except SingularTaskError:
                continue
            h_call, J_call = formation.task(q)
            np.testing.assert_array_equal(h, h_call)
            np.testing.assert_array_equal(J, J_call)
            h_analytic, J_analytic = analytic.task(q, angles)
            np.testing.assert_allclose(h, h_analytic, atol=1e-12)
            np.testing.assert_allclose(J, J_analytic, atol=1e-12)


def test_formation_task_declares_its_rows(robot):
    task = FormationTask(robot)
    assert task.dim == 6 and task.angle_rows == (4, 5)
    assert task.labels == ("x", "y", "z", "d", "theta", "phi")
    assert task.units == ("m", "m", "m", "m", "rad", "rad")
    with pytest.raises(InvalidParameterError, match="angles"):
        FormationTask(robot, "euler")


def test_task_stack_concatenates_rows_and_offsets_angle_rows(robot):
    formation, heading, tool = FormationTask(robot), HeadingTask(robot.nv), ToolPositionTask()
    stack = TaskStack([tool, formation, heading])
    assert stack.dim == 10 and stack.angle_rows == (7, 8, 9)
    assert stack.labels == ("px", "py", "pz", "x", "y", "z", "d", "theta", "phi", "psi")
    assert stack.units[-1] == "rad"
    configuration = Configuration(robot, robot.random_configuration(np.random.default_rng(2)))
    h, J = stack.compute(configuration)
    parts = [task.compute(configuration) for task in (tool, formation, heading)]
    np.testing.assert_array_equal(h, np.concatenate([p[0] for p in parts]))
    np.testing.assert_array_equal(J, np.vstack([p[1] for p in parts]))
    a, b = np.zeros(10), np.zeros(10)
    a[[0, 8, 9]] = 3.0
    b[[0, 8, 9]] = -3.0
    np.testing.assert_allclose(stack.difference(a, b)[[0, 8, 9]], [6.0, 6.0 - 2 * np.pi, 6.0 - 2 * np.pi])
    twice = TaskStack([tool, tool])
    assert twice.labels == ("0.px", "0.py", "0.pz", "1.px", "1.py", "1.pz")


def test_bad_tasks_are_refused(robot):
    with pytest.raises(InvalidParameterError, match="TaskStack"):
        TaskStack([])
    with pytest.raises(InvalidParameterError, match="TaskStack"):
        TaskStack([FormationTask(robot), "x"])  # type: ignore[list-item]

    class Broken(ToolPositionTask):
        def __init__(self, units, angle_rows):
            Task.__init__(self, ("a", "b"), units, angle_rows)

    with pytest.raises(InvalidParameterError, match="one label and one unit"):
        Broken(("m",), ())
    with pytest.raises(InvalidParameterError, match="angle_rows"):
        Broken(("m", "rad"), (2,))
    with pytest.raises(InvalidArrayError, match=r"\(\.\.\., 3\)"):
        ToolPositionTask().difference(np.zeros(4), np.zeros(4))
