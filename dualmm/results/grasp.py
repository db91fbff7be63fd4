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
    quaternions = pose[:, 3:] / np.linalg.norm(pose[:, 3:], axis=1, keepdims=True)  # (K, 4) x, y, z, w
    t = pose[:, :3]
    s0 = t[0] / np.linalg.norm(t[0])
    dt = t - t[0]
    series["along"] = dt @ s0
    series["across"] = np.linalg.norm(dt - np.outer(series["along"], s0), axis=1)
    omega = _log_quaternion(_multiply(_conjugate(quaternions[0]), quaternions))  # (K, 3) log(R(0)ᵀR(k))
    s2 = _rotate(_conjugate(quaternions), t) / np.linalg.norm(t, axis=1, keepdims=True)  # R(k)ᵀ t(k)/|t(k)|
    twist = np.einsum("ki,ki->k", omega, s2)
    series["rotation"] = np.linalg.norm(omega, axis=1)
    series["twist"] = twist
    series["bending"] = np.linalg.norm(omega - twist[:, None] * s2, axis=1)
    return series


def _conjugate(q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(…, 4) conjugate of unit quaternions [x, y, z, w] (the inverse rotation)."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def _multiply(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(…, 4) Hamilton product a ⊗ b of quaternions [x, y, z, w] (R(a ⊗ b) = R(a) R(b)), broadcast."""
    va, wa = a[..., :3], a[..., 3:]
    vb, wb = b[..., :3], b[..., 3:]
    vector = wa * vb + wb * va + np.cross(va, vb)
    scalar = wa * wb - np.sum(va * vb, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


def _rotate(q: npt.NDArray[np.float64], x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(K, 3) R(q_k) x_k for unit quaternions q (K, 4) [x, y, z, w] and vectors x (K, 3)."""
    v, w = q[:, :3], q[:, 3:]
    u = 2.0 * np.cross(v, x)
    return x + w * u + np.cross(v, u)


def _log_quaternion(q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(K, 3) rotation vectors ω (angle in [0, π]) of unit quaternions q (K, 4) [x, y, z, w]."""
    q = np.where(q[:, 3:] < 0.0, -q, q)  # the shorter way round: w ≥ 0
    v, w = q[:, :3], q[:, 3]
    sine = np.linalg.norm(v, axis=1)  # sin(angle / 2)
    angle = 2.0 * np.arctan2(sine, w)
    small = sine < 1e-12
    scale = np.where(small, 2.0 / np.where(w > 0.0, w, 1.0), angle / np.where(small, 1.0, sine))
    return v * scale[:, None]


def grasp_stress(pose: npt.ArrayLike) -> dict[str, Any] | None:
    """The largest |deviation| over the run of each of :data:`DEVIATIONS` [m or rad], from a
    (K, 7) ``tool_relative_pose``; None for an empty run."""
    series = grasp_deviation(pose)
    if not next(iter(series.values())).size:
        return None
    return {name: float(np.abs(values).max()) for name, values in series.items()}
