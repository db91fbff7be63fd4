"""The closed loop: convergence, O(T0²) tracking, integrators, limits under qp, perturbations, records."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import (
    InvalidArrayError,
    InvalidParameterError,
    ResultFileError,
    SingularTaskError,
    UnknownJointError,
)
from dualmm.kinematics.configuration import tool_positions
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, HALTED, simulate
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.results.result import ARRAYS, Result
from dualmm.tasks.formation import Formation, task_difference
from dualmm.trajectories import SampledTrajectory, circle, line, paper

LIMIT_TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def h0(robot):
    return Formation(robot).coordinates(robot.home)


@pytest.fixture(scope="module")
def paper_run(robot, h0):
    """The paper's scenario: paper trajectory, T0 = 0.05 s, W = 0.9, min_norm, the ideal plant
    (v_ref = v: the paper's law e(k+1) = W e(k) holds from the first period)."""
    return simulate(
        robot, NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS), paper(h0), plant=IdealPlant()
    )


def steady_state_error(robot, h0, period):
    """Largest |e| over the second half of a smooth circle started without error."""
    result = simulate(robot, NumericalMethodsController(period, 0.9), circle(h0, radius=0.2, period=20.0))
    return np.abs(result.e[len(result.t) // 2 :]).max()


def test_home_configuration_is_inside_the_limits_with_the_tools_about_30_cm_apart(robot, h0):
    lower, upper, _ = robot.joint_limits()
    joints = robot.joint_positions(robot.home)
    assert np.all(joints > lower) and np.all(joints < upper)
    assert 0.25 < h0[3] < 0.35


def test_default_scenario_converges_without_nan(paper_run):
    result = paper_run
    assert result.status == "completed" and result.reason == ""
    assert len(result.t) == 601 and result.t[-1] == pytest.approx(30.0)
    for name in ARRAYS[:-1]:
        assert np.all(np.isfinite(getattr(result, name))), name
    final = np.abs(result.e[-1])
    assert np.all(final[:4] < 1e-3)  # x, y, z, d [m]
    assert np.all(final[4:] < 1e-3)  # θ, φ [rad]
    assert np.abs(result.e[0]).max() > 0.01  # it started with an error to remove


def test_error_first_contracts_by_w_each_period(paper_run):
    # e(k+1) = W e(k) on the linearised plant (Eq. (12)-(14)); the real one follows closely
    # while the error is large compared to the O(T0²) residual.
    e = paper_run.e
    for row in (0, 1, 2, 4, 5):
        np.testing.assert_allclose(e[1:6, row] / e[:5, row], DEFAULT_GAINS, rtol=2e-2)


def test_recorded_series_are_consistent(robot, paper_run):
    result = paper_run
    formation = Formation(robot)
    for k in (0, 123, 600):
        np.testing.assert_allclose(result.h[k], formation.coordinates(result.q[k]), atol=1e-14)
        np.testing.assert_allclose(result.e[k], task_difference(result.hd[k], result.h[k]), atol=1e-15)
    np.testing.assert_allclose(
        result.q[1], robot.integrate(result.q[0], result.v[0], DEFAULT_PERIOD), atol=1e-15
    )
    # wheels from the mecanum formula of the youBot, written out independently
    R, k = 0.0475, 0.228 + 0.158
    u_l, u_m, omega = result.v[:, 0], result.v[:, 1], result.v[:, 2]
    expected = np.stack(
        [u_l - u_m - k * omega, u_l + u_m + k * omega, u_l + u_m - k * omega, u_l - u_m + k * omega]
    )
    np.testing.assert_allclose(result.wheels, expected.T / R, atol=1e-12)
    assert set(result.solver_status) == {"ok"}


def test_steady_state_tracking_error_is_second_order_in_the_period(robot, h0):
    errors = [steady_state_error(robot, h0, period) for period in (0.04, 0.02, 0.01)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.0) & (ratios < 5.0)), (errors, ratios)


def test_lie_and_euler_integrators_differ_by_first_order_in_the_period(robot, h0):
    differences = []
    for period in (0.04, 0.02, 0.01):
        controller = NumericalMethodsController(period, 0.9)
        trajectory = circle(h0, radius=0.2, period=20.0)
        lie = simulate(robot, controller, trajectory, integrator="lie")
        euler = simulate(robot, controller, trajectory, integrator="euler")
        assert lie.parameters["integrator"] == "lie" and euler.parameters["integrator"] == "euler"
        differences.append(np.abs(lie.q - euler.q).max())
    ratios = np.array(differences[:-1]) / np.array(differences[1:])
    assert differences[0] > 1e-7  # they do differ: the platform turns (ω ≠ 0)
    assert np.all((ratios > 1.6) & (ratios < 2.4)), (differences, ratios)


def test_lie_and_euler_agree_exactly_when_the_platform_does_not_turn(robot, h0):
    controller = NumericalMethodsController(0.04, 0.9)
    trajectory = circle(h0, radius=0.2, period=20.0)
    runs = [simulate(robot, controller, trajectory, integrator=m, stuck_joint=2) for m in ("lie", "euler")]
    assert np.all(runs[0].v[:, 2] == 0.0)  # ω held at 0
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-13)
    rng = np.random.default_rng(7)
    for _ in range(20):  # and the integrator itself, on random states
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        v[2] = 0.0
        np.testing.assert_allclose(
            robot.integrate(q, v, 0.05, "lie"), robot.integrate(q, v, 0.05, "euler"), rtol=0, atol=1e-15
        )


