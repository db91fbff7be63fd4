"""Loading a robot: a URDF (or a bundled one) into a :class:`~dualmm.model.robot.Robot` with its tools,
locked joints, base, home and record.

:func:`load_robot` checks the file (:mod:`dualmm.model.urdf`), builds the Pinocchio model (a planar root
joint added to fixed-base robots), adds tool frames by parent link and offset, locks joints, picks
the home (the bundled youBots' own, else the well-conditioned home of :mod:`dualmm.robots.home`) and
records how in ``robot.spec`` (:class:`~dualmm.model.robot_spec.RobotSpec`), which
:func:`load_robot_from_spec` rebuilds from (DESIGN.md §7).
"""

from __future__ import annotations

import fnmatch
import functools
import hashlib
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, choice, positive_finite
from ..core.numba_cache import user_cache_dir
from ..errors import InvalidParameterError, UnknownJointError, URDFError
from ..model.actuators import NO_ACTUATOR_LIMITS, YOUBOT_ACTUATORS, Actuators
from ..model.mecanum import YOUBOT_BASE, MecanumBase
from ..model.robot import Joint, Robot, one_dof_joints, set_joint_values
from ..model.robot_spec import BASE_KINDS, RobotSpec, ToolFrame
from ..model.urdf import Mimic, MissingMeshError, build_models, check_meshes, read_urdf
from ..model.xacro import expand_xacro, is_xacro
from .bundled import (
    BUNDLED_ROBOTS,
    DEFAULT_URDF,
    EXAMPLE_ROBOTS,
    example_robot_data_share_dirs,
    example_robot_urdf,
)
from .home import task_sigma_min, well_conditioned_home
from .tool_frames import ToolArgument, add_tool_frames, tool_arguments

__all__ = ["BaseArgument", "ToolArgument", "load_robot", "load_robot_from_spec"]

BaseArgument = MecanumBase | Literal["mecanum", "omni", "none"] | None


