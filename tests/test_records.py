"""The records say what was applied (issue 23, item 4): every figure of summary.json recomputed here
from result.npz alone (independent arithmetic: numpy and Pinocchio, none of dualmm's summary code),
and the verdict line, summary["verdict"] and the exit status agree over a table of runs."""

from __future__ import annotations

import json
import re

import numpy as np
import pinocchio as pin
import pytest
from tool_poses import relative_rotation_and_translation

import dualmm
from dualmm.cli import main
from dualmm.results.result import Result
from dualmm.results.verdict import verdict

TIGHT = 1e-12  # the same floats summed in another order


@pytest.fixture(scope="module")
def fast_line(tmp_path_factory):
    """The 1 m/s line from the home formation (the wheels allow 0.475 m/s): the actuators saturate."""
    robot = dualmm.load_robot()
    h0, _ = dualmm.Formation(robot).task(robot.home)
    path = tmp_path_factory.mktemp("csv") / "fast_line.csv"
    dualmm.to_csv(dualmm.line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0, duration=8.0), path)
    return path


def _run(tmp_path, capsys, *args):
    out = tmp_path / "run"
    status = main(["simulate", *map(str, args), "--no-plots", "--no-html", "--out", str(out)])
    captured = capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    return status, summary, Result.load(out / "result.npz"), captured.out


def assert_summary_recomputed(summary, result, robot):
    """Every figure of ``summary`` from the arrays of ``result`` (K rows: v applied, v_command)."""
    labels = result.labels
    assert summary["steps"] == len(result.t) - 1
    assert summary["duration"] == pytest.approx(result.t[-1], abs=TIGHT)
    names, counts = np.unique(result.solver_status, return_counts=True)
    assert summary["solver_status"] == dict(zip(names.tolist(), counts.tolist()))
    e = np.asarray(result.hd) - np.asarray(result.h)
    angle_rows = list(result.task["angle_rows"])
    e[:, angle_rows] = np.angle(np.exp(1j * e[:, angle_rows]))  # wrapped to (−π, π]
    np.testing.assert_allclose(np.abs(result.e), np.abs(e), atol=1e-12)
    for label, final, largest in zip(labels, np.abs(e[-1]), np.abs(e).max(axis=0)):
        assert summary["final_error"][label] == pytest.approx(final, abs=1e-12)
        assert summary["max_error"][label] == pytest.approx(largest, abs=1e-12)
    v = np.asarray(result.v)
    assert np.all(np.isfinite(v))  # every row an applied velocity, the last one too
    wheels = v[:, :3] @ np.asarray(result.limits["wheel_matrix"]).T
    np.testing.assert_allclose(result.wheels, wheels, atol=1e-12)
    speed = summary["max_speed"]
    joint_names = result.limits["joint_names"]
    for i, name in enumerate(["u_l", "u_m", "omega", *joint_names]):
        assert speed[name] == pytest.approx(np.abs(v[:, i]).max(), abs=TIGHT)
    assert speed["wheel"] == pytest.approx(np.abs(wheels).max(), abs=1e-12)
    margin = summary["margin"]
    assert margin["wheel_speed"] == pytest.approx(
        result.limits["max_wheel_speed"] - np.abs(wheels).max(), abs=1e-12
    )
    lower, upper, max_speed = robot.joint_limits()
    joints = np.asarray(result.q)[:, robot.joint_q_indices]
    for i, name in enumerate(joint_names):
        position = min((joints[:, i] - lower[i]).min(), (upper[i] - joints[:, i]).min())
        if np.isfinite(position):
            assert margin["joint_position"][name] == pytest.approx(position, abs=1e-12)
        expected = max_speed[i] - np.abs(v[:, 3 + i]).max()
        assert margin["joint_speed"][name] == pytest.approx(expected, abs=1e-12)
    # the limits report's applied side: the K − 1 periods run
    applied, command = v[:-1], np.asarray(result.v_command)[:-1]
    limits = summary["limits"]
    for side, series in (("applied", applied), ("commanded", command)):
        wheel_side = np.abs(series[:, :3] @ np.asarray(result.limits["wheel_matrix"]).T)
        assert limits["wheel_speed"][side]["value"] == pytest.approx(wheel_side.max(), abs=1e-12)
        excess = np.abs(series[:, 3:]) - max_speed
        worst = np.unravel_index(np.argmax(excess), excess.shape)
        assert limits["joint_speed"][side]["value"] == pytest.approx(np.abs(series[:, 3:])[worst], abs=1e-12)
        excess = wheel_side > result.limits["max_wheel_speed"] + 1e-9
        assert limits["wheel_speed"][side]["steps"] == int(np.any(excess, axis=1).sum())
    # the grasp stress: the tools' relative pose from the recorded q
    rotation, translation = relative_rotation_and_translation(robot, result.q)
    s0 = translation[0] / np.linalg.norm(translation[0])
    drift = translation - translation[0]
    along = drift @ s0
    assert summary["grasp_stress"]["rotation"] == pytest.approx(rotation.max(), abs=1e-9)
    assert summary["grasp_stress"]["along"] == pytest.approx(np.abs(along).max(), abs=1e-12)
    across = np.linalg.norm(drift - np.outer(along, s0), axis=1)
    assert summary["grasp_stress"]["across"] == pytest.approx(across.max(), abs=1e-12)
    # the law of Eq. (8): K − 1 periods (the last row of the series is NaN: no period follows)
    gains = np.asarray(result.parameters["gains"])
    residual = e[1:] - gains * e[:-1]
    residual[:, angle_rows] = np.angle(np.exp(1j * residual[:, angle_rows]))
    assert summary["max_law_residual"] == pytest.approx(np.abs(residual).max(), abs=1e-12)
    assert np.isnan(result.extras["law_residual"][-1])
    if "internal_force" in result.extras:
        force = np.linalg.norm(result.extras["internal_force"], axis=1)
        moment = np.linalg.norm(result.extras["internal_moment"], axis=1)
        assert summary["internal"]["peak_force"] == pytest.approx(force.max(), abs=1e-9)
        assert summary["internal"]["peak_moment"] == pytest.approx(moment.max(), abs=1e-9)
    if "collisions" in result.limits:
        assert summary["collisions"] == json.loads(json.dumps(result.limits["collisions"]))
    # every run's static torque margins (issue 24); without a payload: gravity alone, from Pinocchio
    margins = summary["torque_margins"]
    assert margins["joints"], "every youBot joint has a torque limit (the URDF efforts)"
    if margins["payload"] == 0.0:
        model, data = robot.model, robot.model.createData()
        gravity = np.abs([pin.computeGeneralizedGravity(model, data, q) for q in result.q])
        for name, joint in margins["joints"].items():
            column = gravity[:, model.joints[model.getJointId(name)].idx_v]
            assert joint["peak"] == pytest.approx(column.max(), rel=1e-12, abs=1e-12)
            assert joint["margin"] == pytest.approx(joint["limit"] - column.max(), rel=1e-12, abs=1e-12)
            assert joint["time"] == pytest.approx(result.t[int(np.argmax(column))], abs=TIGHT)
    assert summary["verdict"] == verdict(summary)