def assert_within_limits(robot, result):
    """Every step keeps joints inside their limits and every speed within its limit."""
    lower, upper, max_speed = robot.joint_limits()
    assert np.all(result.joints >= lower - LIMIT_TOLERANCE)
    assert np.all(result.joints <= upper + LIMIT_TOLERANCE)
    assert np.all(np.abs(result.v[:, 3:]) <= max_speed + LIMIT_TOLERANCE)
    assert np.all(np.abs(result.v[:, :3]) <= robot.platform_speed_limits + LIMIT_TOLERANCE)
    assert np.all(np.abs(result.wheels) <= 10.0 + LIMIT_TOLERANCE)


def test_qp_keeps_every_limit_on_a_trajectory_faster_than_the_platform(robot, h0):
    fast = line(h0, displacement=(1.5, 0.5, 0.0), speed=1.0)  # 1 m/s; the wheels allow 0.475 m/s
    result = simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), fast, duration=8.0)
    assert result.status == "completed"
    assert np.all(np.isfinite(result.e))
    assert_within_limits(robot, result)
    assert np.abs(result.wheels).max() > 10.0 - 1e-6  # the wheel limit was reached, and held
    assert "constrained" in set(result.solver_status)
    assert np.abs(result.e[-1]).max() < 1e-3  # and it catches up once the line ends
    unconstrained = simulate(robot, NumericalMethodsController(0.05, 0.9), fast, plant=IdealPlant())
    assert np.abs(unconstrained.wheels).max() > 15.0  # min_norm alone would break the limit


def test_qp_keeps_the_joint_limits_when_the_target_is_out_of_reach(robot, h0):
    upward = line(h0, displacement=(0.0, 0.0, 0.6), speed=0.3)  # above what the arms reach
    result = simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), upward)
    assert np.all(np.isfinite(result.e)) and result.status == "completed"
    assert_within_limits(robot, result)
    assert result.e[-1, 2] > 0.05  # the height cannot be reached


