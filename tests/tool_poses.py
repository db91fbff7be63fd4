"""The tools' relative pose from recorded configurations, by Pinocchio's frame placements alone (the
independent measure of the grasp the tests hold the records and the solvers to)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def relative_rotation_and_translation(robot, q):
    """(K,) |log(R_rel(0)ᵀ R_rel(k))| [rad] and (K, 3) t_rel(k) [m], T_rel = T1⁻¹T2 by Pinocchio."""
    model, data = robot.model, robot.data
    poses = []
    for qk in q:
        pin.framesForwardKinematics(model, data, qk)
        T1, T2 = (data.oMf[f] for f in robot.tool_frame_ids)
        poses.append(T1.inverse() * T2)
    rotation = np.array([np.linalg.norm(pin.log3(poses[0].rotation.T @ p.rotation)) for p in poses])
    return rotation, np.array([p.translation for p in poses])