def test_a_saturating_actuated_run_reports_the_applied_speeds(tmp_path, capsys, fast_line):
    _, summary, result, out = _run(tmp_path, capsys, "--trajectory", fast_line, "--duration", "8")
    robot = dualmm.load_robot()
    assert_summary_recomputed(summary, result, robot)
    # the actuators held the wheels at their limit: no figure says otherwise
    limit = result.limits["max_wheel_speed"]
    assert summary["max_speed"]["wheel"] <= limit + 1e-9
    assert summary["limits"]["wheel_speed"]["commanded"]["value"] > 5 * limit  # what was asked
    assert f"wheels {summary['max_speed']['wheel']:.3g} rad/s (limit 10)" in out


def test_a_collision_run_recomputes(tmp_path, capsys):
    status, summary, result, _ = _run(
        tmp_path, capsys, "--scene", "pillar", "--solver", "qp", "--no-collision-avoidance"
    )
    assert_summary_recomputed(summary, result, dualmm.load_robot())
    assert status == 3 and summary["verdict"]["collision_free"] is False


def test_a_mujoco_run_recomputes(tmp_path, capsys):
    _, summary, result, _ = _run(tmp_path, capsys, "--plant", "mujoco", "--duration", "2")
    assert "internal_force" in result.extras
    assert_summary_recomputed(summary, result, dualmm.load_robot())


VERDICT_CASES = {
    "default": ((), 0, "verdict: ok (completed, tracked, position and speed limits respected; exit"),
    "pillar without avoidance": (
        ("--scene", "pillar", "--solver", "qp", "--no-collision-avoidance"),
        3,
        "did not keep the safety distance",
    ),
    "pillar with avoidance": (("--scene", "pillar", "--solver", "qp"), 0, "safety distance kept"),
    "too slow to track": (("--period", "2", "--duration", "10"), 3, "did not track"),
    "too fast a line": (("--trajectory", "FAST", "--duration", "8"), 3, "broke its limits (wheel speed"),
}


@pytest.mark.parametrize("case", list(VERDICT_CASES))
def test_the_verdict_line_the_summary_and_the_exit_status_agree(case, tmp_path, capsys, fast_line):
    args, expected_status, phrase = VERDICT_CASES[case]
    args = [str(fast_line) if a == "FAST" else a for a in args]
    status, summary, _, out = _run(tmp_path, capsys, *args)
    line = next(line for line in out.splitlines() if line.startswith("verdict:"))
    assert status == expected_status == summary["verdict"]["exit_status"]
    assert line == summary["verdict"]["line"] and phrase in line
    assert int(re.search(r"exit status (\d+)\)$", line).group(1)) == status


def test_the_verdict_of_a_stopped_or_interrupted_run():
    base = {"final_error": {"x": 0.0}, "parameters": {"task": {"labels": ["x"], "units": ["m"]}}}
    assert verdict({**base, "status": "stopped"})["exit_status"] == 1
    assert verdict({**base, "status": "interrupted"})["exit_status"] == 130
    collisions = {"a": {"kept": False, "min_distance": 0.01}}
    outcome = verdict({**base, "status": "completed", "collisions": collisions})
    assert outcome["exit_status"] == 3 and "did not keep the safety distance (a 0.01 m)" in outcome["line"]