def test_solve_failure_stops_the_run_and_keeps_the_steps_before(robot, h0):
    class FailsAtStep:
        """A Controller (the protocol: period, uses_limits, step) failing after ``step`` calls."""

        def __init__(self, step):
            self.inner = NumericalMethodsController(0.05, 0.9)
            self.period, self.uses_limits = self.inner.period, False
            self.calls, self.fail_after = 0, step

        def step(self, *args):
            self.calls += 1
            if self.calls > self.fail_after:
                raise SingularTaskError("J is singular (test)")
            return self.inner.step(*args)

    result = simulate(robot, FailsAtStep(10), paper(h0), duration=2.0)
    assert result.status == "stopped"
    assert "step 10" in result.reason and "SingularTaskError" in result.reason
    assert len(result.t) == 11  # rows 0..9 complete, row 10: the state where it halted
    assert result.solver_status[-1] == HALTED and np.all(result.v_command[-1] == 0.0)
    # v's last row is applied: the actuators' answer to the halt (0) from the speed before
    halt = ActuatedPlant()
    halt.reset(robot, result.q[-1], 0.05)
    halt.continue_from(result.v[-2])
    np.testing.assert_array_equal(result.v[-1], halt.step(result.q[-1].copy(), np.zeros(robot.nv), 0.05)[1])
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.e))
    reference = simulate(
        robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=2.0, kinematics="pinocchio"
    )  # the loop of seams, as the failing controller's run
    np.testing.assert_array_equal(result.q, reference.q[:11])


def test_singular_formation_stops_the_run_without_nan(robot, h0):
    closing = h0.copy()
    closing[3] = 1e-8  # ask the tools to meet: the angles become undefined
    trajectory = SampledTrajectory([0.0, 5.0], [h0, closing])
    result = simulate(robot, NumericalMethodsController(0.05, 0.9), trajectory, duration=8.0)
    assert result.status == "stopped" and "SingularFormationError" in result.reason
    assert 0 < len(result.t) < 161
    for name in ARRAYS[:-1]:
        assert np.all(np.isfinite(getattr(result, name))), name


def test_measurement_noise_is_seeded_and_leaves_the_recorded_h_true(robot, h0):
    controller = NumericalMethodsController(0.05, 0.9)
    runs = [simulate(robot, controller, paper(h0), duration=3.0, noise=1e-3, seed=s) for s in (1, 1, 2)]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert np.abs(runs[0].q - runs[2].q).max() > 1e-6
    formation = Formation(robot)
    np.testing.assert_allclose(runs[0].h[-1], formation.coordinates(runs[0].q[-1]), atol=1e-14)
    clean = simulate(robot, controller, paper(h0), duration=3.0)
    noisy_error = np.abs(runs[0].e[-20:, :3]).max()
    assert 1e-5 < noisy_error < 1e-2  # perturbed, still bounded
    assert np.abs(clean.e[-20:, :3]).max() < noisy_error
    assert runs[0].parameters["perturbations"]["noise"] == [1e-3] * 6


def test_delay_feeds_the_controller_the_state_of_n_periods_ago(robot, h0):
    class Recorder(NumericalMethodsController):
        def step(self, configuration, task, value, jacobian, hd_now, hd_next, bounds):
            self.seen.append(np.array(value))
            return super().step(configuration, task, value, jacobian, hd_now, hd_next, bounds)

    controller = Recorder(0.05, 0.9)
    controller.seen = []
    result = simulate(robot, controller, paper(h0), duration=2.0, delay_steps=3)
    seen = np.array(controller.seen)
    np.testing.assert_array_equal(seen[3:], result.h[:-3])
    np.testing.assert_array_equal(seen[:3], np.tile(result.h[0], (3, 1)))


def test_stuck_joint_keeps_its_angle(robot, h0):
    result = simulate(
        robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=4.0, stuck_joint="arm1_joint2"
    )
    index = 3 + 1  # v = [u_l, u_m, ω, arm1 q1, arm1 q2, ...]
    assert np.all(result.v[:, index] == 0.0)
    np.testing.assert_allclose(result.joints[:, 1], result.joints[0, 1], atol=1e-15)
    assert np.abs(result.v[:, 3]).max() > 0.0
    assert np.abs(result.e[-1]).max() < 5e-3  # the other ten DOF still do the six-row task


