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

import fnmatch
import functools
import hashlib
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, choice, positive_finite
from ..core.compile import compiled
from ..core.lie import INTEGRATORS, check_integrator, integrate, integrate_into
from ..core.numba_cache import user_cache_dir
from ..errors import InvalidArrayError, InvalidParameterError, UnknownFrameError, UnknownJointError, URDFError
from ..kinematics.configuration import Configuration
from ..limits import VelocityBounds, default_limits
from ..plants.ideal import joint_table
from .actuators import NO_ACTUATOR_LIMITS, YOUBOT_ACTUATORS, Actuators
from .mecanum import YOUBOT_BASE, MecanumBase
from .robot_spec import BASE_KINDS, RobotSpec, ToolFrame
from .urdf import Mimic, MissingMeshError, build_models, check_meshes, read_urdf

__all__ = [
    "BUNDLED_ROBOTS",
    "DEFAULT_URDF",
    "YOUBOT5_HOME",
    "YOUBOT5_URDF",
    "YOUBOT_HOME",
    "Robot",
    "ToolFrame",
    "load_robot",
    "load_robot_from_spec",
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
        tool_placement_views: ((3,), (3, 3)) translation and rotation of each tool in ``data.oMf``,
            views that follow every placement update of ``data`` (read them right after one).
        base: mecanum geometry for wheel speeds and the wheel-speed limit, or None.
        platform_speed_limits: (3,) limits on |u_l| [m/s], |u_m| [m/s], |ω| [rad/s].
        arm_joints: names of the joints of each arm (the chain to each tool, less shared joints).
        arm_velocity_indices: two integer arrays, the indices of each arm's joints in v.
        home: (nq,) the home configuration.
        spec: what :func:`load_robot` built it from (None for a robot built directly), enough to
            rebuild it (:meth:`from_spec`).
        actuators: acceleration limits and speed-loop lags of the joints and wheels
            (:class:`~dualmm.model.actuators.Actuators`; none unless :func:`load_robot` sets them).
    """

    platform_velocity_indices = np.arange(3)
    actuators: Actuators = NO_ACTUATOR_LIMITS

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
        spec: RobotSpec | None = None,
    ) -> None:
        self.spec = spec
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.collision_model = collision_model
        self.urdf_path = urdf_path
        self.name = model.name
        self.tools = tools
        self.tool_frame_ids = tuple(_frame_id(model, name) for name in tools)
        _check_tools_apart(model, tools, self.tool_frame_ids)
        # (translation, rotation) of each tool's placement in data.oMf: views that Pinocchio updates
        self.tool_placement_views = tuple(
            (self.data.oMf[fid].translation, self.data.oMf[fid].rotation) for fid in self.tool_frame_ids
        )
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
        self._integration_joints = joint_table(self)  # for the compiled integrate
        self.home = self._default_home()
        if home is not None:
            self.home = self.configuration(**home)  # built on the default home

    @classmethod
    def from_spec(cls, spec: RobotSpec | Mapping[str, Any], *, visuals: bool | None = None) -> Robot:
        """The robot a recorded spec describes: :func:`load_robot_from_spec`."""
        return load_robot_from_spec(spec, visuals=visuals)

    def record(self) -> dict[str, Any]:
        """The JSON-ready record of this robot for a result file (``Result.parameters["robot"]``):
        ``spec.to_json()``, or name, URDF path and tools for a robot built without :func:`load_robot`."""
        if self.spec is not None:
            return self.spec.to_json()
        return {"name": self.name, "urdf": str(self.urdf_path), "tools": list(self.tools)}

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
    def joint_names(self) -> tuple[str, ...]:
        """Names of the one-DOF joints, in the order of v[3:]."""
        return tuple(joint.name for joint in self._joints)

    @property
    def joint_q_indices(self) -> npt.NDArray[np.int64]:
        """(nv − 3,) index into q of every one-DOF joint, in the order of v[3:] (the first of the
        [cos, sin] pair for a continuous joint)."""
        return self._joint_idx_q.copy()

    @property
    def unit_pairs(self) -> npt.NDArray[np.int64]:
        """Indices into q of the first entry of every [cos, sin] pair (the heading ψ, continuous joints)."""
        return self._unit_pairs.copy()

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
            UnknownJointError: a name in ``joints`` that the model does not have.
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
        code, i = configuration_error(array, self._unit_pairs, UNIT_COMPLEX_TOLERANCE)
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
        if (  # float64 arrays of the right shapes, a valid dt and method: one compiled pass
            q.__class__ is np.ndarray
            and v.__class__ is np.ndarray
            and q.dtype == v.dtype == np.float64  # type: ignore[union-attr]
            and q.shape == (self.nq,)  # type: ignore[union-attr]
            and v.shape == (self.nv,)  # type: ignore[union-attr]
            and dt.__class__ is float
            and 0.0 < dt < math.inf
            and method in INTEGRATORS
        ):
            q_next = np.empty(self.nq)
            if _checked_integration(
                q, self._unit_pairs, v, dt, method == "euler", self._integration_joints, q_next
            ):
                return q_next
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
        translational rows of :attr:`dualmm.kinematics.configuration.Configuration.J_tools`.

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


ToolArgument = str | ToolFrame | tuple[str, str, npt.ArrayLike]
"""A tool: the name of a frame of the URDF, or (name, parent link, offset [m] in the link's frame)."""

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
) -> Robot:
    """Load a dual-arm mobile manipulator from a URDF.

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
            PKG's own folder (example-robot-data's share folder is added).
        home: start values [rad or m] of some joints by name; the other joints of the bundled
            youBot take :data:`YOUBOT_HOME`, those of any other robot the well-conditioned home
            of :func:`dualmm.robots.home.well_conditioned_home` (within limits, largest σ_min of J).
        visuals: False loads the kinematics only (no mesh is read; empty geometry models).
        actuators: acceleration limits and speed-loop lags (:class:`~dualmm.model.actuators.Actuators`);
            None gives the bundled youBots :data:`~dualmm.model.actuators.YOUBOT_ACTUATORS` (3 rad/s²
            arm joints, 20 rad/s² wheels: assumed, not published) and any other robot none;
            ``Actuators()`` turns them off.

    A URDF whose root joint is not planar gets one added
    (``buildModelFromUrdf(path, JointModelPlanar())``). ``robot.spec`` records all of the above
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
            limits, platform speed limits ≤ 0, an unknown base kind.
    """
    document = read_urdf(DEFAULT_URDF if path is None else path)
    source = _bundled_source(document.sha256)
    youbot = source in BUNDLED_ROBOTS  # a bundled youBot: its home and mecanum base
    tool_args = _tool_arguments(tools)
    dirs = [Path(d).expanduser().resolve() for d in package_dirs]
    search = dirs + example_robot_data_share_dirs()
    if visuals:
        check_meshes(document, search)
    model, visual, collision = build_models(document, search, visuals)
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
        _set_joint_values(q_reference, _one_dof_joints(model), locks)
        model, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids, q_reference)
    if model.nv <= 3:
        raise URDFError(
            f"{document.path}: no joint left to move below the planar root (locked: {list(locks)})"
        )
    tool_names = _add_tool_frames(model, tool_args)
    base_model, base_record = _base(base, youbot)
    limits = _platform_speed_limits(platform_speed_limits, base_model, base_record["kind"])
    robot = Robot(model, visual, collision, document.path, tool_names, base_model, limits)
    free = {joint.name for joint in robot._joints}
    start = {name: value for name, value in preferred.items() if name in free}
    unknown = set(given_home) - free - set(locks)
    if unknown:
        raise UnknownJointError(
            f"unknown home joint(s) {', '.join(map(repr, sorted(unknown)))}; the model's joints are: "
            f"{', '.join(sorted(free))}"
        )
    _check_within_limits(robot._joints, start, "home")
    from ..robots.home import task_sigma_min, well_conditioned_home

    if free <= set(start):
        robot.home = robot.configuration(joints=start)
        method = "given" if free <= set(given_home) else source
    else:
        robot.home = well_conditioned_home(robot, fixed=start)
        method = "well-conditioned"
    robot.spec = RobotSpec(
        name=robot.name,
        source=source,
        urdf=str(document.path.resolve()),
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
            "joints": dict(zip((j.name for j in robot._joints), robot.joint_positions(robot.home).tolist())),
        },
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