def load_robot(
    path: str | Path | None = None,
    tools: Sequence[ToolArgument] = ("arm1_tool", "arm2_tool"),
    locked_joints: Sequence[str] | Mapping[str, float] | None = None,
    base: BaseArgument = None,
    platform_speed_limits: npt.ArrayLike | None = None,
    default_speed_limit: float = math.pi,
    package_dirs: Sequence[str | Path] = (),
    *,
    home: Mapping[str, float] | None = None,
    visuals: bool = True,
    actuators: Actuators | None = None,
    xacro_args: Mapping[str, str] | None = None,
) -> Robot:
    """Load a dual-arm mobile manipulator from a URDF (or a xacro file, expanded to one).

    Args:
        path: the URDF (ROS conventions: meters, radians, ``package://`` meshes, a xacro expanded
            to URDF); None loads the bundled dual-arm youBot (``robots/youbot_dual.urdf``). The
            bundled URDFs (:data:`BUNDLED_ROBOTS`) get their home and the youBot's mecanum base; a
            file with a bundled robot's content is that robot wherever it lies.
        tools: the two tool frames (arm 1, arm 2), whose midpoint is the point of interest: each
            the name of a frame of the URDF, or ``(name, parent, offset)`` (or a
            :class:`~dualmm.model.robot_spec.ToolFrame`) to add a frame at ``offset`` [m] in the frame of
            the link ``parent``.
        locked_joints: joints that take no part in the task, fixed in the model. A mapping gives
            each its value [rad or m]; a sequence locks each at its value in ``home``, else (the
            bundled youBot) its home value, else Pinocchio's neutral value clipped into its
            limits. Names may be glob patterns (``"wheel_joint_*"``). A ``mimic`` joint must be
            locked with the joint it follows; listed without a value it takes
            ``multiplier · leader + offset``.
        base: the platform: a :class:`MecanumBase` (wheel speeds and their limit), ``"omni"``
            (holonomic, platform speed limits only), ``"none"`` (a fixed base: platform speed
            limits 0, which the ``qp`` solver enforces) or None (the youBot's wheels for the
            bundled robot, ``"omni"`` otherwise).
        platform_speed_limits: limits (> 0) on |u_l| [m/s], |u_m| [m/s], |ω| [rad/s]; None takes
            the largest speeds the wheels allow alone, or (0.5, 0.5, 1.0) without wheels.
        default_speed_limit: joint speed limit [rad/s or m/s] where the URDF gives none.
        package_dirs: where ``package://PKG/...`` meshes are looked up: folders holding PKG, or
            PKG's own folder (example-robot-data's share folder is added). For a xacro file, also
            where ``$(find PKG)`` is looked up first (:mod:`dualmm.model.xacro`).
        home: start values [rad or m] of some joints by name; the other joints of the bundled
            youBot take :data:`YOUBOT_HOME`, those of any other robot the well-conditioned home
            of :func:`dualmm.robots.home.well_conditioned_home` (within limits, largest σ_min of J).
        visuals: False loads the kinematics only (no mesh is read; empty geometry models).
        actuators: acceleration limits and speed-loop lags (:class:`~dualmm.model.actuators.Actuators`);
            None gives the bundled youBots :data:`~dualmm.model.actuators.YOUBOT_ACTUATORS` (3 rad/s²
            arm joints, 20 rad/s² wheels: assumed, not published) and any other robot none;
            ``Actuators()`` turns them off.
        xacro_args: with a ``.xacro`` ``path``: its arguments by name (``name:=value``), strings.

    A ``.xacro`` file is expanded (:func:`dualmm.model.xacro.expand_xacro`) and the URDF it gives is
    what is loaded and recorded (``spec.urdf_text``; ``spec.xacro`` the file, arguments and
    packages), so a saved run rebuilds without the packages. A URDF whose root joint is not planar
    gets one added (``buildModelFromUrdf(path, JointModelPlanar())``). ``robot.spec`` records all of the above
    (:class:`~dualmm.model.robot_spec.RobotSpec`), so that a saved run can rebuild its robot.

    Raises:
        URDFError: the file is missing, too large (:data:`~dualmm.model.urdf.MAX_URDF_BYTES`,
            :data:`~dualmm.model.urdf.MAX_URDF_LINKS`), not valid URDF, has no movable joint, a zero
            axis, lower > upper limits, an unlocked mimic joint, a missing mesh (naming where it
            looked), joints other than one-DOF ones below the root, or a lock of the planar root.
        UnknownFrameError: a tool parent or tool frame the model does not have (the message lists
            the names it has); :class:`~dualmm.errors.UnknownJointError`, its child, for a locked or
            home joint.
        InvalidParameterError: two identical tools, a lock or home value outside the joint's
            limits, platform speed limits ≤ 0, an unknown base kind, xacro_args for a file that
            is not a xacro.
        XacroError: a xacro file that cannot be expanded, an argument it does not know;
            :class:`~dualmm.errors.XacroPackageNotFoundError` for a package found nowhere.
    """
    xacro = None
    if path is not None and is_xacro(path):
        xacro = expand_xacro(path, xacro_args, package_dirs)
        package_dirs = [*package_dirs, *xacro.packages.values()]  # package:// meshes found there
        path = _cached_urdf(xacro.text)
    elif xacro_args:
        raise InvalidParameterError(f"xacro_args given for {path}, which is not a .xacro file")
    try:
        document = read_urdf(DEFAULT_URDF if path is None else path)
        source = _bundled_source(document.sha256)
        youbot = source in BUNDLED_ROBOTS  # a bundled youBot: its home and mecanum base
        tool_args = tool_arguments(tools)
        dirs = [Path(d).expanduser().resolve() for d in package_dirs]
        search = dirs + example_robot_data_share_dirs()
        if visuals:
            check_meshes(document, search)
        model, visual, collision = build_models(document, search, visuals)
    except URDFError as exc:
        if xacro is None:
            raise
        given = " ".join(f"{name}:={value}" for name, value in xacro.args.items())
        raise type(exc)(
            f"{xacro.path}{f' ({given})' if given else ''} expands to a URDF that cannot be used: {exc}"
        ) from None
    if model.joints[1].shortname() != "JointModelPlanar":
        raise URDFError(f"{document.path}: the root joint must be planar; got {model.joints[1].shortname()}")
    model.velocityLimit[3:] = np.where(
        np.isfinite(model.velocityLimit[3:]) & (model.velocityLimit[3:] > 0),
        model.velocityLimit[3:],
        positive_finite("default_speed_limit", default_speed_limit),
    )
    given_home = {str(k): float(as_array(f"home[{k!r}]", v, ())) for k, v in (home or {}).items()}
    preferred = {**(_home_by_name(BUNDLED_ROBOTS[source][1]) if youbot else {}), **given_home}
    locks = _lock_values(model, document.mimics, locked_joints, preferred)
    if locks:
        ids = [model.getJointId(name) for name in locks]
        q_reference = _clipped_neutral(model)
        set_joint_values(q_reference, one_dof_joints(model), locks)
        model, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids, q_reference)
    if model.nv <= 3:
        raise URDFError(
            f"{document.path}: no joint left to move below the planar root (locked: {list(locks)})"
        )
    tool_names = add_tool_frames(model, tool_args)
    base_model, base_record = _base(base, youbot)
    limits = _platform_speed_limits(platform_speed_limits, base_model, base_record["kind"])
    robot = Robot(model, visual, collision, document.path, tool_names, base_model, limits)
    free = {joint.name for joint in robot.joints}
    start = {name: value for name, value in preferred.items() if name in free}
    unknown = set(given_home) - free - set(locks)
    if unknown:
        raise UnknownJointError(
            f"unknown home joint(s) {', '.join(map(repr, sorted(unknown)))}; the model's joints are: "
            f"{', '.join(sorted(free))}"
        )
    _check_within_limits(robot.joints, start, "home")
    if free <= set(start):
        robot.home = robot.configuration(joints=start)
        method = "given" if free <= set(given_home) else source
    else:
        robot.home = well_conditioned_home(robot, fixed=start)
        method = "well-conditioned"
    robot.spec = RobotSpec(
        name=robot.name,
        source=source,
        urdf=str(document.path.resolve()) if xacro is None else str(xacro.path),
        urdf_sha256=document.sha256,
        urdf_text=None if source != "urdf" else document.text,
        tools=tool_names,
        tool_frames=tuple(t for t in tool_args if isinstance(t, ToolFrame)),
        locks=locks,
        base=base_record,
        platform_speed_limits=(float(limits[0]), float(limits[1]), float(limits[2])),
        default_speed_limit=float(default_speed_limit),
        package_dirs=tuple(str(d) for d in dirs),
        visuals=bool(visuals),
        home={
            "method": method,
            "sigma_min": task_sigma_min(robot, robot.home),
            "given": sorted(set(given_home) & free),
            "joints": dict(zip((j.name for j in robot.joints), robot.joint_positions(robot.home).tolist())),
        },
        xacro=None if xacro is None else xacro.record(),
    )
    if actuators is None:
        actuators = YOUBOT_ACTUATORS if youbot else NO_ACTUATOR_LIMITS
    if not isinstance(actuators, Actuators):
        raise InvalidParameterError(
            f"actuators must be a dualmm.model.actuators.Actuators; got {actuators!r}"
        )
    actuators.joint_accelerations(robot.joint_names)  # joint names checked once, here
    actuators.joint_time_constants(robot.joint_names)
    robot.actuators = actuators
    return robot


