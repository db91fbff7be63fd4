"""The carried object as a rigid body (issue 14): the grasp tasks on the paper scenario, their
singular sets, the stack's linear law, the held rows, and the grasp stress every run records."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidArrayError, InvalidParameterError, SingularGraspError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import RobotLimits
from dualmm.loop.held_rows import HeldRowsTrajectory, task_trajectory, with_held_rows
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.results.grasp import TOOL_RELATIVE_POSE, grasp_deviation, grasp_stress
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot
from dualmm.tasks import FormationTask, ObjectPoseTask, ObjectTwistTask, RelativeOrientationTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory, paper

PERIOD, GAIN = 0.05, 0.9

IDEAL = IdealPlant()
"""The paper's plant (v applied as commanded): the default actuated plant's acceleration limits
reshape the first periods of the paper start, from rest 2 cm off the formation."""


def PAPER_PLANT(robot):
    """simulate's plant and limits for the paper's scenario: the ideal plant and the robot's joint,
    platform and wheel limits without acceleration limits (the paper start is a velocity step)."""
    return {"plant": IDEAL, "limits": [RobotLimits(robot)]}


@pytest.fixture(scope="module")
def youbot5():
    return load_robot(YOUBOT5_URDF)


def home_formation(robot):
    return Formation(robot).coordinates(robot.home)


def assert_every_limit_kept(result):
    margin = result.summary()["margin"]
    for group in ("joint_position", "joint_speed", "platform_speed"):
        assert min(margin[group].values()) >= -1e-12, group
    assert margin["wheel_speed"] >= -1e-12


# --- the paper scenario with the new rows ------------------------------------------------------


def test_formation_and_twist_hold_the_twist_on_the_paper_scenario_of_the_4dof_youbot(robot):
    task = TaskStack([FormationTask(robot), ObjectTwistTask(robot)])
    result = simulate(
        robot, NumericalMethodsController(PERIOD, GAIN), paper(home_formation(robot)), task=task, plant=IDEAL
    )
    assert result.completed, result.reason
    after_transient = result.t >= 1.0
    assert np.abs(result.e[after_transient, 6]).max() <= 1e-6  # |twist − twist_d| [rad]
    assert np.abs(result.e[-1, :6]).max() <= 1e-8  # the six formation errors at the end
    np.testing.assert_allclose(result.hd[:, 6], result.h[0, 6], rtol=0, atol=0)  # held at its start


def test_the_paper_run_without_the_new_rows_drifts_as_the_issue_measured(robot):
    result = simulate(
        robot, NumericalMethodsController(PERIOD, GAIN), paper(home_formation(robot)), plant=IDEAL
    )
    stress = result.summary()["grasp_stress"]
    assert stress["rotation"] == pytest.approx(0.0889, abs=1e-4)  # the issue: 0.089 rad
    assert stress["twist"] == pytest.approx(0.0723, abs=1e-4)  # the issue: 0.072 rad of twist


def test_the_full_relative_pose_is_held_on_the_paper_scenario_of_the_5dof_youbot(youbot5):
    """qp, from the home (where d and the relative yaw are coupled: min_norm refuses σ_min = 0);
    the trajectory's 30 s and 1 s held at its end."""
    start = Configuration(youbot5, youbot5.home)
    task = TaskStack([FormationTask(youbot5), ObjectPoseTask.at(start)])
    controller = NumericalMethodsController(PERIOD, GAIN, solver="qp")
    result = simulate(
        youbot5, controller, paper(home_formation(youbot5)), task=task, duration=31.0, **PAPER_PLANT(youbot5)
    )
    assert result.completed, result.reason
    deviation = grasp_deviation(result.extras[TOOL_RELATIVE_POSE])
    translation = np.hypot(deviation["along"], deviation["across"])  # |t(k) − t(0)| [m]
    assert deviation["rotation"].max() <= 1e-6  # the whole run
    assert translation[result.t >= 2.5].max() <= 1e-6
    # the first 2.5 s turn the object by the scenario's (0.02, 0.03) rad start offset: one
    # linearised step per period shears the grasp by up to 1.6e-5 m there
    assert translation.max() <= 2e-5
    # the held second (hd constant from 30 s): the law's e(k+1) = W e(k), period by period, on
    # errors of 1e-8..1e-7 (the linearisation's, left by the path); their size at 30 s is the
    # 13-DOF robot's drift in the null space of its 12 rows, which rounding steers: 9.4e-8 on the
    # compiled kinematics, 3.0e-8 on Pinocchio's (kinematics="pinocchio"), same machine
    held = np.linalg.norm(result.e[result.t >= 30.0 - 1e-9, :6], axis=1)
    assert held.shape == (21,)
    np.testing.assert_allclose(held[1:] / held[:-1], GAIN, rtol=1e-6)
    assert held[0] <= 2e-7
    assert_every_limit_kept(result)


