"""Honest runs (issue 13): the actuated plant, acceleration limits, and a report that names every
limit a run asked the robot to break."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.core.bounds import VelocityBounds
from dualmm.limits import default_limits
from dualmm.loop.simulation import simulate
from dualmm.model.actuators import NO_ACTUATOR_LIMITS
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.results.result import Result
from dualmm.robots.loading import load_robot
from dualmm.sweep import run_one
from dualmm.sweep.grid import SweepGrid
from dualmm.sweep.output import read_csv, write_csv
from dualmm.sweep.task import start_configuration, worker_robot
from dualmm.tasks.formation import Formation
from dualmm.trajectories import from_csv, line, paper

TOLERANCE = 1e-9
HARD_KINDS = ("joint_position", "joint_speed", "wheel_speed", "platform_speed")


@pytest.fixture(scope="module")
def h0(robot):
    return Formation(robot).coordinates(robot.home)


def _csv(path, rows):
    """A formation CSV (t, x, y, z, d, theta, phi) from (t, h) pairs."""
    lines = ["t,x,y,z,d,theta,phi"] + [",".join(repr(float(x)) for x in (t, *h)) for t, h in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def impossible_csv(tmp_path, h0):
    """The tools asked to move apart from d = 0.294 m to 3 m in 10 s: far past what the arms reach."""
    far = h0.copy()
    far[3] = 3.0
    return _csv(tmp_path / "far.csv", [(0.0, h0), (10.0, far)])


@pytest.fixture
def phi_zero_csv(tmp_path, h0):
    """φ = 0 where the robot has φ = π: a half turn of the object asked at once."""
    turned = h0.copy()
    turned[5] = 0.0
    return _csv(tmp_path / "phi0.csv", [(0.0, turned), (10.0, turned)])


def _simulate_cli(capsys, csv, out, *options):
    status = main(
        ["simulate", "--trajectory", str(csv), "--out", str(out), "--no-plots", "--no-html", *options]
    )
    captured = capsys.readouterr()
    return status, json.loads((out / "summary.json").read_text()), captured.out, captured.err


def assert_applied_within_limits(robot, result, acceleration=True):
    """Every period's applied velocity, and every recorded state, within every limit, to 1e-9."""
    lower, upper, max_speed = robot.joint_limits()
    assert np.all(result.joints >= lower - TOLERANCE) and np.all(result.joints <= upper + TOLERANCE)
    applied = result.v  # every row applied (the last: one more period from the final state)
    assert np.all(np.abs(applied[:, 3:]) <= max_speed + TOLERANCE)
    assert np.all(np.abs(applied[:, :3]) <= robot.platform_speed_limits + TOLERANCE)
    assert np.all(np.abs(robot.base.wheel_speeds(applied[:, :3])) <= robot.base.max_wheel_speed + TOLERANCE)
    if acceleration:
        change = np.abs(np.diff(np.vstack([np.zeros(robot.nv), applied]), axis=0))  # |v(k) − v(k−1)|
        a_joint = robot.actuators.joint_accelerations(robot.joint_names)
        assert np.all(change[:, 3:] <= a_joint * result.parameters["period"] + TOLERANCE)
        wheel_change = np.abs(
            robot.base.wheel_speeds(np.diff(np.vstack([np.zeros(3), applied[:, :3]]), axis=0))
        )
        assert np.all(
            wheel_change <= robot.actuators.wheel_acceleration * result.parameters["period"] + TOLERANCE
        )


# --- the report ----------------------------------------------------------------------------


