"""A MuJoCo model of a dualmm robot holding an object: built from its Pinocchio model with MjSpec.

The kinematic tree is Pinocchio's, joint for joint: each joint i becomes a body placed at
``model.jointPlacements[i]`` in its parent's body, with a hinge (revolute, continuous) or slide
(prismatic) joint along the joint's motion axis at the body origin, so a MuJoCo joint angle is
dualmm's (a continuous joint's [cos, sin] pair becomes its angle). Each body carries
``model.inertias[i]`` (mass, centre of mass, rotational inertia), i.e. the URDF's inertias with
locked and fixed links merged in. The planar root becomes three joints on the base body: slide
along world x, slide along world y, hinge about z; MuJoCo's velocities there are world-frame
[ẋ, ẏ, ψ̇] where dualmm's are the platform-frame [u_l, u_m, ω] (Eq. (5)):
ẋ = cos ψ u_l − sin ψ u_m, ẏ = sin ψ u_l + cos ψ u_m. Bounded joints get their URDF limits as
mechanical stops.

The tools are sites at the tool frames. The object is a free body: a bar of length d = ‖p2 − p1‖
with a square section, its x axis from tool 1 to tool 2 (z as close to world z as possible), centre of
mass at the midpoint, held by two equality constraints between each tool site and a grasp site on
the bar: ``weld`` (a rigid grasp: the full pose) or ``connect`` (a point grasp: positions only).

Every DOF is driven like the youBot's joint and wheel controllers, a PI velocity servo
(two MuJoCo actuators on the joint)::

    τ = kv (u − q̇) + kp (∫u dt − q),    |τ| ≤ the DOF's force limit (joint actuatorfrcrange)

where u is the commanded velocity (MuJoCo's integrator actuator holds the position reference
∫u dt). At rest it holds a load with no drift, which a pure velocity servo τ = kv (u − q̇) cannot.
Contacts are off: collision avoidance is the controller's business, and the object is held by the
constraints. Gravity −9.81 m/s² along z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import choice, positive_finite
from ..errors import InvalidParameterError, MissingDependencyError

if TYPE_CHECKING:
    from ..model.robot import Robot

try:
    import mujoco
except ImportError as exc:  # the optional extra is not installed
    raise MissingDependencyError(
        "the MuJoCo plant needs the 'mujoco' package: pip install 'dualmm[mujoco]'"
    ) from exc

__all__ = ["GRASPS", "MujocoOptions", "MujocoRobotModel", "ServoGains", "build_mujoco_model"]

GRASPS = ("weld", "connect")
"""``weld``: rigid grasp (position and orientation); ``connect``: point grasp (position only)."""

GRAVITY = 9.81
"""[m/s²] along −z."""

USERDATA_SIZE = 9
"""``mjData.userdata`` entries of the model: the platform servo callback's slots
(:data:`dualmm.plants._mujoco_servo.USERDATA`)."""


@dataclass(frozen=True)
class ServoGains:
    """One PI velocity servo: τ = kv (u − q̇) + kp (∫u dt − q), clamped to ±force_limit.

    Units per DOF kind: revolute kp [N·m/rad], kv [N·m·s/rad], force_limit [N·m]; prismatic and
    the platform's x, y: [N/m], [N·s/m], [N]. ``force_limit=None`` takes the URDF's effort limit.
    """

    kp: float
    kv: float
    force_limit: float | None = None

    def __post_init__(self) -> None:
        positive_finite("kp", self.kp)
        positive_finite("kv", self.kv)
        if self.force_limit is not None:
            positive_finite("force_limit", self.force_limit)


ARM_SERVO = ServoGains(kp=400.0, kv=20.0)
"""Default arm-joint servo: velocity loop 20 N·m·s/rad, integral 400 N·m/rad (0.05 s integral time),
torque limited to the URDF effort (youBot: 9.5, 9.5, 6, 2, 1 N·m)."""

BASE_SERVO = ServoGains(kp=20000.0, kv=2000.0, force_limit=200.0)
"""Default platform x, y servo (the four wheel controllers seen in the plane): 2000 N·s/m,
20000 N/m, at most 200 N a direction."""

YAW_SERVO = ServoGains(kp=4000.0, kv=400.0, force_limit=60.0)
"""Default platform yaw servo: 400 N·m·s/rad, 4000 N·m/rad, at most 60 N·m."""

DEFAULT_EFFORT = 10.0
"""[N·m or N] force limit of a joint whose URDF gives none."""

MIN_BODY_MASS = 1e-3
"""[kg] the smallest body mass given to MuJoCo (it refuses massless moving bodies): a massless
Pinocchio body (e.g. a link with no inertial) gets this, with the inertia of a 1 cm sphere."""


@dataclass(frozen=True)
class MujocoRobotModel:
    """A compiled MuJoCo model of a robot and its object, with dualmm's indices into it.

    Attributes:
        model: the ``mujoco.MjModel``.
        robot: the dualmm robot it was built from.
        qpos_adr, dof_adr: (nv,) MuJoCo qpos and dof address of each entry of dualmm's v
            (x, y, ψ, then the one-DOF joints in the order of v[3:]).
        velocity_actuators, position_actuators: (nv,) actuator ids of the two halves of each
            servo (kv and kp parts), in dualmm's v order.
        tool_sites: the site ids of arm1_tool and arm2_tool; grasp_sites: the matching sites on
            the object.
        object_body: the object's body id; object_qpos_adr, object_dof_adr: its free joint.
        grasp_equalities: the ids of the two grasp constraints.
        object_mass: [kg]; grasp: ``weld`` or ``connect``.
    """

    model: Any
    robot: Robot
    qpos_adr: npt.NDArray[np.int64]
    dof_adr: npt.NDArray[np.int64]
    velocity_actuators: npt.NDArray[np.int64]
    position_actuators: npt.NDArray[np.int64]
    tool_sites: tuple[int, int]
    grasp_sites: tuple[int, int]
    object_body: int
    object_qpos_adr: int
    object_dof_adr: int
    grasp_equalities: tuple[int, int]
    object_mass: float
    grasp: str

    @property
    def tool_sites_array(self) -> npt.NDArray[np.int64]:
        """(2,) :attr:`tool_sites` as an index array."""
        return np.array(self.tool_sites, dtype=np.int64)

    @property
    def grasp_sites_array(self) -> npt.NDArray[np.int64]:
        """(2,) :attr:`grasp_sites` as an index array."""
        return np.array(self.grasp_sites, dtype=np.int64)

    def qpos(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """(nv,) MuJoCo joint positions of dualmm's q (nq,): [x, y, ψ, joint angles...]."""
        return np.concatenate(([q[0], q[1], math.atan2(q[3], q[2])], self.robot.joint_positions(q)))

    def configuration(self, data: Any) -> npt.NDArray[np.float64]:
        """dualmm's q (nq,) of a MuJoCo state."""
        positions = data.qpos[self.qpos_adr]
        robot = self.robot
        q = pin.neutral(robot.model)
        psi = positions[2]
        q[:4] = positions[0], positions[1], math.cos(psi), math.sin(psi)
        for joint_id in range(2, robot.model.njoints):
            joint = robot.model.joints[joint_id]
            angle = positions[joint.idx_v]
            if joint.nq == 2:
                q[joint.idx_q : joint.idx_q + 2] = math.cos(angle), math.sin(angle)
            else:
                q[joint.idx_q] = angle
        return q

    def set_configuration(self, data: Any, q: npt.NDArray[np.float64]) -> None:
        """Write dualmm's q (nq,) into a MuJoCo state's qpos (the robot part)."""
        data.qpos[self.qpos_adr] = self.qpos(q)

    def velocity(self, data: Any) -> npt.NDArray[np.float64]:
        """dualmm's v (nv,) of a MuJoCo state: the platform's world velocity turned into its frame."""
        qvel = data.qvel[self.dof_adr]
        psi = data.qpos[self.qpos_adr[2]]
        c, s = math.cos(psi), math.sin(psi)
        v = qvel.copy()
        v[0], v[1] = c * qvel[0] + s * qvel[1], -s * qvel[0] + c * qvel[1]
        return v


