"""``dualmm simulate``'s run: the scenario, the closed loop, the files written at once, the report
(imported once the arguments are valid)."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..control.controller import NumericalMethodsController
from ..core.atomic import MANIFEST, OutputFolder, output_errors
from ..core.run_limits import check_run_size, result_bytes
from ..errors import InvalidParameterError
from ..io.rosbag2_cli import write_rosbag2
from ..limits.collision_avoidance import DEFAULT_SAFETY_DISTANCE
from ..loop.run_checks import check_run
from ..loop.simulation import simulate
from ..model.model_error import ModelError, read_model_error_file
from ..model.robot import Robot
from ..results.collision_run import collisions_kept, record_collisions
from ..results.result import RESULT_MAX_BYTES, Result
from ..results.stress import format_stress, record_stress_limits
from ..results.torque_margins import format_torque_margins, record_torque_margins
from ..results.verdict import check_warnings, limit_warnings, tracking_warning
from ..tasks import Task
from ..tasks.formation import FORMATION_LABELS
from ..trajectories import Trajectory
from .arguments import EXIT_INTERRUPTED, EXIT_TERMINATED, PROG
from .names import SIMULATE_OUTPUTS
from .notice import notice
from .scenario import (
    collision_setup,
    payload_setup,
    plant_from_args,
    scenario_from_args,
    start_from_args,
    stress_setup,
    task_from_args,
)
from .signals import last_signal, rearm

__all__ = ["format_summary", "run_simulate", "save_replay"]


def run_simulate(args: argparse.Namespace) -> int:
    plant = plant_from_args(args)  # a missing optional extra fails before anything is written
    with output_errors(args.out):  # an unusable folder fails before the run (exit 4)
        args.out.mkdir(parents=True, exist_ok=True)
    robot, controller, trajectory, task = _simulate_scenario(args)
    _check_run_size(robot, trajectory, args, len(FORMATION_LABELS) if task is None else task.dim)
    q0 = start_from_args(args, robot)
    scene, carried, limits = collision_setup(args, robot, q0)
    limits = payload_setup(args, robot, q0, limits)
    stress_limits = stress_setup(args, robot)
    model_error = _model_error(args, robot)
    check_run(  # the same checks as simulate's, before a viewer starts or a file is written
        robot,
        trajectory,
        q0,
        period=args.period,
        duration=trajectory.duration if args.duration is None else args.duration,
        task=task,
        gains=args.gains,
        noise=args.noise,
        scene=scene,
        safety_distance=DEFAULT_SAFETY_DISTANCE,
    )
    live = _live_view(robot, trajectory, args.period) if args.meshcat else None
    try:
        with notice(
            "running the closed loop (a first run compiles its kernels, up to a minute; later runs "
            "start at once)"
        ):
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
                model_error=model_error,
            )
    except KeyboardInterrupt:  # raised by the library before it had a result to return
        print(f"{PROG}: interrupted before the run recorded a step; nothing was written", file=sys.stderr)
        return _interrupted_status()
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
    record_torque_margins(result, robot)  # every run: how close it came to each joint's torque limit
    if stress_limits.any:
        record_stress_limits(result, stress_limits)
    interrupted = result.status == "interrupted"
    rearm()  # a Ctrl-C that stopped the loop is handled: the next one stops the writing
    folder = OutputFolder(args.out, SIMULATE_OUTPUTS, command="simulate")
    try:
        written = _write_run(result, robot, args, folder)
    except KeyboardInterrupt:
        if folder.written:  # it came while the folder was swapped: held until the folder was whole
            print(f"{PROG}: interrupted; {args.out}/ holds this run's files, complete", file=sys.stderr)
        else:
            print(
                f"{PROG}: interrupted while writing; nothing was changed in {args.out}/ (it holds the "
                "previous run's files, complete)",
                file=sys.stderr,
            )
        return _interrupted_status()
    if args.rosbag2 is not None:  # the run as a rosbag2 folder too, written at once on its own
        written.append(write_rosbag2(result, robot, args.rosbag2))
    print(format_summary(result, written), flush=True)
    summary = result.summary()
    for line in limit_warnings(summary):
        print(f"{PROG}: warning: {line}", file=sys.stderr)
    untracked = tracking_warning(summary["verdict"])
    if untracked is not None:
        print(f"{PROG}: warning: {untracked}", file=sys.stderr)
    if interrupted:
        print(
            f"{PROG}: interrupted ({result.reason or 'Ctrl-C'}); the {result.steps} steps done were written, "
            "marked interrupted",
            file=sys.stderr,
        )
        return _interrupted_status()
    if not result.completed:
        print(f"{PROG}: warning: the run stopped at {result.reason}", file=sys.stderr)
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
    for problem in check_warnings(summary["verdict"]):  # the object's stress, the grasp, the torques
        print(f"{PROG}: warning: {problem}", file=sys.stderr)
    # the line and the exit status are the summary's one verdict (dualmm.results.verdict)
    status = int(summary["verdict"]["exit_status"])
    print(summary["verdict"]["line"], flush=True)
    if args.meshcat:  # replay the run in the browser until Ctrl-C
        from ..viewer import view

        status = max(status, view(result, robot))
    return status


def _model_error(args: argparse.Namespace, robot: Robot) -> ModelError | None:
    """``--model-error FILE.toml``'s [model_error] table, or None."""
    path = getattr(args, "model_error", None)
    if path is None:
        return None
    error, _ = read_model_error_file(robot, path)
    if error is None:
        raise InvalidParameterError(
            f"--model-error {path}: the file has no [model_error] table; expected one"
        )
    return error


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


