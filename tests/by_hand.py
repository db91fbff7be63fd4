"""The closed loop stepped by hand from the public per-call API, for the composed loop's tests.

Each step is ``Configuration(robot, q)`` → ``task.compute`` → ``controller.step`` → ``plant.step``:
the seams a user would call, none of ``dualmm.loop``. What :func:`by_hand` returns is compared with
``simulate``'s composed run (its compiled kinematics differ from Pinocchio's at round-off, ≤ 1e-15).
"""

from __future__ import annotations

import numpy as np

from dualmm.kinematics.configuration import Configuration
from dualmm.tasks import FormationTask


def by_hand(robot, controller, trajectory, plant, duration, *, angles="spherical", integrator="lie"):
    """(q (K, nq), v (K, nv) applied, h (K, 6), statuses (K,)) of ``duration`` [s] from robot.home,
    the trajectory sampled at k·T0 (the last row's v is what the plant applies over one more period
    from the final state, the state it reaches not recorded: ``simulate``'s records)."""
    period = controller.period
    rows = round(duration / period) + 1
    task = FormationTask(robot, angles)
    hd = trajectory.sample(np.arange(rows + 1) * period)
    controller.follow_plant(integrator)
    q = robot.home.copy()
    plant.reset(robot, q, period)
    Q, V, H, statuses = [], [], [], []
    for k in range(rows):
        configuration = Configuration(robot, q)
        h, J = task.compute(configuration)
        solution = controller.step(configuration, task, h, J, hd[k], hd[k + 1], None)
        Q.append(q.copy())
        H.append(h.copy())
        statuses.append(solution.status)
        q, v = plant.step(q.copy(), solution.v.copy(), period)
        V.append(np.array(v, dtype=np.float64))
    return np.array(Q), np.array(V), np.array(H), np.array(statuses)


def assert_by_hand(result, expected, tolerance=1e-12):
    """``simulate``'s Result equals :func:`by_hand`'s series: statuses exactly, q, v, h to ``tolerance``
    (the angle rows wrapped)."""
    Q, V, H, statuses = expected
    assert len(result.t) == Q.shape[0]
    np.testing.assert_array_equal(result.solver_status, statuses)
    np.testing.assert_allclose(result.q, Q, rtol=0, atol=tolerance, err_msg="q")
    np.testing.assert_allclose(result.v, V, rtol=0, atol=tolerance, err_msg="v")
    difference = result.h - H
    difference[:, 4:] = (difference[:, 4:] + np.pi) % (2.0 * np.pi) - np.pi
    np.testing.assert_allclose(difference, 0.0, rtol=0, atol=tolerance, err_msg="h")
