"""Static torque margins of a path: how far each joint's quasi-static torque stays from its limit.

Along K configurations (a run's recorded q, or a plan of the desired path), each limited joint's
quasi-static torque τ_s(q_k) (gravity on the robot and half the payload at each tool:
:class:`dualmm.limits.JointTorqueLimit`) against its torque limit τ_max: the margin
τ_max − max_k |τ_s(q_k)|, negative where the payload cannot be held there, and when it is smallest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..limits.joint_torque import JointTorqueLimit

if TYPE_CHECKING:
    from ..model.robot import Robot
    from .result import Result

__all__ = ["format_torque_margins", "record_torque_margins", "torque_margins"]


def torque_margins(
    robot: Robot, Q: npt.ArrayLike, t: npt.ArrayLike, payload: float | None = None
) -> dict[str, Any]:
    """The margins (module docstring) along Q (K, nq) at the times t (K,) [s].

    Returns:
        ``payload`` [kg] and ``joints``: joint name → ``limit``, ``peak`` (max |τ_s|), ``margin``
        (limit − peak) [N·m or N] and ``time`` [s] of the peak; with a payload also
        ``unloaded_margin``, the margin of the same path without it (negative where the robot's own
        weight already exceeds the limit in this model: an arm held by a counterbalance, as PR2's
        shoulders, whose spring the quasi-static model leaves out).
    """
    limit = JointTorqueLimit(robot, payload)
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, robot.nq)
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    torques = _peaks(limit, Q)
    unloaded = _peaks(JointTorqueLimit(robot, 0.0), Q) if limit.payload > 0.0 else None
    joints = {}
    for j, name in enumerate(limit.joint_names):
        row = int(np.argmax(torques[:, j])) if len(Q) else 0
        peak = float(torques[row, j]) if len(Q) else 0.0
        joints[name] = {
            "limit": float(limit.torque_limit[j]),
            "peak": peak,
            "margin": float(limit.torque_limit[j]) - peak,
            "time": float(t[row]) if len(Q) else None,
        }
        if unloaded is not None:
            own = float(unloaded[:, j].max()) if len(Q) else 0.0
            joints[name]["unloaded_margin"] = float(limit.torque_limit[j]) - own
    return {"payload": limit.payload, "joints": joints}


def _peaks(limit: JointTorqueLimit, Q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """|τ_s(q_k)| (K, m) of ``limit``'s joints along Q (K, nq)."""
    return np.abs(np.array([limit.static_torques(q) for q in Q])).reshape(len(Q), -1)


def record_torque_margins(result: Result, robot: Robot, payload: float | None = None) -> None:
    """Keep the margins along the run's recorded configurations with it (``result.limits``), so
    its summary reports them (``torque_margins``)."""
    result.limits["torque_margins"] = torque_margins(robot, result.q, result.t, payload)


def format_torque_margins(margins: dict[str, Any]) -> str:
    """One line: the payload and the joint with the least margin, e.g. ``static torque margin (payload
    0.5 kg): smallest arm1_joint4 0.136 N·m (1.86 of 2 N·m at t = 0 s)``."""
    joints = margins["joints"]
    if not joints:
        return f"static torque margin (payload {margins['payload']:g} kg): no joint has a torque limit"
    name = min(joints, key=lambda joint: joints[joint]["margin"])
    worst = joints[name]
    held = "" if worst["margin"] >= 0 else ", NOT HELD"
    return (
        f"static torque margin (payload {margins['payload']:g} kg): smallest {name} "
        f"{worst['margin']:.3g} N·m "
        f"({worst['peak']:.3g} of {worst['limit']:g} N·m at t = {worst['time']:g} s){held}"
    )