@dataclass(frozen=True)
class MujocoOptions:
    """How the MuJoCo model is built (module docstring).

    Attributes:
        timestep: MuJoCo's step [s].
        grasp: ``"weld"`` (rigid grasp) or ``"connect"`` (point grasp).
        object_mass: [kg]; object_width: side of the bar's square section [m] (its inertia).
        arm_servo, base_servo, yaw_servo: the servos of the one-DOF joints, the platform's x and y,
            and its yaw (:data:`ARM_SERVO`, :data:`BASE_SERVO`, :data:`YAW_SERVO`).
        grasp_timeconst: time constant of the grasp constraints' softness [s]; None: 2 × timestep
            (MuJoCo's stiffest stable setting).

    Raises:
        InvalidParameterError: a non-positive or non-finite number, or an unknown grasp.
    """

    timestep: float = 1e-3
    grasp: str = "weld"
    object_mass: float = 0.5
    object_width: float = 0.03
    arm_servo: ServoGains = ARM_SERVO
    base_servo: ServoGains = BASE_SERVO
    yaw_servo: ServoGains = YAW_SERVO
    grasp_timeconst: float | None = None

    def __post_init__(self) -> None:
        for name in ("timestep", "object_mass", "object_width"):
            positive_finite(name, getattr(self, name))
        if self.grasp_timeconst is not None:
            positive_finite("grasp_timeconst", self.grasp_timeconst)
        choice("grasp", self.grasp, GRASPS)
        for name in ("arm_servo", "base_servo", "yaw_servo"):
            if not isinstance(getattr(self, name), ServoGains):
                raise InvalidParameterError(f"{name} must be a ServoGains; got {getattr(self, name)!r}")

    @property
    def timeconst(self) -> float:
        """The grasp constraints' time constant [s]."""
        return 2 * self.timestep if self.grasp_timeconst is None else self.grasp_timeconst


