"""Payload and stress in the verdict (issue 24): the object's strength fails a run that exceeds it, and
a payload the arms cannot hold is refused before the run, naming the joint and the torque."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dualmm.cli import main
from dualmm.errors import PayloadError
from dualmm.limits.joint_torque import JointTorqueLimit, check_payload
from dualmm.results.stress import StressLimits, stress_checks
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.loading import load_robot

try:
    import mujoco  # noqa: F401

    HAS_MUJOCO = True
except ImportError:
    HAS_MUJOCO = False
needs_mujoco = pytest.mark.skipif(not HAS_MUJOCO, reason="needs the mujoco extra")

QUIET = ["--no-plots", "--no-html"]
YOUBOT5_OBJECT_POSE = ["--robot", "youbot5", "--task", "object-pose", "--plant", "mujoco", "--solver", "qp"]


def _run(tmp_path, capsys, *args):
    out = tmp_path / "out"
    status = main(["simulate", *args, *QUIET, "--out", str(out)])
    captured = capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return status, captured.out, captured.err, summary, out


@needs_mujoco
def test_the_4dof_weld_run_with_max_internal_force_20_exits_3_naming_the_peak(tmp_path, capsys):
    status, stdout, _, summary, _ = _run(tmp_path, capsys, "--plant", "mujoco", "--max-internal-force", "20")
    assert status == 3
    verdict, check = summary["verdict"], summary["stress"]["max_internal_force"]
    assert verdict["tracked"] and verdict["respected"] and verdict["within_stress"] is False  # stress alone
    assert check["peak"] == summary["internal"]["peak_force"] > 40.0  # the formation-only weld: ≈ 45.6 N
    assert check["time"] == summary["internal"]["peak_force_time"]
    # the decomposition at the peak: f_I = squeeze e + shear, shear ⟂ e
    assert check["squeeze"] ** 2 + check["shear"] ** 2 == pytest.approx(check["peak"] ** 2, rel=1e-9)
    peak = f"internal force {check['peak']:.3g} N > 20 N at t = {check['time']:g} s"
    assert f"overstressed the object ({peak})" in stdout
    assert f"{100 * check['peak'] / 20:.0f} % of the limit 20 N, EXCEEDED" in stdout


@needs_mujoco
def test_the_5dof_object_pose_run_with_the_same_limit_exits_0_and_says_how_close(tmp_path, capsys):
    status, stdout, _, summary, _ = _run(tmp_path, capsys, *YOUBOT5_OBJECT_POSE, "--max-internal-force", "20")
    assert status == 0
    check = summary["stress"]["max_internal_force"]
    assert (
        check["within"]
        and check["ratio"] == pytest.approx(check["peak"] / 20, rel=1e-12)
        and check["ratio"] < 0.5
    )
    assert summary["verdict"]["within_stress"] is True
    assert f"{100 * check['ratio']:.0f} % of the limit 20 N, within" in stdout


def test_grasp_shear_on_the_kinematic_plant_comes_from_the_tool_poses(tmp_path, capsys):
    status, stdout, _, summary, _ = _run(tmp_path, capsys, "--max-grasp-shear", "0.05")
    assert status == 3  # the formation-only paper run shears the grasp by ≈ 0.11 m
    check = summary["stress"]["max_grasp_shear"]
    assert check["peak"] == pytest.approx(summary["grasp_stress"]["across"], rel=1e-12)
    assert "overstressed the object (grasp shear" in stdout
    status, _, _, summary, _ = _run(tmp_path, capsys, "--max-grasp-shear", "0.5")
    assert status == 0 and summary["stress"]["max_grasp_shear"]["within"]


def test_an_internal_force_limit_on_a_kinematic_plant_is_refused_before_the_run(tmp_path, capsys):
    status = main(["simulate", "--max-internal-force", "20", *QUIET, "--out", str(tmp_path / "out")])
    assert status == 2
    assert (
        "--max-internal-force: the internal wrench is measured by --plant mujoco only"
        in capsys.readouterr().err
    )


def test_a_limit_on_a_series_the_run_lacks_is_not_kept():
    t = np.array([0.0, 0.05])
    checks = stress_checks(StressLimits(max_internal_force=5.0).to_json(), {}, t)
    assert checks["max_internal_force"]["peak"] is None and checks["max_internal_force"]["within"] is False


def test_two_kilograms_on_the_5dof_youbot_are_refused_before_the_run_naming_joint_torque_limit(
    tmp_path, capsys
):
    args = [*YOUBOT5_OBJECT_POSE, "--object-mass", "2", "--torque-limit"]
    status = main(["simulate", *args, *QUIET, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    robot = load_robot(YOUBOT5_URDF)
    torque = JointTorqueLimit(robot, 2.0).static_torques(robot.home)
    assert status == 2 and len(err) == 1
    assert err[0] == (
        "dualmm: error: a payload of 2 kg cannot be held at the start: arm1_joint4 needs "
        f"{torque[3]:.3g} N·m of its 2 N·m limit (gravity and half the payload at each tool); lighten "
        "the object (--object-mass) or start from a configuration that holds it"
    )
    assert not (tmp_path / "out" / "result.npz").exists()


def test_check_payload_refuses_exactly_beyond_the_weakest_joint():
    robot = load_robot(YOUBOT5_URDF)
    bare = JointTorqueLimit(robot, 0.0)
    per_kg = JointTorqueLimit(robot, 1.0).static_torques(robot.home) - bare.static_torques(robot.home)
    j = 3  # arm1_joint4, the wrist pitch: 2 N·m
    largest = (2.0 - bare.static_torques(robot.home)[j]) / per_kg[j]  # the heaviest payload it holds
    check_payload(robot, robot.home, 0.999 * largest)
    with pytest.raises(PayloadError, match="arm1_joint4 needs"):
        check_payload(robot, robot.home, 1.001 * largest)


@needs_mujoco
def test_half_a_kilogram_with_the_torque_limit_on_mujoco_stays_within_every_torque_and_2_mm(tmp_path, capsys):
    status, stdout, _, summary, out = _run(
        tmp_path, capsys, *YOUBOT5_OBJECT_POSE, "--object-mass", "0.5", "--torque-limit"
    )
    assert status == 0
    robot = load_robot(YOUBOT5_URDF)
    limit = JointTorqueLimit(robot, 0.5)
    with np.load(out / "result.npz") as archive:
        torques = archive["actuator_torque"][:, 3:]
        t, e = archive["t"], archive["e"]
    assert np.all(np.abs(torques) <= limit.torque_limit * (1 + 1e-9))
    assert np.linalg.norm(e[t >= 3.0, :3], axis=1).max() <= 2e-3
    margins = summary["torque_margins"]["joints"]
    assert min(entry["margin"] for entry in margins.values()) > 0.0
    assert "static torque margin (payload 0.5 kg): smallest arm1_joint4" in stdout


def test_formation_payload_reports_every_joints_margin_along_the_path(capsys):
    status = main(["formation", "--robot", "youbot5", "--payload", "0.5", "--task", "object-pose"])
    stdout = capsys.readouterr().out
    assert status == 0
    robot = load_robot(YOUBOT5_URDF)
    limit = JointTorqueLimit(robot, 0.5)
    for name, bound in zip(limit.joint_names, limit.torque_limit):
        assert f"  {name:<14} peak" in stdout and f"of {bound:g} N·m" in stdout
    start = limit.static_torques(robot.home)
    assert f"arm2_joint2    peak {abs(start[6]):6.3f} of 9.5 N·m at t = 0 s" in stdout  # largest at the start


def test_formation_payload_exits_3_where_the_path_goes_beyond_a_limit_and_2_where_the_start_does(capsys):
    assert main(["formation", "--robot", "youbot5", "--payload", "0.5"]) == 3  # formation only: the wrists
    assert "NOT HELD" in capsys.readouterr().out
    assert main(["formation", "--robot", "youbot5", "--payload", "2"]) == 2
    assert "cannot be held at the start: arm1_joint4 needs" in capsys.readouterr().err


@needs_mujoco
def test_the_torque_limit_carries_a_payload_the_plain_qp_drops():
    """1.2 kg on the 4-DOF youBot (point grasp, formation task): the wrist pitch needs more than its
    2 N·m along the path the plain qp takes (the tools sag by centimetres and limits break); with
    JointTorqueLimit the qp bends the arms to hold it and tracks within 2 mm."""
    from dualmm.control.controller import NumericalMethodsController
    from dualmm.limits import default_limits
    from dualmm.loop.simulation import simulate
    from dualmm.plants import MujocoPlant
    from dualmm.tasks.formation import Formation
    from dualmm.trajectories import load_trajectory

    robot = load_robot()
    mass = 1.2
    trajectory = load_trajectory("paper", Formation(robot).coordinates(robot.home))
    limit = JointTorqueLimit(robot, mass)
    runs = {}
    for name, limits in (("plain", None), ("torque", [*default_limits(robot), limit])):
        controller = NumericalMethodsController(0.05, 0.9, solver="qp")
        plant = MujocoPlant(grasp="connect", object_mass=mass)
        runs[name] = simulate(robot, controller, trajectory, plant=plant, limits=limits)
    for name, result in runs.items():
        error = np.linalg.norm(result.e[result.t >= 3.0, :3], axis=1).max()
        verdict = result.summary()["verdict"]
        if name == "plain":
            assert error > 0.02 and not verdict["respected"]
        else:
            assert error <= 2e-3 and verdict["exit_status"] == 0
            torques = np.abs(result.extras["actuator_torque"][:, 3:])
            assert np.all(torques <= limit.torque_limit * (1 + 1e-9))


def test_a_robot_files_actuators_table_sets_torque_limits_payload_and_strength(tmp_path, capsys):
    from dualmm.robots.bundled import DEFAULT_URDF
    from dualmm.robots.robot_file import load_robot_file

    path = tmp_path / "mine.toml"
    path.write_text(
        f'urdf = "{DEFAULT_URDF}"\n'
        'tools = [{ name = "arm1_tool" }, { name = "arm2_tool" }]\n'
        "[actuators]\n"
        "joint_acceleration = 3.0\n"
        "joint_torque = { arm1_joint4 = 2.5 }\n"
        "payload = 0.4\n"
        "max_internal_force = 20.0\n"
        "max_grasp_shear = 0.05\n"
    )
    robot = load_robot_file(path)
    limit = JointTorqueLimit(robot)
    assert limit.payload == 0.4 and limit.torque_limit[3] == 2.5 and limit.torque_limit[7] == 2.0
    status, stdout, _, summary, _ = _run(tmp_path, capsys, "--robot", str(path))
    assert status == 3  # the formation-only paper run shears the grasp by ≈ 0.11 m > 0.05 m
    assert set(summary["stress"]) == {"max_grasp_shear"}  # the kinematic plant leaves the force limit out
    assert summary["torque_margins"]["payload"] == 0.4
    assert "static torque margin (payload 0.4 kg)" in stdout


def test_the_torque_limit_needs_the_qp_solver(tmp_path, capsys):
    status = main(["simulate", "--torque-limit", *QUIET, "--out", str(tmp_path / "out")])
    assert status == 2
    assert (
        "--torque-limit: its rows are constraints of --solver qp; got --solver min_norm"
        in capsys.readouterr().err
    )
