"""The MuJoCo plant: the robot's dynamics, servos and the grasped object between controller periods.

The controller runs at its period T0 and sees the configuration MuJoCo measures; in between,
MuJoCo steps at its own ``timestep`` (1 ms by default) with the servo targets of the last command
(the model: :mod:`dualmm.plants.mujoco_model`). Needs the optional extra: ``pip install 'dualmm[mujoco]'``.

Each period it records (rows aligned with the result's t: row 0 at reset, row k after k steps):

* ``object_position`` (K, 3) [m], ``object_quaternion`` (K, 4) [w, x, y, z]: the object's pose;
* ``grasp_wrench`` (K, 2, 6): the wrench each grasp constraint applies to the object, [force [N];
  moment about the grasp point [N·m]], world frame;
* ``internal_force``, ``internal_moment`` (K, 3) [N], [N·m], world frame, and ``internal_squeeze``,
  ``internal_twist`` (K,) and ``internal_shear``, ``internal_bending`` (K,) (magnitudes): the part
  of the two grasp wrenches that does not move the object (:mod:`dualmm.plants.internal_wrench`);
* ``grasp_slip`` (K, 2) [m]: the distance between each tool and its grasp point (the constraints are
  soft: this is how far they give);
* ``actuator_torque`` (K, nv): each DOF's servo force, in dualmm's v order — the platform's
  [F_l, F_m] [N] in its own frame and yaw torque [N·m], then the joint torques [N·m].
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, positive_finite
from ..errors import InvalidParameterError, SimulationError
from ..model.robot import Robot
from . import _mujoco_servo
from .internal_wrench import internal_wrench
from .mujoco_model import GRAVITY, MujocoOptions, MujocoRobotModel, build_mujoco_model, mujoco
from .plant import Plant

__all__ = ["MujocoPlant"]

RECORDS = (
    "object_position",
    "object_quaternion",
    "grasp_wrench",
    "internal_force",
    "internal_moment",
    "internal_squeeze",
    "internal_twist",
    "internal_shear",
    "internal_bending",
    "grasp_slip",
    "actuator_torque",
)
"""The recorded series' names, in the order of the module docstring."""

STATE_TOLERANCE = 1e-9
"""Largest accepted ‖q ⊖ q_plant‖ between the q given to :meth:`MujocoPlant.step` and the plant's."""