def build_mujoco_model(
    robot: Robot, q0: npt.NDArray[np.float64], options: MujocoOptions = MujocoOptions()
) -> MujocoRobotModel:
    """Build the MuJoCo model of ``robot`` holding a bar between its tools at q0 (module docstring).

    Args:
        robot: the dualmm robot (its Pinocchio model is read, not the URDF).
        q0: (nq,) a checked configuration: where the object is placed and the grasps are defined.
        options: timestep, grasp, object, servos.

    Raises:
        InvalidParameterError: tools that coincide at q0 (no object between them).
    """
    timestep, grasp, object_mass, object_width = (
        options.timestep,
        options.grasp,
        options.object_mass,
        options.object_width,
    )
    arm_servo, base_servo, yaw_servo = options.arm_servo, options.base_servo, options.yaw_servo
    timeconst = options.timeconst
    model = robot.model

    spec = mujoco.MjSpec()
    spec.modelname = f"dualmm_{robot.name}"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = timestep
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.nuserdata = USERDATA_SIZE  # the platform servo's slots (plants/_mujoco_servo.py)

    bodies: dict[int, Any] = {}
    base = spec.worldbody.add_body(name=model.names[1])
    _place(base, model.jointPlacements[1])
    _set_inertia(base, model.inertias[1])
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    for name, kind, direction in (
        ("x", slide, (1, 0, 0)),
        ("y", slide, (0, 1, 0)),
        ("yaw", hinge, (0, 0, 1)),
    ):
        base.add_joint(name=f"{model.names[1]}_{name}", type=kind, axis=list(direction))
    bodies[1] = base
    for joint_id in range(2, model.njoints):
        body = bodies[model.parents[joint_id]].add_body(name=model.names[joint_id])
        _place(body, model.jointPlacements[joint_id])
        _set_inertia(body, model.inertias[joint_id])
        joint_type, axis = _joint_axis(model.joints[joint_id])
        joint = body.add_joint(name=model.names[joint_id], type=joint_type, axis=axis.tolist())
        if model.joints[joint_id].nq == 1:
            idx_q = model.joints[joint_id].idx_q
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]]
        bodies[joint_id] = body
    for name in robot.tools:
        frame = model.frames[model.getFrameId(name)]
        site = bodies[frame.parentJoint].add_site(name=name)
        _place(site, frame.placement)

    dof_names = [f"{model.names[1]}_{axis}" for axis in ("x", "y", "yaw")] + list(model.names[2:])
    servos = [base_servo, base_servo, yaw_servo] + [arm_servo] * (model.nv - 3)
    for index, (name, servo) in enumerate(zip(dof_names, servos)):
        limit = servo.force_limit
        if limit is None:
            effort = float(model.effortLimit[index])
            limit = effort if math.isfinite(effort) and effort > 0 else DEFAULT_EFFORT
        joint = spec.joint(name)
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-limit, limit]
        _add_servo(spec, name, servo)

    p_tools, R_tools = _tool_placements(robot, q0)
    r = p_tools[1] - p_tools[0]
    length = float(np.linalg.norm(r))
    if length < 1e-6:
        raise InvalidParameterError(
            f"the tools must be apart at q0 to hold an object; they are {length:.3g} m apart"
        )
    R_object = _bar_rotation(r / length)
    centre = 0.5 * (p_tools[0] + p_tools[1])
    bar = spec.worldbody.add_body(name="object", pos=centre.tolist())
    bar.quat = _quaternion(R_object).tolist()
    bar.add_freejoint(name="object_free")
    bar.mass = object_mass
    bar.ipos = [0.0, 0.0, 0.0]
    side2 = object_width**2
    across = object_mass * (length**2 + side2) / 12  # [kg m²] a solid bar of square section
    bar.inertia = [object_mass * side2 / 6, across, across]
    bar.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[length / 2, object_width / 2, object_width / 2],
        contype=0,
        conaffinity=0,
        rgba=[0.2, 0.6, 0.9, 1.0],
    )
    equality_type = mujoco.mjtEq.mjEQ_WELD if grasp == "weld" else mujoco.mjtEq.mjEQ_CONNECT
    for i, (tool, p_tool, R_tool) in enumerate(zip(robot.tools, p_tools, R_tools), start=1):
        site = bar.add_site(name=f"grasp{i}", pos=(R_object.T @ (p_tool - centre)).tolist())
        site.quat = _quaternion(R_object.T @ R_tool).tolist()
        spec.add_equality(
            name=f"grasp{i}",
            type=equality_type,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            name1=tool,
            name2=f"grasp{i}",
            solref=[timeconst, 1.0],
        )

    compiled = spec.compile()
    ids = {name: mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_JOINT, name) for name in dof_names}
    object_joint = mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_JOINT, "object_free")

    def actuator(name: str) -> int:
        return int(mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_ACTUATOR, name))

    def site_id(name: str) -> int:
        return int(mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_SITE, name))

    def equality_id(name: str) -> int:
        return int(mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_EQUALITY, name))

    return MujocoRobotModel(
        model=compiled,
        robot=robot,
        qpos_adr=np.array([compiled.jnt_qposadr[ids[n]] for n in dof_names], dtype=np.int64),
        dof_adr=np.array([compiled.jnt_dofadr[ids[n]] for n in dof_names], dtype=np.int64),
        velocity_actuators=np.array([actuator(f"{n}_velocity") for n in dof_names], dtype=np.int64),
        position_actuators=np.array([actuator(f"{n}_integral") for n in dof_names], dtype=np.int64),
        tool_sites=(site_id(robot.tools[0]), site_id(robot.tools[1])),
        grasp_sites=(site_id("grasp1"), site_id("grasp2")),
        object_body=int(mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_BODY, "object")),
        object_qpos_adr=int(compiled.jnt_qposadr[object_joint]),
        object_dof_adr=int(compiled.jnt_dofadr[object_joint]),
        grasp_equalities=(equality_id("grasp1"), equality_id("grasp2")),
        object_mass=object_mass,
        grasp=grasp,
    )


