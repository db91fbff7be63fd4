"""Grasp stress: the relative pose of the two tool frames over a run, and its drift from the start.

A rigid object held in two rigid grasps forces the relative pose T1⁻¹T2 of the tool frames to stay
what it was when the object was grasped; whatever it does instead, the object has to absorb. Every
run records it, each step from the kinematics it already has (:mod:`dualmm.kinematics.relative_pose`; the
``tool_relative_pose`` series of :class:`~dualmm.results.result.Result`); :func:`relative_pose_series`
computes it from any recorded configurations, and :func:`grasp_stress` summarises its largest
deviation.

With t(k) = R1ᵀ(p2 − p1) tool 2's position in tool 1's frame [m], R(k) = R1ᵀR2 the relative
rotation, s0 = t(0)/|t(0)| and Δt = t(k) − t(0)::

    along    = s0 · Δt                    stretch (+) or squeeze (−) of the object [m]
    across   = |Δt − (s0 · Δt) s0|         shear across the object [m]
    ω        = log(R(0)ᵀ R(k))             the relative rotation since the start [rad]
               (a rotation vector in tool 2's frame)
    rotation = |ω|
    twist    = ω · s2,  s2 = R(k)ᵀ t(k)/|t(k)|   its component about the segment (torsion) [rad]
    bending  = |ω − twist s2|              the rest (bending) [rad]
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..tasks.relative_orientation_task import log_rotation

if TYPE_CHECKING:
    from ..model.robot import Robot

__all__ = ["DEVIATIONS", "TOOL_RELATIVE_POSE", "grasp_deviation", "grasp_stress", "relative_pose_series"]

TOOL_RELATIVE_POSE = "tool_relative_pose"
"""Name of the (K, 7) series [t (3) [m], quaternion (x, y, z, w)] of T1⁻¹T2 in a Result's extras
(pinocchio's XYZQUAT order)."""

DEVIATIONS = {"along": "m", "across": "m", "rotation": "rad", "twist": "rad", "bending": "rad"}
"""The deviations of :func:`grasp_deviation` with their units."""


def relative_pose_series(robot: Robot, Q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(K, 7) T1⁻¹T2 = [t (3) [m], quaternion (x, y, z, w)] at K configurations Q (K, nq).

    Pinocchio's forward kinematics of the two tool frames a row and ``SE3ToXYZQUAT``: the series
    :func:`dualmm.loop.simulation.simulate` records in its loop, for configurations recorded elsewhere.
    """
    model, data = robot.model, robot.data
    pose = np.empty((Q.shape[0], 7))
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        placement1, placement2 = (pin.updateFramePlacement(model, data, f) for f in robot.tool_frame_ids)
        pose[k] = pin.SE3ToXYZQUAT(placement1.actInv(placement2))
    return pose


def grasp_deviation(pose: npt.ArrayLike) -> dict[str, npt.NDArray[np.float64]]:
    """(K,) series of each deviation of :data:`DEVIATIONS` from a (K, 7) ``tool_relative_pose``
    (module docstring); empty arrays for K = 0."""
    pose = np.asarray(pose, dtype=np.float64).reshape(-1, 7)
    rows = pose.shape[0]
    series = {name: np.zeros(rows) for name in DEVIATIONS}
    if rows == 0:
        return series
    rotations = [pin.Quaternion(row[3:].copy()).normalized().toRotationMatrix() for row in pose]
    t = pose[:, :3]
    s0 = t[0] / np.linalg.norm(t[0])
    dt = t - t[0]
    series["along"] = dt @ s0
    series["across"] = np.linalg.norm(dt - np.outer(series["along"], s0), axis=1)
    for k, rotation in enumerate(rotations):
        omega, angle = log_rotation(rotations[0].T @ rotation)
        s2 = rotation.T @ t[k] / np.linalg.norm(t[k])
        twist = float(omega @ s2)
        series["rotation"][k] = angle
        series["twist"][k] = twist
        series["bending"][k] = np.linalg.norm(omega - twist * s2)
    return series


def grasp_stress(pose: npt.ArrayLike) -> dict[str, Any] | None:
    """The largest |deviation| over the run of each of :data:`DEVIATIONS` [m or rad], from a
    (K, 7) ``tool_relative_pose``; None for an empty run."""
    series = grasp_deviation(pose)
    if not next(iter(series.values())).size:
        return None
    return {name: float(np.abs(values).max()) for name, values in series.items()}