class MujocoPlant(Plant):
    """A physics plant: the robot in MuJoCo, with PI velocity servos and the object held at both tools.

    Args:
        options: how the model is built (:class:`~dualmm.plants.mujoco_model.MujocoOptions`:
            timestep [s], grasp ``"weld"`` or ``"connect"``, object_mass [kg], object_width [m],
            arm_servo, base_servo, yaw_servo, grasp_timeconst [s]); the control period must be a
            whole number of timesteps.
        **overrides: fields of ``options`` to change, e.g. ``MujocoPlant(grasp="connect")``.

    At :meth:`reset` the servos start preloaded with the static torques that hold the robot and
    the object (its weight shared equally by the grasps), so a robot commanded v = 0 stays put.

    Raises:
        InvalidParameterError: an unknown option, a non-positive or non-finite number, an unknown
            grasp.
    """

    def __init__(self, options: MujocoOptions | None = None, **overrides: Any) -> None:
        unknown = sorted(set(overrides) - {field.name for field in fields(MujocoOptions)})
        if unknown:
            names = ", ".join(field.name for field in fields(MujocoOptions))
            raise InvalidParameterError(f"unknown MujocoPlant option(s) {unknown}; the options are: {names}")
        self.options = replace(options or MujocoOptions(), **overrides)
        self._mj: MujocoRobotModel | None = None
        self.data: Any = None  # the mujoco.MjData of the run
        self._rows: dict[str, list[npt.NDArray[np.float64]]] = {}

    # -- the Plant seam -------------------------------------------------------------------------

    def reset(self, robot: Robot, q0: npt.NDArray[np.float64], period: float) -> None:
        """Build the model at q0 (object between the tools), preload the servos, record row 0.

        Raises:
            InvalidArrayError: q0 not a valid configuration of ``robot``.
            InvalidParameterError: a period that is not a whole number of MuJoCo steps.
            SimulationError: another MuJoCo control callback is installed (the plant needs its own).
        """
        q0 = robot.check_configuration(q0)
        self._substeps(period)
        _mujoco_servo.install()
        mj = self._mj = build_mujoco_model(robot, q0, self.options)
        self.data = mujoco.MjData(mj.model)
        mj.set_configuration(self.data, q0)
        mujoco.mj_forward(mj.model, self.data)
        self.data.userdata[: len(_mujoco_servo.USERDATA)] = (
            _mujoco_servo.MARKER,
            0.0,  # active only inside step()
            0.0,
            0.0,
            mj.qpos_adr[2],
            mj.velocity_actuators[0],
            mj.velocity_actuators[1],
            mj.position_actuators[0],
            mj.position_actuators[1],
        )
        self._preload()
        mujoco.mj_forward(mj.model, self.data)
        self._q = mj.configuration(self.data)
        self._rows = {}
        self._record()

    def step(
        self, q: npt.NDArray[np.float64], v_command: npt.NDArray[np.float64], period: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Run MuJoCo for one period with the servos tracking v_command (nv,).

        The platform's [u_l, u_m] are turned into world-frame targets for the x, y servos at every
        MuJoCo step, with the platform's current heading (so the command stays in the platform
        frame, as in Eq. (5)): by a compiled MuJoCo control callback
        (:mod:`dualmm.plants._mujoco_servo`), so the period's substeps run in one
        ``mj_step(model, data, nstep)`` call.

        Returns:
            (q_next (nq,), v_applied (nv,)): the configuration MuJoCo reaches, and the constant
            velocity that would take q to it in one period, ``pinocchio.difference(q, q_next) / period``.

        Raises:
            SimulationError: step before reset, or a q that is not the plant's state (the plant owns
                the state: pass back the q it returned).
            InvalidArrayError: v_command of the wrong shape or non-finite.
            InvalidParameterError: a period that is not a whole number of MuJoCo steps.
        """
        mj, data = self.mujoco_model, self.data
        robot = mj.robot
        v_command = as_array("v_command", v_command, (robot.nv,))
        gap = float(np.linalg.norm(pin.difference(robot.model, self._q, robot.check_configuration(q))))
        if gap > STATE_TOLERANCE:
            raise SimulationError(
                f"q differs from the MuJoCo plant's state by {gap:.3g}; the plant owns the state: "
                "pass back the q_next it returned"
            )
        substeps = self._substeps(period)
        data.ctrl[mj.velocity_actuators] = v_command  # the platform's x, y: turned by the callback
        data.ctrl[mj.position_actuators] = v_command
        data.userdata[2:4] = v_command[:2]
        unstable = data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        data.userdata[1] = 1.0  # the callback turns [u_l, u_m] by ψ before every substep
        try:
            mujoco.mj_step(mj.model, data, nstep=substeps)
        finally:
            data.userdata[1] = 0.0
        mujoco.mj_forward(mj.model, data)  # constraint forces of the state reached
        q_next = mj.configuration(data)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > unstable:
            # MuJoCo then resets its state to the model's rest pose: the run cannot go on from it
            raise SimulationError(
                "MuJoCo's physics step is unstable (a bad acceleration, e.g. a mass or stiffness far "
                "beyond the robot's actuators); it reset its state, so the run stops here: lighten the "
                "object (--object-mass) or shorten its time step"
            )
        if not np.all(np.isfinite(q_next)):
            raise SimulationError("MuJoCo diverged: the state is not finite")
        v_applied = pin.difference(robot.model, self._q, q_next) / period
        self._q = q_next
        self._record()
        return q_next.copy(), v_applied

    def records(self) -> dict[str, npt.NDArray[np.float64]]:
        """The recorded series (module docstring), (K, ...) each, K = 1 + the steps since reset.

        The per-period rows hold what MuJoCo measured; the internal wrench and the slip are
        computed from them here, for all rows at once.
        """
        rows = {name: np.array(values) for name, values in self._rows.items()}
        if not rows:
            return {}
        p_grasps, p_tools = rows.pop("grasp_position"), rows.pop("tool_position")
        wrenches = rows["grasp_wrench"]
        internal = internal_wrench(p_grasps[:, 0], p_grasps[:, 1], wrenches[:, 0], wrenches[:, 1])
        rows.update(
            internal_force=internal.force,
            internal_moment=internal.moment,
            internal_squeeze=internal.squeeze,
            internal_twist=internal.twist,
            internal_shear=np.linalg.norm(internal.shear, axis=-1),
            internal_bending=np.linalg.norm(internal.bending, axis=-1),
            grasp_slip=np.linalg.norm(p_tools - p_grasps, axis=-1),
        )
        return {name: rows[name] for name in RECORDS}

    @property
    def mujoco_model(self) -> MujocoRobotModel:
        """The MuJoCo model of the current run, with dualmm's indices into it.

        Raises:
            SimulationError: before :meth:`reset`.
        """
        if self._mj is None:
            raise SimulationError("the MuJoCo plant has no model before reset(robot, q0, period)")
        return self._mj

    # -- internals ------------------------------------------------------------------------------

    def _substeps(self, period: float) -> int:
        period = positive_finite("period", period)
        timestep = self.options.timestep
        substeps = round(period / timestep)
        if substeps < 1 or abs(substeps * timestep - period) > 1e-9 * period:
            raise InvalidParameterError(
                f"the control period {period:g} s must be a whole number of MuJoCo steps of {timestep:g} s"
            )
        return substeps

    def _preload(self) -> None:
        """Start the integral servos at the static torque that holds robot and object at rest.

        τ0 = g(q0) + Σ_i J_i(q0)ᵀ (0, 0, m g/2): gravity on the robot plus half the object's weight
        hanging from each tool (the object's centre of mass is midway). The integral actuator
        kp (a − q) gives τ0 when its state is a = q0 + τ0/kp.
        """
        mj, data = self.mujoco_model, self.data
        model = mj.model
        torque = data.qfrc_bias.copy()  # gravity (q̇ = 0)
        jacobian = np.empty((3, model.nv))
        half_weight = np.array([0.0, 0.0, 0.5 * mj.object_mass * GRAVITY])
        for site in mj.tool_sites:
            mujoco.mj_jacSite(model, data, jacobian, None, site)
            torque += jacobian.T @ half_weight
        actuators = mj.position_actuators
        kp = model.actuator_gainprm[actuators, 0]
        data.act[model.actuator_actadr[actuators]] = data.qpos[mj.qpos_adr] + torque[mj.dof_adr] / kp

    def _grasp_wrenches(self) -> npt.NDArray[np.float64]:
        """(2, 6) wrench of each grasp constraint on the object: [force; moment about the grasp point]."""
        mj, data = self.mujoco_model, self.data
        adr = mj.object_dof_adr
        equality_rows = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        jacobian = data.efc_J.reshape(data.nefc, mj.model.nv)[:, adr : adr + 6]
        R_object = data.xmat[mj.object_body].reshape(3, 3)
        origin = data.xpos[mj.object_body]
        wrenches = np.empty((2, 6))
        for i, (equality, site) in enumerate(zip(mj.grasp_equalities, mj.grasp_sites)):
            rows = equality_rows & (data.efc_id == equality)
            generalized = data.efc_force[rows] @ jacobian[rows]  # on the free joint
            force = generalized[:3]  # world frame, at the body origin
            torque = R_object @ generalized[3:]  # about the body origin, turned to the world frame
            lx, ly, lz = data.site_xpos[site] - origin  # lever from the body origin to the grasp
            fx, fy, fz = force
            wrenches[i, :3] = force
            wrenches[i, 3] = torque[0] - (ly * fz - lz * fy)
            wrenches[i, 4] = torque[1] - (lz * fx - lx * fz)
            wrenches[i, 5] = torque[2] - (lx * fy - ly * fx)
        return wrenches

    def _record(self) -> None:
        mj, data = self.mujoco_model, self.data
        torque = data.qfrc_actuator[mj.dof_adr]
        psi = data.qpos[mj.qpos_adr[2]]
        c, s = math.cos(psi), math.sin(psi)
        torque[0], torque[1] = c * torque[0] + s * torque[1], -s * torque[0] + c * torque[1]
        row = {
            "object_position": data.xpos[mj.object_body].copy(),
            "object_quaternion": data.xquat[mj.object_body].copy(),
            "grasp_wrench": self._grasp_wrenches(),
            "grasp_position": data.site_xpos[mj.grasp_sites_array],
            "tool_position": data.site_xpos[mj.tool_sites_array],
            "actuator_torque": torque,
        }
        for name, value in row.items():
            self._rows.setdefault(name, []).append(value)
