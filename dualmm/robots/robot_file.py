"""A robot description file (TOML): a user's URDF with the tools, locks, home and base dualmm needs.

    urdf = "youbot_dual_arm.urdf"          # relative to this file
    package_dirs = [".."]                  # where package:// resolves (relative to this file)
    visuals = true                         # false: kinematics only, no mesh needed
    default_speed_limit = 3.14             # [rad/s or m/s] for joints whose URDF gives none (optional)
    tools = [                              # exactly two, arm 1 first
      { name = "arm1_tool", parent = "arm_link_5", offset = [0.0, 0.0, 0.0875] },
      { name = "arm2_tool", parent = "arm_2_link_5", offset = [0.0, 0.0, 0.0875] },
    ]                                      # { name = "frame" } alone: a frame the URDF has

    [lock]                                 # joint = value [rad or m]; glob patterns allowed
    arm_joint_5 = 2.9234
    "wheel_joint_*" = 0.0

    [home]                                 # start configuration, joint = value; the rest chosen
    arm_joint_1 = 2.95                     # well-conditioned (dualmm.robots.home)

    [base]
    kind = "mecanum"                       # mecanum | omni | none
    wheel_radius = 0.0475                  # [m]      (mecanum only, all four required)
    half_length = 0.228                    # [m]
    half_width = 0.158                     # [m]
    wheel_speed_limit = 10.0               # [rad/s]
    platform_speed_limits = [0.8, 0.8, 1.2]  # [m/s, m/s, rad/s] (optional; not for none)

    [xacro]                                # optional, for urdf = "….xacro" (dualmm.model.xacro)
    package_paths = ["../ws/src"]          # where $(find pkg) and package:// are looked up (after
                                           # --package-path, before ROS_PACKAGE_PATH, AMENT_PREFIX_PATH)
    [xacro.args]                           # the xacro's arguments, name = value (name:=value)
    prefix = "left_"

    [actuators]                            # optional (dualmm.model.actuators.Actuators); default:
                                           # the youBot's for its URDF, none for any other
    joint_acceleration = 3.0               # [rad/s²], all joints, or a table joint = limit
    wheel_acceleration = 20.0              # [rad/s²] per mecanum wheel
    joint_time_constant = 0.0              # [s] speed-loop lag, all joints or a table
    wheel_time_constant = 0.0              # [s]
    joint_torque = { arm_joint_4 = 2.0 }   # [N·m] all joints or a table (default: the URDF efforts)
    payload = 0.5                          # [kg] carried between the tools (JointTorqueLimit)
    max_internal_force = 20.0              # [N] what the object takes (the verdict; MuJoCo measures it)
    max_internal_moment = 2.0              # [N·m]
    max_grasp_shear = 0.01                 # [m] the tools' drift across the object (any plant)

:func:`load_robot_file` checks every key and value first; each mistake is one
:class:`RobotFileError` naming the file and the key. The URDF and the names in it are then checked
by :func:`~dualmm.robots.loading.load_robot`, whose errors are prefixed with the file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..core.user_files import read_user_toml
from ..errors import DualmmError, InvalidParameterError, XacroError
from ..model.actuators import Actuators
from ..model.mecanum import MecanumBase
from ..model.robot import Robot
from ..model.robot_spec import BASE_KINDS, ToolFrame
from ..model.xacro import is_xacro, xacro_arg_value
from .loading import BaseArgument, load_robot

__all__ = ["RobotFileError", "load_robot_file"]

TOP_KEYS = (
    "urdf",
    "package_dirs",
    "visuals",
    "default_speed_limit",
    "tools",
    "lock",
    "home",
    "base",
    "actuators",
    "xacro",
)
XACRO_KEYS = ("args", "package_paths")
TOOL_KEYS = ("name", "parent", "offset")
WHEEL_KEYS = ("wheel_radius", "half_length", "half_width", "wheel_speed_limit")
BASE_KEYS = ("kind", *WHEEL_KEYS, "platform_speed_limits")


class RobotFileError(DualmmError, ValueError):
    """A robot description file that cannot be used; the message names the file and the key."""


def load_robot_file(
    path: str | Path, *, package_dirs: Sequence[str | Path] = (), xacro_args: Mapping[str, str] | None = None
) -> Robot:
    """Load the robot a TOML description file describes (schema in the module docstring).

    ``package_dirs`` (``--package-path``) are searched before the file's own folders, and
    ``xacro_args`` (``--xacro-arg``) override its ``[xacro.args]``.

    Raises:
        RobotFileError: a missing or unreadable file, invalid TOML, an unknown key, a value of the
            wrong type, a missing URDF, or not exactly two tools; any error of the URDF, prefixed
            with the file.
    """
    path = Path(path)
    options = read_robot_file(path)
    options["package_dirs"] = [*package_dirs, *options["package_dirs"]]
    if xacro_args:
        if "xacro_args" not in options:
            raise RobotFileError(f"{path}: --xacro-arg given, but its urdf is not a .xacro file")
        options["xacro_args"] = {**options["xacro_args"], **xacro_args}
    try:
        robot = load_robot(**options)
    except RobotFileError:
        raise
    except DualmmError as exc:
        raise RobotFileError(f"{path}: {exc}") from exc
    # the user's robot is named after its file, even when its URDF is a bundled robot's
    # (recognised by its hash, whose home it then starts from)
    robot.name = path.stem
    if robot.spec is not None:
        robot.spec = replace(robot.spec, name=path.stem)
    return robot


def read_robot_file(path: str | Path) -> dict[str, Any]:
    """The keyword arguments of :func:`~dualmm.robots.loading.load_robot` a description file gives, checked.

    Raises:
        RobotFileError: see :func:`load_robot_file`.
    """
    path = Path(path)
    if not path.exists():
        raise RobotFileError(f"robot file not found: {path}")
    document = read_user_toml(path, what="robot file (TOML)", error=RobotFileError)
    where = _Where(path)
    where.only(document, TOP_KEYS, "")
    if "urdf" not in document:
        raise where.error("urdf", "missing: give the URDF file, relative to this file")
    name = where.kind(document, "urdf", str)
    if "\x00" in name:
        raise where.error("urdf", f"expected a file name without a NUL character; got {name!r}")
    urdf = path.parent / name
    if not urdf.is_file():
        raise where.error("urdf", f"file not found: {urdf}")
    folders = where.kind(document, "package_dirs", list, [])
    package_dirs = []
    for i, folder in enumerate(folders):
        if not isinstance(folder, str) or "\x00" in folder:
            raise where.error(
                f"package_dirs[{i}]", f"expected a folder name (a string, no NUL character); got {folder!r}"
            )
        package_dirs.append((path.parent / folder).resolve())
    options: dict[str, Any] = {
        "path": urdf,
        "package_dirs": package_dirs,
        "visuals": where.kind(document, "visuals", bool, True),
        "tools": _tools(where, document),
        "locked_joints": _values(where, document, "lock"),
        "home": _values(where, document, "home"),
    }
    _xacro(where, document, options)
    if "default_speed_limit" in document:
        options["default_speed_limit"] = where.positive(document, "default_speed_limit")
    options["base"], options["platform_speed_limits"] = _base(where, document.get("base"))
    if "actuators" in document:
        try:
            options["actuators"] = Actuators.from_mapping(where.kind(document, "actuators", dict))
        except InvalidParameterError as exc:
            raise where.error("actuators", str(exc)) from exc
    return options


class _Where:
    """Error messages that name the file and the key."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, key: str, problem: str) -> RobotFileError:
        return RobotFileError(f"{self.path}: {key}: {problem}")

    def only(self, table: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
        for key in table:
            if key not in allowed:
                raise self.error(f"{prefix}{key}", f"unknown key; expected one of {', '.join(allowed)}")

    def kind(
        self, table: Mapping[str, Any], key: str, kind: type, default: Any = None, prefix: str = ""
    ) -> Any:
        if key not in table:
            return default
        value = table[key]
        if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
            raise self.error(f"{prefix}{key}", f"expected {_KIND_NAMES[kind]}; got {value!r}")
        return value

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"expected a finite number; got {value!r}")
        return float(value)

    def positive(self, table: Mapping[str, Any], key: str, prefix: str = "") -> float:
        value = self.number(table[key], f"{prefix}{key}")
        if value <= 0:
            raise self.error(f"{prefix}{key}", f"expected a number > 0; got {value!r}")
        return value