def test_callback_sees_every_step(robot, h0):
    calls = []
    result = simulate(
        robot,
        NumericalMethodsController(0.05, 0.9),
        paper(h0),
        duration=1.0,
        callback=lambda *a: calls.append(a),
    )
    assert [c[0] for c in calls] == list(range(len(result.t)))
    np.testing.assert_array_equal(calls[5][2], result.q[5])
    assert calls[5][1] == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"integrator": "rk4"}, InvalidParameterError),
        ({"angles": "euler"}, InvalidParameterError),
        ({"duration": 0.0}, InvalidParameterError),
        ({"noise": -1.0}, InvalidParameterError),
        ({"noise": [0.1, 0.1]}, InvalidParameterError),
        ({"delay_steps": -1}, InvalidParameterError),
        ({"delay_steps": 1.5}, InvalidParameterError),
        ({"stuck_joint": "elbow"}, UnknownJointError),
        ({"stuck_joint": 11}, InvalidParameterError),
        ({"q0": np.zeros(11)}, InvalidArrayError),
    ],
)
def test_simulate_rejects_bad_arguments(robot, h0, kwargs, error):
    with pytest.raises(error):
        simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), **kwargs)


def test_result_round_trips_through_npz_and_summary_json(tmp_path, paper_run):
    path = paper_run.save(tmp_path / "run" / "result.npz")
    loaded = Result.load(path)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(paper_run, name))
    assert loaded.parameters == json.loads(json.dumps(paper_run.summary()["parameters"]))
    assert loaded.status == paper_run.status and loaded.wall_time == paper_run.wall_time
    assert loaded.summary() == paper_run.summary()
    summary = json.loads(paper_run.save_summary(tmp_path / "summary.json").read_text())
    assert summary["steps"] == 600 and summary["status"] == "completed"
    assert summary["parameters"]["solver"] == "min_norm" and summary["parameters"]["gains"] == [0.9] * 6
    assert summary["parameters"]["trajectory"]["name"] == "paper"
    np.testing.assert_allclose(summary["final_error"]["x"], abs(paper_run.e[-1, 0]))
    np.testing.assert_allclose(summary["max_error"]["phi"], np.abs(paper_run.e[:, 5]).max())
    np.testing.assert_allclose(summary["max_speed"]["wheel"], np.abs(paper_run.wheels).max())
    np.testing.assert_allclose(summary["margin"]["wheel_speed"], 10.0 - np.abs(paper_run.wheels).max())
    lower, upper, max_speed = (
        np.array(a)
        for a in (paper_run.limits["lower"], paper_run.limits["upper"], paper_run.limits["max_speed"])
    )
    j = paper_run.joints[:, 1]
    np.testing.assert_allclose(
        summary["margin"]["joint_position"]["arm1_joint2"], min((j - lower[1]).min(), (upper[1] - j).min())
    )
    np.testing.assert_allclose(
        summary["margin"]["joint_speed"]["arm2_joint4"], max_speed[7] - np.abs(paper_run.v[:, 10]).max()
    )
    assert summary["solver_status"] == {"ok": 601}


def test_result_load_refuses_other_files(tmp_path):
    with pytest.raises(ResultFileError, match="no result file"):
        Result.load(tmp_path / "none.npz")
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ResultFileError, match="not a dualmm result"):
        Result.load(other)


def test_robot_without_mecanum_base_reports_zero_wheel_speeds():
    from dualmm.robots.examples import load_example_robot

    pr2 = load_example_robot("pr2")  # a planar base without wheels
    assert pr2.base is None
    h0 = Formation(pr2).coordinates(pr2.home)
    result = simulate(pr2, NumericalMethodsController(0.05, 0.9), paper(h0), duration=1.0)
    assert result.status == "completed"
    assert result.wheels.shape == (21, 4) and np.all(result.wheels == 0.0)
    assert result.q.shape == (21, pr2.nq) and result.v.shape == (21, pr2.nv)
    summary = result.summary()
    assert summary["margin"]["wheel_speed"] is None and math.isfinite(summary["max_speed"]["u_l"])