def _add_servo(spec: Any, joint: str, servo: ServoGains) -> None:
    """The two actuators of a PI velocity servo on ``joint``: kv (u − q̇) and kp (∫u − q)."""
    velocity = spec.add_actuator(name=f"{joint}_velocity", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    velocity.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    velocity.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    velocity.gainprm[0] = servo.kv
    velocity.biasprm[:3] = [0.0, 0.0, -servo.kv]
    integral = spec.add_actuator(name=f"{joint}_integral", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    integral.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
    integral.actearly = True
    integral.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    integral.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    integral.gainprm[0] = servo.kp
    integral.biasprm[:3] = [0.0, -servo.kp, 0.0]


def _joint_axis(joint: Any) -> tuple[Any, npt.NDArray[np.float64]]:
    """MuJoCo joint type and axis (joint frame) of a one-DOF Pinocchio joint, from its motion subspace."""
    data = joint.createData()
    q = np.array([1.0, 0.0]) if joint.nq == 2 else np.zeros(1)
    joint.calc(data, q)
    subspace = np.asarray(data.S).reshape(6)  # [linear; angular], one column
    if np.linalg.norm(subspace[3:]) > 0:
        return mujoco.mjtJoint.mjJNT_HINGE, subspace[3:]
    return mujoco.mjtJoint.mjJNT_SLIDE, subspace[:3]


def _place(element: Any, placement: pin.SE3) -> None:
    element.pos = placement.translation.tolist()
    element.quat = _quaternion(placement.rotation).tolist()


def _set_inertia(body: Any, inertia: pin.Inertia) -> None:
    """Mass, centre of mass and full inertia (about the centre of mass, body frame) of a body."""
    mass = float(inertia.mass)
    if mass < MIN_BODY_MASS:
        body.mass, body.ipos = MIN_BODY_MASS, [0.0, 0.0, 0.0]
        body.inertia = [0.4 * MIN_BODY_MASS * 0.01**2] * 3
        return
    tensor = np.asarray(inertia.inertia)  # [kg m²] about the centre of mass, body frame
    body.mass = mass
    body.ipos = np.asarray(inertia.lever).tolist()
    body.fullinertia = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]


def _tool_placements(
    robot: Robot, q: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(2, 3) world positions and (2, 3, 3) rotations of the tool frames at q."""
    pin.framesForwardKinematics(robot.model, robot.data, q)
    placements = [robot.data.oMf[frame] for frame in robot.tool_frame_ids]
    return (
        np.array([p.translation for p in placements]),
        np.array([p.rotation for p in placements]),
    )


def _bar_rotation(x_axis: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Rotation whose x axis is ``x_axis`` and whose z axis is as close to world z as possible."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(x_axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y_axis = np.cross(helper, x_axis)
    y_axis /= np.linalg.norm(y_axis)
    return np.column_stack([x_axis, y_axis, np.cross(x_axis, y_axis)])


def _quaternion(rotation: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """[w, x, y, z] of a rotation matrix (MuJoCo's order)."""
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, np.ascontiguousarray(rotation, dtype=np.float64).ravel())
    return quaternion
