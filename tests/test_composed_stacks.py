"""The object tasks on the compiled loop (issue 22): a task stack of the formation and the grasp tasks
(dualmm.loop.task_stages) with its priority levels (dualmm.solvers._priority_kernels) runs as the
composed loop, and equals a plain Python loop written here from the public per-call API
(Configuration → task.compute → controller.step → plant.step; tests/by_hand.py) to 1e-12, the
per-call Configuration computing the tool frames with the compiled table as the composed loop does
(tests/seam_comparison.py). A singular task of the stack and a rank-deficient priority level stop
the compiled run with the error the per-call API raises, at the same step."""

from __future__ import annotations

import numpy as np
import pytest
from by_hand import TOLERANCE, assert_by_hand, by_hand, cli_inputs, kept_drivers, simulate_args
from seam_comparison import seams_on_the_compiled_kinematics

from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import SingularGraspError, SingularTaskError
from dualmm.kinematics.configuration import Configuration
from dualmm.loop import simulation
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.robots.loading import load_robot
from dualmm.solvers import DampedSolver
from dualmm.tasks import FormationTask, ObjectTwistTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory

DURATION = 2.0  # [s], 41 rows
FAR = "far.csv"

CASES = {
    "twist_min_norm_actuated": ["--task", "formation+twist"],
    "twist_min_norm_ideal": ["--task", "formation+twist", "--plant", "ideal"],
    "twist_weighted_euler": ["--task", "formation+twist", "--solver", "weighted", "--integrator", "euler"],
    "twist_formation_first": ["--task", "formation+twist", "--task-priorities", "formation"],
    "twist_damped_flat": ["--task", "formation+twist", "--solver", "damped", "--task-priorities", "flat"],
    "object_pose_min_norm_actuated": ["--robot", "youbot5", "--task", "object-pose"],
    "object_pose_min_norm_ideal": ["--robot", "youbot5", "--task", "object-pose", "--plant", "ideal"],
    "object_pose_flat_min_norm": ["--robot", "youbot5", "--task", "object-pose", "--task-priorities", "flat"],
    "object_pose_qp_actuated": ["--robot", "youbot5", "--task", "object-pose", "--solver", "qp"],
    "object_pose_qp_ideal": [
        "--robot", "youbot5", "--task", "object-pose", "--solver", "qp", "--plant", "ideal",
    ],
    # the grasp's level 0: σ_0 ≈ 0.015 along the run, below ε = 0.04: damped at every step
    "object_pose_damped_ideal": [
        "--robot", "youbot5", "--task", "object-pose", "--solver", "damped", "--plant", "ideal",
    ],
    "twist_qp_actuated": ["--task", "formation+twist", "--solver", "qp"],
    # d asked to 3 m in 1 s: the limits bind, level 0 relaxed, the levels solved by daqp
    "twist_qp_far": ["--task", "formation+twist", "--solver", "qp", "--trajectory", FAR],
}  # fmt: skip


def _far(folder):
    """A CSV formation trajectory from the youBot's home, d to 3 m at t = 1 s (the arms reach less)."""
    robot = load_robot()
    h0 = Formation(robot).coordinates(robot.home)
    far = h0.copy()
    far[3] = 3.0
    path = folder / FAR
    lines = ["t,x,y,z,d,theta,phi"] + [",".join(map(str, [t, *h])) for t, h in ((0.0, h0), (1.0, far))]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.mark.parametrize("name", list(CASES))
def test_a_stack_of_the_object_tasks_runs_compiled_as_the_plain_python_loop(name, monkeypatch, tmp_path):
    drivers = kept_drivers(monkeypatch)
    argv = [_far(tmp_path) if a == FAR else a for a in CASES[name]]
    robot, controller, trajectory, task, plant, q0, limits, args = cli_inputs(argv, DURATION)
    assert isinstance(task, TaskStack) and isinstance(plant, (IdealPlant, ActuatedPlant))
    result = simulate_args(robot, controller, trajectory, task, plant, q0, limits, args)
    (driver,) = drivers
    assert driver.compiled and driver.host_steps == 0 and result.status == "completed"
    stages = result.parameters["stages"]["compiled"]
    assert stages[3:5] == ["task stack", "formation task"]
    level_stage = {
        "qp": "prioritized qp (levels as equality rows)",
        "damped": "priority levels (damped lexicographic)",
    }.get(controller.solver.name, "priority levels (lexicographic)")
    assert (level_stage in stages) is (task.levels is not None)
    parameters = result.summary()["parameters"]  # the run's summary says so
    assert parameters["kinematics"] == "compiled" and parameters["stages"]["compiled"] == stages

    robot, controller, trajectory, task, plant, q0, limits, args = cli_inputs(argv, DURATION)
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    expected = by_hand(robot, controller, trajectory, plant, DURATION, task=task, limits=limits, q0=q0)
    if name == "twist_qp_far":  # the daqp levels ran, level 0 relaxed
        assert "relaxed" in set(expected[3])
    if name == "object_pose_damped_ideal":  # the grasp's level damped (σ_0 ≈ 0.015 < ε = 0.04)
        assert set(expected[3]) == {"damped"}
    assert_by_hand(result, expected, task=task)


