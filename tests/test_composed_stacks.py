"""The object tasks on the compiled loop (issue 22): a task stack of the formation and the grasp tasks
(dualmm.loop.task_stages) with its priority levels (dualmm.solvers._priority_kernels) runs as the
composed loop, and equals a plain Python loop written here from the public per-call API
(Configuration → task.compute → controller.step → plant.step) to 1e-12, the per-call Configuration
computing the tool frames with the compiled table as the composed loop does
(tests/seam_comparison.py). A singular task of the stack and a rank-deficient priority level stop
the compiled run with the error the per-call API raises, at the same step."""

from __future__ import annotations

import numpy as np
import pytest
from seam_comparison import seams_on_the_compiled_kinematics

from dualmm.cli import build_parser
from dualmm.cli.scenario import simulate_inputs
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import SingularGraspError, SingularTaskError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.loop import simulation
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.robots.loading import load_robot
from dualmm.tasks import FormationTask, ObjectTwistTask, TaskStack
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory

TOLERANCE = 1e-12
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
    "twist_qp_actuated": ["--task", "formation+twist", "--solver", "qp"],
    # d asked to 3 m in 1 s: the limits bind, level 0 relaxed, the levels solved by daqp
    "twist_qp_far": ["--task", "formation+twist", "--solver", "qp", "--trajectory", FAR],
}  # fmt: skip


def _kept_drivers(monkeypatch):
    """The drivers ``simulate`` composes, kept in a list."""
    drivers = []
    compose = simulation.compose

    def kept(**run):
        drivers.append(compose(**run))
        return drivers[-1]

    monkeypatch.setattr(simulation, "compose", kept)
    return drivers


def _assemble(argv):
    args = build_parser().parse_args(["simulate", *argv, "--duration", str(DURATION)])
    robot, controller, trajectory, task, plant, q0, limits = simulate_inputs(args)
    return robot, controller, trajectory, task, plant, q0, limits, args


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


def _plain_loop(robot, controller, trajectory, task, plant, q0, limits):
    """(q, v applied, h, statuses) of the closed loop stepped by hand from the per-call API (the
    limits' bounds for a controller that uses them, each limit told the applied v)."""
    period = controller.period
    rows = round(DURATION / period) + 1
    hd = trajectory.sample(np.arange(rows + 1) * period)
    controller.follow_plant(plant.integrator)
    limits = (default_limits(robot) if limits is None else limits) if controller.uses_limits else []
    plant.reset(robot, q0, period)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    q, Q, V, H, statuses = q0.copy(), [], [], [], []
    for k in range(rows):
        configuration = Configuration(robot, q)
        h, J = task.compute(configuration)
        bounds = None
        if limits:
            bounds = VelocityBounds.combine([limit.compute(configuration, period) for limit in limits])
        solution = controller.step(configuration, task, h, J, hd[k], hd[k + 1], bounds)
        Q.append(q.copy())
        H.append(h)
        statuses.append(solution.status)
        q, v = plant.step(q.copy(), solution.v.copy(), period)
        V.append(v)
        for limit in limits:
            limit.update(v)
    return np.array(Q), np.array(V), np.array(H), np.array(statuses)


@pytest.mark.parametrize("name", list(CASES))
def test_a_stack_of_the_object_tasks_runs_compiled_as_the_plain_python_loop(name, monkeypatch, tmp_path):
    drivers = _kept_drivers(monkeypatch)
    argv = [_far(tmp_path) if a == FAR else a for a in CASES[name]]
    robot, controller, trajectory, task, plant, q0, limits, args = _assemble(argv)
    assert isinstance(task, TaskStack) and isinstance(plant, (IdealPlant, ActuatedPlant))
    result = simulation.simulate(
        robot, controller, trajectory, q0=q0, duration=DURATION, task=task, integrator=args.integrator,
        plant=plant, limits=limits,
    )  # fmt: skip
    (driver,) = drivers
    assert driver.compiled and driver.host_steps == 0 and result.status == "completed"
    stages = result.parameters["stages"]["compiled"]
    assert stages[3:5] == ["task stack", "formation task"]
    qp = "prioritized qp (levels as equality rows)"
    assert ((qp if controller.uses_limits else "priority levels (lexicographic)") in stages) is (
        task.levels is not None
    )

    robot, controller, trajectory, task, plant, q0, limits, args = _assemble(argv)
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    Q, V, H, statuses = _plain_loop(robot, controller, trajectory, task, plant, q0, limits)
    if name == "twist_qp_far":  # the daqp levels ran, level 0 relaxed
        assert "relaxed" in set(statuses)
    np.testing.assert_array_equal(result.solver_status, statuses)
    np.testing.assert_allclose(result.q, Q, rtol=0, atol=TOLERANCE, err_msg="q")
    np.testing.assert_allclose(result.v, V, rtol=0, atol=TOLERANCE, err_msg="v")
    np.testing.assert_allclose(task.difference(result.h, H), 0.0, rtol=0, atol=TOLERANCE, err_msg="h")
    np.testing.assert_allclose(result.e, task.difference(result.hd, H), rtol=0, atol=TOLERANCE, err_msg="e")


def _held_still(robot, task):
    """hd(t) = [the home formation, 0 …]: every row of ``task`` held (a constant), built without
    evaluating the task (which may be singular at home)."""
    start = np.concatenate([Formation(robot).coordinates(robot.home), np.zeros(task.dim - 6)])
    return FunctionTrajectory(
        "still", lambda t: np.tile(start, (t.shape[0], 1)), 1.0, dim=task.dim, angle_rows=task.angle_rows
    )


def _stopped(robot, task, monkeypatch, kinematics):
    """The still run of ``task`` from the home configuration: (result, its driver)."""
    drivers = _kept_drivers(monkeypatch)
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
        robot, controller, trajectory, task, plant, q0, limits, args = _assemble(argv)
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