def load_robot_from_spec(spec: RobotSpec | Mapping[str, Any], *, visuals: bool | None = None) -> Robot:
    """Rebuild the robot a :class:`~dualmm.model.robot_spec.RobotSpec` (or its JSON form, as stored in
    ``Result.parameters["robot"]``) describes: the same model, tools, locks, base and home.

    A bundled robot is loaded from this install; any other from its recorded file if it still has
    the recorded content, else from the URDF text the spec carries (written once to the user cache
    folder). With ``visuals`` None the recorded choice is tried first and, if meshes are no longer
    found, the kinematics are loaded alone (a warning says so).

    Raises:
        URDFError: a record that is not a robot spec (the message names the key), or a URDF that
            no longer loads.
    """
    if isinstance(spec, Mapping) and "source" not in spec:
        return _load_legacy(spec)
    spec = spec if isinstance(spec, RobotSpec) else RobotSpec.from_json(spec)
    path = _spec_urdf(spec)
    frames = {tool.name: tool for tool in spec.tool_frames}
    kind = spec.base.get("kind")
    base: BaseArgument
    if kind == "mecanum":
        base = MecanumBase(
            spec.base["wheel_radius"],
            spec.base["half_length"],
            spec.base["half_width"],
            spec.base["wheel_speed_limit"],
        )
    else:
        base = "omni" if kind == "omni" else "none"
    options: dict[str, Any] = {
        "tools": [frames.get(name, name) for name in spec.tools],
        "locked_joints": dict(spec.locks),
        "base": base,
        "platform_speed_limits": None if kind == "none" else spec.platform_speed_limits,
        "default_speed_limit": spec.default_speed_limit,
        "package_dirs": [d for d in spec.package_dirs if Path(d).is_dir()],
        "home": spec.home.get("joints", {}),
    }
    try:
        robot = load_robot(path, visuals=spec.visuals if visuals is None else visuals, **options)
    except MissingMeshError as exc:
        if visuals is not None:
            raise
        warnings.warn(f"{exc}; loading the kinematics only", stacklevel=2)
        robot = load_robot(path, visuals=False, **options)
    if robot.spec is not None:
        robot.spec = replace(
            robot.spec, home=dict(spec.home), urdf=spec.urdf, xacro=spec.xacro, name=spec.name
        )
    robot.name = spec.name  # a robot file's own name, not its URDF's
    return robot