def test_the_damped_levels_take_the_per_call_solvers_kernel_at_every_step(monkeypatch):
    """youbot5's object pose (the combination of CASES["object_pose_damped_ideal"]: the same
    generated loop) under DampedSolver(ε = 0.0155): the grasp's level 0 starts at σ_0 = 0.0150 < ε
    and rises above it within 2 s (0.0158 at 1.5 s), so the compiled stage takes the SVD levels'
    kernel, damped, then the regular levels' kernel, "ok", as the per-call solver does at each step:
    the loop by hand to 1e-12."""

    def assembled():
        robot, _, trajectory, task, plant, q0, limits, args = cli_inputs(
            CASES["object_pose_damped_ideal"], DURATION
        )
        controller = NumericalMethodsController(0.05, 0.9, DampedSolver(threshold=0.0155))
        return robot, controller, trajectory, task, plant, q0, limits, args

    drivers = kept_drivers(monkeypatch)
    result = simulate_args(*assembled())
    assert drivers[0].compiled and drivers[0].host_steps == 0 and result.status == "completed"
    assert "priority levels (damped lexicographic)" in result.parameters["stages"]["compiled"]
    robot, controller, trajectory, task, plant, q0, limits, _ = assembled()
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    expected = by_hand(robot, controller, trajectory, plant, DURATION, task=task, limits=limits, q0=q0)
    statuses = list(expected[3])
    assert (
        statuses[0] == "damped" and statuses[-1] == "ok" and statuses == sorted(statuses)
    )  # damped, then ok
    assert_by_hand(result, expected, task=task)


def _held_still(robot, task):
    """hd(t) = [the home formation, 0 …]: every row of ``task`` held (a constant), built without
    evaluating the task (which may be singular at home)."""
    start = np.concatenate([Formation(robot).coordinates(robot.home), np.zeros(task.dim - 6)])
    return FunctionTrajectory(
        "still", lambda t: np.tile(start, (t.shape[0], 1)), 1.0, dim=task.dim, angle_rows=task.angle_rows
    )


def _stopped(robot, task, monkeypatch, kinematics):
    """The still run of ``task`` from the home configuration: (result, its driver)."""
    drivers = kept_drivers(monkeypatch)
    result = simulation.simulate(
        robot, NumericalMethodsController(0.05, 0.9), _held_still(robot, task), duration=1.0, task=task,
        kinematics=kinematics, plant=IdealPlant(),
    )  # fmt: skip
    return result, drivers[-1]


@pytest.mark.parametrize(
    ("tasks", "priorities", "error"),
    [
        # the tools' y axes lie along the segment at the youBot's home: the twist about it is undefined
        (lambda robot: [FormationTask(robot), ObjectTwistTask(robot, axis="y")], None, SingularGraspError),
        # the same twist row twice, at levels 0 and 1: nothing left of level 1 in level 0's null space
        (
            lambda robot: [FormationTask(robot), ObjectTwistTask(robot), ObjectTwistTask(robot)],
            [0, 0, 1],
            SingularTaskError,
        ),
    ],
)
def test_a_singular_task_or_level_stops_the_compiled_run_with_the_per_call_error(
    tasks, priorities, error, monkeypatch
):
    robot = load_robot()
    task = TaskStack(tasks(robot), priorities)
    compiled, driver = _stopped(robot, task, monkeypatch, "auto")
    # a singular task stops before the state is recorded, a singular level after (as the host stages)
    assert driver.compiled and compiled.status == "stopped"
    assert len(compiled.t) == (0 if error is SingularGraspError else 1)
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    configuration = Configuration(robot, robot.home)
    with pytest.raises(error) as raised:  # the per-call API at the same state
        h, J = task.compute(configuration)
        hd = _held_still(robot, task).sample(np.array([0.0, 0.05]))
        NumericalMethodsController(0.05, 0.9).step(configuration, task, h, J, hd[0], hd[1], None)
    assert compiled.reason.endswith(str(raised.value))
    hosted, driver = _stopped(robot, task, monkeypatch, "pinocchio")  # the host stages, the same error
    assert not driver.compiled and hosted.status == "stopped" and hosted.reason == compiled.reason
    assert len(hosted.t) == len(compiled.t)


@pytest.mark.parametrize("solver", ["min_norm", "qp"])
def test_a_perturbed_stack_runs_compiled_as_its_host_stages(solver, monkeypatch):
    """Noise, a delay of 2 periods and (min_norm) a stuck joint on formation+twist: the compiled run
    (dualmm.loop.perturbation's stages after the stack's) equals the host stages' run on the same
    frames (the compiled table) to 1e-12."""
    argv = ["--task", "formation+twist", "--solver", solver, "--noise", "1e-3", "--delay-steps", "2"]
    argv += ["--stuck-joint", "arm1_joint2"] if solver == "min_norm" else []
    runs = {}
    for kinematics in ("compiled", "pinocchio"):
        robot, controller, trajectory, task, plant, q0, limits, args = cli_inputs(argv, DURATION)
        if kinematics == "pinocchio":
            seams_on_the_compiled_kinematics(robot, monkeypatch)
        runs[kinematics] = simulation.simulate(
            robot, controller, trajectory, q0=q0, duration=DURATION, task=task, plant=plant,
            limits=limits, noise=args.noise, delay_steps=args.delay_steps, stuck_joint=args.stuck_joint,
            seed=args.seed, kinematics=kinematics,
        )  # fmt: skip
    compiled, hosted = runs["compiled"], runs["pinocchio"]
    assert compiled.parameters["kinematics"] == "compiled" and hosted.parameters["kinematics"] == "pinocchio"
    np.testing.assert_array_equal(compiled.solver_status, hosted.solver_status)
    for name in ("q", "v", "h", "e"):
        np.testing.assert_allclose(getattr(compiled, name), getattr(hosted, name), rtol=0, atol=TOLERANCE)
