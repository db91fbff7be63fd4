"""Accuracy: the Pinocchio path against the analytic model (Eq. (1)–(3)), and both against finite differences.

For N random configurations (``Robot.random_configuration``) and each angle convention:

- ``J_abs`` = max |J_pinocchio − J_analytic| over every entry, ``J_rel`` the same entry by
  entry over max(1, |J|) (near the paper convention's singular direction entries reach ~20, where
  an absolute 1e-12 asks for more digits than a double has), ``h_abs`` = max |h − h_analytic|
  (angles wrapped);
- ``fd_pinocchio`` / ``fd_analytic``: each model's J against central differences of its own h on
  the configuration manifold, h(q ⊕ ε e_j) − h(q ⊖ ε e_j) over 2ε with ⊕ = ``pinocchio.integrate``
  (so the platform columns are w.r.t. v = [u_l, u_m, ω], not [ẋ, ẏ, ψ̇]). Their size is the
  truncation error ε²·h'''/6 plus round-off ~1e-16/ε, not a defect.

Configurations where either model refuses a singular formation are skipped and counted.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from dualmm.analytic import AnalyticModel
from dualmm.errors import SingularFormationError
from dualmm.formation import ANGLE_CONVENTIONS, Formation, formation_coordinates, task_difference
from dualmm.robot import Robot

FD_STEP = 1e-6
"""ε of the central differences [rad or m along each velocity direction]."""


def _relative(difference: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(difference) / np.maximum(1.0, np.abs(reference))))


def _perturbed(robot: Robot, Q: np.ndarray, step: float) -> np.ndarray:
    """(N, nv, 2, nq): q ⊕ (+ε e_j) and q ⊕ (−ε e_j) for every configuration and direction."""
    n, nv = Q.shape[0], robot.nv
    out = np.empty((n, nv, 2, robot.nq))
    directions = step * np.eye(nv)
    for i, q in enumerate(Q):
        for j in range(nv):
            out[i, j, 0] = pin.integrate(robot.model, q, directions[j])
            out[i, j, 1] = pin.integrate(robot.model, q, -directions[j])
    return out


def _central_difference(h_pairs: np.ndarray, step: float) -> np.ndarray:
    """J (N, 6, nv) from h (N, nv, 2, 6) at q ⊕ ±ε e_j."""
    return np.swapaxes(task_difference(h_pairs[..., 0, :], h_pairs[..., 1, :]) / (2.0 * step), 1, 2)


def run(robot: Robot, count: int, seed: int = 0) -> dict[str, Any]:
    """The accuracy figures for ``count`` random configurations of ``robot`` (seeded)."""
    rng = np.random.default_rng(seed)
    analytic = AnalyticModel.from_urdf(robot.urdf_path)
    Q = np.array([robot.random_configuration(rng) for _ in range(count)])  # (N, nq)
    Q_fd = _perturbed(robot, Q, FD_STEP)  # (N, nv, 2, nq)
    flat = Q_fd.reshape(-1, robot.nq)
    p_pinocchio = np.array([np.concatenate(robot.tool_positions(q)) for q in flat]).reshape(
        Q_fd.shape[:3] + (2, 3)
    )
    p_analytic = analytic.tool_positions_batch(flat).reshape(Q_fd.shape[:3] + (2, 3))
    results: dict[str, Any] = {"configurations": count, "seed": seed, "fd_step": FD_STEP}
    for angles in ANGLE_CONVENTIONS:
        formation = Formation(robot, angles)
        tasks, kept = [], []
        for i, q in enumerate(Q):
            try:
                tasks.append(formation.task(q))
                kept.append(i)
            except SingularFormationError:
                continue
        h_pin = np.array([h for h, _ in tasks])  # (n, 6)
        J_pin = np.array([J for _, J in tasks])  # (n, 6, nv)
        h_an, J_an = analytic.task_batch(Q[kept], angles)
        J_fd_pin = _central_difference(
            formation_coordinates(p_pinocchio[kept, ..., 0, :], p_pinocchio[kept, ..., 1, :], angles), FD_STEP
        )
        J_fd_an = _central_difference(
            formation_coordinates(p_analytic[kept, ..., 0, :], p_analytic[kept, ..., 1, :], angles), FD_STEP
        )
        results[angles] = {
            "skipped_singular": count - len(kept),
            "J_abs": float(np.max(np.abs(J_pin - J_an))),
            "J_rel": _relative(J_pin - J_an, J_an),
            "h_abs": float(np.max(np.abs(task_difference(h_pin, h_an)))),
            "J_largest_entry": float(np.max(np.abs(J_an))),
            "fd_pinocchio_abs": float(np.max(np.abs(J_fd_pin - J_pin))),
            "fd_pinocchio_rel": _relative(J_fd_pin - J_pin, J_pin),
            "fd_analytic_abs": float(np.max(np.abs(J_fd_an - J_an))),
            "fd_analytic_rel": _relative(J_fd_an - J_an, J_an),
            "fd_pinocchio_rel_median": float(
                np.median(np.max(np.abs(J_fd_pin - J_pin) / np.maximum(1.0, np.abs(J_pin)), axis=(1, 2)))
            ),
        }
    return results
