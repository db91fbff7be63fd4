"""The ``dualmm`` command: ``dualmm simulate`` runs an experiment and writes what it shows.

    dualmm simulate                        # the paper's Section 4 scenario, into out/
    dualmm simulate --trajectory circle --solver qp --out out/circle
    dualmm simulate --trajectory my_path.csv --period 0.01 --gains 0.8
    dualmm simulate --task formation+twist # hold the grasps' twist about the object too
    dualmm simulate --robot youbot5 --task object-pose --solver qp   # the full pose of both grasps
    dualmm view out/result.npz             # replay a saved run in Meshcat
    dualmm formation --robot my_robot.toml # h0 where the robot starts; --csv-template FILE
    dualmm sweep --gains 0.5,0.7,0.9       # a grid of runs on Dask (dualmm/sweep/)
    dualmm export out --rosbag2 out_bag    # the run as a rosbag2 (MCAP) log (dualmm/io/rosbag2.py)

Exit status (:data:`EXIT_STATUSES`): 0 success; 1 the run stopped early (a failed solve; its
results are still written); 2 bad arguments or input, reported as one ``dualmm: error: ...``
line on stderr; 3 the run completed but did not track (a final error above 1 cm or 0.05 rad),
broke a position or speed limit (:mod:`dualmm.results.verdict`) or, through a ``--scene``, did not keep
the safety distance (one ``dualmm: warning:`` line per cause); 4 an output file could not be
written (disk full, no permission, ...: one ``dualmm: error:`` line naming the file; the output
folder keeps the previous run's files, untouched); 130 interrupted by Ctrl-C (``simulate``
writes the steps done, marked ``interrupted``; ``sweep`` writes the runs finished).

The files of a run are written all at once (:class:`dualmm.core.atomic.OutputFolder`): the output
folder never mixes two runs, and ``manifest.json`` lists the files of the run that wrote it.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import numpy.typing as npt

from .control.controller import NumericalMethodsController
from .core.atomic import MANIFEST, OutputFolder, output_errors
from .core.run_limits import (
    MAX_DELAY_STEPS,
    MAX_NOISE_STD,
    MAX_REFINE,
    MAX_SEED,
    MIN_PERIOD,
    check_run_size,
    result_bytes,
)
from .errors import DualmmError, InvalidParameterError, OutputError
from .io.rosbag2_cli import (
    add_export_parser,
    add_rosbag2_option,
    add_xacro_arguments,
    write_rosbag2,
    xacro_args_from,
)
from .kinematics.configuration import Configuration
from .limits import CollisionAvoidanceLimit, Limit, default_limits
from .limits.collision_avoidance import DEFAULT_SAFETY_DISTANCE
from .loop.held_rows import task_trajectory
from .loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, simulate
from .model.robot import Robot
from .results.collision_run import collisions_kept, record_collisions
from .results.result import RESULT_MAX_BYTES, Result
from .results.verdict import format_verdict, limit_warnings
from .robots.bundled import BUNDLED_ROBOTS
from .robots.loading import load_robot, load_robot_from_spec
from .scene.carried_object import DEFAULT_OBJECT_RADIUS, CarriedObject
from .scene.obstacles import Scene, load_scene
from .solvers import SOLVERS
from .tasks import NAMED_TASKS, FormationTask, Task, named_task
from .tasks.formation import ANGLE_CONVENTIONS, FORMATION_LABELS, Formation
from .trajectories import LIBRARY, Trajectory, load_trajectory

__all__ = ["add_scenario_arguments", "build_parser", "format_summary", "main", "scenario_from_args"]

PROG = "dualmm"
EXAMPLE_ROBOT_NAMES = ("pr2", "baxter")

EXIT_OK, EXIT_STOPPED, EXIT_USAGE, EXIT_COLLISIONS, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
EXIT_STATUSES = {
    EXIT_OK: "success",
    EXIT_STOPPED: "the run stopped early (a failed solve; its results are written)",
    EXIT_USAGE: "bad arguments or input (one 'dualmm: error:' line on stderr)",
    EXIT_COLLISIONS: "the run completed but did not track (final |e| above 1 cm or 0.05 rad), broke a "
    "position or speed limit, or (--scene) did not keep the safety distance (one 'dualmm: warning:' line "
    "per cause)",
    EXIT_OUTPUT: "an output file could not be written (disk full, no permission, ...); the file is "
    "named and the output folder keeps the previous run's files",
    EXIT_INTERRUPTED: "interrupted by Ctrl-C (simulate writes the steps done, marked interrupted; "
    "sweep the runs finished)",
}
"""Every exit status of the ``dualmm`` command and what it means."""

EXIT_STATUS_HELP = "Exit status: " + "; ".join(f"{code} {text}" for code, text in EXIT_STATUSES.items()) + "."
"""The epilog of every ``--help``."""

SIMULATE_OUTPUTS = (
    "result.npz",
    "summary.json",
    "replay.html",
    "fig3_stroboscope.png",
    "fig4_paths.png",
    "fig5_position_errors.png",
    "fig6_shape_errors.png",
    "law_residual.png",
    "fig7_platform_speeds.png",
    "fig8_arm_speeds.png",
    "wheel_speeds.png",
    "task_errors.png",
    "platform_speeds.png",
    "arm_speeds.png",
    "internal_wrench.png",
    "actuator_torques.png",
)
"""Every file ``dualmm simulate`` may write (the figures are those of :data:`dualmm.plots.FIGURES`,
``GENERIC_FIGURES`` and ``PLANT_FIGURES``)."""


class UsageError(Exception):
    """A command-line mistake: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


