"""The robot model: a Pinocchio model of a mobile base with two tool frames (data only: loading is
:mod:`dualmm.robots.loading`).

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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, positive_finite
from ..core.lie import (
    INTEGRATORS,
    NOT_FINITE,
    OFF_CIRCLE,
    UNIT_COMPLEX_TOLERANCE,
    check_integrator,
    checked_integration,
    configuration_error,
    integrate,
)
from ..errors import InvalidArrayError, InvalidParameterError, UnknownFrameError, UnknownJointError, URDFError
from .actuators import NO_ACTUATOR_LIMITS, Actuators
from .mecanum import MecanumBase
from .robot_spec import RobotSpec

__all__ = ["Joint", "Robot", "frame_id_of", "one_dof_joints", "set_joint_values"]


@dataclass(frozen=True)
class Joint:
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
        self.tool_frame_ids = tuple(frame_id_of(model, name) for name in tools)
        _check_tools_apart(model, tools, self.tool_frame_ids)
        # (translation, rotation) of each tool's placement in data.oMf: views that Pinocchio updates
        self.tool_placement_views = tuple(
            (self.data.oMf[fid].translation, self.data.oMf[fid].rotation) for fid in self.tool_frame_ids
        )
        self.base = base
        self.platform_speed_limits = as_array("platform_speed_limits", platform_speed_limits, (3,))
        self._joints = one_dof_joints(model)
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
        # (3, nv − 3) the joints of dualmm.core.lie.integrate_into: index into q, into v, continuous (0/1)
        self.integration_joints = np.array(
            [self._joint_idx_q, 3 + np.arange(model.nv - 3), ~self._bounded], dtype=np.int64
        )
        self.integration_joints.setflags(write=False)
        self.home = self._default_home()
        if home is not None:
            self.home = self.configuration(**home)  # built on the default home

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
    def joints(self) -> tuple[Joint, ...]:
        """The one-DOF joints (name, indices into q and v, limits), in the order of v[3:]."""
        return tuple(self._joints)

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
            return frame_id_of(self.model, frame)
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
        set_joint_values(q, self._joints, values)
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
        if code == NOT_FINITE:
            raise InvalidArrayError(f"q must be finite; got {array[i]} at index ({i},)")
        if code == OFF_CIRCLE:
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
            if checked_integration(
                q, self._unit_pairs, v, dt, method == "euler", self.integration_joints, q_next
            ):
                return q_next
        q = self.check_configuration(q)
        v = as_array("v", v, (self.nv,))
        dt = positive_finite("dt", dt)
        return integrate(self.model, q, v, dt, check_integrator("method", method))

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


def frame_id_of(model: pin.Model, name: str) -> int:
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


def one_dof_joints(model: pin.Model) -> list[Joint]:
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
            Joint(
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


def set_joint_values(
    q: npt.NDArray[np.float64], joints: Sequence[Joint], values: Mapping[str, float]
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
