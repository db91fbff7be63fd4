"""``dualmm simulate``: its options (this module imports nothing heavy; the run is
:mod:`dualmm.cli.simulate_run`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io.rosbag2_cli import add_rosbag2_option
from .arguments import add_plant_arguments, add_scenario_arguments, check_output_folder, positive_number
from .names import DEFAULT_OBJECT_RADIUS, NAMED_TASKS, TASK_PRIORITIES

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "run"]

HELP = "run the closed loop and write results, figures and a replay"

DESCRIPTION = (
    "Run the closed loop of Fig. 2 on a trajectory and write, into --out: result.npz (the "
    "time series), summary.json (final and largest errors, speeds, limit margins), the figures "
    "fig3_stroboscope.png ... fig8_arm_speeds.png, wheel_speeds.png, law_residual.png and "
    "grasp_stress.png, and "
    "replay.html (an interactive Meshcat replay), and manifest.json (the list of those files). The "
    "files are written all at once: the folder never mixes two runs (an earlier run's outputs that "
    "this run does not write are removed), and a failure to write leaves it as it was. Ctrl-C "
    "writes the steps done, marked interrupted. summary.json's 'limits' section says, per kind of limit, "
    "the worst commanded and applied value against it (one 'warning:' line per kind exceeded on stderr; "
    "an acceleration beyond its limit warns but does not change the status: the robot's velocity loop "
    "ramps it, which the actuated plant models); its 'verdict' gives the exit status."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``simulate`` to ``parser``."""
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
    parser.add_argument(
        "--task-priorities",
        choices=tuple(TASK_PRIORITIES),
        default="grasp",
        help="the priority levels of --task formation+twist and object-pose: "
        + "; ".join(f"{name}: {meaning}" for name, meaning in TASK_PRIORITIES.items())
        + ". A step whose level 0 the limits cannot meet is 'relaxed' (summary.json's solver_status) "
        "and the verdict says the grasp was not held (exit status 3) (default: grasp)",
    )
    add_plant_arguments(parser)
    parser.add_argument_group("model mismatch (dualmm.model.model_error)").add_argument(
        "--model-error",
        type=Path,
        metavar="FILE.toml",
        help="the plant moves a robot that differs from the controller's model: the file's [model_error] "
        "table (joint_origin [m], encoder_offset [rad], wheel_radius, slip, tool_offset [m, rad]; by joint "
        "or tool name). The summary's errors and verdict are then the true ones (min_norm and weighted "
        "solvers, without refinement)",
    )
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
        type=positive_number,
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


def run(args: argparse.Namespace) -> int:
    """Run ``dualmm simulate`` with the parsed options; returns the exit status."""
    check_output_folder(args.out)
    if args.rosbag2 is not None:
        from ..io.rosbag2_cli import check_bag_folder

        check_bag_folder(args.rosbag2, args.out, "--out")
    from .simulate_run import run_simulate

    return run_simulate(args)