_NOT_FINITE, _OFF_CIRCLE = 1, 2  # codes of configuration_error


@compiled
def configuration_error(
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


@compiled
def _checked_integration(
    q: npt.NDArray[np.float64],
    pair_starts: npt.NDArray[np.int64],
    v: npt.NDArray[np.float64],
    dt: float,
    euler: bool,
    joints: npt.NDArray[np.int64],
    out: npt.NDArray[np.float64],
) -> bool:
    """The checks of :meth:`Robot.integrate` on q (:func:`configuration_error`) and v (finite), then
    :func:`dualmm.core.lie.integrate_into` into ``out`` (the bits of ``pinocchio.integrate``);
    False, ``out`` unset, when q or v fails its check."""
    if configuration_error(q, pair_starts, UNIT_COMPLEX_TOLERANCE)[0] != 0:
        return False
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    integrate_into(q, v, dt, euler, joints, out)
    return True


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
        robot.spec = replace(robot.spec, home=dict(spec.home), urdf=spec.urdf, name=spec.name)
    robot.name = spec.name  # a robot file's own name, not its URDF's
    return robot


def _spec_urdf(spec: RobotSpec) -> Path:
    """Where the URDF of ``spec`` is on this machine (see :func:`load_robot_from_spec`)."""
    if spec.source in BUNDLED_ROBOTS:
        return BUNDLED_ROBOTS[spec.source][0]
    if spec.source in ("pr2", "baxter"):
        from ..robots.bundled import example_robot_urdf

        return example_robot_urdf(spec.source)
    recorded = Path(spec.urdf)
    if recorded.is_file() and hashlib.sha256(recorded.read_bytes()).hexdigest() == spec.urdf_sha256:
        return recorded
    text = spec.urdf_text or ""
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
    from ..robots.bundled import EXAMPLE_ROBOTS, example_robot_urdf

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


def _tool_arguments(tools: Sequence[ToolArgument]) -> list[str | ToolFrame]:
    if isinstance(tools, (str, bytes)) or not isinstance(tools, Sequence) or len(tools) != 2:
        raise UnknownFrameError(f"tools must give exactly two tool frames (arm 1, arm 2); got {tools!r}")
    parsed: list[str | ToolFrame] = []
    for tool in tools:
        if isinstance(tool, (str, ToolFrame)):
            parsed.append(tool)
        elif isinstance(tool, Sequence) and len(tool) == 3 and all(isinstance(x, str) for x in tool[:2]):
            offset = as_array(f"offset of tool {tool[0]!r}", tool[2], (3,))
            parsed.append(ToolFrame(tool[0], tool[1], (float(offset[0]), float(offset[1]), float(offset[2]))))
        else:
            raise UnknownFrameError(
                f"a tool must be a frame name or (name, parent link, offset [x, y, z] m); got {tool!r}"
            )
    names = [t if isinstance(t, str) else t.name for t in parsed]
    if names[0] == names[1]:
        raise InvalidParameterError(f"the two tools must be different frames; got {names[0]!r} twice")
    return parsed


def _add_tool_frames(model: pin.Model, tools: Sequence[str | ToolFrame]) -> tuple[str, str]:
    """Add the tool frames given by parent and offset to ``model`` (in place); the two tool names."""
    for tool in tools:
        if isinstance(tool, str):
            if not model.existFrame(tool):
                raise UnknownFrameError(
                    f"unknown frame {tool!r} for a tool; the model has: "
                    + ", ".join(frame.name for frame in model.frames)
                    + "; or add it as (name, parent link, offset)"
                )
            continue
        if model.existFrame(tool.name):
            raise URDFError(
                f"tool {tool.name!r}: the URDF already has a frame of that name; give the tool by name "
                "alone to use it, or choose another name"
            )
        if not model.existFrame(tool.parent):
            links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            raise UnknownFrameError(
                f"tool {tool.name!r}: unknown parent link {tool.parent!r}; the model's links are: "
                + ", ".join(links)
            )
        parent_id = int(model.getFrameId(tool.parent))
        parent = model.frames[parent_id]
        placement = parent.placement * pin.SE3(np.eye(3), np.array(tool.offset))
        model.addFrame(
            pin.Frame(tool.name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME), False
        )
    names = [t if isinstance(t, str) else t.name for t in tools]
    return names[0], names[1]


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
    for joint in _one_dof_joints(model):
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
    joints = _one_dof_joints(model)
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


def _check_within_limits(joints: Sequence[_Joint], values: Mapping[str, float], what: str) -> None:
    by_name = {joint.name: joint for joint in joints}
    for name, value in values.items():
        joint = by_name[name]
        if not joint.continuous and not joint.lower - 1e-12 <= value <= joint.upper + 1e-12:
            raise InvalidParameterError(
                f"{what} value of joint {name!r} must be within its limits [{joint.lower:g}, "
                f"{joint.upper:g}]; got {value:g}"
            )


def _check_tools_apart(model: pin.Model, tools: Sequence[str], frame_ids: Sequence[int]) -> None:
    """Refuse two tool frames that are one point in every configuration (the same joint, the same
    position on it): their distance d is 0 and the formation singular everywhere."""
    first, second = (model.frames[fid] for fid in frame_ids)
    same_joint = first.parentJoint == second.parentJoint
    if same_joint and np.allclose(first.placement.translation, second.placement.translation, atol=1e-9):
        raise InvalidParameterError(
            f"the tools {tools[0]!r} and {tools[1]!r} are the same point (both at "
            f"{np.round(first.placement.translation, 6).tolist()} m on joint "
            f"{model.names[first.parentJoint]!r}): the distance d between them would be 0 in every "
            "configuration; give the tools different parents or offsets"
        )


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


def _set_joint_values(
    q: npt.NDArray[np.float64], joints: Sequence[_Joint], values: Mapping[str, float]
) -> None:
    """Write joint angles [rad] (or positions [m]) by name into q, in place."""
    by_name = {joint.name: joint for joint in joints}
    for name, value in values.items():
        if name not in by_name:
            raise UnknownJointError(f"unknown joint {name!r}; the model has: {', '.join(by_name)}")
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