_KIND_NAMES = {str: "a string", list: "an array", bool: "true or false", dict: "a table"}


def _tools(where: _Where, document: Mapping[str, Any]) -> list[str | ToolFrame]:
    if "tools" not in document:
        raise where.error("tools", "missing: give exactly two tools, arm 1 first")
    tools = where.kind(document, "tools", list)
    if len(tools) != 2:
        raise where.error("tools", f"expected exactly two tools (arm 1, arm 2); got {len(tools)}")
    parsed: list[str | ToolFrame] = []
    for i, tool in enumerate(tools):
        prefix = f"tools[{i}]."
        if not isinstance(tool, dict):
            raise where.error(
                f"tools[{i}]",
                f"expected a table {{ name = ..., parent = ..., offset = [x, y, z] }}; got {tool!r}",
            )
        where.only(tool, TOOL_KEYS, prefix)
        if "name" not in tool:
            raise where.error(f"{prefix}name", "missing: the tool frame's name")
        name = where.kind(tool, "name", str, prefix=prefix)
        if "parent" not in tool:
            if "offset" in tool:
                raise where.error(
                    f"{prefix}parent", "missing: an offset is measured in a parent link's frame"
                )
            parsed.append(name)
            continue
        parent = where.kind(tool, "parent", str, prefix=prefix)
        offset = where.kind(tool, "offset", list, [0.0, 0.0, 0.0], prefix=prefix)
        if len(offset) != 3:
            raise where.error(f"{prefix}offset", f"expected [x, y, z] in meters; got {offset!r}")
        x, y, z = (where.number(v, f"{prefix}offset") for v in offset)
        parsed.append(ToolFrame(name, parent, (x, y, z)))
    return parsed