def test_with_refinement_the_full_relative_pose_is_held_over_the_whole_paper_run(youbot5):
    """Two Gauss–Newton corrections a period (issue 18) remove the start transient's shear."""
    start = Configuration(youbot5, youbot5.home)
    task = TaskStack([FormationTask(youbot5), ObjectPoseTask.at(start)])
    controller = NumericalMethodsController(PERIOD, GAIN, solver="qp", refine=2)
    result = simulate(
        youbot5, controller, paper(home_formation(youbot5)), task=task, duration=32.0, **PAPER_PLANT(youbot5)
    )
    assert result.completed, result.reason
    deviation = grasp_deviation(result.extras[TOOL_RELATIVE_POSE])
    assert np.hypot(deviation["along"], deviation["across"]).max() <= 1e-6
    assert deviation["rotation"].max() <= 1e-6
    assert np.abs(result.e[-1, :6]).max() <= 1e-8  # the paper's six errors, 2 s after the path ends
    assert_every_limit_kept(result)


def test_the_full_relative_pose_is_held_over_the_whole_run_when_the_object_starts_unturned(youbot5):
    start = Configuration(youbot5, youbot5.home)
    task = TaskStack([FormationTask(youbot5), ObjectPoseTask.at(start)])
    trajectory = paper(home_formation(youbot5), start_offset=(0.02, -0.02, 0.015, 0.0, 0.0, 0.0))
    result = simulate(
        youbot5,
        NumericalMethodsController(PERIOD, GAIN, solver="qp"),
        trajectory,
        task=task,
        **PAPER_PLANT(youbot5),
    )
    deviation = grasp_deviation(result.extras[TOOL_RELATIVE_POSE])
    assert np.hypot(deviation["along"], deviation["across"]).max() <= 1e-6
    assert deviation["rotation"].max() <= 1e-6
    assert_every_limit_kept(result)


# --- the stack's law on the linear plant -------------------------------------------------------


def test_formation_and_twist_contract_by_w_on_the_linear_plant_row_by_row(robot):
    """h(k+1) = h(k) + T0 J v(k) with the angle rows wrapped, J of a real configuration; the
    desired twist turns across ±π."""
    task = TaskStack([FormationTask(robot), ObjectTwistTask(robot)])
    configuration = Configuration(robot, robot.home)
    h, J = task.compute(configuration)
    gains = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3])
    controller = NumericalMethodsController(PERIOD, gains)
    h0 = h.copy()

    def desired(t):
        samples = np.repeat(h0[None, :] + 0.01, t.shape[0], axis=0)
        samples[:, 6] = 3.0 + 0.5 * t  # crosses π at t ≈ 0.28 s
        return samples

    hd = FunctionTrajectory("turning", desired, 2.0, dim=7, angle_rows=task.angle_rows)
    angle_rows = list(task.angle_rows)
    for k in range(40):
        hd_now, hd_next = hd.sample(k * PERIOD), hd.sample((k + 1) * PERIOD)
        v = controller.step(configuration, task, h, J, hd_now, hd_next, None).v
        error = task.difference(hd_now, h)
        h = h + PERIOD * J @ v
        h[angle_rows] = np.angle(np.exp(1j * h[angle_rows]))
        np.testing.assert_allclose(task.difference(hd_next, h), gains * error, rtol=0, atol=1e-12)


# --- singular sets -----------------------------------------------------------------------------


def tools(robot, p, R):
    """A configuration-like snapshot with given tool positions (2, 3) and rotations (2, 3, 3)."""
    return SimpleNamespace(
        robot=robot,
        p_tools=np.asarray(p, float),
        R_tools=np.asarray(R, float),
        J_tools=np.zeros((2, 6, robot.nv)),
    )


