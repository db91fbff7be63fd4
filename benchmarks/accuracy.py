"""Accuracy: the Pinocchio path against the analytic model (Eq. (1)–(3)), and both against finite differences.

For N random configurations (``Robot.random_configuration``) and each angle convention:

- ``J_abs`` = max |J_pinocchio − J_analytic| over every entry, ``J_rel`` the same entry by
  entry over max(1, |J|) (near the paper convention's singular direction entries reach ~20, where
  an absolute 1e-12 asks for more digits than a double has), ``h_abs`` = max |h − h_analytic|
  (angles wrapped);
- ``fd_pinocchio`` / ``fd_analytic``: each model's J against central differences of its own h on
  the configuration manifold, h(q ⊕ ε e_j) − h(q ⊖ ε e_j) over 2ε with ⊕ = ``pinocchio.integrate``
  (so the platform columns are w.r.t. v = [u_l, u_m, ω], not [ẋ, ẏ, ψ̇]): the library's one
  :func:`dualmm.analysis.finite_difference_jacobian`, on the analytic model through
  :class:`AnalyticFormationTask`. Their size is the truncation error ε²·h'''/6 plus round-off
  ~1e-16/ε, not a defect.

Configurations where either model refuses a singular formation are skipped and counted.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dualmm.analysis import finite_difference_jacobian
from dualmm.analysis.analytic import AnalyticModel
from dualmm.errors import SingularFormationError
from dualmm.kinematics.configuration import Configuration
from dualmm.model.robot import Robot
from dualmm.tasks import FORMATION_ANGLE_ROWS, FORMATION_LABELS, FORMATION_UNITS, FormationTask, Task
from dualmm.tasks.formation import ANGLE_CONVENTIONS, AngleConvention, Formation, task_difference

FD_STEP = 1e-6
"""ε of the central differences [rad or m along each velocity direction]."""


class AnalyticFormationTask(Task):
    """The formation of the analytic model (Eq. (1)–(3) by hand) as a task, so that the same
    central differences (:func:`dualmm.analysis.finite_difference_jacobian`) apply to it."""

    def __init__(self, model: AnalyticModel, angles: AngleConvention) -> None:
        super().__init__(FORMATION_LABELS, FORMATION_UNITS, FORMATION_ANGLE_ROWS)
        self.model, self.angles = model, angles

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        return self.model.task(configuration.q, self.angles)


def _relative(difference: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(difference) / np.maximum(1.0, np.abs(reference))))


def run(robot: Robot, count: int, seed: int = 0) -> dict[str, Any]:
    """The accuracy figures for ``count`` random configurations of ``robot`` (seeded)."""
    rng = np.random.default_rng(seed)
    analytic = AnalyticModel.from_urdf(robot.urdf_path)
    Q = np.array([robot.random_configuration(rng) for _ in range(count)])  # (N, nq)
    results: dict[str, Any] = {"configurations": count, "seed": seed, "fd_step": FD_STEP}
    for angles in ANGLE_CONVENTIONS:
        formation = Formation(robot, angles)
        task, analytic_task = FormationTask(robot, angles), AnalyticFormationTask(analytic, angles)
        rows, kept = [], []
        for i, q in enumerate(Q):
            configuration = Configuration(robot, q)
            try:
                h, J = formation.task(q)
                fd_pinocchio = finite_difference_jacobian(task, configuration, FD_STEP)
                fd_analytic = finite_difference_jacobian(analytic_task, configuration, FD_STEP)
            except SingularFormationError:
                continue
            rows.append((h, J, fd_pinocchio, fd_analytic))
            kept.append(i)
        h_pin, J_pin, J_fd_pin, J_fd_an = (np.array(column) for column in zip(*rows))  # (n, 6), (n, 6, nv)
        h_an, J_an = analytic.task_batch(Q[kept], angles)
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