# --- the seams: tasks of any dimension, limits under delay, plants, Ctrl-C, the file format ---------


@pytest.mark.parametrize("delay", [3, 10])
def test_qp_under_delay_keeps_the_joint_limits_at_the_predicted_configuration(robot, h0, delay):
    """A fast downward line drives an arm joint onto its limit; the delayed controller gets the
    limits at the configuration predicted by the commands sent since, so the joints hold."""
    downward = line(h0, displacement=(0.0, 0.0, -0.4), speed=0.3)
    controller = NumericalMethodsController(0.05, 0.9, solver="qp")
    result = simulate(robot, controller, downward, duration=6.0, delay_steps=delay)
    assert result.status == "completed"
    lower, upper, _ = robot.joint_limits()
    margin = np.minimum(result.joints - lower, upper - result.joints)
    assert margin.min() >= -LIMIT_TOLERANCE
    assert margin.min() < 1e-6  # the run does push a joint onto its limit


def test_a_three_row_task_flows_through_controller_simulate_result_and_plots(robot, tmp_path):
    from example_tasks import ToolPositionTask

    from dualmm.plots import save_figures
    from dualmm.trajectories import FunctionTrajectory

    task = ToolPositionTask()
    p0 = tool_positions(robot, robot.home)[0]
    target = FunctionTrajectory(
        "tool line",
        lambda t: p0 + np.outer(np.minimum(t, 2.0), [0.05, 0.02, -0.03]),
        4.0,
        dim=3,
        angle_rows=(),
    )
    for solver in ("min_norm", "qp"):
        result = simulate(robot, NumericalMethodsController(0.05, 0.9, solver=solver), target, task=task)
        assert result.status == "completed", result.reason
        assert result.h.shape == result.hd.shape == result.e.shape == (len(result.t), 3)
        np.testing.assert_allclose(result.h[-1], tool_positions(robot, result.q[-1])[0], atol=1e-15)
        assert np.abs(result.e[-1]).max() < 1e-4
        assert result.labels == ("px", "py", "pz")
        assert set(result.summary()["final_error"]) == {"px", "py", "pz"}
    loaded = Result.load(result.save(tmp_path / "result.npz"))
    assert loaded.labels == ("px", "py", "pz") and loaded.task["units"] == ["m", "m", "m"]
    np.testing.assert_array_equal(loaded.e, result.e)
    names = sorted(path.name for path in save_figures(loaded, robot, tmp_path / "figures"))
    assert names == [
        "arm_speeds.png",
        "grasp_stress.png",
        "platform_speeds.png",
        "task_errors.png",
        "wheel_speeds.png",
    ]


def test_a_stack_of_tasks_tracks_its_trajectory_with_its_angle_rows_wrapped(robot, h0):
    from example_tasks import HeadingTask

    from dualmm.tasks import FormationTask, TaskStack
    from dualmm.trajectories import FunctionTrajectory

    stack = TaskStack([FormationTask(robot), HeadingTask(robot.nv)])
    formation_path = circle(h0, radius=0.1, period=20.0)

    def desired(t):  # the formation on its circle, the platform turning across ±π
        return np.column_stack([formation_path.sample(t), 3.0 + 0.2 * t])

    target = FunctionTrajectory("stacked", desired, 6.0, dim=7, angle_rows=(4, 5, 6))
    q0 = robot.configuration(psi=3.0)
    # the ideal plant: what is tested is the wrapping, not how the actuators cope with the 3 rad start
    result = simulate(
        robot, NumericalMethodsController(0.05, 0.9), target, q0=q0, task=stack, plant=IdealPlant()
    )
    assert result.status == "completed", result.reason
    assert result.e.shape[1] == 7 and np.all(result.hd[:, 6] <= np.pi)
    assert np.abs(result.e[-1]).max() < 1e-3  # across the ±π cut: the heading's row is wrapped
    assert np.abs(np.diff(result.v[:, 2])).max() < 0.1  # no 2π/T0 kick where hd crosses π