def test_the_twist_is_refused_where_a_tool_lies_along_the_segment_or_the_tools_meet(robot):
    task = ObjectTwistTask(robot)
    segment = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]  # along world x
    with pytest.raises(SingularGraspError, match="tool 1's x axis lies along the segment"):
        task.compute(tools(robot, segment, [np.eye(3), pin.utils.rpyToMatrix(0, 0, 1.0)]))
    with pytest.raises(SingularGraspError, match="m apart"):
        task.compute(tools(robot, [[0.1, 0.2, 0.3]] * 2, [np.eye(3)] * 2))
    tool_up = pin.utils.rpyToMatrix(0.0, -np.pi / 2, 0.0)  # x axis up: across the segment
    (twist,), _ = task.compute(
        tools(robot, segment, [tool_up, pin.utils.rpyToMatrix(0.3, 0.0, 0.0) @ tool_up])
    )
    assert twist == pytest.approx(0.3, abs=1e-12)  # tool 2 rolled 0.3 rad about the segment
    (twist,), _ = ObjectTwistTask(robot, axis="y").compute(tools(robot, segment, [tool_up, tool_up]))
    assert twist == pytest.approx(0.0, abs=1e-15)


def test_the_relative_orientation_is_refused_a_half_turn_from_its_reference(robot):
    half_turn = pin.utils.rpyToMatrix(0.0, 0.0, np.pi)
    snapshot = tools(robot, [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]], [np.eye(3), half_turn])
    with pytest.raises(SingularGraspError, match="half turn"):
        RelativeOrientationTask(robot).compute(snapshot)
    rho, _ = RelativeOrientationTask(robot, reference=half_turn).compute(snapshot)
    np.testing.assert_allclose(rho, 0.0, atol=1e-15)  # the grippers facing: fine about their own grasp
    with pytest.raises(InvalidArrayError, match="rotation matrix"):
        RelativeOrientationTask(robot, reference=2.0 * np.eye(3))


def test_the_object_pose_is_refused_where_its_roll_or_translation_rows_are_undefined(robot):
    task = ObjectPoseTask(robot, np.eye(3), [0.0, 0.0, 1.0])
    tool_up = pin.utils.rpyToMatrix(0.0, -np.pi / 2, 0.0)
    vertical = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]]
    with pytest.raises(SingularGraspError, match="vertical"):
        task.compute(tools(robot, vertical, [np.eye(3)] * 2))
    along = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]
    with pytest.raises(SingularGraspError, match="tool 1's x axis lies along"):
        task.compute(tools(robot, along, [np.eye(3)] * 2))
    with pytest.raises(SingularGraspError, match="from its reference direction"):
        task.compute(tools(robot, along, [tool_up] * 2))  # tool 2 along tool 1's −z, s0 = +z


# --- held rows, trajectories, records ----------------------------------------------------------


def test_rows_the_trajectory_lacks_are_held_at_their_start_value(robot):
    task = TaskStack([FormationTask(robot), ObjectTwistTask(robot)])
    configuration = Configuration(robot, robot.home)
    formation_path = paper(home_formation(robot))
    held = with_held_rows(formation_path, task, configuration)
    assert isinstance(held, HeldRowsTrajectory) and held.dim == 7 and held.angle_rows == (4, 5, 6)
    samples = held.sample(np.linspace(0.0, 30.0, 7))
    np.testing.assert_array_equal(samples[:, :6], formation_path.sample(np.linspace(0.0, 30.0, 7)))
    np.testing.assert_array_equal(samples[:, 6], task.compute(configuration)[0][6])
    with pytest.raises(InvalidParameterError, match="whole leading tasks"):
        with_held_rows(
            FunctionTrajectory("three", lambda t: np.zeros((t.shape[0], 3)), 1.0, dim=3, angle_rows=()),
            task,
            configuration,
        )


def test_a_csv_column_named_like_a_row_drives_it(robot, tmp_path):
    task = TaskStack([FormationTask(robot), ObjectTwistTask(robot)])
    configuration = Configuration(robot, robot.home)
    h0 = home_formation(robot)
    lines = ["t,x,y,z,d,theta,phi,twist"] + [
        ",".join(repr(float(value)) for value in [t, *h0, 0.1 * t]) for t in (0.0, 1.0, 2.0)
    ]
    path = tmp_path / "twisting.csv"
    path.write_text("\n".join(lines) + "\n")
    trajectory = task_trajectory(path, task, configuration)
    assert trajectory.dim == 7 and trajectory.angle_rows == (4, 5, 6)
    np.testing.assert_allclose(trajectory.sample(1.5), [*h0, 0.15], atol=1e-12)
    without = tmp_path / "plain.csv"
    without.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    held = task_trajectory(without, task, configuration)
    assert held.sample(1.5)[6] == task.compute(configuration)[0][6]


