"""The linearised plant of Eq. (8) run by simulate: its state update by hand, the contraction of
Eq. (14) on any task, and the errors of a plant used before reset."""

from __future__ import annotations

import numpy as np
import pytest
from example_tasks import ToolPositionTask

from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import SimulationError
from dualmm.kinematics.configuration import Configuration
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant, LinearPlant
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory, paper

PERIOD = 0.05


def test_the_state_follows_h_plus_period_times_J_v_and_q_follows_the_ideal_plant(robot):
    task = FormationTask(robot)
    plant = LinearPlant(task)
    controller = NumericalMethodsController(PERIOD, 0.9)
    trajectory = paper(Formation(robot).coordinates(robot.home))
    run = simulate(robot, controller, trajectory, duration=1.0, task=plant.task, plant=plant)
    assert run.status == "completed"
    np.testing.assert_array_equal(run.h[0], task.compute(Configuration(robot, robot.home))[0])
    ideal = IdealPlant()
    ideal.reset(robot, robot.home, PERIOD)
    for k in range(len(run.t) - 1):
        _, J = task.compute(Configuration(robot, run.q[k]))
        np.testing.assert_allclose(run.h[k + 1], run.h[k] + PERIOD * J @ run.v[k], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(run.q[k + 1], ideal.step(run.q[k], run.v[k], PERIOD)[0])
    # the linear state is not the formation of q: the real kinematics are not linear
    assert np.abs(run.h[-1] - task.compute(Configuration(robot, run.q[-1]))[0]).max() > 1e-6


def test_any_task_contracts_exactly_by_W_on_the_linear_plant(robot):
    """e(k+1) = W e(k) (Eq. (14)) whatever the task: here tool 1's position, 3 rows."""
    task = ToolPositionTask(0)
    plant = LinearPlant(task)
    p0 = task.compute(Configuration(robot, robot.home))[0]
    target = SampledTrajectory([0.0, 2.0], [p0 + [0.1, -0.05, 0.02]] * 2, name="step", angle_rows=())
    gains = np.array([0.9, 0.7, 0.5])
    controller = NumericalMethodsController(PERIOD, gains)
    run = simulate(robot, controller, target, duration=1.0, task=plant.task, plant=plant)
    assert run.e.shape == (21, 3)
    np.testing.assert_allclose(run.e, gains ** np.arange(21)[:, None] * run.e[0], rtol=0, atol=1e-14)


def test_a_plant_used_before_reset_says_so(robot):
    plant = LinearPlant(FormationTask(robot))
    with pytest.raises(SimulationError, match="before reset"):
        plant.task.compute(Configuration(robot, robot.home))


def test_the_linearised_task_has_the_rows_of_the_real_task(robot):
    task = FormationTask(robot, "paper")
    linearised = LinearPlant(task).task
    assert (linearised.dim, linearised.labels, linearised.units, linearised.angle_rows) == (
        task.dim,
        task.labels,
        task.units,
        task.angle_rows,
    )