# --- the scenario options, shared by simulate (and sweep) ------------------------------------


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options that describe an experiment: robot, trajectory, controller, integrator."""
    group = parser.add_argument_group("experiment")
    group.add_argument(
        "--trajectory",
        default="paper",
        metavar="NAME|FILE.csv",
        help=f"desired formation hd(t): a library trajectory ({', '.join(LIBRARY)}) starting from the "
        "home formation, or a CSV file with header t,x,y,z,d,theta,phi [s, m, m, m, m, rad, rad], "
        "interpolated by a cubic spline (default: paper, the Section 4 scenario)",
    )
    group.add_argument(
        "--duration",
        type=_positive,
        metavar="S",
        help="simulated time [s] (default: the trajectory's own length, 30 s for paper)",
    )
    group.add_argument(
        "--period",
        type=_period,
        default=DEFAULT_PERIOD,
        metavar="T0",
        help=f"control period T0 [s], at least {MIN_PERIOD:g} (default: {DEFAULT_PERIOD})",
    )
    group.add_argument(
        "--gains",
        type=_gains,
        default=DEFAULT_GAINS,
        metavar="W",
        help="diagonal of W in Eq. (10), each strictly in (0, 1): one value for all six task rows, or "
        f"six comma-separated values for x,y,z,d,theta,phi (default: {DEFAULT_GAINS}); the error "
        "shrinks by the factor w every period",
    )
    group.add_argument(
        "--solver",
        choices=tuple(SOLVERS),
        default="min_norm",
        help="velocity solver: min_norm (Eq. (11)), damped (least squares near singularities), weighted "
        "(weighted norm), qp (joint position, joint speed and wheel speed limits as constraints) "
        "(default: min_norm)",
    )
    group.add_argument(
        "--refine",
        type=_refine,
        default=0,
        metavar="N",
        help="Gauss-Newton corrections of each command on the robot's own kinematics, so that the law "
        "e(k+1) = W e(k) holds exactly instead of to O(T0^2); 2-3 reach round-off, each costs one more "
        "kinematics evaluation and solve; the prediction integrates as --integrator (default: 0, the "
        "paper's linearised step)",
    )
    group.add_argument(
        "--angles",
        choices=ANGLE_CONVENTIONS,
        default="spherical",
        help="formation angles: spherical (azimuth/elevation of the object, singular only when vertical) "
        "or paper (theta=atan2(rz,rx), phi=atan2(ry,rx)) (default: spherical)",
    )
    group.add_argument(
        "--integrator",
        choices=("lie", "euler"),
        default="lie",
        help="state update: lie (pinocchio.integrate, exact on SE(2)) or euler (the paper's forward Euler "
        "on Eq. (5)) (default: lie)",
    )
    add_robot_arguments(group)
    perturbations = parser.add_argument_group("perturbations (robustness studies)")
    perturbations.add_argument(
        "--noise",
        type=_noise,
        default=0.0,
        metavar="STD",
        help="standard deviation of Gaussian noise on the measured h [m for x,y,z,d; rad for theta,phi], "
        f"at most {MAX_NOISE_STD:g} (default: 0)",
    )
    perturbations.add_argument(
        "--delay-steps",
        type=_delay_steps,
        default=0,
        metavar="N",
        help=f"the controller sees the state of N periods ago, N ≤ {MAX_DELAY_STEPS} (default: 0)",
    )
    perturbations.add_argument(
        "--stuck-joint",
        metavar="JOINT",
        help="a joint (e.g. arm1_joint2) whose velocity is forced to 0 (default: none)",
    )
    perturbations.add_argument(
        "--seed", type=_seed, default=0, help=f"seed of the noise, 0 to {MAX_SEED} (default: 0)"
    )


def add_robot_arguments(group: Any) -> None:
    """The options that choose the robot and where it starts: --robot, --package-dir,
    --no-visuals, --q0."""
    group.add_argument(
        "--robot",
        default="youbot",
        metavar="youbot|youbot5|pr2|baxter|FILE.toml|FILE.urdf|FILE.xacro",
        help="the robot: the bundled dual-arm KUKA youBot (4-DOF arms, the paper's), youbot5 (the real "
        "5-DOF arms with the wrist roll, 13 DOF), PR2 or Baxter from example-robot-data on a planar base, a "
        "robot description file (TOML: the URDF with its tools, locked joints, home and base; see the "
        "README), or a URDF (or a xacro, expanded with --xacro-arg) whose tool frames are arm1_tool and "
        "arm2_tool (default: youbot)",
    )
    group.add_argument(
        "--package-path",
        "--package-dir",
        dest="package_dir",
        action="append",
        type=Path,
        default=[],
        metavar="DIR",
        help="with --robot FILE.urdf|.xacro|.toml: a ROS package, or a folder holding packages, where "
        "package:// meshes and $(find pkg) are looked up first (repeatable; then a robot file's "
        "package_paths, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH)",
    )
    add_xacro_arguments(group)
    group.add_argument(
        "--no-visuals",
        action="store_true",
        help="with --robot FILE.urdf: load the kinematics only (no mesh is read)",
    )
    group.add_argument(
        "--q0",
        metavar="NAME=VALUE,...|V1,...,Vnq",
        help="start configuration: joint values by name (and x, y [m], psi [rad] of the platform), the "
        "rest from the robot's home; or all nq numbers of q (default: the robot's home)",
    )


def scenario_from_args(args: argparse.Namespace) -> tuple[Robot, NumericalMethodsController, Trajectory]:
    """The robot, controller and trajectory the scenario options describe.

    Raises:
        DualmmError: a robot, trajectory file or parameter that cannot be used.
    """
    robot = robot_from_args(args)
    if getattr(args, "no_acceleration_limits", False):
        robot.actuators = robot.actuators.without_acceleration_limits()
    controller = NumericalMethodsController(args.period, args.gains, solver=args.solver, refine=args.refine)
    if Path(args.trajectory).is_dir():
        raise InvalidParameterError(
            f"--trajectory {args.trajectory!r} is a folder; expected a library trajectory "
            f"({', '.join(LIBRARY)}) or a CSV file"
        )
    start = start_from_args(args, robot)
    h0 = Formation(robot, args.angles).coordinates(start)
    task_name = getattr(args, "task", "formation")  # simulate's --task: rows beyond the formation held
    if task_name == "formation":
        trajectory = load_trajectory(args.trajectory, h0)
    else:
        configuration = Configuration(robot, start)
        task = named_task(task_name, robot, configuration, args.angles)
        trajectory = task_trajectory(args.trajectory, task, configuration)
    duration = trajectory.duration if args.duration is None else args.duration
    if args.period > duration:
        raise InvalidParameterError(
            f"--period {args.period:g} s is longer than the run ({duration:g} s); give a shorter period "
            "or a longer --duration"
        )
    if robot.spec is not None and robot.spec.base.get("kind") == "none" and args.solver != "qp":
        raise InvalidParameterError(
            f"{robot.name} has a fixed base (base kind 'none'): only --solver qp holds the platform still; "
            f"got --solver {args.solver}"
        )
    return robot, controller, trajectory


def robot_from_args(args: argparse.Namespace) -> Robot:
    """The robot of --robot (with --package-dir and --no-visuals for a URDF).

    Raises:
        DualmmError: an unknown name or a file that cannot be loaded.
    """
    spec, xacro_args = args.robot, xacro_args_from(args)
    if spec in BUNDLED_ROBOTS:
        return load_robot(BUNDLED_ROBOTS[spec][0])
    if spec in EXAMPLE_ROBOT_NAMES:
        from .robots.examples import load_example_robot

        return load_example_robot(spec)
    if spec.lower().endswith(".toml"):
        from .robots.robot_file import load_robot_file

        return load_robot_file(spec, package_dirs=args.package_dir, xacro_args=xacro_args)
    if not spec.lower().endswith((".urdf", ".xacro")):
        raise InvalidParameterError(
            f"--robot must be {', '.join([*BUNDLED_ROBOTS, *EXAMPLE_ROBOT_NAMES])}, a .toml robot file, a "
            ".urdf or a .xacro file; "
            f"got {spec!r}"
        )
    return load_robot(spec, package_dirs=args.package_dir, visuals=not args.no_visuals, xacro_args=xacro_args)


def start_from_args(args: argparse.Namespace, robot: Robot) -> npt.NDArray[np.float64]:
    """The start configuration q0 (nq,) of --q0, or the robot's home.

    Raises:
        InvalidParameterError: text that is neither NAME=VALUE pairs nor nq numbers.
        UnknownJointError: a joint name the robot does not have.
    """
    text = getattr(args, "q0", None)
    if not text:
        return robot.home
    parts = [part.strip() for part in text.split(",") if part.strip()]
    if all("=" not in part for part in parts):
        try:
            values = [float(part) for part in parts]
        except ValueError:
            raise InvalidParameterError(
                f"--q0 must be NAME=VALUE pairs or {robot.nq} numbers; got {text!r}"
            ) from None
        if len(values) != robot.nq:
            raise InvalidParameterError(f"--q0 must give all {robot.nq} numbers of q; got {len(values)}")
        return robot.check_configuration(values)
    pairs: dict[str, float] = {}
    for part in parts:
        name, _, value = part.partition("=")
        try:
            pairs[name.strip()] = float(value)
        except ValueError:
            raise InvalidParameterError(f"--q0: {part!r} is not NAME=VALUE with a number") from None
    home_x, home_y, home_psi, _, _ = robot.split(robot.home)
    return robot.configuration(
        x=pairs.pop("x", home_x), y=pairs.pop("y", home_y), psi=pairs.pop("psi", home_psi), joints=pairs
    )


# --- simulate --------------------------------------------------------------------------------


def _add_simulate(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="run the closed loop and write results, figures and a replay",
        description="Run the closed loop of Fig. 2 on a trajectory and write, into --out: result.npz (the "
        "time series), summary.json (final and largest errors, speeds, limit margins), the figures "
        "fig3_stroboscope.png ... fig8_arm_speeds.png, wheel_speeds.png and law_residual.png, and "
        "replay.html (an interactive Meshcat replay), and manifest.json (the list of those files). The "
        "files are written all at once: the folder never mixes two runs (an earlier run's outputs that "
        "this run does not write are removed), and a failure to write leaves it as it was. Ctrl-C "
        "writes the steps done, marked interrupted. summary.json's 'limits' section says, per kind of limit, "
        "the worst commanded and applied value against it (one 'warning:' line per kind exceeded on stderr; "
        "an acceleration saturated by the actuators warns but does not change the status); its 'verdict' "
        "gives the exit status.",
        epilog=EXIT_STATUS_HELP,
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--task",
        choices=tuple(NAMED_TASKS),
        default="formation",
        help="what the controller tracks: "
        + "; ".join(f"{name}: {meaning}" for name, meaning in NAMED_TASKS.items())
        + ". The rows beyond the formation keep their start value (keep the grasp) unless the CSV "
        "trajectory has a column of that name (twist; roll, rho_x, rho_y, rho_z, t_a, t_b) "
        "(default: formation)",
    )
    _add_plant_arguments(parser)
    collisions = parser.add_argument_group("collision avoidance (dualmm.scene.obstacles, dualmm.limits)")
    collisions.add_argument(
        "--scene",
        metavar="pillar|doorway|FILE.toml",
        help="obstacles to carry the object through: a bundled scene (pillar: on the paper path; doorway: "
        "on the doorway trajectory's) or a TOML scene file. With --solver qp the controller keeps every "
        "pair (arms, platform, carried object, obstacles) d_s = 0.02 m apart; other solvers cannot "
        "(refused unless --no-collision-avoidance). The distances are reported in summary.json "
        "(collisions); a run that did not keep d_s warns and exits with status 3",
    )
    collisions.add_argument(
        "--object-radius",
        type=_positive,
        default=DEFAULT_OBJECT_RADIUS,
        metavar="R",
        help="radius of the carried object, a capsule from tool to tool [m] "
        f"(default: {DEFAULT_OBJECT_RADIUS})",
    )
    collisions.add_argument(
        "--no-collision-avoidance",
        action="store_true",
        help="with --scene: run without the collision rows (any solver), only measure the distances",
    )
    output = parser.add_argument_group("output")
    output.add_argument(
        "--out", type=Path, default=Path("out"), metavar="DIR", help="output folder (default: out)"
    )
    output.add_argument("--no-plots", action="store_true", help="do not write the figures")
    output.add_argument("--no-html", action="store_true", help="do not write replay.html")
    add_rosbag2_option(output)
    output.add_argument(
        "--meshcat",
        action="store_true",
        help="show the run live in a Meshcat viewer (a local server; its URL is printed), then replay it "
        "there until Ctrl-C",
    )
    parser.set_defaults(run=_run_simulate)


def _run_simulate(args: argparse.Namespace) -> int:
    plant = plant_from_args(args)  # a missing optional extra fails before anything is written
    with output_errors(args.out):  # an unusable folder fails before the run (exit 4)
        args.out.mkdir(parents=True, exist_ok=True)
    robot, controller, trajectory, task = _simulate_scenario(args)
    _check_run_size(robot, trajectory, args, len(FORMATION_LABELS) if task is None else task.dim)
    q0 = start_from_args(args, robot)
    scene, carried, limits = _collision_setup(args, robot, q0)
    live = _live_view(robot, trajectory, args.period) if args.meshcat else None
    try:
        result = simulate(
            robot,
            controller,
            trajectory,
            q0=q0,
            duration=args.duration,
            task=task,
            integrator=args.integrator,
            angles=args.angles,
            noise=args.noise,
            delay_steps=args.delay_steps,
            stuck_joint=args.stuck_joint,
            seed=args.seed,
            callback=live,
            plant=plant,
            limits=limits,
        )
    except KeyboardInterrupt:  # raised by the library before it had a result to return
        print(f"{PROG}: interrupted before the run recorded a step; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if live is not None:
            live.close()
    if scene is not None:
        record_collisions(
            result,
            robot,
            scene,
            carried,
            collision_avoidance=not args.no_collision_avoidance,
            safety_distance=DEFAULT_SAFETY_DISTANCE,
        )
    interrupted = result.status == "interrupted"
    try:
        written = _write_run(result, robot, args)
    except KeyboardInterrupt:
        print(
            f"{PROG}: interrupted while writing; {args.out}/ holds the files completed "
            f"(listed in {args.out / 'manifest.json'})",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if args.rosbag2 is not None:
        written.append(write_rosbag2(result, robot, args.rosbag2))
    print(format_summary(result, written), flush=True)
    summary = result.summary()
    for line in limit_warnings(summary):
        print(f"{PROG}: warning: {line}", file=sys.stderr)
    if interrupted:
        print(
            f"{PROG}: interrupted ({result.reason or 'Ctrl-C'}); the {result.steps} steps done were written, "
            "marked interrupted",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if not result.completed:
        print(f"{PROG}: warning: the run stopped at {result.reason}", file=sys.stderr)
    status = int(summary["verdict"]["exit_status"])  # 0, 1 or 3 (dualmm.results.verdict)
    if collisions_kept(result) is False:
        broken = [
            f"{name} {entry['min_distance']:.3g} m"
            for name, entry in result.limits["collisions"].items()
            if not entry["kept"]
        ]
        print(
            f"{PROG}: warning: collisions: d_s = {DEFAULT_SAFETY_DISTANCE:g} m not kept: {', '.join(broken)}",
            file=sys.stderr,
        )
        status = max(status, EXIT_COLLISIONS)
    print(format_verdict(summary["verdict"]), flush=True)
    if args.meshcat:  # replay the run in the browser until Ctrl-C
        from .viewer import view

        status = max(status, view(result, robot))
    return status


def _check_run_size(robot: Robot, trajectory: Trajectory, args: argparse.Namespace, task_dim: int) -> None:
    """Refuse, before anything is allocated, a run that would not fit in memory or whose
    result.npz ``dualmm view`` could not read back (over :data:`dualmm.results.result.RESULT_MAX_BYTES`)."""
    duration = trajectory.duration if args.duration is None else args.duration
    rows = check_run_size(duration, args.period, robot.nq, robot.nv, task_dim)
    size = result_bytes(rows, robot.nq, robot.nv, task_dim)
    if size > RESULT_MAX_BYTES:
        raise InvalidParameterError(
            f"--duration {duration:g} s at --period {args.period:g} s records {rows:,} rows, a result of "
            f"{size / 1e9:.3g} GB; dualmm view reads results up to {RESULT_MAX_BYTES / 1e9:.3g} GB: "
            "shorten --duration or lengthen --period"
        )


def _write_run(result: Result, robot: Robot, args: argparse.Namespace) -> list[Path]:
    """Write the run's files into ``args.out`` at once (:class:`dualmm.core.atomic.OutputFolder`);
    returns their paths. On Ctrl-C while writing, the files complete by then (the result
    first) are kept, the others skipped."""
    folder = OutputFolder(args.out, SIMULATE_OUTPUTS, command="simulate", keep_on_interrupt=True)
    with folder as stage:
        result.save(stage / "result.npz")
        result.save_summary(stage / "summary.json")
        if not args.no_plots:
            from .plots import save_figures

            save_figures(result, robot, stage)
        if not args.no_html:
            _save_replay(result, robot, stage / "replay.html")
    return [path for path in folder.written if path.name != MANIFEST]


def _simulate_scenario(
    args: argparse.Namespace,
) -> tuple[Robot, NumericalMethodsController, Trajectory, Task | None]:
    """The scenario of ``simulate`` with its ``--task`` (None: the default formation task)."""
    robot, controller, trajectory = scenario_from_args(args)
    if args.task == "formation":
        return robot, controller, trajectory, None
    start = Configuration(robot, start_from_args(args, robot))
    return robot, controller, trajectory, named_task(args.task, robot, start, args.angles)


# --- the plant: what the command does to the robot --------------------------------------------

PLANTS = ("actuated", "ideal", "mujoco")
"""``--plant`` choices: ``actuated`` (the robot's actuators: speed and acceleration saturation, position
stops), ``ideal`` (v applied exactly, the paper's assumption), ``mujoco`` (physics)."""

GRASPS = ("weld", "connect")
"""``--grasp`` choices (``dualmm.plants.mujoco_model.GRASPS``, named here so that ``--help`` works
without MuJoCo)."""


def _add_plant_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("plant")
    group.add_argument(
        "--plant",
        choices=PLANTS,
        default="actuated",
        help="what the command does: actuated (the joint and wheel speeds saturate at their limits, the "
        "twist scaled keeping its direction; the joints stop at their position limits; the robot's "
        "acceleration limits and speed-loop lags), ideal (the robot moves exactly at the commanded v, the "
        "paper's v_ref = v) or mujoco (MuJoCo physics: masses, gravity, PI velocity servos with the URDF "
        "torque limits, the object held at both tools; records the internal force and moment; needs pip "
        "install 'dualmm[mujoco]') (default: actuated)",
    )
    group.add_argument(
        "--no-acceleration-limits",
        action="store_true",
        help="drop the robot's acceleration limits (the bundled youBot's: 3 rad/s² per arm joint, 20 rad/s² "
        "per wheel, assumed figures) from the qp's constraints, the actuated plant and the report",
    )
    group.add_argument(
        "--grasp",
        choices=GRASPS,
        help="--plant mujoco: weld (rigid grasp, the tools' relative pose held) or connect (point grasp, "
        "positions only) (default: weld)",
    )
    group.add_argument(
        "--object-mass",
        type=_positive,
        metavar="KG",
        help="--plant mujoco: mass of the carried bar [kg] (default: 0.5)",
    )


def plant_from_args(args: argparse.Namespace) -> Any:
    """The plant ``--plant`` names.

    Raises:
        UsageError: ``--grasp`` or ``--object-mass`` without ``--plant mujoco``.
        MissingDependencyError: ``--plant mujoco`` without the ``mujoco`` package.
    """
    physics = {"grasp": args.grasp, "object_mass": args.object_mass}
    given = {name: value for name, value in physics.items() if value is not None}
    if args.plant != "mujoco":
        if given:
            options = ", ".join("--" + name.replace("_", "-") for name in given)
            raise UsageError(f"{options}: only for --plant mujoco; got --plant {args.plant}")
        from .plants import ActuatedPlant, IdealPlant

        return ActuatedPlant(args.integrator) if args.plant == "actuated" else IdealPlant(args.integrator)
    from .plants.mujoco import MujocoPlant

    return MujocoPlant(**given)


def _collision_setup(
    args: argparse.Namespace, robot: Robot, q0: npt.ArrayLike | None
) -> tuple[Scene | None, CarriedObject | None, list[Limit] | None]:
    """(scene, carried object, limits for simulate) of --scene, --object-radius and
    --no-collision-avoidance: the default limits and the collision limit with qp; None limits (the
    defaults) without a scene or with --no-collision-avoidance. The object reaches from tool to
    tool at the start configuration q0 (None: the robot's home).

    Raises:
        InvalidParameterError: --scene with a solver other than qp and no --no-collision-avoidance.
        SceneFileError: an unreadable scene.
    """
    if args.scene is None:
        if args.no_collision_avoidance:
            raise InvalidParameterError("--no-collision-avoidance needs --scene")
        return None, None, None
    if args.solver != "qp" and not args.no_collision_avoidance:
        raise InvalidParameterError(
            f"--scene: collision avoidance needs --solver qp (its rows are constraints; got --solver "
            f"{args.solver}); add --solver qp, or --no-collision-avoidance to only measure the distances"
        )
    scene = load_scene(args.scene)
    start = robot.home if q0 is None else q0
    carried = CarriedObject.between_tools(Configuration(robot, start).p_tools, args.object_radius)
    if args.no_collision_avoidance:
        return scene, carried, None
    return scene, carried, [*default_limits(robot), CollisionAvoidanceLimit(robot, scene, carried)]


def format_summary(result: Result, written: Sequence[Path] = ()) -> str:
    """A short text report of a run: settings, status, final and largest errors, speeds, files."""
    summary = result.summary()
    p = result.parameters
    gains = np.asarray(p.get("gains") or [np.nan])
    gains_text = f"{gains[0]:g}" if np.all(gains == gains[0]) else ",".join(f"{g:g}" for g in gains)
    lines = [
        f"{p['trajectory']['name']} trajectory, {summary['duration']:g} s, T0 = {p['period']:g} s, "
        f"W = {gains_text}, solver {p['solver']}, angles {p['angles']}, integrator {p['integrator']}",
        f"status: {result.status}"
        + (f" ({result.reason})" if result.reason else "")
        + f"; {result.steps} steps in {result.wall_time:.2f} s"
        + (f" ({summary['steps_per_second']:.0f} steps/s)" if summary["steps_per_second"] else ""),
    ]
    if summary["final_error"] is not None:
        units = dict(zip(result.labels, result.task["units"]))
        lines.append("final |e|: " + _errors(summary["final_error"], units))
        lines.append("max   |e|: " + _errors(summary["max_error"], units))
        speed, margin = summary["max_speed"], summary["margin"]
        names = result.limits.get("joint_names", [])
        arm = max((speed[name] for name in names), default=0.0)
        wheel_limit = result.limits.get("max_wheel_speed")
        lines.append(
            f"max speeds: u_l {speed['u_l']:.3g} m/s, u_m {speed['u_m']:.3g} m/s, omega {speed['omega']:.3g} "
            f"rad/s, joints {arm:.3g} rad/s, wheels {speed['wheel']:.3g} rad/s"
            + (f" (limit {wheel_limit:g})" if wheel_limit is not None else "")
        )
        stress = summary.get("grasp_stress")
        if stress:
            lines.append(
                f"grasp drift: along {stress['along']:.2e} m, across {stress['across']:.2e} m, rotation "
                f"{stress['rotation']:.2e} rad (twist {stress['twist']:.2e}, bending {stress['bending']:.2e})"
            )
        position = margin.get("joint_position") or {}
        values = [m for m in position.values() if m is not None]
        if values:
            lines.append(f"smallest joint-limit margin: {min(values):.3g} rad")
        if summary.get("max_law_residual") is not None:
            refine = (p.get("refinement") or {}).get("iterations", 0)
            lines.append(
                f"max |e(k+1) - W e(k)|: {summary['max_law_residual']:.2e} ({refine} refinements a step)"
            )
    internal = summary.get("internal")
    if internal is not None:
        lines.append(
            f"internal wrench: peak force {internal['peak_force']:.3g} N"
            f" at t = {internal['peak_force_time']:g} s"
            f" (squeeze {internal['peak_squeeze']:.3g} N), peak moment {internal['peak_moment']:.3g} N·m"
            f" at t = {internal['peak_moment_time']:g} s (twist {internal['peak_twist']:.3g} N·m)"
        )
    collisions = summary.get("collisions")
    if collisions:
        verdict = "kept" if collisions_kept(result) else "NOT KEPT"
        lines.append(
            f"collisions (d_s = {DEFAULT_SAFETY_DISTANCE:g} m {verdict}): smallest distance "
            + ", ".join(f"{name} {entry['min_distance']:.3g} m" for name, entry in collisions.items())
        )
    if written:
        folder = Path(written[0]).parent
        lines.append(f"wrote {len(written)} files to {folder}/: " + ", ".join(Path(w).name for w in written))
    return "\n".join(lines)


def _errors(errors: dict[str, float], units: dict[str, str]) -> str:
    return ", ".join(f"{name} {value:.2e} {units.get(name, '')}".rstrip() for name, value in errors.items())


# --- view ------------------------------------------------------------------------------------


def _add_view(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "view",
        help="replay a saved run in Meshcat, or write its replay HTML",
        description="Replay a result.npz written by 'dualmm simulate' in a Meshcat viewer (or, with "
        "--html, write a self-contained replay page). The robot is rebuilt from the robot spec the result "
        "records (a bundled robot by name, any other by its URDF text; tools, locked joints, base), so a "
        "run replays after the install moved. The file is checked before use: a regular file, its arrays "
        f"within {RESULT_MAX_BYTES / 2**30:g} GiB uncompressed, every field of the expected type and shape.",
        epilog=EXIT_STATUS_HELP,
    )
    parser.add_argument(
        "result",
        type=Path,
        nargs="?",
        default=Path("out/result.npz"),
        metavar="RESULT",
        help="a result.npz, or a folder holding one (default: out/result.npz)",
    )
    parser.add_argument(
        "--html", type=Path, metavar="FILE", help="write the replay to this HTML file and exit"
    )
    parser.add_argument(
        "--speed",
        type=_positive,
        default=1.0,
        metavar="X",
        help="playback speed of the live replay, a multiple of real time (default: 1.0)",
    )
    parser.set_defaults(run=_run_view)


def _run_view(args: argparse.Namespace) -> int:
    path = args.result / "result.npz" if args.result.is_dir() else args.result
    result = Result.load(path)  # checked: "is not a dualmm result file" for anything else
    robot = _robot_of(result)
    if args.html is not None:
        print(f"wrote {_save_replay(result, robot, args.html)}")
        return 0
    from .viewer import view

    return int(view(result, robot, speed=args.speed))


def _robot_of(result: Result) -> Robot:
    """The robot a result was computed with, rebuilt from the spec it records (a bundled robot by
    name, any other from the URDF text it carries), whatever install wrote it."""
    recorded = result.parameters.get("robot") or {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot_from_spec(recorded)
    for warning in caught:
        print(f"{PROG}: warning: {' '.join(str(warning.message).split())}", file=sys.stderr)
    return robot


# --- formation ---------------------------------------------------------------------------------


def _add_formation(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "formation",
        help="print the formation h0 where the robot starts; write a CSV trajectory template from there",
        description="Print the task value at the start configuration (the robot's home, or --q0): "
        "h0 = [c_x, c_y, c_z, d, theta, phi] with units, and sigma_min of the task Jacobian. With "
        "--csv-template, write a CSV trajectory (header t,x,y,z,d,theta,phi) that starts at h0 and "
        "moves the point of interest 0.2 m along x, to edit and give to 'dualmm simulate --trajectory'.",
        epilog=EXIT_STATUS_HELP,
    )
    group = parser.add_argument_group("robot")
    add_robot_arguments(group)
    parser.add_argument(
        "--angles",
        choices=ANGLE_CONVENTIONS,
        default="spherical",
        help="formation angles (default: spherical)",
    )
    parser.add_argument("--csv-template", type=Path, metavar="FILE", help="write a CSV trajectory from h0")
    parser.set_defaults(run=_run_formation)


TEMPLATE_DISPLACEMENT = (0.2, 0.0, 0.0)
"""Motion [m] of the point of interest in the CSV template (then held 2 s)."""


def _run_formation(args: argparse.Namespace) -> int:
    from .robots.home import task_sigma_min
    from .trajectories import line, to_csv

    robot = robot_from_args(args)
    q0 = start_from_args(args, robot)
    task = FormationTask(robot, args.angles)
    h0 = Formation(robot, args.angles).coordinates(q0)
    origin = "--q0" if args.q0 else f"home ({robot.spec.home['method'] if robot.spec else 'given'})"
    sigma = task_sigma_min(robot, q0)
    lines = [f"{robot.name}: nq = {robot.nq}, nv = {robot.nv}, start: {origin}, angles {args.angles}"]
    lines += [f"  {label:<6} {value: .6f} {unit}" for label, value, unit in zip(task.labels, h0, task.units)]
    lines.append("  sigma_min(J) " + ("singular" if sigma is None else f"{sigma:.4g}"))
    lines.append("h0 = " + ",".join(f"{value:.9g}" for value in h0))
    if args.csv_template is not None:
        trajectory = line(h0, TEMPLATE_DISPLACEMENT, speed=0.05)
        path = to_csv(trajectory, args.csv_template, np.arange(0.0, trajectory.duration + 0.25, 0.5))
        lines.append(f"wrote {path}: {trajectory.duration:g} s from h0 (edit it, then --trajectory {path})")
    print("\n".join(lines))
    return 0


# --- hooks to the viewer (dualmm/viewer.py, optional) ---------------------------------------


def _save_replay(result: Result, robot: Robot, path: Path) -> Path:
    """Write the self-contained Meshcat replay HTML (the viewer is imported only when needed)."""
    from .viewer import Visualizer

    path.parent.mkdir(parents=True, exist_ok=True)
    with Visualizer(robot) as visualizer:
        return visualizer.save_html(result, path)


LIVE_FRAME_PERIOD = 0.04
"""Simulated time [s] between two frames of the live view (25 frames per simulated second)."""


def _live_view(robot: Robot, trajectory: Trajectory, period: float) -> Any:
    """The live Meshcat callback of ``--meshcat`` (it prints the viewer's URL)."""
    every = max(1, round(LIVE_FRAME_PERIOD / period))
    from .viewer import live_callback

    return live_callback(robot, trajectory=trajectory, every=every)


# --- sweep (dualmm/sweep/: its options and its run) ------------------------------------------


def _add_sweep(subparsers: Any) -> None:
    from . import sweep

    parser = subparsers.add_parser(
        "sweep",
        help=sweep.HELP,
        description=sweep.DESCRIPTION,
        epilog=EXIT_STATUS_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sweep.add_arguments(parser)
    parser.set_defaults(run=sweep.run)


# --- argument types --------------------------------------------------------------------------


def _finite_float(text: str, zero_allowed: bool, low: float = 0.0, high: float = math.inf) -> float:
    bound = ("≥ 0" if zero_allowed else "> 0") if low == 0.0 else f"≥ {low:g}"
    bound += "" if high == math.inf else f" and ≤ {high:g}"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number {bound}; got {text!r}") from None
    if not math.isfinite(value) or value < low or value > high or (value == 0.0 and not zero_allowed):
        raise argparse.ArgumentTypeError(f"expected a finite number {bound}; got {text!r}")
    return value


def _positive(text: str) -> float:
    return _finite_float(text, zero_allowed=False)


def _period(text: str) -> float:
    return _finite_float(text, zero_allowed=False, low=MIN_PERIOD)


def _noise(text: str) -> float:
    return _finite_float(text, zero_allowed=True, high=MAX_NOISE_STD)


def _bounded_int(text: str, high: int | None) -> int:
    expected = "an integer ≥ 0" if high is None else f"an integer from 0 to {high}"
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
    if value < 0 or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}")
    return value


def _non_negative_int(text: str) -> int:
    return _bounded_int(text, None)


def _refine(text: str) -> int:
    return _bounded_int(text, MAX_REFINE)


def _delay_steps(text: str) -> int:
    return _bounded_int(text, MAX_DELAY_STEPS)


def _seed(text: str) -> int:
    return _bounded_int(text, MAX_SEED)


def _gains(text: str) -> float | tuple[float, ...]:
    parts = [part.strip() for part in text.split(",")]
    expected = f"one number or {len(FORMATION_LABELS)} comma-separated numbers, each strictly between 0 and 1"
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
    if len(values) not in (1, len(FORMATION_LABELS)) or not all(0.0 < value < 1.0 for value in values):
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}")
    return values[0] if len(values) == 1 else values


# --- entry point -----------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The ``dualmm`` parser and its subcommands."""
    parser = _Parser(
        prog=PROG,
        description="Cooperative control of a dual-arm mobile manipulator by numerical methods "
        "(the paper's Eq. (10)-(11) on a KUKA youBot with two arms).",
        epilog=f"{EXIT_STATUS_HELP} See '{PROG} COMMAND --help' for each command's options.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_simulate(subparsers)
    _add_view(subparsers)
    _add_formation(subparsers)
    _add_sweep(subparsers)
    add_export_parser(subparsers, epilog=EXIT_STATUS_HELP)
    return parser


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("dualmm")
    except PackageNotFoundError:
        return "unknown"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dualmm`` command with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return args.run(args)
    except OutputError as exc:  # before DualmmError, its parent
        return _fail(str(exc), EXIT_OUTPUT)
    except (UsageError, DualmmError) as exc:
        return _fail(str(exc))
    except OSError as exc:  # reading an input (writes raise OutputError)
        return _fail(f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "))
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _fail(message: str, status: int = EXIT_USAGE) -> int:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return status
