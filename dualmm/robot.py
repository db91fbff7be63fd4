"""The robot model: a Pinocchio model of a mobile base with two tool frames.

Pinocchio maps the URDF ``planar`` root joint to SE(2): the configuration holds
[x, y, cos ψ, sin ψ] and the velocity [u_l, u_m, ω] is expressed in the platform frame, exactly
the inputs of Eq. (5) (DESIGN.md §2). For the bundled dual-arm youBot::

    q = [x, y, cos ψ, sin ψ, q11, q21, q31, q41, q12, q22, q32, q42]        (12,)
    v = [u_l, u_m, ω, q̇11, q̇21, q̇31, q̇41, q̇12, q̇22, q̇32, q̇42]             (11,)

Any URDF with two tool frames works: one with a fixed base (PR2, Baxter) gets a planar root joint
added, and joints that take no part in the task (head, grippers) can be locked.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ._checks import as_array, positive_finite
from ._compile import compiled
from .configuration import Configuration
from .errors import InvalidArrayError, UnknownFrameError, URDFError
from .limits import VelocityBounds, default_limits
from .mecanum import YOUBOT_BASE, MecanumBase
from .plants.ideal import check_integrator, integrate

__all__ = [
    "BUNDLED_ROBOTS",
    "DEFAULT_URDF",
    "YOUBOT5_HOME",
    "YOUBOT5_URDF",
    "YOUBOT_HOME",
    "Robot",
    "load_robot",
]

DEFAULT_URDF: Path = Path(str(resources.files("dualmm") / "robots" / "youbot_dual.urdf"))
"""The bundled dual-arm youBot, ``robots/youbot_dual.urdf`` (shipped inside the package)."""

YOUBOT_HOME = {"arm1": (math.pi / 2, 1.3, -1.4, -0.4), "arm2": (math.pi / 2, 1.3, -1.4, -0.4)}
"""Home joint angles [rad] of the dual-arm youBot: both arms turned to the platform's left
(q1 = 90°), elbows bent, grippers pitched 29° down. Every joint is ≥ 1.1 rad inside its limits;
the tools are 0.294 m apart (= 2a), 0.367 m left of the platform axis and 0.274 m above the floor,
so the carried object is horizontal and parallel to the platform's x axis."""

YOUBOT5_URDF: Path = Path(str(resources.files("dualmm") / "robots" / "youbot_dual_5dof.urdf"))
"""The bundled dual-arm youBot with the real 5-DOF arms (wrist roll), 13 DOF (DESIGN.md §1b)."""

YOUBOT5_HOME = {
    "arm1": (math.pi / 2, 1.3, -1.4, -0.4, 0.0),
    "arm2": (-math.pi / 2, 1.3, -1.4, -0.4, 0.0),
}
"""Home joint angles [rad] of the 5-DOF youBot: the pitches of :data:`YOUBOT_HOME`, both arms turned
to the platform's left (arm 2 is mounted yawed 180°, so its q1 is −90°), wrists unrolled. The tools
are 0.294 m apart, 0.400 m left of the platform axis, at the same height: the object is horizontal
and parallel to the platform's x axis."""

BUNDLED_ROBOTS: dict[str, tuple[Path, Mapping[str, Any]]] = {
    "youbot": (DEFAULT_URDF, YOUBOT_HOME),
    "youbot5": (YOUBOT5_URDF, YOUBOT5_HOME),
}
"""The URDFs shipped with dualmm by name (``--robot``), with their home configurations; both get the
youBot's mecanum base."""

UNIT_COMPLEX_TOLERANCE = 1e-6
"""Largest accepted |cos² + sin² − 1| of the [cos, sin] pairs of q (planar and continuous joints)."""


@dataclass(frozen=True)
class _Joint:
    """A one-DOF joint of the model: where it sits in q and v, and its limits."""

    name: str
    idx_q: int
    idx_v: int
    continuous: bool  # nq = 2 ([cos, sin]), unbounded
    lower: float  # [rad] or [m]; -inf for continuous joints
    upper: float
    max_speed: float  # [rad/s] or [m/s]