def test_a_trajectory_of_another_dim_than_the_task_is_refused(robot, h0):
    from example_tasks import ToolPositionTask

    with pytest.raises(InvalidParameterError, match="6 rows but the task") as info:
        simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), task=ToolPositionTask())
    assert "3" in str(info.value)
    with pytest.raises(InvalidParameterError, match="gains has 6 values"):
        simulate(
            robot,
            NumericalMethodsController(0.05, [0.9] * 6),
            SampledTrajectory([0.0, 1.0], np.zeros((2, 3)), angle_rows=()),
            task=ToolPositionTask(),
        )


def test_ctrl_c_returns_the_run_so_far_marked_interrupted(robot, h0):
    class InterruptedAt(NumericalMethodsController):
        def step(self, *args):
            if len(self.calls) == 5:
                raise KeyboardInterrupt
            self.calls.append(1)
            return super().step(*args)

    controller = InterruptedAt(0.05, 0.9)
    controller.calls = []
    result = simulate(robot, controller, paper(h0), duration=2.0)
    assert result.status == "interrupted" and not result.completed
    assert "step 5" in result.reason and "KeyboardInterrupt" in result.reason
    assert len(result.t) == 6 and result.solver_status[-1] == HALTED
    reference = simulate(
        robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=2.0, kinematics="pinocchio"
    )  # the loop of seams, as the interrupted controller's run
    np.testing.assert_array_equal(result.q, reference.q[:6])


def test_a_plant_of_its_own_records_series_that_the_result_file_keeps(robot, h0, tmp_path):
    from dualmm.plants import IdealPlant

    class HalfSpeedPlant(IdealPlant):
        """Applies half the command, and records what was asked."""

        def reset(self, robot, q0, period):
            super().reset(robot, q0, period)
            self.asked = []

        def step(self, q, v_command, period):
            self.asked.append(v_command.copy())
            return super().step(q, 0.5 * v_command, period)

        def records(self):
            asked = np.array(self.asked + [np.zeros(self.robot.nv)])  # one row per recorded instant
            return {"v_command": asked}

    result = simulate(
        robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=2.0, plant=HalfSpeedPlant()
    )
    assert result.status == "completed"
    np.testing.assert_allclose(result.v[:-1], 0.5 * result.extras["v_command"][:-1], rtol=0, atol=0)
    loaded = Result.load(result.save(tmp_path / "result.npz"))
    np.testing.assert_array_equal(loaded.extras["v_command"], result.extras["v_command"])
    with np.load(tmp_path / "result.npz") as archive:
        assert "v_command" in archive.files  # under its own key
    result.extras["q"] = result.q
    with pytest.raises(InvalidParameterError, match="taken"):
        result.save(tmp_path / "clash.npz")


def test_version_1_result_files_still_load(tmp_path, paper_run):
    path = tmp_path / "old.npz"
    metadata = {
        "format": "dualmm.result/1",
        "parameters": {"period": 0.05},
        "limits": {},
        "status": "completed",
    }
    arrays = {name: np.asarray(getattr(paper_run, name)) for name in ARRAYS}
    np.savez_compressed(path, metadata=np.array(json.dumps(metadata)), **arrays)
    loaded = Result.load(path)
    assert loaded.labels == ("x", "y", "z", "d", "theta", "phi") and loaded.extras == {}
    np.testing.assert_array_equal(loaded.q, paper_run.q)
    assert set(loaded.summary()["final_error"]) == set(loaded.labels)


