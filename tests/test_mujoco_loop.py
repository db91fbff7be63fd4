"""The closed loop on the MuJoCo plant: simulate(plant=...), the CLI's --plant mujoco, its records,
summary, figures and replay; the paper scenario's tracking and internal stress under both grasps."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import dualmm
from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import SingularTaskError
from dualmm.kinematics.configuration import Configuration, tool_positions
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant, internal_peaks
from dualmm.plots import plot_actuator_torques, plot_internal_wrench, plot_plant_comparison
from dualmm.results.plant_comparison import plant_comparison
from dualmm.results.result import Result
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.home import task_home
from dualmm.robots.loading import load_robot
from dualmm.tasks import FormationTask, named_task
from dualmm.tasks.formation import Formation
from dualmm.trajectories import load_trajectory

ROOT = Path(dualmm.__file__).resolve().parent.parent
PERIOD = 0.05
SETTLED = 33.0  # [s]: the paper trajectory ends at rest at 30 s; the runs below go to 35 s

try:
    import mujoco  # noqa: F401

    HAS_MUJOCO = True
except ImportError:
    HAS_MUJOCO = False
needs_mujoco = pytest.mark.skipif(not HAS_MUJOCO, reason="needs the mujoco extra")


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def paper_run(robot, grasp, duration=35.0, solver="qp", task="formation", refine=0):
    """The paper scenario on MuJoCo; ``task`` a name of :data:`dualmm.tasks.NAMED_TASKS` (the rows
    beyond the formation held at the start: the grasp is kept)."""
    from dualmm.plants import MujocoPlant

    controller = NumericalMethodsController(PERIOD, 0.9, solver=solver, refine=refine)
    start = task_home(robot, task)  # the 5-DOF youBot's object pose: away from its singular set
    trajectory = load_trajectory("paper", Formation(robot).coordinates(start))
    held = named_task(task, robot, Configuration(robot, start))
    return simulate(
        robot, controller, trajectory, q0=start, duration=duration, task=held, plant=MujocoPlant(grasp=grasp)
    )


@pytest.fixture(scope="module")
def weld_run(robot):
    return paper_run(robot, "weld")


@pytest.fixture(scope="module")
def connect_run(robot):
    return paper_run(robot, "connect")


def settled(result):
    """(largest position error [m], largest |e_d| [m]) once the trajectory has come to rest."""
    rows = result.t >= SETTLED
    return np.linalg.norm(result.e[rows, :3], axis=1).max(), np.abs(result.e[rows, 3]).max()


# --- the loop and its records ------------------------------------------------------------------


@needs_mujoco
def test_simulate_on_mujoco_records_one_row_per_state_and_saves_them(robot, tmp_path):
    from dualmm.plants import MujocoPlant

    plant = MujocoPlant(grasp="connect")
    controller = NumericalMethodsController(PERIOD, 0.9, solver="qp")
    trajectory = load_trajectory("paper", Formation(robot).coordinates(robot.home))
    result = simulate(robot, controller, trajectory, duration=1.0, plant=plant)
    assert result.completed and len(result.t) == 21
    for name, series in result.extras.items():
        assert len(series) == 21, name
    # the loop's q is the plant's state: the object's recorded pose follows the tools at every row
    grasp_mid = np.array([0.5 * sum(tool_positions(robot, q)) for q in result.q])
    np.testing.assert_allclose(result.extras["object_position"], grasp_mid, atol=2e-4)
    # v is the velocity MuJoCo applied: it integrates row to row to the recorded q
    for k in (0, 7, 19):
        q_next = pin.integrate(robot.model, result.q[k], result.v[k] * PERIOD)
        np.testing.assert_allclose(q_next, result.q[k + 1], atol=1e-12)
    loaded = Result.load(result.save(tmp_path / "result.npz"))
    for name in ("internal_force", "internal_moment"):
        assert loaded.extras[name].shape == (21, 3)
        np.testing.assert_array_equal(loaded.extras[name], result.extras[name])
    internal = loaded.summary()["internal"]
    force = np.linalg.norm(result.extras["internal_force"], axis=1)
    assert internal["peak_force"] == pytest.approx(force.max())
    assert internal["peak_moment"] == pytest.approx(
        np.linalg.norm(result.extras["internal_moment"], axis=1).max()
    )


def test_internal_peaks_are_the_largest_norms_and_signed_extremes():
    t = np.array([0.0, 0.5, 1.0])
    extras = {
        "internal_force": np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [1.0, 0.0, 0.0]]),
        "internal_moment": np.array([[0.0, 0.1, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -0.3]]),
        "internal_squeeze": np.array([0.5, -2.0, 1.0]),
        "internal_twist": np.array([0.1, 0.0, -0.3]),
    }
    peaks = internal_peaks(extras, t)
    assert peaks["peak_force"] == 5.0 and peaks["peak_force_time"] == 0.5
    assert peaks["peak_moment"] == pytest.approx(0.3) and peaks["peak_moment_time"] == 1.0
    assert peaks["peak_squeeze"] == -2.0 and peaks["peak_twist"] == -0.3
    assert peaks["peak_shear"] is None and peaks["peak_bending"] is None
    assert internal_peaks({"internal_force": extras["internal_force"]}, t) is None


class _CountingPlant(IdealPlant):
    """An ideal plant that records one row per state (row 0 at reset), like the MuJoCo plant."""

    def reset(self, robot, q0, period):
        super().reset(robot, q0, period)
        self.rows = [q0[0]]

    def step(self, q, v_command, period):
        q_next, v = super().step(q, v_command, period)
        self.rows.append(q_next[0])
        return q_next, v

    def records(self):
        return {"x": np.array(self.rows)}


class _FailingAt(FormationTask):
    """The formation, singular from the ``fail_at``-th evaluation on (after the plant stepped)."""

    def __init__(self, robot, fail_at):
        super().__init__(robot)
        self.calls, self.fail_at = 0, fail_at

    def compute(self, configuration):
        self.calls += 1
        if self.calls > self.fail_at:
            raise SingularTaskError("stop here")
        return super().compute(configuration)


def test_a_run_stopped_after_a_plant_step_keeps_the_plant_records_aligned_with_its_rows(robot):
    controller = NumericalMethodsController(PERIOD, 0.9)
    trajectory = load_trajectory("paper", Formation(robot).coordinates(robot.home))
    result = simulate(
        robot, controller, trajectory, duration=1.0, task=_FailingAt(robot, 5), plant=_CountingPlant()
    )
    assert result.status == "stopped" and len(result.t) == 5
    np.testing.assert_array_equal(result.extras["x"], result.q[:, 0])  # the plant had 6 rows


# --- the paper scenario ------------------------------------------------------------------------


@needs_mujoco
def test_rigid_grasp_paper_scenario_settles_within_5_mm_and_holds_d_within_2_mm(weld_run):
    assert weld_run.completed
    position, distance = settled(weld_run)
    assert position <= 5e-3  # measured 2.1 mm
    assert np.abs(weld_run.e[:, 3]).max() <= 2e-3 and distance <= 2e-3  # measured 0.01 mm


@needs_mujoco
def test_the_formation_task_alone_fights_the_rigid_grasp(weld_run, connect_run):
    """The formation leaves the tools' relative orientation free: a weld resists it (issue 16's
    motivation for the relative-orientation task); the point grasp does not."""
    weld, connect = weld_run.summary()["internal"], connect_run.summary()["internal"]
    assert weld["peak_force"] > 20.0 and weld["peak_moment"] > 2.0  # measured 45.7 N, 5.8 N·m
    assert connect["peak_force"] < 1.0 and connect["peak_moment"] < 1e-6  # 0.16 N; no moment
    assert connect["peak_force"] < 0.05 * weld["peak_force"]


@needs_mujoco
def test_point_grasp_paper_scenario_tracks_within_5_mm_under_5_n(connect_run):
    assert connect_run.completed
    position, distance = settled(connect_run)
    assert position <= 5e-3 and distance <= 2e-3  # measured 0.3 µm, 0.3 µm
    assert connect_run.summary()["internal"]["peak_force"] <= 5.0


@pytest.fixture(scope="module")
def youbot5():
    return load_robot(YOUBOT5_URDF)


@needs_mujoco
@pytest.mark.parametrize("refine", [0, 2])
def test_rigid_grasp_paper_scenario_holding_the_object_pose_meets_the_stress_bounds(youbot5, refine):
    """Issue 16 on the 5-DOF youBot, weld + qp, the formation stacked with the object-pose task
    (the tools' relative pose held at the start grasp: ``--task object-pose``)."""
    run = paper_run(youbot5, "weld", task="object-pose", refine=refine)
    assert run.completed
    position, distance = settled(run)
    assert position <= 5e-3  # measured 50 nm with refine 0 and 2 (from the object pose's start)
    assert np.abs(run.e[:, 3]).max() <= 2e-3 and distance <= 2e-3  # measured 7.5 nm (refine 0)
    internal = run.summary()["internal"]
    assert internal["peak_force"] <= 5.0  # measured 0.53 N (refine 0), 0.54 N (2): the first step
    assert internal["peak_moment"] <= 0.5  # measured 0.015 N·m (refine 0), 0.014 N·m (2)


@needs_mujoco
def test_without_the_object_pose_rows_the_rigid_grasp_of_the_youbot5_is_stressed_and_drifts(youbot5):
    """The same run with the formation alone: the figures issue 16 asks to report without the task."""
    run = paper_run(youbot5, "weld")
    internal = run.summary()["internal"]
    assert internal["peak_force"] > 20.0 and internal["peak_moment"] > 2.0  # measured 53.5 N, 4.6 N·m
    assert settled(run)[0] > 20e-3  # measured 77 mm: the arms saturate against the weld


# --- the command line ----------------------------------------------------------------------


@needs_mujoco
def test_cli_plant_mujoco_writes_the_internal_wrench_its_figures_and_a_replay(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["simulate", "--plant", "mujoco", "--grasp", "connect", "--object-mass", "0.3"]
    status = main([*args, "--duration", "1", "--solver", "qp", "--out", str(out)])
    assert status == 0
    stdout = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    internal = summary["internal"]
    assert f"internal wrench: peak force {internal['peak_force']:.3g} N" in stdout
    assert f"peak moment {internal['peak_moment']:.3g} N·m" in stdout
    assert {"peak_squeeze", "peak_twist"} <= set(internal)
    with np.load(out / "result.npz") as archive:
        assert archive["internal_force"].shape == archive["internal_moment"].shape == (21, 3)
    assert "MujocoPlant" in summary["parameters"]["plant"]
    for name in ("internal_wrench.png", "actuator_torques.png", "replay.html"):
        assert (out / name).stat().st_size > 10_000


def test_cli_grasp_options_need_the_mujoco_plant(tmp_path, capsys):
    status = main(["simulate", "--grasp", "weld", "--out", str(tmp_path)])
    assert status == 2
    assert "--grasp: only for --plant mujoco" in capsys.readouterr().err


def test_cli_plant_mujoco_without_the_extra_exits_2_with_the_install_line(tmp_path):
    script = (
        "import sys; sys.modules['mujoco'] = None\n"  # what an environment without the package sees
        "from dualmm.cli import main\n"
        f"sys.exit(main(['simulate', '--plant', 'mujoco', '--out', {str(tmp_path / 'out')!r}]))\n"
    )
    process = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert process.returncode == 2
    assert process.stderr.strip() == (
        "dualmm: error: the MuJoCo plant needs the 'mujoco' package: pip install 'dualmm[mujoco]'"
    )
    assert not (tmp_path / "out").exists()  # nothing written


# --- figures and replay --------------------------------------------------------------------


def fake_records(robot, steps=5):
    t = np.arange(steps) * PERIOD
    rng = np.random.default_rng(3)
    extras = {
        "internal_force": rng.normal(size=(steps, 3)),
        "internal_moment": rng.normal(size=(steps, 3)),
        "internal_squeeze": rng.normal(size=steps),
        "actuator_torque": rng.normal(size=(steps, robot.nv)),
    }
    return SimpleNamespace(t=t, extras=extras)


def test_internal_wrench_figure_draws_the_components_and_the_norms(robot):
    run = fake_records(robot)
    ax_force, ax_moment = plot_internal_wrench(run).axes
    for ax, name in ((ax_force, "internal_force"), (ax_moment, "internal_moment")):
        lines = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
        symbol = name[len("internal_")]
        np.testing.assert_allclose(lines[f"${symbol}_{{I,y}}$"], run.extras[name][:, 1])
        np.testing.assert_allclose(lines[f"$\\|{symbol}_I\\|$"], np.linalg.norm(run.extras[name], axis=1))
    assert "squeeze" in {line.get_label() for line in ax_force.get_lines()}
    assert "twist" not in {line.get_label() for line in ax_moment.get_lines()}  # not recorded


def test_actuator_torque_figure_draws_each_arm_joint_with_its_limit(robot):
    run = fake_records(robot)
    axes = plot_actuator_torques(run, robot).axes
    for ax, indices in zip(axes, robot.arm_velocity_indices):
        curves = [line for line in ax.get_lines() if len(line.get_xdata()) == len(run.t)]
        for line, index in zip(curves, indices):
            np.testing.assert_allclose(line.get_ydata(), run.extras["actuator_torque"][:, index])
        limits = {abs(line.get_ydata()[0]) for line in ax.get_lines() if len(line.get_xdata()) == 2}
        assert limits == set(robot.model.effortLimit[indices])


def test_replay_draws_the_bar_at_the_pose_the_plant_recorded(robot):
    from dualmm.viewer import Visualizer

    steps = 4
    q = np.tile(robot.home, (steps, 1))
    h = np.tile(Formation(robot).coordinates(robot.home), (steps, 1))
    angles = np.linspace(0.0, 0.3, steps)  # a twist about world x
    quaternions = np.column_stack([np.cos(angles / 2), np.sin(angles / 2), np.zeros(steps), np.zeros(steps)])
    positions = np.array([[0.1 * k, 0.0, 0.4] for k in range(steps)])
    run = SimpleNamespace(
        t=np.arange(steps) * PERIOD,
        q=q,
        h=h,
        hd=h,
        extras={"object_position": positions, "object_quaternion": quaternions},
    )
    with Visualizer(robot) as viz:
        animation = viz.record(run, max_frames=steps)
    clips = {str(path.lower()): clip for path, clip in animation.clips.items()}
    tracks = clips["/meshcat/dualmm/carried"].tracks
    for k in range(steps):
        np.testing.assert_allclose(tracks["position"].values[k], positions[k], atol=1e-12)
        x, y, z, w = tracks["quaternion"].values[k]
        np.testing.assert_allclose(
            pin.Quaternion(w, x, y, z).toRotationMatrix(), pin.utils.rotate("x", angles[k]), atol=1e-9
        )


def test_plant_comparison_measures_each_run_and_skips_the_wrench_of_a_kinematic_one():
    t = np.array([0.0, 1.0, 2.0])
    e = np.zeros((3, 6))
    e[:, 0], e[:, 3] = [0.03, 0.004, 0.001], [0.0, -0.002, 0.0]
    physics = SimpleNamespace(
        t=t, e=e, extras={"internal_force": np.eye(3) * 2.0, "internal_moment": np.eye(3)}
    )
    kinematic = SimpleNamespace(t=t, e=e * 0.5, extras={})
    table = plant_comparison({"mujoco": physics, "ideal": kinematic}, settled_after=1.0)
    assert table["mujoco"] == {
        "max_position_error": 0.03,
        "settled_position_error": 0.004,
        "max_distance_error": 0.002,
        "peak_force": 2.0,
        "peak_moment": 1.0,
    }
    assert table["ideal"]["settled_position_error"] == 0.002 and table["ideal"]["peak_force"] is None
    axes = plot_plant_comparison({"mujoco": physics, "ideal": kinematic}).axes
    assert [len(ax.get_lines()) for ax in axes] == [2, 1, 1]
