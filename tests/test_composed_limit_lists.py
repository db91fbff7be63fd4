"""The qp composes for any list of limits that declare kernels (dualmm/limits/kernel_limit.py), not
only the default one: a subset, another order, a class repeated. Such a run's limits stage is
compiled (``result.parameters["stages"]``) and the run equals the closed loop stepped by hand from
the public per-call API (tests/by_hand.py: Configuration → task.compute → limit.compute, combined →
controller.step → plant.step → limit.update) to 1e-12, on the ideal and the actuated plant; the
hand-stepped loop computes the tool frames with the compiled table, as the composed stages do
(tests/seam_comparison.py: a constrained qp amplifies a round-off of J, tests/test_composed_qp.py)."""

from __future__ import annotations

import numpy as np
import pytest
from by_hand import assert_by_hand, by_hand
from seam_comparison import seams_on_the_compiled_kinematics

from dualmm.control.controller import NumericalMethodsController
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
from dualmm.tasks.formation import Formation
from dualmm.trajectories import line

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
    controller = NumericalMethodsController(PERIOD, 0.9, solver="qp")
    expected = by_hand(robot, controller, trajectory, make_plant(), DURATION, limits=make_limits(robot))
    assert_by_hand(result, expected, wrapped=False)
