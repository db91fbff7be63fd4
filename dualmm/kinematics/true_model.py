"""The true robot of a model mismatch (:class:`dualmm.model.model_error.ModelError`) as kinematics.

The joint-origin and tool errors change the placements the forward kinematics read, nothing else:

    joint j (one-DOF, Pinocchio id i):  t_λi,true = t_λi + δt_j       (its parent joint's frame) [m]
    tool f (parent joint i):            M_f,true = M_f · (exp₃(r_f), δt_f)
                                        t_f,true = t_f + R_f δt_f,  R_f,true = R_f exp₃(r_f)

:func:`true_geometry` writes them into a compiled table's arrays (``geometry``, ``frame_geometry``
of :class:`~dualmm.kinematics.compiled.KinematicsTable`): the table of the true robot, without
building a model (a batch does it per run). :func:`true_model` builds the same robot as a Pinocchio
model (``pinocchio.Model`` copied, its ``jointPlacements`` and tool frames' placements changed) for
reference computations.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..model.model_error import ModelError
from ..model.robot import Robot
from .compiled import KinematicsTable

__all__ = ["true_geometries", "true_geometry", "true_model"]

FloatArray = npt.NDArray[np.float64]


def true_geometry(robot: Robot, table: KinematicsTable, error: ModelError) -> tuple[FloatArray, FloatArray]:
    """(geometry (njoints, 16), frame_geometry (k, 12)): ``table``'s (built from ``robot`` with the
    tools as frames 0 and 1) with ``error``'s joint origins and tool placements (module docstring)."""
    geometry, frame_geometry = true_geometries(
        robot, table, error.joint_origin[None], error.tool_offset[None]
    )
    return geometry[0], frame_geometry[0]


def true_geometries(
    robot: Robot, table: KinematicsTable, joint_origin: FloatArray, tool_offset: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`true_geometry` of n errors at once: joint_origin (n, nj, 3) [m] and tool_offset
    (n, 2, 6) [m, rad] (:class:`~dualmm.model.model_error.ModelError`'s fields) give geometry
    (n, njoints, 16) and frame_geometry (n, k, 12); exp₃(r) by Rodrigues' formula
    I + (sin θ/θ)[r]× + ((1 − cos θ)/θ²)[r]×², θ = |r| (I where r = 0)."""
    n = joint_origin.shape[0]
    geometry = np.broadcast_to(table.geometry, (n, *table.geometry.shape)).copy()
    ids = np.array([robot.model.getJointId(name) for name in robot.joint_names], dtype=np.int64)
    geometry[:, ids, 0:3] += joint_origin
    frame_geometry = np.broadcast_to(table.frame_geometry, (n, *table.frame_geometry.shape)).copy()
    rotation = frame_geometry[:, :2, 3:12].reshape(n, 2, 3, 3)
    frame_geometry[:, :2, 0:3] += np.einsum("nfij,nfj->nfi", rotation, tool_offset[:, :, :3])
    r = tool_offset[:, :, 3:]
    theta = np.linalg.norm(r, axis=-1)[..., None, None]
    skew = np.zeros((n, 2, 3, 3))
    skew[..., 0, 1], skew[..., 0, 2], skew[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    skew -= np.swapaxes(skew, -1, -2)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(theta > 0.0, np.sin(theta) / theta, 1.0)
        b = np.where(theta > 0.0, (1.0 - np.cos(theta)) / theta**2, 0.5)
    exp_r = np.eye(3) + a * skew + b * (skew @ skew)
    rotated = np.any(r != 0.0, axis=-1)
    frame_geometry[:, :2, 3:12] = np.where(
        rotated[..., None], (rotation @ exp_r).reshape(n, 2, 9), frame_geometry[:, :2, 3:12]
    )
    return geometry, frame_geometry


def true_model(robot: Robot, error: ModelError) -> pin.Model:
    """A copy of ``robot.model`` with ``error``'s joint origins and tool placements (module
    docstring); its joint and frame ids are ``robot.model``'s."""
    model = pin.Model(robot.model)
    for name, offset in zip(error.joint_names, error.joint_origin):
        if np.any(offset):
            i = model.getJointId(name)
            placement = model.jointPlacements[i]
            model.jointPlacements[i] = pin.SE3(placement.rotation, placement.translation + offset)
    for f, frame_id in enumerate(robot.tool_frame_ids):
        if np.any(error.tool_offset[f]):
            frame = model.frames[frame_id]
            offset = pin.SE3(pin.exp3(error.tool_offset[f, 3:]), error.tool_offset[f, :3])
            frame.placement = frame.placement * offset
            model.frames[frame_id] = frame
    return model
