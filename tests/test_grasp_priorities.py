"""The grasp as a hard constraint (issue 23, items 2–3): the object tasks hold the grasp at level 0,
measured from the recorded q with Pinocchio's tool placements (tests/tool_poses.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from tool_poses import relative_rotation_and_translation

import dualmm
from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import SingularGraspError
from dualmm.kinematics.configuration import Configuration
from dualmm.plants import IdealPlant
from dualmm.robots.bundled import DEFAULT_URDF, YOUBOT5_URDF
from dualmm.robots.home import task_home
from dualmm.tasks import FormationTask, ObjectTwistTask, TaskStack, named_task
from dualmm.trajectories import paper

FORMATION = slice(0, 6)
APPLIED = 1e-9  # limits kept by the applied motion (the limits report's tolerance)


@pytest.fixture(scope="module")
def youbot5():
    return dualmm.load_robot(YOUBOT5_URDF)


def _object_pose_run(robot, solver, plant=None, refine=0):
    start = task_home(robot, "object-pose")
    task = named_task("object-pose", robot, Configuration(robot, start))
    h0 = dualmm.Formation(robot).coordinates(start)
    controller = NumericalMethodsController(0.05, 0.9, solver=solver, refine=refine)
    return dualmm.simulate(robot, controller, paper(h0), q0=start, task=task, plant=plant)


def _grasp_drift(robot, result):
    rotation, translation = relative_rotation_and_translation(robot, result.q)
    return rotation, np.linalg.norm(translation - translation[0], axis=1)


def test_the_5dof_object_pose_holds_the_grasp_on_the_actuated_plant_without_refinement(youbot5):
    result = _object_pose_run(youbot5, "qp")  # the default plant: the actuators saturate at the start
    rotation, translation = _grasp_drift(youbot5, result)
    assert rotation.max() <= 2e-5 and translation.max() <= 2e-5  # measured 1.2e-6 rad, 1.1e-5 m
    summary = result.summary()
    assert max(np.abs(result.e[-1, FORMATION])) <= 1e-8
    assert summary["limits"]["respected"] and summary["verdict"]["exit_status"] == 0
    assert summary["verdict"]["grasp_held"] is True and "relaxed" not in summary["solver_status"]
    assert summary["priorities"]["levels"][0] == ["d", "roll", "rho_x", "rho_y", "rho_z", "t_a", "t_b"]
    # the summary's grasp stress is the applied one: from the recorded q
    assert summary["grasp_stress"]["rotation"] == pytest.approx(rotation.max(), abs=1e-9)


def test_with_refinement_the_grasp_is_held_to_1e_9(youbot5):
    result = _object_pose_run(youbot5, "qp", refine=2)
    rotation, translation = _grasp_drift(youbot5, result)
    assert rotation.max() <= 1e-9 and translation.max() <= 1e-9  # measured 1.5e-15 rad, 3.3e-14 m
    # the law of Eq. (8) row by row on the level that is met, every period, saturated or not
    level0, level1 = result.summary()["priorities"]["max_law_residual"]
    assert level0 <= 1e-12 and level1 > 1e-4  # measured 3.2e-14; 1.5e-3 where the actuators saturate


@pytest.mark.parametrize("solver", ["min_norm", "weighted", "damped"])
def test_the_minimum_norm_solvers_run_the_object_pose_from_the_default_start(youbot5, solver):
    result = _object_pose_run(youbot5, solver, plant=IdealPlant())
    assert result.completed
    rotation, translation = _grasp_drift(youbot5, result)
    assert rotation.max() <= 2e-5 and translation.max() <= 2e-5  # min_norm: 1.3e-6 rad, 1.4e-5 m


def test_a_start_on_the_singular_set_is_refused_naming_it(youbot5, tmp_path, capsys):
    with pytest.raises(SingularGraspError, match=r"object-pose task's singular set.*shoulder-yaw planes"):
        named_task("object-pose", youbot5, Configuration(youbot5, youbot5.home))
    status = main(
        ["simulate", "--robot", "youbot5", "--task", "object-pose", "--q0", f"arm1_joint1={math.pi / 2}"]
        + ["--no-plots", "--no-html", "--out", str(tmp_path)]
    )
    assert status == 2 and "singular set" in capsys.readouterr().err
    # the flat stack (no levels) is refused there too: the same singular start
    with pytest.raises(SingularGraspError):
        named_task("object-pose", youbot5, Configuration(youbot5, youbot5.home), priorities="flat")


def test_the_4dof_twist_is_held_within_1e_6_rad_on_the_default_plant():
    robot = dualmm.load_robot(DEFAULT_URDF)
    task = named_task("formation+twist", robot, Configuration(robot, robot.home))
    h0 = dualmm.Formation(robot).coordinates(robot.home)
    result = dualmm.simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), paper(h0), task=task)
    twist = np.abs(result.e[:, 6])
    assert twist[1:].max() <= 1e-6  # measured 9.1e-7 rad: the start transient's O(T0²)
    assert result.summary()["verdict"]["exit_status"] == 0


def test_a_level_0_the_limits_cannot_meet_is_relaxed_and_the_verdict_names_the_grasp(tmp_path, capsys):
    """The grasp's d asked from 0.294 m to 3 m in 10 s: level 0 is met as far as the limits allow,
    the formation's other rows give way, every step after the limits bind is 'relaxed', exit 3."""
    robot = dualmm.load_robot(DEFAULT_URDF)
    h0 = dualmm.Formation(robot).coordinates(robot.home)
    far = h0.copy()
    far[3] = 3.0
    csv = tmp_path / "far.csv"
    rows = [",".join(["t", "x", "y", "z", "d", "theta", "phi"])]
    rows += [",".join(map(str, [t, *h])) for t, h in ((0.0, h0), (10.0, far))]
    csv.write_text("\n".join(rows) + "\n")
    out = tmp_path / "run"
    status = main(
        ["simulate", "--trajectory", str(csv), "--task", "formation+twist", "--solver", "qp"]
        + ["--no-plots", "--no-html", "--out", str(out)]
    )
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert status == 3 == summary["verdict"]["exit_status"]
    assert summary["verdict"]["grasp_held"] is False and summary["solver_status"]["relaxed"] > 0
    assert "did not hold the grasp (level 0 relaxed in" in summary["verdict"]["line"]
    assert summary["verdict"]["line"] in printed
    relaxed = summary["priorities"]["relaxed"]
    assert relaxed["level"] == 0 and relaxed["residual"] > 1e-3
    result = dualmm.Result.load(out / "result.npz")
    # as far as the limits allow: d grows to the arms' reach, the speeds within their limits
    assert result.h[-1, 3] > h0[3] + 0.1 and summary["limits"]["joint_speed"]["applied"]["steps"] == 0


def test_priorities_per_row_and_per_task():
    robot = dualmm.load_robot(DEFAULT_URDF)
    formation, twist = FormationTask(robot), ObjectTwistTask(robot)
    stack = TaskStack([formation, twist], priorities=[(1, 1, 1, 0, 1, 1), 0])
    assert [level.tolist() for level in stack.levels] == [[3, 6], [0, 1, 2, 4, 5]]
    assert TaskStack([formation, twist], priorities=[2, 2]).levels is None
    assert [level.tolist() for level in TaskStack([formation, twist], [5, 0]).levels] == [[6], list(range(6))]
    with pytest.raises(dualmm.InvalidParameterError, match="priorities must give each task a level"):
        TaskStack([formation, twist], priorities=[0, (0, 1)])