def test_impossible_distance_csv_is_reported_as_breaking_its_limits_and_exits_3(
    tmp_path, capsys, impossible_csv
):
    status, summary, out, err = _simulate_cli(capsys, impossible_csv, tmp_path / "far")
    assert status == 3
    limits = summary["limits"]
    assert limits["respected"] is False
    for kind in ("joint_position", "joint_speed", "wheel_speed"):
        assert limits[kind]["respected"] is False
        assert limits[kind]["commanded"]["steps"] > 0 and limits[kind]["commanded"]["excess"] > 0
        assert f"warning: {kind.replace('_', ' ')}: commanded" in err
        assert limits[kind]["applied"]["steps"] == 0  # the actuated plant: the robot did not
    assert summary["verdict"] == {
        **summary["verdict"],
        "tracked": False,
        "respected": False,
        "exit_status": 3,
    }
    assert summary["final_error"]["d"] > 1.0  # the distance is not reached: the report says so
    assert "verdict: completed but did not track" in out and "joint position" in out
    # the ideal plant does what the command says: the report shows the motion breaking them too
    status, summary, _, err = _simulate_cli(
        capsys, impossible_csv, tmp_path / "far_ideal", "--plant", "ideal"
    )
    assert status == 3
    for kind in ("joint_position", "joint_speed", "wheel_speed"):
        assert summary["limits"][kind]["applied"]["steps"] > 0
    assert summary["limits"]["joint_position"]["applied"]["excess"] > 1.0  # radians past a stop


def test_phi_zero_csv_names_the_wheel_speed_limit_and_exits_3(tmp_path, capsys, phi_zero_csv):
    status, summary, _, err = _simulate_cli(capsys, phi_zero_csv, tmp_path / "phi0")
    assert status == 3
    wheel = summary["limits"]["wheel_speed"]
    assert wheel["respected"] is False and wheel["commanded"]["value"] > 10.0
    assert wheel["commanded"]["first_exceeded"] == 0.0 and wheel["applied"]["steps"] == 0
    warnings = [line for line in err.splitlines() if "warning:" in line]
    assert len({line.split(":")[2] for line in warnings}) == len(warnings)  # one line per kind
    assert any(line.startswith("dualmm: warning: wheel speed: commanded") for line in warnings)
    assert summary["verdict"]["tracked"] is True  # it tracks in the end, but asked what cannot be


def test_acceleration_saturation_warns_but_does_not_fail_the_default_run(tmp_path, capsys):
    status = main(["simulate", "--out", str(tmp_path / "paper"), "--no-plots", "--no-html"])
    captured = capsys.readouterr()
    summary = json.loads((tmp_path / "paper" / "summary.json").read_text())
    assert status == 0 and summary["limits"]["respected"] is True
    assert max(summary["final_error"].values()) <= 1e-8
    wheel = summary["limits"]["wheel_acceleration"]
    assert wheel["respected"] is False and wheel["applied"]["steps"] == 0  # saturated, held
    assert wheel["commanded"]["steps"] == 2 and wheel["commanded"]["first_exceeded"] == 0.0
    assert "warning: wheel acceleration (saturated by the actuators): commanded" in captured.err
    assert "verdict: ok" in captured.out


def test_a_payload_that_overloads_a_joint_fails_the_verdict_with_its_warning(tmp_path, capsys, robot):
    """1.2 kg on the paper path: arm1_joint4's static torque peaks above its 2 N·m (the margins
    recomputed here from the recorded q by JointTorqueLimit), so exit 3, the verdict and one warning
    line name the joint; without the payload the same check does not apply."""
    from dualmm.limits import JointTorqueLimit

    out = tmp_path / "heavy"
    status = main(["simulate", "--object-mass", "1.2", "--out", str(out), "--no-plots", "--no-html"])
    captured = capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    verdict = summary["verdict"]
    assert status == 3 == verdict["exit_status"]
    assert verdict["torques_held"] is False and verdict["tracked"] and verdict["respected"]
    with np.load(out / "result.npz") as archive:
        q = archive["q"]
    limit = JointTorqueLimit(robot, 1.2)
    peaks = np.abs(np.array([limit.static_torques(row) for row in q])).max(axis=0)
    over = {name for name, peak, cap in zip(limit.joint_names, peaks, limit.torque_limit) if peak > cap}
    assert set(verdict["overloaded"]) == over and "arm1_joint4" in over
    joint = summary["torque_margins"]["joints"]["arm1_joint4"]
    assert joint["peak"] == pytest.approx(peaks[limit.joint_names.index("arm1_joint4")], rel=1e-12)
    assert joint["unloaded_margin"] > 0.0 > joint["margin"]
    warnings = [line for line in captured.err.splitlines() if "overloaded its joints" in line]
    assert len(warnings) == 1 and warnings[0].startswith("dualmm: warning: ") and "arm1_joint4" in warnings[0]
    assert "overloaded its joints" in verdict["line"] and "(exit status 3)" in verdict["line"]
    assert main(["simulate", "--out", str(tmp_path / "none"), "--no-plots", "--no-html"]) == 0
    plain = json.loads((tmp_path / "none" / "summary.json").read_text())["verdict"]
    assert plain["torques_held"] is None


