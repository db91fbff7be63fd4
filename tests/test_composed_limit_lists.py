"""The qp composes for any list of limits that declare kernels (dualmm/limits/kernel_limit.py), not
only the default one: a subset, another order, a class repeated. Such a run's limits stage is
compiled (``result.parameters["stages"]``) and the run equals the closed loop stepped by hand here
from the public per-call API (Configuration → task.compute → limit.compute, combined →
controller.step → plant.step → limit.update) to 1e-12, on the ideal and the actuated plant; the
hand-stepped loop computes the tool frames with the compiled table, as the composed stages do
(tests/seam_comparison.py: a constrained qp amplifies a round-off of J, tests/test_composed_qp.py)."""

from __future__ import annotations

import numpy as np
import pytest
from seam_comparison import seams_on_the_compiled_kinematics

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.bounds import VelocityBounds
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import (
    JointAccelerationLimit,
    JointPositionLimit,
    JointVelocityLimit,
    PlatformVelocityLimit,
    WheelAccelerationLimit,
    WheelSpeedLimit,
)
from dualmm.loop.simulation import simulate
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line

TOLERANCE = 1e-12
PERIOD, DURATION = 0.05, 3.0


def _speeds_only(robot):
    return [JointVelocityLimit(robot), PlatformVelocityLimit(robot)]


def _reversed_with_a_repeat(robot):
    return [
        WheelAccelerationLimit(robot),
        JointAccelerationLimit(robot),
        WheelSpeedLimit(robot),
        JointPositionLimit(robot),
        PlatformVelocityLimit(robot),
        JointVelocityLimit(robot),
        JointVelocityLimit(robot),
    ]


CASES = {  # limits, plant
    "joint and platform speeds, ideal": (_speeds_only, IdealPlant),
    "every class reversed, joint speeds twice, actuated": (_reversed_with_a_repeat, ActuatedPlant),
}


def _trajectory(robot):
    """The 1 m/s line from rest: the speed and acceleration limits bind."""
    h0 = Formation(robot).coordinates(robot.home)
    return line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0, duration=DURATION)


def _by_hand(robot, limits, plant, trajectory):
    """(Q, V applied, H, statuses) of the closed loop stepped from the per-call API."""
    controller = NumericalMethodsController(PERIOD, 0.9, solver="qp")
    task = FormationTask(robot)
    rows = round(DURATION / PERIOD) + 1
    hd = trajectory.sample(np.arange(rows + 1) * PERIOD)
    plant.reset(robot, robot.home, PERIOD)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    q = robot.home.copy()
    Q, V, H, statuses = [], [], [], []
    for k in range(rows):
        configuration = Configuration(robot, q)
        h, J = task.compute(configuration)
        bounds = VelocityBounds.combine([limit.compute(configuration, PERIOD) for limit in limits])
        solution = controller.step(configuration, task, h, J, hd[k], hd[k + 1], bounds)
        Q.append(q.copy())
        H.append(np.array(h))
        statuses.append(solution.status)
        q, v = plant.step(q.copy(), np.array(solution.v, dtype=np.float64), PERIOD)
        V.append(np.array(v, dtype=np.float64))
        for limit in limits:
            limit.update(V[-1])
    return np.array(Q), np.array(V), np.array(H), np.array(statuses)


@pytest.mark.parametrize("name", list(CASES))
def test_a_qp_run_under_another_list_of_limits_is_compiled_and_is_the_per_call_loop(robot, name, monkeypatch):
    make_limits, make_plant = CASES[name]
    trajectory = _trajectory(robot)
    controller = NumericalMethodsController(PERIOD, 0.9, solver="qp")
    result = simulate(robot, controller, trajectory, limits=make_limits(robot), plant=make_plant())
    stages = result.parameters["stages"]
    assert "the limits' bounds" in stages["compiled"] and "qp solve (steps 1–3)" in stages["compiled"]
    assert result.parameters["kinematics"] == "compiled" and result.status == "completed"
    assert np.count_nonzero(result.solver_status == "constrained") > 10  # the limits bind

    seams_on_the_compiled_kinematics(robot, monkeypatch)
    Q, V, H, statuses = _by_hand(robot, make_limits(robot), make_plant(), trajectory)
    np.testing.assert_array_equal(result.solver_status, statuses)
    np.testing.assert_allclose(result.q, Q, rtol=0, atol=TOLERANCE, err_msg="q")
    np.testing.assert_allclose(result.v, V, rtol=0, atol=TOLERANCE, err_msg="v")
    np.testing.assert_allclose(result.h, H, rtol=0, atol=TOLERANCE, err_msg="h")