class Robot:
    """A mobile base (planar root joint) carrying two arms, each ending at a tool frame.

    Build it with :func:`load_robot`. The methods share one ``pinocchio.Data``: a ``Robot`` is not
    thread-safe; give each thread or process its own.

    Attributes:
        model: the Pinocchio model (root joint: planar, nq = 4, nv = 3).
        data: its data.
        visual_model, collision_model: Pinocchio geometry models from the URDF.
        urdf_path: the URDF file.
        name: the model's name.
        tools: names of the two tool frames (arm 1, arm 2).
        tool_frame_ids: their Pinocchio frame ids.
        base: mecanum geometry for wheel speeds and the wheel-speed limit, or None.
        platform_speed_limits: (3,) limits on |u_l| [m/s], |u_m| [m/s], |ω| [rad/s].
        arm_joints: names of the joints of each arm (the chain to each tool, less shared joints).
        arm_velocity_indices: two integer arrays, the indices of each arm's joints in v.
        home: (nq,) the home configuration.
    """

    platform_velocity_indices = np.arange(3)

    def __init__(
        self,
        model: pin.Model,
        visual_model: pin.GeometryModel,
        collision_model: pin.GeometryModel,
        urdf_path: Path,
        tools: tuple[str, str],
        base: MecanumBase | None,
        platform_speed_limits: npt.ArrayLike,
        home: Mapping[str, Any] | None = None,  # keyword arguments of configuration()
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.collision_model = collision_model
        self.urdf_path = urdf_path
        self.name = model.name
        self.tools = tools
        self.tool_frame_ids = tuple(_frame_id(model, name) for name in tools)
        self.base = base
        self.platform_speed_limits = as_array("platform_speed_limits", platform_speed_limits, (3,))
        self._joints = _one_dof_joints(model)
        chains = [_chain_joint_ids(model, model.frames[fid].parentJoint) for fid in self.tool_frame_ids]
        self.arm_joints = tuple(
            tuple(model.names[j] for j in chain if j not in other)
            for chain, other in zip(chains, chains[::-1])
        )
        by_name = {joint.name: joint for joint in self._joints}
        self.arm_velocity_indices = tuple(
            np.array([by_name[name].idx_v for name in arm], dtype=int) for arm in self.arm_joints
        )
        self._idx_v = np.array([joint.idx_v for joint in self._joints], dtype=int)
        self._lower = np.array([joint.lower for joint in self._joints])
        self._upper = np.array([joint.upper for joint in self._joints])
        self._max_speed = np.array([joint.max_speed for joint in self._joints])
        self._bounded = ~np.array([joint.continuous for joint in self._joints])
        self._bounded_idx_q = np.array([j.idx_q for j in self._joints if not j.continuous], dtype=int)
        self._joint_idx_q = np.array([joint.idx_q for joint in self._joints], dtype=np.int64)
        self._continuous_idx_q = np.array([j.idx_q for j in self._joints if j.continuous], dtype=int)
        # q indices of the [cos, sin] pairs: ψ and each continuous joint
        self._unit_pairs = np.array([2, *(j.idx_q for j in self._joints if j.continuous)], dtype=np.int64)
        self._bounded_lower = self._lower[self._bounded]
        self._bounded_upper = self._upper[self._bounded]
        self.home = self._default_home()
        if home is not None:
            self.home = self.configuration(**home)  # built on the default home

    # -- configuration --------------------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Dimension of the configuration q."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Dimension of the velocity v (the number of DOF)."""
        return int(self.model.nv)

    @property
    def joint_q_indices(self) -> npt.NDArray[np.int64]:
        """(nv − 3,) index into q of every one-DOF joint, in the order of v[3:] (the first of the
        [cos, sin] pair for a continuous joint)."""
        return self._joint_idx_q.copy()

    def frame_id(self, frame: int | str) -> int:
        """The Pinocchio id of a frame given by name (or its id, returned as it is).

        Raises:
            UnknownFrameError: a name the model does not have, or an id out of range.
        """
        if isinstance(frame, str):
            return _frame_id(self.model, frame)
        if isinstance(frame, bool) or not 0 <= int(frame) < self.model.nframes:
            raise UnknownFrameError(f"frame id {frame!r} out of range [0, {self.model.nframes})")
        return int(frame)

    def configuration(
        self,
        x: float = 0.0,
        y: float = 0.0,
        psi: float = 0.0,
        arm1: npt.ArrayLike | None = None,
        arm2: npt.ArrayLike | None = None,
        joints: Mapping[str, float] | None = None,
    ) -> npt.NDArray[np.float64]:
        """The configuration q (nq,) of a platform pose and joint angles.

        Args:
            x, y: platform position in the world [m].
            psi: platform heading ψ [rad].
            arm1, arm2: joint angles of each arm [rad], in the order of ``arm_joints``; None
                keeps the home values.
            joints: other joint values by name (e.g. a torso joint shared by both arms).

        Raises:
            InvalidArrayError: an arm vector of the wrong length or with non-finite values.
            UnknownFrameError: a name in ``joints`` that the model does not have.
        """
        q = self.home.copy()
        psi = float(as_array("psi", psi, ()))
        q[:4] = [float(as_array("x", x, ())), float(as_array("y", y, ())), math.cos(psi), math.sin(psi)]
        values = dict(joints or {})
        for name, arm, names in (("arm1", arm1, self.arm_joints[0]), ("arm2", arm2, self.arm_joints[1])):
            if arm is not None:
                values.update(zip(names, as_array(name, arm, (len(names),))))
        _set_joint_values(q, self._joints, values)
        return q

    def split(
        self, q: npt.ArrayLike
    ) -> tuple[float, float, float, npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Inverse of :meth:`configuration`: (x [m], y [m], ψ [rad], arm1 angles, arm2 angles).

        Raises:
            InvalidArrayError: q of the wrong shape, non-finite, or with a non-unit [cos, sin] pair.
        """
        q = self.check_configuration(q)
        angles = self.joint_positions(q)
        by_name = dict(zip((joint.name for joint in self._joints), angles))
        arm1, arm2 = (np.array([by_name[name] for name in arm]) for arm in self.arm_joints)
        return float(q[0]), float(q[1]), math.atan2(q[3], q[2]), arm1, arm2

    def joint_positions(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Angles [rad] (or positions [m]) of every one-DOF joint, in the order of v[3:].

        Args:
            q: (nq,) a configuration, or (..., nq) many (e.g. a simulation's K rows at once).

        Returns:
            (nv − 3,) or (..., nv − 3); a continuous joint's angle is atan2(sin, cos) of its pair.

        Raises:
            InvalidArrayError: q not finite real numbers of shape (..., nq).
        """
        q = as_array("q", q, None)
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise InvalidArrayError(f"q must have shape (..., {self.nq}); got shape {q.shape}")
        positions = q[..., self._joint_idx_q]  # a fresh array (fancy indexing)
        if self._continuous_idx_q.size:
            cos, sin = q[..., self._continuous_idx_q], q[..., self._continuous_idx_q + 1]
            positions[..., ~self._bounded] = np.arctan2(sin, cos)
        return positions

    def check_configuration(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Return q as a (nq,) float array after checking it.

        Raises:
            InvalidArrayError: wrong shape, NaN/inf, or a [cos, sin] pair off the unit circle.
        """
        array = q if isinstance(q, np.ndarray) and q.dtype == np.float64 else None
        if array is None or array.shape != (self.nq,):
            array = as_array("q", q, (self.nq,))
        # one compiled pass: finiteness, then the unit pairs
        code, i = _configuration_error(array, self._unit_pairs, UNIT_COMPLEX_TOLERANCE)
        if code == _NOT_FINITE:
            raise InvalidArrayError(f"q must be finite; got {array[i]} at index ({i},)")
        if code == _OFF_CIRCLE:
            norm = math.hypot(float(array[i]), float(array[i + 1]))
            raise InvalidArrayError(
                f"q[{i}:{i + 2}] must be a unit [cos, sin] pair; got {array[i : i + 2]} "
                f"(norm {norm:.6g}); build q with Robot.configuration()"
            )
        return array

    def random_configuration(
        self, rng: np.random.Generator, position_range: float = 1.0
    ) -> npt.NDArray[np.float64]:
        """A random q: platform uniform in [−position_range, position_range]² [m] with any
        heading, every joint uniform within its limits (continuous joints: any angle)."""
        q = pin.neutral(self.model)
        psi = rng.uniform(-math.pi, math.pi)
        q[:4] = [*rng.uniform(-position_range, position_range, 2), math.cos(psi), math.sin(psi)]
        for joint in self._joints:
            if joint.continuous:
                angle = rng.uniform(-math.pi, math.pi)
                q[joint.idx_q : joint.idx_q + 2] = math.cos(angle), math.sin(angle)
            else:
                q[joint.idx_q] = rng.uniform(joint.lower, joint.upper)
        return q

    def integrate(
        self, q: npt.ArrayLike, v: npt.ArrayLike, dt: float, method: str = "lie"
    ) -> npt.NDArray[np.float64]:
        """The configuration after applying v (nv,) for dt [s] (:func:`dualmm.plants.integrate`).

        ``"lie"``: ``pinocchio.integrate(model, q, v·dt)``, exact on SE(2) for constant v.
        ``"euler"``: the paper's forward Euler on Eq. (5) for the platform,
        [x, y, ψ] += dt·R(ψ)·[u_l, u_m, ω], and q += dt·q̇ for the joints. Both agree exactly
        when ω = 0.

        Raises:
            InvalidArrayError: q or v of the wrong shape or non-finite.
            InvalidParameterError: dt not finite and > 0, or an unknown method.
        """
        q = self.check_configuration(q)
        v = as_array("v", v, (self.nv,))
        dt = positive_finite("dt", dt)
        return integrate(self.model, q, v, dt, check_integrator("method", method))

    # -- kinematics -----------------------------------------------------------------------------

    def tool_positions(self, q: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """World positions p1, p2 (3,) [m] of the two tool frames (Eq. (1)).

        Raises:
            InvalidArrayError: bad q.
        """
        p = Configuration(self, q).p_tools
        return p[0].copy(), p[1].copy()

    def tool_jacobians(self, q: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Translational Jacobians J1, J2 (3, nv) of the tool frames, world-aligned, w.r.t. v.

        ``ṗ_i = J_i v`` with ``p_i`` in the world frame and v = [u_l, u_m, ω, q̇...]: the
        translational rows of :attr:`dualmm.configuration.Configuration.J_tools`.

        Raises:
            InvalidArrayError: bad q.
        """
        J = Configuration(self, q).J_tools
        return J[0, :3].copy(), J[1, :3].copy()

    # -- limits ---------------------------------------------------------------------------------

    def velocity_bounds(self, q: npt.ArrayLike, period: float) -> VelocityBounds:
        """Deprecated: the intersection of :func:`dualmm.limits.default_limits` at q for one period
        T0, ``VelocityBounds.combine([limit.compute(Configuration(robot, q), T0) for limit in
        default_limits(robot)])``.

        Raises:
            InvalidArrayError: bad q. InvalidParameterError: period not finite and > 0.
        """
        warnings.warn(
            "Robot.velocity_bounds is deprecated; combine dualmm.limits.default_limits(robot) instead",
            DeprecationWarning,
            stacklevel=2,
        )
        configuration = Configuration(self, q)
        period = positive_finite("period", period)
        return VelocityBounds.combine(
            [limit.compute(configuration, period) for limit in default_limits(self)]
        )

    def joint_limits(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(lower, upper, max speed) of every one-DOF joint, in the order of v[3:]
        (continuous joints: ∓inf)."""
        return self._lower.copy(), self._upper.copy(), self._max_speed.copy()

    def _default_home(self) -> npt.NDArray[np.float64]:
        """Neutral configuration with every bounded joint moved inside its limits."""
        q = pin.neutral(self.model)
        lower, upper = self._bounded_lower, self._bounded_upper
        inside = np.clip(q[self._bounded_idx_q], lower, upper)
        at_limit = (inside <= lower) | (inside >= upper)
        inside[at_limit] = 0.5 * (lower + upper)[at_limit]
        q[self._bounded_idx_q] = inside
        return q


def load_robot(
    path: str | Path | None = None,
    tools: tuple[str, str] = ("arm1_tool", "arm2_tool"),
    locked_joints: Sequence[str] | Mapping[str, float] | None = None,
    base: MecanumBase | None = None,
    platform_speed_limits: npt.ArrayLike | None = None,
    default_speed_limit: float = math.pi,
    package_dirs: Sequence[str | Path] = (),
) -> Robot:
    """Load a dual-arm mobile manipulator from a URDF.

    Args:
        path: the URDF; None loads the bundled dual-arm youBot (``robots/youbot_dual.urdf``). The
            bundled URDFs (:data:`BUNDLED_ROBOTS`) get their home and the youBot's mecanum base.
        tools: the two tool frames (arm 1, arm 2); their midpoint is the point of interest.
        locked_joints: joints that take no part in the task, locked at the given values (a
            mapping) or at their home value (a sequence of names).
        base: the mecanum geometry; None uses the youBot's for the bundled URDF and no wheels
            otherwise.
        platform_speed_limits: limits on |u_l| [m/s], |u_m| [m/s], |ω| [rad/s]; None takes the
            largest speeds the wheels allow alone, or (0.5, 0.5, 1.0) without wheels.
        default_speed_limit: joint speed limit [rad/s or m/s] where the URDF gives none.
        package_dirs: where ``package://`` mesh paths are looked up (example-robot-data's share
            folder is added).

    A URDF whose root joint is not planar gets one added
    (``buildModelFromUrdf(path, JointModelPlanar())``).

    Raises:
        URDFError: the file is missing, not valid URDF XML, or has joints other than one-DOF ones
            below the root.
        UnknownFrameError: a tool frame or locked joint the URDF does not have (the message lists
            the names it has).
    """
    urdf_path = DEFAULT_URDF if path is None else Path(path)
    bundled_home = {p.resolve(): home for p, home in BUNDLED_ROBOTS.values()}.get(urdf_path.resolve())
    bundled = bundled_home is not None
    _check_urdf_file(urdf_path)
    if len(tools) != 2:
        raise UnknownFrameError(f"tools must name exactly two frames; got {tools!r}")
    planar_root = _root_joint_is_planar(urdf_path)
    dirs = [str(d) for d in package_dirs] + [str(d) for d in example_robot_data_share_dirs()]
    try:
        if planar_root:
            model = pin.buildModelFromUrdf(str(urdf_path))
        else:
            model = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelPlanar())
        visual = pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL, package_dirs=dirs)
        collision = pin.buildGeomFromUrdf(
            model, str(urdf_path), pin.GeometryType.COLLISION, package_dirs=dirs
        )
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"Pinocchio cannot build a model from {urdf_path}: {exc}") from exc
    if model.joints[1].shortname() != "JointModelPlanar":
        raise URDFError(f"{urdf_path}: the root joint must be planar; got {model.joints[1].shortname()}")
    model.velocityLimit[3:] = np.where(
        np.isfinite(model.velocityLimit[3:]) & (model.velocityLimit[3:] > 0),
        model.velocityLimit[3:],
        positive_finite("default_speed_limit", default_speed_limit),
    )
    for name in tools:
        _frame_id(model, name)
    if locked_joints:
        model, visual, collision = _lock_joints(model, visual, collision, locked_joints)
    if base is None and bundled:
        base = YOUBOT_BASE
    if platform_speed_limits is None:
        platform_speed_limits = base.max_platform_speed if base is not None else (0.5, 0.5, 1.0)
    return Robot(
        model,
        visual,
        collision,
        urdf_path,
        (tools[0], tools[1]),
        base,
        platform_speed_limits,
        home=bundled_home
        if bundled and tuple(tools) == ("arm1_tool", "arm2_tool") and not locked_joints
        else None,
    )


_NOT_FINITE, _OFF_CIRCLE = 1, 2  # codes of _configuration_error


@compiled
def _configuration_error(
    q: npt.NDArray[np.float64], pair_starts: npt.NDArray[np.int64], tolerance: float
) -> tuple[int, int]:
    """(_NOT_FINITE, i) if q[i] is NaN/inf, else (_OFF_CIRCLE, i) for the first [cos, sin] pair
    q[i:i+2] (i in pair_starts) with |cos² + sin² − 1| > tolerance, else (0, 0)."""
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return _NOT_FINITE, i
    for i in pair_starts:
        if abs(q[i] * q[i] + q[i + 1] * q[i + 1] - 1.0) > tolerance:
            return _OFF_CIRCLE, i
    return 0, 0


def _check_urdf_file(path: Path) -> None:
    if not path.is_file():
        raise URDFError(f"URDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise URDFError(f"{path} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise URDFError(f"{path} is not a URDF: the root element is <{root.tag}>, expected <robot>")


def _root_joint_is_planar(path: Path) -> bool:
    """True if the URDF's first joint from its root link is a planar joint."""
    root = ET.parse(path).getroot()
    joints = root.findall("joint")
    children = {child.get("link") for j in joints if (child := j.find("child")) is not None}
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    from_root = [
        j for j in joints if (parent := j.find("parent")) is not None and parent.get("link") in roots
    ]
    return len(from_root) == 1 and from_root[0].get("type") == "planar"


def _frame_id(model: pin.Model, name: str) -> int:
    if not model.existFrame(name):
        names = ", ".join(frame.name for frame in model.frames)
        raise UnknownFrameError(f"unknown frame {name!r}; the model has: {names}")
    return int(model.getFrameId(name))


def _chain_joint_ids(model: pin.Model, joint_id: int) -> list[int]:
    """Ids of the joints from the root (excluded: universe and the planar joint) to joint_id."""
    chain = []
    while joint_id > 1:
        chain.append(joint_id)
        joint_id = model.parents[joint_id]
    return chain[::-1]


def _one_dof_joints(model: pin.Model) -> list[_Joint]:
    joints = []
    for joint_id in range(2, model.njoints):
        joint = model.joints[joint_id]
        if joint.nv != 1 or joint.nq not in (1, 2):
            raise URDFError(
                f"joint {model.names[joint_id]!r} is a {joint.shortname()} (nq={joint.nq}, nv={joint.nv}); "
                "below the planar root only one-DOF joints (revolute, continuous, prismatic) are supported"
            )
        continuous = joint.nq == 2
        lower = -math.inf if continuous else float(model.lowerPositionLimit[joint.idx_q])
        upper = math.inf if continuous else float(model.upperPositionLimit[joint.idx_q])
        joints.append(
            _Joint(
                model.names[joint_id],
                joint.idx_q,
                joint.idx_v,
                continuous,
                lower,
                upper,
                float(model.velocityLimit[joint.idx_v]),
            )
        )
    return joints


def _lock_joints(
    model: pin.Model,
    visual: pin.GeometryModel,
    collision: pin.GeometryModel,
    locked: Sequence[str] | Mapping[str, float],
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Reduce the model, fixing the named joints (at their home or given values)."""
    values = dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked)
    names = [model.names[j] for j in range(model.njoints)]
    unknown = [name for name in values if name not in names]
    if unknown:
        raise UnknownFrameError(
            f"unknown joint(s) {', '.join(map(repr, unknown))}; the model has: {', '.join(names[1:])}"
        )
    q_reference = pin.neutral(model)
    _set_joint_values(q_reference, _one_dof_joints(model), {k: v for k, v in values.items() if v is not None})
    ids = [model.getJointId(name) for name in values]
    reduced, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids, q_reference)
    return reduced, visual, collision


def _set_joint_values(
    q: npt.NDArray[np.float64], joints: Sequence[_Joint], values: Mapping[str, float]
) -> None:
    """Write joint angles [rad] (or positions [m]) by name into q, in place."""
    by_name = {joint.name: joint for joint in joints}
    for name, value in values.items():
        if name not in by_name:
            raise UnknownFrameError(f"unknown joint {name!r}; the model has: {', '.join(by_name)}")
        joint = by_name[name]
        value = float(as_array(name, value, ()))
        if joint.continuous:
            q[joint.idx_q : joint.idx_q + 2] = math.cos(value), math.sin(value)
        else:
            q[joint.idx_q] = value


def example_robot_data_share_dirs() -> list[Path]:
    """Folders holding ``example-robot-data/robots`` (for ``package://example-robot-data/...``)."""
    import sys

    candidates = [Path(p) / "cmeel.prefix" / "share" for p in sys.path if p]
    candidates += [Path(sys.prefix) / "share"]
    return [d for d in dict.fromkeys(candidates) if (d / "example-robot-data" / "robots").is_dir()]
