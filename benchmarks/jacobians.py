"""Jacobian speed per configuration: the Pinocchio path, the analytic model one at a time and batched.

- ``bare_pinocchio``: the calls no formation Jacobian can avoid — ``computeJointJacobians``,
  ``updateFramePlacements`` and two ``getFrameJacobian`` (LOCAL_WORLD_ALIGNED) — the floor.
- ``pinocchio_path``: ``Formation.task(q)`` (checks, the same Pinocchio calls, h and the chain
  rule J = ∂h/∂p1·J1 + ∂h/∂p2·J2), looped over the configurations.
- ``analytic_single``: ``AnalyticModel.task(q)``, looped.
- ``analytic_batch``: ``AnalyticModel.task_batch(Q)`` on all N at once, per configuration.

Throughput ratios are over ``pinocchio_path``; the goal is ``analytic_batch`` ≥ 10×.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from timing import compare, loop

from dualmm.analysis.analytic import AnalyticModel
from dualmm.model.robot import Robot
from dualmm.tasks.formation import Formation


def bare_pinocchio_calls(robot: Robot):
    """f(q): the four Pinocchio calls behind every formation Jacobian, nothing else."""
    model, data = robot.model, robot.data
    frame1, frame2 = robot.tool_frame_ids
    world = pin.LOCAL_WORLD_ALIGNED

    def calls(q: np.ndarray) -> None:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, frame1, world)
        pin.getFrameJacobian(model, data, frame2, world)

    return calls


def run(robot: Robot, count: int, repeat: int, seed: int = 1) -> dict[str, Any]:
    """Per-configuration times [µs] over ``count`` random configurations, ``repeat`` repeats."""
    rng = np.random.default_rng(seed)
    Q = np.array([robot.random_configuration(rng) for _ in range(count)])
    formation = Formation(robot)
    analytic = AnalyticModel.from_urdf(robot.urdf_path)
    bare = bare_pinocchio_calls(robot)
    timings = compare(
        {
            "bare_pinocchio": loop(lambda i: bare(Q[i]), count),
            "pinocchio_path": loop(lambda i: formation.task(Q[i]), count),
            "analytic_single": loop(lambda i: analytic.task(Q[i]), count),
            "analytic_batch": lambda: analytic.task_batch(Q),
        },
        calls=count,
        repeat=repeat,
    )
    reference = timings["pinocchio_path"].min_us
    return {
        "configurations": count,
        "per_configuration": {name: t.as_dict() for name, t in timings.items()},
        "throughput_over_pinocchio_path": {name: reference / t.min_us for name, t in timings.items()},
    }