def test_the_torque_check_leaves_out_a_joint_its_own_weight_overloads_and_counts_sent_periods():
    """The verdict's rules on hand-made summaries: a joint over its limit without the payload too (a
    counterbalanced arm in the static model) is not the payload's overload; the grasp's relaxed steps
    are the periods whose command was sent (the priorities section), not every row's status."""
    from dualmm.results.verdict import check_warnings, verdict

    base = {"status": "completed", "final_error": {"x": 0.0}, "limits": {"respected": True}}
    joints = {
        "shoulder": {"limit": 30.0, "peak": 44.0, "margin": -14.0, "time": 1.0, "unloaded_margin": -13.0},
        "wrist": {"limit": 2.0, "peak": 2.5, "margin": -0.5, "time": 2.0, "unloaded_margin": 0.4},
    }
    heavy = verdict({**base, "torque_margins": {"payload": 1.0, "joints": joints}})
    assert heavy["torques_held"] is False and list(heavy["overloaded"]) == ["wrist"]
    assert check_warnings(heavy) == [
        "overloaded its joints (static torque with a 1 kg payload: wrist 2.5 > 2 N·m at t = 2 s)"
    ]
    only_own = verdict(
        {**base, "torque_margins": {"payload": 1.0, "joints": {"shoulder": joints["shoulder"]}}}
    )
    assert only_own["torques_held"] is True and only_own["exit_status"] == 0
    unloaded = {"payload": 0.0, "joints": {"wrist": {**joints["wrist"], "margin": -0.1}}}
    assert verdict({**base, "torque_margins": unloaded})["torques_held"] is None
    levels = {"parameters": {"task": {"levels": [[0], [1]]}}, "solver_status": {"relaxed": 7, "ok": 154}}
    sent = verdict({**base, **levels, "priorities": {"relaxed": {"level": 0, "steps": 6, "residual": 1e-3}}})
    assert sent["grasp_held"] is False and sent["relaxed_steps"] == 6
    assert "level 0 relaxed in 6 steps" in sent["line"]
    assert check_warnings(sent) == [sent["line"].split("but ", 1)[1].rsplit(" (exit", 1)[0]]


def test_a_run_that_overstresses_the_object_warns_as_it_fails(tmp_path, capsys):
    status = main(
        ["simulate", "--max-grasp-shear", "0.05", "--out", str(tmp_path / "o"), "--no-plots", "--no-html"]
    )
    captured = capsys.readouterr()
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert status == 3 and summary["verdict"]["within_stress"] is False
    warnings = [line for line in captured.err.splitlines() if "overstressed the object" in line]
    assert len(warnings) == 1 and "grasp shear" in warnings[0] and warnings[0].startswith("dualmm: warning: ")


# --- the actuated plant and the acceleration limits ----------------------------------------


def test_qp_with_acceleration_limits_never_applies_a_velocity_beyond_any_limit(robot, impossible_csv):
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    result = simulate(robot, controller, from_csv(impossible_csv))
    assert result.status == "completed"
    assert_applied_within_limits(robot, result)
    # and through the limits themselves, replayed with the applied velocities (stateful ones too)
    limits = default_limits(robot)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    from dualmm.kinematics.configuration import Configuration

    for k in range(len(result.t) - 1):
        bounds = VelocityBounds.combine(
            [limit.compute(Configuration(robot, result.q[k]), 0.05) for limit in limits]
        )
        assert bounds.violation(result.v[k]) <= TOLERANCE, k
        for limit in limits:
            limit.update(result.v[k])
    assert result.summary()["limits"]["respected"] is True  # the qp asks only what can be done