def _spec_urdf(spec: RobotSpec) -> Path:
    """Where the URDF of ``spec`` is on this machine (see :func:`load_robot_from_spec`)."""
    if spec.source in BUNDLED_ROBOTS:
        return BUNDLED_ROBOTS[spec.source][0]
    if spec.source in ("pr2", "baxter"):
        return example_robot_urdf(spec.source)
    recorded = Path(spec.urdf)
    if recorded.is_file() and hashlib.sha256(recorded.read_bytes()).hexdigest() == spec.urdf_sha256:
        return recorded
    return _cached_urdf(spec.urdf_text or "")


def _cached_urdf(text: str) -> Path:
    """The URDF ``text`` as a file of the user cache folder (named by its sha256, written once)."""
    copy = user_cache_dir() / "urdf" / f"{hashlib.sha256(text.encode()).hexdigest()}.urdf"
    if not copy.is_file():
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(text, encoding="utf-8")
    return copy


def _load_legacy(record: Mapping[str, Any]) -> Robot:
    """A robot recorded by dualmm ≤ 0.1 (``{"name", "urdf", "tools"}``): by path, the bundled youBot
    when that install is gone."""
    urdf, tools = record.get("urdf"), record.get("tools")
    if not isinstance(urdf, str) or not urdf or Path(urdf).name == DEFAULT_URDF.name:
        urdf = None if not isinstance(urdf, str) or not Path(urdf).is_file() else urdf
    if isinstance(tools, list) and len(tools) == 2 and all(isinstance(t, str) for t in tools):
        return load_robot(urdf, tools=tools)
    return load_robot(urdf)


@functools.lru_cache(maxsize=1)
def _bundled_hashes() -> dict[str, str]:
    """sha256 of each bundled URDF → its name (example robots only if example-robot-data is there)."""
    hashes = {
        hashlib.sha256(path.read_bytes()).hexdigest(): name for name, (path, _) in BUNDLED_ROBOTS.items()
    }
    for name in EXAMPLE_ROBOTS:
        try:
            hashes[hashlib.sha256(example_robot_urdf(name).read_bytes()).hexdigest()] = name
        except URDFError:
            continue  # example-robot-data not installed: that robot is never bundled
    return hashes


def _bundled_source(sha256: str) -> str:
    return _bundled_hashes().get(sha256, "urdf")


def _home_by_name(home: Mapping[str, Sequence[float]]) -> dict[str, float]:
    """A bundled home ({"arm1": angles, "arm2": angles}) by joint name (arm1_joint1, ...)."""
    return {f"{arm}_joint{i + 1}": value for arm, values in home.items() for i, value in enumerate(values)}


def _base(base: BaseArgument, youbot: bool) -> tuple[MecanumBase | None, dict[str, Any]]:
    """The wheel model and the JSON record of the platform kind."""
    if base is None:
        base = YOUBOT_BASE if youbot else "omni"
    if base == "mecanum":
        if not youbot:
            raise InvalidParameterError(
                "base 'mecanum' needs the wheel geometry: give a MecanumBase(wheel_radius, half_length, "
                "half_width, max_wheel_speed)"
            )
        base = YOUBOT_BASE
    if isinstance(base, MecanumBase):
        record = {
            "kind": "mecanum",
            "wheel_radius": base.wheel_radius,
            "half_length": base.half_length,
            "half_width": base.half_width,
            "wheel_speed_limit": base.max_wheel_speed,
        }
        return base, record
    return None, {"kind": choice("base", base, BASE_KINDS)}