def _xacro(where: _Where, document: Mapping[str, Any], options: dict[str, Any]) -> None:
    """The ``[xacro]`` table: ``xacro_args`` (strings) and its ``package_paths`` put first."""
    table = where.kind(document, "xacro", dict, None)
    if not is_xacro(options["path"]):
        if table is not None:
            raise where.error("xacro", f"only a .xacro urdf takes a [xacro] table; urdf is {options['path']}")
        return
    table = table or {}
    where.only(table, XACRO_KEYS, "xacro.")
    args = where.kind(table, "args", dict, {}, prefix="xacro.")
    try:
        options["xacro_args"] = {name: xacro_arg_value(name, value) for name, value in args.items()}
    except XacroError as exc:
        raise where.error("xacro.args", str(exc)) from exc
    folders = where.kind(table, "package_paths", list, [], prefix="xacro.")
    paths = []
    for i, folder in enumerate(folders):
        if not isinstance(folder, str) or "\x00" in folder:
            raise where.error(
                f"xacro.package_paths[{i}]",
                f"expected a folder name (a string, no NUL character); got {folder!r}",
            )
        paths.append((where.path.parent / folder).resolve())
    options["package_dirs"] = [*paths, *options["package_dirs"]]


def _values(where: _Where, document: Mapping[str, Any], key: str) -> dict[str, float]:
    table = where.kind(document, key, dict, {})
    return {name: where.number(value, f"{key}.{name}") for name, value in table.items()}


def _base(where: _Where, table: Any) -> tuple[BaseArgument, list[float] | None]:
    if table is None:
        return None, None
    if not isinstance(table, dict):
        raise where.error("base", f"expected a table [base]; got {table!r}")
    where.only(table, BASE_KEYS, "base.")
    if "kind" not in table:
        raise where.error("base.kind", f"missing: one of {', '.join(BASE_KINDS)}")
    kind = where.kind(table, "kind", str, prefix="base.")
    if kind not in BASE_KINDS:
        raise where.error("base.kind", f"expected one of {', '.join(BASE_KINDS)}; got {kind!r}")
    limits = None
    if "platform_speed_limits" in table:
        values = where.kind(table, "platform_speed_limits", list, prefix="base.")
        if len(values) != 3:
            raise where.error("base.platform_speed_limits", f"expected [u_l, u_m, omega] > 0; got {values!r}")
        limits = [where.number(v, "base.platform_speed_limits") for v in values]
        if min(limits) <= 0:
            raise where.error("base.platform_speed_limits", f"expected three numbers > 0; got {values!r}")
    if kind != "mecanum":
        extra = [key for key in WHEEL_KEYS if key in table]
        if extra:
            raise where.error(f"base.{extra[0]}", f"only a mecanum base has wheels (kind is {kind!r})")
        return kind, limits  # type: ignore[return-value]
    for key in WHEEL_KEYS:
        if key not in table:
            raise where.error(f"base.{key}", "missing: a mecanum base needs " + ", ".join(WHEEL_KEYS))
    radius, half_length, half_width, speed = (where.positive(table, key, "base.") for key in WHEEL_KEYS)
    return MecanumBase(radius, half_length, half_width, speed), limits
