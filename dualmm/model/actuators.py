"""What a robot's motors can do beyond the URDF's speed limits: acceleration limits and lags.

The URDF gives each joint a position range and a speed limit, and the mecanum base has a wheel
speed limit (:class:`~dualmm.model.mecanum.MecanumBase`). :class:`Actuators` adds what the motors'
current limits and speed loops impose: the largest change of speed per second of every joint
and every wheel, and the time constant of each speed loop. A robot carries one as
``robot.actuators`` (:func:`dualmm.robots.loading.load_robot`); the acceleration limits become rows of the
qp (:class:`~dualmm.limits.JointAccelerationLimit`, :class:`~dualmm.limits.WheelAccelerationLimit`)
and the :class:`~dualmm.plants.ActuatedPlant` applies all of it.

The bundled youBot's figures (:data:`YOUBOT_ACTUATORS`) are assumptions: KUKA publishes the
youBot's joint and wheel speed limits but no acceleration figure; 3 rad/s² for the arm joints and
20 rad/s² for the wheels are round values of what its motors are usually driven at, and the speed
loops are taken as immediate (no lag).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError, UnknownFrameError

__all__ = ["NO_ACTUATOR_LIMITS", "YOUBOT_ACTUATORS", "Actuators"]

STRESS_KEYS = ("max_internal_force", "max_internal_moment", "max_grasp_shear")
"""The stress limits an :class:`Actuators` may carry (the grippers' and the object's strength)."""

PerJoint = float | Mapping[str, float] | None
"""One value for every joint, a value per joint name (the others unlimited), or None (none)."""


@dataclass(frozen=True)
class Actuators:
    """Acceleration limits and first-order speed lags of the joint motors and the mecanum wheels.

    Attributes:
        joint_acceleration: limit a on |q̈| [rad/s², m/s² for a prismatic joint] of the one-DOF
            joints: one number for all, or a mapping joint name → limit (the joints it does not
            name are unlimited); None: no limit.
        wheel_acceleration: limit on |ω̇_w| [rad/s²] of each mecanum wheel; None: no limit.
        joint_time_constant: τ [s] of each joint's speed loop, τ q̈ + q̇ = q̇_ref (a number for
            all, or per joint name); 0: the joint follows its reference at once.
        wheel_time_constant: τ [s] of the wheels' speed loops, one for the four wheels (so that
            the platform's twist keeps its direction while it follows); 0: none.
        joint_torque: limit on |τ| [N·m, N for a prismatic joint] of the one-DOF joints (one
            number, or per joint name; the joints not named keep their URDF effort); None: the
            URDF's ``effort`` limits (:meth:`joint_torques`).
        payload: the mass [kg] the two tools carry together (an object held between them, its
            weight shared equally), which :class:`~dualmm.limits.JointTorqueLimit` and the
            formation's torque margins count; 0: none.
        max_internal_force, max_internal_moment, max_grasp_shear: what the grippers and the
            object can take, the internal force [N] and moment [N·m] of the two grasps and the
            tools' drift across the object [m] (:mod:`dualmm.results.stress`); None: not limited.

    Raises:
        InvalidParameterError: a limit not finite and > 0, a time constant not finite and ≥ 0.
    """

    joint_acceleration: PerJoint = None
    wheel_acceleration: float | None = None
    joint_time_constant: PerJoint = 0.0
    wheel_time_constant: float = 0.0
    joint_torque: PerJoint = None
    payload: float = 0.0
    max_internal_force: float | None = None
    max_internal_moment: float | None = None
    max_grasp_shear: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "joint_acceleration", _per_joint("joint_acceleration", self.joint_acceleration)
        )
        object.__setattr__(
            self,
            "joint_time_constant",
            _per_joint("joint_time_constant", self.joint_time_constant, zero=True),
        )
        if self.wheel_acceleration is not None:
            object.__setattr__(
                self, "wheel_acceleration", _number("wheel_acceleration", self.wheel_acceleration)
            )
        object.__setattr__(
            self, "wheel_time_constant", _number("wheel_time_constant", self.wheel_time_constant, zero=True)
        )
        object.__setattr__(self, "joint_torque", _per_joint("joint_torque", self.joint_torque))
        object.__setattr__(self, "payload", _number("payload", self.payload, zero=True))
        for name in STRESS_KEYS:
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _number(name, getattr(self, name)))

    @property
    def has_acceleration_limits(self) -> bool:
        """True if some joint or the wheels have an acceleration limit."""
        return self.joint_acceleration is not None or self.wheel_acceleration is not None

    def without_acceleration_limits(self) -> Actuators:
        """The same actuators with no acceleration limit (the lags kept)."""
        return replace(self, joint_acceleration=None, wheel_acceleration=None)

    def joint_accelerations(self, joint_names: Sequence[str]) -> npt.NDArray[np.float64]:
        """(n,) acceleration limits of the joints named, in their order; inf where unlimited.

        Raises:
            UnknownFrameError: a mapping naming a joint not in ``joint_names``.
        """
        return _values("joint_acceleration", self.joint_acceleration, joint_names, math.inf)

    def joint_time_constants(self, joint_names: Sequence[str]) -> npt.NDArray[np.float64]:
        """(n,) speed-loop time constants [s] of the joints named; 0 where none.

        Raises:
            UnknownFrameError: a mapping naming a joint not in ``joint_names``.
        """
        return _values("joint_time_constant", self.joint_time_constant, joint_names, 0.0)

    def joint_torques(
        self, joint_names: Sequence[str], urdf_efforts: npt.ArrayLike
    ) -> npt.NDArray[np.float64]:
        """(n,) torque limits [N·m or N] of the joints named: ``joint_torque`` where it gives one,
        else the URDF's effort (``urdf_efforts``, (n,), in the same order); inf where neither is
        finite and > 0.

        Raises:
            UnknownFrameError: a mapping naming a joint not in ``joint_names``.
        """
        efforts = np.asarray(urdf_efforts, dtype=np.float64).copy()
        efforts[~(np.isfinite(efforts) & (efforts > 0.0))] = math.inf
        given = _values("joint_torque", self.joint_torque, joint_names, math.nan)
        return np.where(np.isnan(given), efforts, given)

    @classmethod
    def from_mapping(cls, record: Mapping[str, Any]) -> Actuators:
        """Read the ``[actuators]`` table of a robot file (the keys are the attributes' names).

        Raises:
            InvalidParameterError: an unknown key or a bad value (the message names the key).
        """
        if not isinstance(record, Mapping):
            raise InvalidParameterError(f"actuators must be a table; got {record!r}")
        known = (
            "joint_acceleration",
            "wheel_acceleration",
            "joint_time_constant",
            "wheel_time_constant",
            "joint_torque",
            "payload",
            *STRESS_KEYS,
        )
        unknown = sorted(set(record) - set(known))
        if unknown:
            raise InvalidParameterError(
                f"unknown actuators keys {unknown}; expected some of {', '.join(known)}"
            )
        return cls(**dict(record))

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict that :meth:`from_mapping` reads back."""
        return {
            "joint_acceleration": _jsonable(self.joint_acceleration),
            "wheel_acceleration": self.wheel_acceleration,
            "joint_time_constant": _jsonable(self.joint_time_constant),
            "wheel_time_constant": self.wheel_time_constant,
            "joint_torque": _jsonable(self.joint_torque),
            "payload": self.payload,
        } | {name: getattr(self, name) for name in STRESS_KEYS}


def _number(name: str, value: Any, zero: bool = False) -> float:
    """``value`` as a float, finite and > 0 (≥ 0 with ``zero``), else InvalidParameterError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameterError(f"{name} must be a number; got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number < 0.0 or (number == 0.0 and not zero):
        raise InvalidParameterError(f"{name} must be finite and {'≥' if zero else '>'} 0; got {value!r}")
    return number


def _per_joint(name: str, value: Any, zero: bool = False) -> PerJoint:
    if value is None and not zero:
        return None
    if isinstance(value, Mapping):
        return {str(joint): _number(f"{name}[{joint!r}]", item, zero) for joint, item in value.items()}
    return _number(name, value, zero)


def _values(name: str, value: PerJoint, joint_names: Sequence[str], fill: float) -> npt.NDArray[np.float64]:
    if value is None:
        return np.full(len(joint_names), fill)
    if not isinstance(value, Mapping):
        return np.full(len(joint_names), float(value))
    unknown = sorted(set(value) - set(joint_names))
    if unknown:
        raise UnknownFrameError(
            f"{name} names unknown joints {unknown}; the robot has: {', '.join(joint_names)}"
        )
    return np.array([value.get(joint, fill) for joint in joint_names], dtype=np.float64)


def _jsonable(value: PerJoint) -> Any:
    return dict(value) if isinstance(value, Mapping) else value


NO_ACTUATOR_LIMITS = Actuators()
"""No acceleration limit, no lag: the actuators of a robot loaded from a URDF alone."""

YOUBOT_ACTUATORS = Actuators(joint_acceleration=3.0, wheel_acceleration=20.0)
"""The bundled youBot's: 3 rad/s² per arm joint, 20 rad/s² per wheel, no lag. Not published
figures (KUKA gives none): assumed values (module docstring)."""