def _platform_speed_limits(
    limits: npt.ArrayLike | None, base: MecanumBase | None, kind: str
) -> npt.NDArray[np.float64]:
    if kind == "none":
        if limits is not None:
            raise InvalidParameterError("a fixed base (base 'none') takes no platform_speed_limits")
        return np.zeros(3)
    if limits is None:
        return base.max_platform_speed if base is not None else np.array([0.5, 0.5, 1.0])
    array = as_array("platform_speed_limits", limits, (3,))
    if np.any(array <= 0):
        raise InvalidParameterError(
            f"platform_speed_limits must be three numbers > 0 ([m/s, m/s, rad/s]); got {array.tolist()}"
        )
    return array


def _clipped_neutral(model: pin.Model) -> npt.NDArray[np.float64]:
    """Pinocchio's neutral configuration with every bounded joint clipped into its limits."""
    q = pin.neutral(model)
    for joint in one_dof_joints(model):
        if not joint.continuous:
            q[joint.idx_q] = min(max(q[joint.idx_q], joint.lower), joint.upper)
    return q


def _lock_values(
    model: pin.Model,
    mimics: Sequence[Mimic],
    locked: Sequence[str] | Mapping[str, float] | None,
    preferred: Mapping[str, float],
) -> dict[str, float]:
    """The value [rad or m] of every joint to lock, checked (see :func:`load_robot`)."""
    joints = one_dof_joints(model)
    by_name = {joint.name: joint for joint in joints}
    root = model.names[1]
    requested: dict[str, float | None] = {}
    if locked:
        items = locked.items() if isinstance(locked, Mapping) else ((name, None) for name in locked)
        for key, value in items:
            if not isinstance(key, str):
                raise UnknownJointError(f"locked joint names must be strings; got {key!r}")
            if key == root:
                raise URDFError(
                    f"cannot lock {root!r}, the planar base joint: dualmm controls the platform; give the "
                    "robot a fixed base with base 'none' instead"
                )
            matches = (
                [n for n in by_name if fnmatch.fnmatchcase(n, key)] if any(c in key for c in "*?[") else []
            )
            if not matches and key not in by_name:
                raise UnknownJointError(
                    f"unknown joint {key!r} to lock; the model's joints are: {', '.join(by_name)}"
                )
            for name in matches or [key]:
                requested[name] = None if value is None else float(as_array(f"lock[{key!r}]", value, ()))
    neutral = _clipped_neutral(model)
    mimic_of = {m.joint: m for m in mimics}
    values: dict[str, float] = {}
    for name, value in requested.items():
        if value is None and name in mimic_of:
            continue  # from its leader, below
        if value is None:
            joint = by_name[name]
            value = preferred.get(name, float(neutral[joint.idx_q]) if not joint.continuous else 0.0)
        values[name] = value
    for mimic in mimics:
        if mimic.joint not in requested or mimic.leader not in requested:
            raise URDFError(
                f"joint {mimic.joint!r} mimics {mimic.leader!r} (q = {mimic.multiplier:g}·q_leader + "
                f"{mimic.offset:g}); dualmm does not model coupled joints: lock both "
                f"(locked_joints / [lock]), e.g. {mimic.leader} = 0.0"
            )
    pending = [m for m in mimics if m.joint not in values]
    while pending:  # a leader may itself follow another joint
        ready = [m for m in pending if m.leader in values]
        if not ready:
            raise URDFError(f"mimic joints follow each other in a cycle: {[m.joint for m in pending]}")
        for mimic in ready:
            values[mimic.joint] = mimic.multiplier * values[mimic.leader] + mimic.offset
            pending.remove(mimic)
    for mimic in mimics:
        expected = mimic.multiplier * values[mimic.leader] + mimic.offset
        if abs(values[mimic.joint] - expected) > 1e-9:
            raise InvalidParameterError(
                f"joint {mimic.joint!r} mimics {mimic.leader!r}: its lock value must be "
                f"{mimic.multiplier:g}·{values[mimic.leader]:g} + {mimic.offset:g} = {expected:g}; "
                f"got {values[mimic.joint]:g}"
            )
    _check_within_limits(joints, values, "lock")
    return {name: values[name] for name in requested}


def _check_within_limits(joints: Sequence[Joint], values: Mapping[str, float], what: str) -> None:
    by_name = {joint.name: joint for joint in joints}
    for name, value in values.items():
        joint = by_name[name]
        if not joint.continuous and not joint.lower - 1e-12 <= value <= joint.upper + 1e-12:
            raise InvalidParameterError(
                f"{what} value of joint {name!r} must be within its limits [{joint.lower:g}, "
                f"{joint.upper:g}]; got {value:g}"
            )
