"""The command line's shared pieces: the parser class, the exit statuses, the argument types and the
options every experiment shares (robot, trajectory, controller, perturbations, plant).

Nothing here imports numpy or the library's heavy modules: the values the options show and check
come from :mod:`dualmm.cli.names`, so a bad argument is refused at once.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
from pathlib import Path
from typing import Any, NoReturn

from ..errors import OutputError
from ..io.rosbag2_cli import add_xacro_arguments
from .names import (
    ANGLE_CONVENTIONS,
    DEFAULT_GAINS,
    DEFAULT_PERIOD,
    FORMATION_DIM,
    GRASPS,
    LIBRARY,
    MAX_DELAY_STEPS,
    MAX_NOISE_STD,
    MAX_REFINE,
    MAX_SEED,
    MIN_PERIOD,
    PLANTS,
    SOLVERS,
)

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_STATUSES",
    "EXIT_STATUS_HELP",
    "PROG",
    "Parser",
    "Terminated",
    "UsageError",
    "add_plant_arguments",
    "add_robot_arguments",
    "add_scenario_arguments",
    "check_output_file",
    "check_output_folder",
    "positive_number",
]

PROG = "dualmm"

EXIT_OK, EXIT_STOPPED, EXIT_USAGE, EXIT_COLLISIONS, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130

EXIT_BROKEN_PIPE = 141
"""Exit status when stdout's reader closed the pipe (128 + SIGPIPE, as a shell reports it)."""

EXIT_TERMINATED = 143
"""Exit status after SIGTERM (128 + 15): handled as Ctrl-C is, the outputs kept whole."""

EXIT_STATUSES = {
    EXIT_OK: "success",
    EXIT_STOPPED: "the run stopped early (a failed solve; its results are written)",
    EXIT_USAGE: "bad arguments or input (one 'dualmm: error:' line on stderr)",
    EXIT_COLLISIONS: "the run completed but did not track (final |e| above 1 cm or 0.05 rad), broke a "
    "position or speed limit, overloaded a joint with its payload, overstressed the object, did not hold "
    "the grasp, or (--scene) did not keep the safety distance (one 'dualmm: warning:' line per cause)",
    EXIT_OUTPUT: "an output file could not be written (disk full, no permission, ...); the file is "
    "named and the output folder keeps the previous run's files",
    EXIT_INTERRUPTED: "interrupted by Ctrl-C (simulate writes the steps done, marked interrupted; "
    "sweep the runs finished; Ctrl-C while the files are written leaves the previous run)",
    EXIT_BROKEN_PIPE: "the reader of the output went away (dualmm ... | head): nothing more is printed",
    EXIT_TERMINATED: "ended by SIGTERM, handled as Ctrl-C",
}

"""Every exit status of the ``dualmm`` command and what it means."""


EXIT_STATUS_HELP = "Exit status: " + "; ".join(f"{code} {text}" for code, text in EXIT_STATUSES.items()) + "."
"""The epilog of every ``--help``."""


class UsageError(Exception):
    """A command-line mistake: reported as one line, exit status 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM while a command runs: handled as Ctrl-C (the outputs kept whole), exit status 143."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def check_output_file(path: Path, option: str) -> Path:
    """``path`` if a file can be written there: not a folder, nor anything else but a regular file
    already there (a FIFO, a device, a socket, a symbolic link: the file is written beside and
    renamed over the path, which would replace it), in a folder that exists (a typo in the path is
    not silently created).

    Raises:
        UsageError: a folder, another kind of file, or a missing parent folder.
    """
    if path.is_dir():
        raise UsageError(f"{option} {path} is a folder; give the name of the file to write")
    if path.is_symlink():
        raise UsageError(
            f"{option} {path} is a symbolic link (to {os.readlink(path)}); give the path of the file itself"
        )
    if path.exists() and not path.is_file():
        raise UsageError(
            f"{option} {path} exists and is not a regular file (a FIFO, a device or a socket); give the "
            "name of a file to write"
        )
    parent = path.parent
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        raise UsageError(
            f"{option} {path}: the folder {parent} {what}; create it first (mkdir -p {parent}) or fix "
            "the path"
        )
    return path


def check_output_folder(path: Path, option: str = "--out") -> Path:
    """``path`` if it is a folder or can be created as one.

    Raises:
        OutputError: an existing file (or anything else not a folder) at ``path`` or above it.
    """
    for place in (path, *path.parents):
        if place.exists() and not place.is_dir():
            where = "" if place == path else f" (its parent {place} is a file)"
            raise OutputError(  # exit 4, as any folder that cannot be written
                f"cannot write {path}: {option} {path} is a file, not a folder{where}; give a folder to "
                "write the run into",
                errno.ENOTDIR,
                "not a folder",
                str(path),
            )
        if place.is_dir():
            break
    return path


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
        type=positive_number,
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
        choices=SOLVERS,
        default="min_norm",
        help="velocity solver: min_norm (Eq. (11)), damped (least squares near singularities), weighted "
        "(weighted norm), qp (the joint position, joint speed, platform speed and wheel speed limits and the "
        "joint and wheel acceleration limits as constraints) "
        "(default: min_norm)",
    )
    group.add_argument(
        "--refine",
        type=_refine,
        default=0,
        metavar="N",
        help="Gauss-Newton corrections of each command on the robot's own kinematics, so that the law "
        "e(k+1) = W e(k) holds to round-off instead of to O(T0^2) where the robot moves as commanded "
        "(--plant ideal, or actuators not saturating) away from the task's singular set: 2-3 reach "
        "round-off there; while the actuators saturate it cannot (default plant: 1.3e-3 in periods "
        "0-1), summary.json's max_law_residual says how far it held; each costs one more kinematics "
        "evaluation and solve; the prediction integrates as --integrator (default: 0, the paper's "
        "linearised step)",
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


def add_plant_arguments(parser: argparse.ArgumentParser) -> None:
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
        type=positive_number,
        metavar="KG",
        help="mass of the carried object [kg]: the payload of --torque-limit and of the torque margins "
        "(default: the robot file's [actuators] payload, else 0) and, with --plant mujoco, the bar's mass "
        "(default there: 0.5)",
    )
    group.add_argument(
        "--torque-limit",
        action="store_true",
        help="--solver qp: keep the quasi-static joint torques (gravity, the payload, the commanded "
        "acceleration's inertia) within the motors' torque limits (the URDF efforts, youBot: 9.5, 9.5, 6, "
        "2, 1 N·m; a robot file's [actuators] joint_torque) as rows of the qp (JointTorqueLimit)",
    )
    stress = parser.add_argument_group("the object's strength (the verdict fails a run that exceeds it)")
    stress.add_argument(
        "--max-internal-force",
        type=positive_number,
        metavar="N",
        help="largest internal force the object may take [N] (--plant mujoco measures it): a run "
        "beyond it exits 3, naming the peak, its time and its squeeze/shear/twist",
    )
    stress.add_argument(
        "--max-internal-moment",
        type=positive_number,
        metavar="NM",
        help="largest internal moment the object may take [N·m] (--plant mujoco measures it)",
    )
    stress.add_argument(
        "--max-grasp-shear",
        type=positive_number,
        metavar="M",
        help="largest drift of the tools across the object [m], from the recorded tool poses (any plant; "
        "the kinematic plants' stand-in for the internal force)",
    )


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


def positive_number(text: str) -> float:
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
    expected = f"one number or {FORMATION_DIM} comma-separated numbers, each strictly between 0 and 1"
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
    if len(values) not in (1, FORMATION_DIM) or not all(0.0 < value < 1.0 for value in values):
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}")
    return values[0] if len(values) == 1 else values