def test_actuated_min_norm_on_a_too_fast_line_keeps_the_limits_and_lets_the_error_grow(
    speed_limited_robot, h0
):
    robot = speed_limited_robot  # the speed saturation and the stops alone
    fast = line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0)  # 1 m/s; the wheels allow 0.475 m/s
    controller = NumericalMethodsController(0.05, 0.9)
    actuated = simulate(robot, controller, fast, duration=8.0, plant=ActuatedPlant())
    ideal = simulate(robot, controller, fast, duration=8.0, plant=IdealPlant())
    assert actuated.status == "completed"
    assert_applied_within_limits(robot, actuated, acceleration=False)
    assert np.abs(actuated.wheels[:-1]).max() == pytest.approx(10.0, abs=1e-9)  # saturated, held
    assert np.abs(ideal.wheels).max() > 15.0  # what the command asked (the ideal plant applies it)
    commanded_wheels = robot.base.wheel_speeds(actuated.v_command[:, :3])
    assert np.abs(commanded_wheels).max() > 15.0
    position_error = np.abs(actuated.e[:, :3]).max(axis=1)
    assert position_error.max() > 0.1 > 10 * np.abs(ideal.e[:, :3]).max()  # the error grows instead
    summary = actuated.summary()
    assert summary["limits"]["wheel_speed"]["applied"]["steps"] == 0
    assert summary["limits"]["wheel_speed"]["commanded"]["steps"] > 0 and not summary["limits"]["respected"]


def test_acceleration_limits_bound_every_change_of_speed_on_the_1_m_s_line(robot, h0):
    fast = line(h0, displacement=(3.0, 0.0, 0.0), speed=1.0)
    result = simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), fast, duration=8.0)
    assert result.status == "completed"
    assert_applied_within_limits(robot, result)  # every per-period change ≤ a·T0 + 1e-9, positions in
    change = np.abs(np.diff(result.v[:-1], axis=0))
    assert change[:, 3:].max() > 0.15 - 1e-6  # the arm limit a·T0 = 0.15 rad/s was reached
    assert np.abs(result.e[-1]).max() < 1e-2


def test_joint_acceleration_limit_lets_a_joint_brake_before_its_position_limit(robot, h0):
    """Arm 1's joint 2 driven onto its upper limit by a fast downward line under the qp: with
    a = 3 rad/s² the braking-distance rows stop it in time, so its speed never changes by more
    than a·T0 and its position never passes the limit."""
    downward = line(h0, displacement=(0.0, 0.0, -0.4), speed=0.3)
    result = simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), downward, duration=6.0)
    assert result.status == "completed"
    assert_applied_within_limits(robot, result)
    lower, upper, _ = robot.joint_limits()
    assert np.minimum(result.joints - lower, upper - result.joints).min() < 1e-3  # it came to a limit


# --- the default run -----------------------------------------------------------------------