def test_grasp_deviation_separates_stretch_shear_twist_and_bending():
    s0 = np.array([0.0, 1.0, 0.0])
    t0 = 0.3 * s0
    twist_only = pin.exp3(0.1 * s0)
    bend_only = pin.exp3(np.array([0.0, 0.0, 0.05]))
    rows = [
        (t0, np.eye(3)),
        (t0 + 0.01 * s0, twist_only),  # stretched 1 cm, twisted 0.1 rad about the segment
        (t0 + np.array([0.02, 0.0, 0.0]), np.eye(3)),  # sheared 2 cm
        (t0, bend_only),  # bent 0.05 rad
    ]
    pose = np.array([[*t, *pin.Quaternion(R).coeffs()] for t, R in rows])
    deviation = grasp_deviation(pose)
    np.testing.assert_allclose(deviation["along"], [0.0, 0.01, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(deviation["across"], [0.0, 0.0, 0.02, 0.0], atol=1e-15)
    np.testing.assert_allclose(deviation["twist"], [0.0, 0.1, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(deviation["rotation"], [0.0, 0.1, 0.0, 0.05], atol=1e-15)
    assert deviation["bending"][3] == pytest.approx(0.05, abs=1e-15)
    assert grasp_stress(pose) == pytest.approx(
        {"along": 0.01, "across": 0.02, "rotation": 0.1, "twist": 0.1, "bending": 0.05}
    )
    assert grasp_stress(np.empty((0, 7))) is None


def test_every_run_records_the_tools_relative_pose(robot):
    result = simulate(
        robot, NumericalMethodsController(PERIOD, GAIN), paper(home_formation(robot)), duration=1.0
    )
    pose = result.extras[TOOL_RELATIVE_POSE]
    assert pose.shape == (len(result.t), 7)
    for k in (0, len(result.t) - 1):
        configuration = Configuration(robot, result.q[k])
        (R1, R2), (p1, p2) = configuration.R_tools, configuration.p_tools
        np.testing.assert_allclose(
            pose[k], pin.SE3ToXYZQUAT(pin.SE3(R1.T @ R2, R1.T @ (p2 - p1))), atol=1e-15
        )


# --- the command line ---------------------------------------------------------------------------


def test_cli_runs_formation_plus_twist_and_reports_the_grasp_drift(tmp_path, capsys):
    out = tmp_path / "twist"
    status = main(
        ["simulate", "--task", "formation+twist", "--duration", "2", "--out", str(out), "--no-html"]
    )
    assert status == 0
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["grasp_stress"]) == {"along", "across", "rotation", "twist", "bending"}
    assert summary["parameters"]["task"]["labels"][-1] == "twist"
    assert (out / "grasp_stress.png").is_file()
    assert "grasp drift:" in capsys.readouterr().out


def test_cli_refuses_the_object_pose_on_the_4dof_youbot(tmp_path, capsys):
    assert main(["simulate", "--task", "object-pose", "--out", str(tmp_path), "--no-plots", "--no-html"]) == 2
    assert "object-pose task has 12 rows but youbot_dual has 11" in capsys.readouterr().err


def test_cli_runs_the_object_pose_on_the_5dof_youbot(tmp_path):
    out = tmp_path / "pose"
    args = ["simulate", "--robot", "youbot5", "--task", "object-pose", "--solver", "qp", "--duration", "2"]
    args += [
        "--plant",
        "ideal",
        "--no-acceleration-limits",
    ]  # the paper's plant: v applied as commanded from the first period
    assert main([*args, "--out", str(out), "--no-plots", "--no-html"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    # from the object pose's start (the home's arms are parallel: its singular set), level 0 held
    assert summary["grasp_stress"]["rotation"] <= 2e-6  # measured 1.25e-6: the law's O(T0²)
    assert summary["parameters"]["angles"] == "spherical"  # the leading formation's convention