def test_simulate_refuses_components_of_the_wrong_kind(robot, h0):
    controller = NumericalMethodsController(0.05, 0.9)
    with pytest.raises(InvalidParameterError, match="Controller"):
        simulate(robot, object(), paper(h0))  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="Task"):
        simulate(robot, controller, paper(h0), task="formation")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="Plant"):
        simulate(robot, controller, paper(h0), plant="ideal")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="Limit"):
        simulate(robot, controller, paper(h0), limits=[None])  # type: ignore[list-item]
    with pytest.raises(InvalidParameterError, match="Trajectory"):
        simulate(robot, controller, h0)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("robot_name", "options", "solver_options"),
    [
        ("youbot", {}, {}),
        (
            "youbot",
            {"angles": "paper", "integrator": "euler"},
            {"solver": "weighted", "weights": [4.0] * 3 + [1.0] * 8},
        ),
        ("pr2", {}, {}),
    ],
)
def test_compiled_step_gives_the_loop_of_seams(robot, robot_name, options, solver_options):
    """The paper's loop composed into one compiled call is the loop of seams: same rows, the same
    values to 1e-12 (its kinematics are compiled, the seams' Pinocchio's: they differ at round-off)."""
    from dualmm.loop import compose
    from dualmm.plants import IdealPlant
    from dualmm.robots.examples import load_example_robot
    from dualmm.tasks import FormationTask, TaskStack

    robot = robot if robot_name == "youbot" else load_example_robot(robot_name)
    angles = options.get("angles", "spherical")
    h0 = Formation(robot, angles).coordinates(robot.home)
    controller = NumericalMethodsController(0.05, 0.9, **solver_options)
    task = FormationTask(robot, angles)
    assert compose.composable(task, controller, IdealPlant()) is not None
    # a stack of the formation composes too (issue 22); the seams' run: Pinocchio's host stages
    assert compose.composable(TaskStack([task]), controller, IdealPlant()) is not None
    compiled = simulate(robot, controller, paper(h0), duration=6.0, **options)
    seams = simulate(
        robot, controller, paper(h0), duration=6.0, task=TaskStack([task]), kinematics="pinocchio", **options
    )
    assert compiled.status == seams.status == "completed"
    for name in ("q", "v", "h", "e"):
        np.testing.assert_allclose(getattr(compiled, name), getattr(seams, name), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(compiled.solver_status, seams.solver_status)
    assert (compiled.parameters["kinematics"], seams.parameters["kinematics"]) == ("compiled", "pinocchio")


def test_compiled_step_stops_as_the_loop_of_seams_on_a_singular_jacobian(robot, h0):
    from dualmm.solvers import MinNormSolver
    from dualmm.tasks import FormationTask, TaskStack

    controller = NumericalMethodsController(0.05, 0.9, solver=MinNormSolver(singular_threshold=0.371))
    upward = line(h0, (0.0, 0.0, 0.3), speed=0.1)  # σ_min: 0.37107 at the start, 0.3709 after 2 s
    runs = [
        simulate(robot, controller, upward, duration=2.0, task=task)
        for task in (FormationTask(robot), TaskStack([FormationTask(robot)]))
    ]
    for result in runs:
        assert result.status == "stopped" and "SingularTaskError" in result.reason
    assert runs[0].reason.split(":")[:2] == runs[1].reason.split(":")[:2]  # the same step, the same error
    assert len(runs[0].t) == len(runs[1].t)
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-12)
    assert runs[0].solver_status[-1] == HALTED and len(runs[0].t) > 10  # σ_min falls below 0.371 late


def test_error_names_say_what_failed():
    """A result file that cannot be read is not a failed run; an unknown joint is an unknown frame
    too (every joint has a frame of its name), so ``except UnknownFrameError`` catches both."""
    from dualmm import errors

    assert not issubclass(errors.ResultFileError, errors.SimulationError)
    assert issubclass(errors.ResultFileError, errors.DualmmError)
    assert issubclass(errors.UnknownJointError, errors.UnknownFrameError)
    assert str(errors.UnknownJointError("unknown joint 'x'")) == "unknown joint 'x'"
