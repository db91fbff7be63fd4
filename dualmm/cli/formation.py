"""``dualmm formation``: the formation h0 where the robot starts, and a CSV trajectory template."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .arguments import add_robot_arguments, check_output_file, positive_number
from .names import ANGLE_CONVENTIONS, NAMED_TASKS

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "run"]

HELP = "print the formation h0 where the robot starts; write a CSV trajectory template from there"

DESCRIPTION = (
    "Print the task value at the start configuration (the robot's home, or --q0): "
    "h0 = [c_x, c_y, c_z, d, theta, phi] with units, and sigma_min of the task Jacobian. With "
    "--csv-template, write a CSV trajectory (header t,x,y,z,d,theta,phi) that starts at h0 and "
    "moves the point of interest 0.2 m along x, to edit and give to 'dualmm simulate --trajectory'."
)

TEMPLATE_DISPLACEMENT = (0.2, 0.0, 0.0)
"""Motion [m] of the point of interest in the CSV template (then held 2 s)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``formation`` to ``parser``."""
    group = parser.add_argument_group("robot")
    add_robot_arguments(group)
    parser.add_argument(
        "--angles",
        choices=ANGLE_CONVENTIONS,
        default="spherical",
        help="formation angles (default: spherical)",
    )
    parser.add_argument("--csv-template", type=Path, metavar="FILE", help="write a CSV trajectory from h0")
    payload = parser.add_argument_group("payload")
    payload.add_argument(
        "--payload",
        type=positive_number,
        metavar="KG",
        help="the mass carried between the tools [kg]: report each joint's static torque margin (gravity and "
        "half the payload at each tool against the URDF efforts or the robot file's [actuators] "
        "joint_torque) along the desired path, planned on the ideal plant; refused (exit 2) if the start "
        "cannot hold it, exit 3 if the path goes beyond a limit",
    )
    payload.add_argument(
        "--trajectory",
        default="paper",
        metavar="NAME|FILE.csv",
        help="with --payload: the desired path (a library trajectory from h0 or a CSV file; default: paper)",
    )
    payload.add_argument(
        "--task",
        choices=tuple(NAMED_TASKS),
        default="formation",
        help="with --payload: what the plan tracks along the path, as dualmm simulate --task "
        "(default: formation)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``dualmm formation`` with the parsed options; returns the exit status."""
    if args.csv_template is not None:
        check_output_file(args.csv_template, "--csv-template")
    import numpy as np

    from ..robots.home import task_sigma_min
    from ..tasks import FormationTask
    from ..tasks.formation import Formation
    from ..trajectories import line, to_csv
    from .scenario import robot_from_args, start_from_args

    robot = robot_from_args(args)
    q0 = start_from_args(args, robot)
    task = FormationTask(robot, args.angles)
    h0 = Formation(robot, args.angles).coordinates(q0)
    origin = "--q0" if args.q0 else f"home ({_home_origin(robot)})"
    sigma = task_sigma_min(robot, q0)
    lines = [f"{robot.name}: nq = {robot.nq}, nv = {robot.nv}, start: {origin}, angles {args.angles}"]
    lines += [f"  {label:<6} {value: .6f} {unit}" for label, value, unit in zip(task.labels, h0, task.units)]
    lines.append("  sigma_min(J) " + ("singular" if sigma is None else f"{sigma:.4g}"))
    lines.append("h0 = " + ",".join(f"{value:.9g}" for value in h0))
    if args.csv_template is not None:
        trajectory = line(h0, TEMPLATE_DISPLACEMENT, speed=0.05)
        path = to_csv(trajectory, args.csv_template, np.arange(0.0, trajectory.duration + 0.25, 0.5))
        lines.append(f"wrote {path}: {trajectory.duration:g} s from h0 (edit it, then --trajectory {path})")
    status = 0
    if args.payload is not None:
        status = _payload_margins(args, robot, q0, lines)
    print("\n".join(lines))
    return status


def _payload_margins(args: argparse.Namespace, robot: Any, q0: Any, lines: list[str]) -> int:
    """The static torque margins of ``--payload`` along the desired path (appended to ``lines``);
    the exit status: 0 held all along, 3 beyond a limit somewhere on the path.

    Raises:
        PayloadError: the start configuration cannot hold the payload.
    """
    from ..control.controller import NumericalMethodsController
    from ..kinematics.configuration import Configuration
    from ..limits.joint_torque import check_payload
    from ..loop.held_rows import task_trajectory
    from ..loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, simulate
    from ..plants import IdealPlant
    from ..results.torque_margins import format_torque_margins, torque_margins
    from ..tasks import named_task

    check_payload(robot, q0, args.payload)
    start = Configuration(robot, q0)
    task = named_task(args.task, robot, start, args.angles)
    trajectory = task_trajectory(args.trajectory, task, start)
    controller = NumericalMethodsController(DEFAULT_PERIOD, DEFAULT_GAINS, solver="qp")
    plan = simulate(robot, controller, trajectory, q0=q0, task=task, angles=args.angles, plant=IdealPlant())
    margins = torque_margins(robot, plan.q, plan.t, args.payload)
    lines.append(
        f"static torque along the {trajectory.name} path ({plan.t[-1]:g} s, task {args.task}, the qp on the "
        f"ideal plant), payload {args.payload:g} kg:"
    )
    for name, entry in margins["joints"].items():
        held = "" if entry["margin"] >= 0 else "  NOT HELD"
        lines.append(
            f"  {name:<14} peak {entry['peak']:6.3f} of {entry['limit']:g} N·m at t = {entry['time']:g} s, "
            f"margin {entry['margin']:.3f}{held}"
        )
    lines.append(format_torque_margins(margins))
    return 0 if all(entry["margin"] >= 0 for entry in margins["joints"].values()) else 3


def _home_origin(robot: Any) -> str:
    """Where the robot's home comes from, in words."""
    spec = robot.spec
    method = spec.home["method"] if spec is not None else "given"
    if method in ("youbot", "youbot5"):
        own_file = robot.name != robot.model.name  # a robot file's robot, named after the file
        return f"the bundled {method}'s" + (", its URDF recognised" if own_file else "")
    return {"well-conditioned": "well-conditioned, chosen by dualmm"}.get(method, method)