def test_default_run_without_acceleration_limits_is_the_ideal_run_exactly(speed_limited_robot):
    robot = speed_limited_robot
    h0 = Formation(robot).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, 0.9)
    actuated = simulate(robot, controller, paper(h0), plant=ActuatedPlant())
    ideal = simulate(robot, controller, paper(h0), plant=IdealPlant())
    for name in ("q", "v", "h", "e"):
        np.testing.assert_allclose(getattr(actuated, name), getattr(ideal, name), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(actuated.v_command, actuated.v)  # nothing saturated
    summary = ideal.summary()  # the paper scenario reaches no limit
    assert summary["limits"]["respected"] is True
    for kind in HARD_KINDS:
        assert summary["limits"][kind]["commanded"]["excess"] < 0  # a margin left on every kind


def test_default_run_with_the_youbot_acceleration_limits_differs_only_in_its_first_periods(robot, h0):
    controller = NumericalMethodsController(0.05, 0.9)
    actuated = simulate(robot, controller, paper(h0))  # the default plant and the youBot's limits
    ideal = simulate(robot, controller, paper(h0), plant=IdealPlant())
    assert np.abs(actuated.e[-1]).max() <= 1e-8
    saturated = np.flatnonzero(np.any(actuated.v_command[:-1] != actuated.v[:-1], axis=1))
    np.testing.assert_array_equal(saturated, [0, 1])  # the wheels' step from rest: two periods
    difference = np.abs(actuated.e - ideal.e).max(axis=1)
    assert difference[0] == 0.0 and difference[2] > 1e-3  # the saturated start, 2 cm off
    assert difference[actuated.t >= 4.0].max() < 1e-6  # then it decays as 0.9^k
    assert difference[actuated.t >= 27.0].max() < 1e-9


# --- the sweep's verdict columns -----------------------------------------------------------


def test_sweep_csv_verdict_columns_agree_with_each_runs_summary(tmp_path, impossible_csv):
    grid = SweepGrid(
        gains=(0.9,), periods=(0.05,), solvers=("min_norm",), trajectories=("paper", str(impossible_csv)),
        duration=4.0,
    )  # fmt: skip
    specs = grid.runs()
    table = read_csv(write_csv([run_one(spec) for spec in specs], tmp_path / "sweep.csv"))
    robot = worker_robot()
    seen = set()
    for spec, row in zip(specs, table):
        h_home = Formation(robot).coordinates(robot.home)
        trajectory = paper(h_home) if spec.trajectory == "paper" else from_csv(spec.trajectory)
        result = simulate(
            robot,
            NumericalMethodsController(spec.period, spec.gain, solver=spec.solver),
            trajectory,
            q0=start_configuration(robot, spec),
            duration=spec.duration,
        )
        summary = result.summary()
        assert row["exit_status"] == summary["verdict"]["exit_status"]
        assert row["tracked"] is summary["verdict"]["tracked"]
        assert row["respected"] is summary["limits"]["respected"]
        for kind in (*HARD_KINDS, "joint_acceleration", "wheel_acceleration"):
            assert row[f"respected_{kind}"] is summary["limits"][kind]["respected"], kind
        seen.add(row["exit_status"])
    assert seen == {0, 3}  # the paper run passes, the impossible one does not


def test_robot_without_acceleration_limits_reports_none_and_loads_by_option():
    robot = load_robot(actuators=NO_ACTUATOR_LIMITS)
    h0 = Formation(robot).coordinates(robot.home)
    result = simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=1.0)
    limits = Result.summary(result)["limits"]
    assert limits["joint_acceleration"] == {
        "limited": False,
        "unit": "rad/s²",
        "commanded": None,
        "applied": None,
        "respected": True,
    }
    assert limits["wheel_acceleration"]["limited"] is False


# --- the figures and the replay's legend ----------------------------------------------------


def test_a_robot_without_mecanum_base_gets_no_wheel_figure_and_no_platform_box(tmp_path):
    from dualmm.plots import save_figures
    from dualmm.plots.paper import _skeleton
    from dualmm.robots.examples import load_example_robot

    pr2 = load_example_robot("pr2")
    h0 = Formation(pr2).coordinates(pr2.home)
    result = simulate(
        pr2, NumericalMethodsController(0.05, 0.9), line(h0, (0.1, 0.0, 0.0), 0.1), duration=1.0
    )
    names = {path.name for path in save_figures(result, pr2, tmp_path)}
    assert "wheel_speeds.png" not in names and "fig8_arm_speeds.png" in names
    assert _skeleton(pr2, pr2.home)["platform"] is None  # PR2's small base boxes are not a platform


def test_the_replay_legend_names_every_overlay_colour():
    from dualmm.viewer.legend import LEGEND, with_legend
    from dualmm.viewer.visualizer import COLORS

    assert set(LEGEND) == set(COLORS)
    page = with_legend("<html><body><div>scene</div></body></html>", COLORS)
    assert page.endswith("</body></html>") and page.count("background:#") == len(COLORS)
    for name, label in LEGEND.items():
        assert f"#{COLORS[name]:06x}" in page and label in page