def _write_run(result: Result, robot: Robot, args: argparse.Namespace, folder: OutputFolder) -> list[Path]:
    """Write the run's files into ``args.out`` at once (:class:`dualmm.core.atomic.OutputFolder`);
    returns their paths. On Ctrl-C (or SIGTERM) while writing, nothing is moved: the folder keeps
    the previous run, complete (a folder only ever holds one whole run)."""
    with folder as stage:
        result.save(stage / "result.npz")
        result.save_summary(stage / "summary.json")
        if not args.no_plots:
            from ..plots import save_figures

            with notice("drawing the figures"):
                save_figures(result, robot, stage)
        if not args.no_html:
            with notice("writing the 3D replay (replay.html)"):
                save_replay(result, robot, stage / "replay.html")
    return [path for path in folder.written if path.name != MANIFEST]


def _interrupted_status() -> int:
    """130 after Ctrl-C, 143 after SIGTERM."""
    return EXIT_TERMINATED if last_signal() == signal.SIGTERM else EXIT_INTERRUPTED


def _simulate_scenario(
    args: argparse.Namespace,
) -> tuple[Robot, NumericalMethodsController, Trajectory, Task | None]:
    """The scenario of ``simulate`` with its ``--task`` (None: the default formation task)."""
    robot, controller, trajectory = scenario_from_args(args)
    task = None if args.task == "formation" else task_from_args(args, robot, start_from_args(args, robot))
    return robot, controller, trajectory, task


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
        + f"; {result.steps} control periods ({len(result.t)} states) in {result.wall_time:.2f} s"
        + (f" ({summary['steps_per_second']:.0f} periods/s)" if summary["steps_per_second"] else ""),
    ]
    if summary["final_error"] is not None:
        units = dict(zip(result.labels, result.task["units"]))
        believed = summary.get("believed_error")  # a model mismatch: the errors above are the true ones
        true = " (true)" if believed else ""
        lines.append(f"final |e|{true}: " + _errors(summary["final_error"], units))
        lines.append(f"max   |e|{true}: " + _errors(summary["max_error"], units))
        if believed:
            lines.append("final |e| the controller believed: " + _errors(believed["final"], units))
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
    if summary.get("torque_margins") is not None:
        lines.append(format_torque_margins(summary["torque_margins"]))
    if summary.get("stress") is not None:
        lines += ["stress: " + line for line in format_stress(summary["stress"])]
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


def save_replay(result: Result, robot: Robot, path: Path) -> Path:
    """Write the self-contained Meshcat replay HTML (the viewer is imported only when needed; the
    scene is built in this process, no server started)."""
    from ..viewer import Visualizer

    with Visualizer(robot, offline=True) as visualizer:
        return visualizer.save_html(result, path)


LIVE_FRAME_PERIOD = 0.04
"""Simulated time [s] between two frames of the live view (25 frames per simulated second)."""


def _live_view(robot: Robot, trajectory: Trajectory, period: float) -> Any:
    """The live Meshcat callback of ``--meshcat`` (it prints the viewer's URL)."""
    every = max(1, round(LIVE_FRAME_PERIOD / period))
    from ..viewer import live_callback

    return live_callback(robot, trajectory=trajectory, every=every)
