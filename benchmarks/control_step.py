"""One control period, for each solver, against the Pinocchio calls it cannot avoid.

A step is what the closed loop of Fig. 2 does every T0 (``dualmm.loop.simulation.simulate`` without
its logging): ``Formation.task(q)`` → (h, J), ``controller.command(h, J, hd(k), hd(k+1))`` → v,
``robot.integrate(q, v, T0)``; with qp, the public per-call step under the default limits:
``Configuration(robot, q)``, ``FormationTask.compute`` and the limits' bounds at it (one
:class:`~dualmm.limits.CombinedLimits` of ``default_limits(robot)``), ``controller.command(h, J,
hd(k), hd(k+1), bounds)``, the limits' ``update(v)``, ``robot.integrate``. The steps run the real
closed loop from ``robot.home`` along the paper scenario, ``steps`` periods per timed call,
per-step times, the limits reset to v(−1) = 0 at the start of each call as ``simulate`` resets
them: the acceleration limits' box is about the last command, as in ``simulate`` (before session 18
they saw v(k−1) = 0 at every step, and 524 of the 600 qp steps went to daqp). Along the paper path
the min-norm velocity then satisfies every bound in all but a few steps, so the qp step is the
min-norm one plus building and checking the bounds (``peer_pink``'s fast scenario makes them
active).

``bare_pinocchio``: ``computeJointJacobians``, ``updateFramePlacements`` and two
``getFrameJacobian`` at the same configurations. Goals: min_norm step ≤ 6× bare, the qp step with
the default limits ≤ 10× bare (issue 22). ``parts`` splits the min_norm step into its calls (each
timed alone on the recorded states). ``numpy_floor`` is the same min_norm loop written flat without
any check (:func:`numpy_floor`): what numpy allows at best.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from jacobians import bare_pinocchio_calls
from scipy.linalg import lapack
from timing import compare, loop

from dualmm.control.controller import NumericalMethodsController
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import CombinedLimits, Limit, VelocityBounds, default_limits
from dualmm.loop.simulation import DEFAULT_GAINS, DEFAULT_PERIOD, simulate
from dualmm.model.robot import Robot
from dualmm.plants import IdealPlant
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "min_norm": {},
    "damped": {},
    "weighted": {"weights": np.r_[4.0, 4.0, 4.0, np.ones(8)]},  # the platform 4× dearer than the arms
    "qp": {},
}
"""The solvers timed, with their options."""


def desired_formation(
    robot: Robot, steps: int, period: float = DEFAULT_PERIOD, **scenario: Any
) -> np.ndarray:
    """hd(k) (steps + 1, 6) of the paper scenario (``scenario``: options of
    :func:`dualmm.trajectories.paper`) started from the home formation."""
    h0 = Formation(robot).coordinates(robot.home)
    return paper(h0, **scenario).sample(np.arange(steps + 1) * period)


def limits_at(robot: Robot, limits: Limit, q: np.ndarray, period: float) -> VelocityBounds:
    """``limits``' bounds at q for one period (what ``simulate`` gives the qp solver): a
    :class:`CombinedLimits` of the default limits, the public per-call form of their intersection."""
    return limits.compute(Configuration(robot, q), period)


def qp_statuses(robot: Robot, hd: np.ndarray, period: float = DEFAULT_PERIOD) -> dict[str, int]:
    """How many steps of the qp closed loop along hd end in each solver status (untimed); the limits
    reset and updated as :func:`closed_loop` does."""
    formation = Formation(robot)
    controller = NumericalMethodsController(period, DEFAULT_GAINS, solver="qp")
    counts: dict[str, int] = {}
    limits = CombinedLimits(default_limits(robot))
    limits.reset(np.zeros(robot.nv))
    q = robot.home
    for k in range(hd.shape[0] - 1):
        h, J = formation.task(q)
        solution = controller.solve(
            controller.build(h, J, hd[k], hd[k + 1], limits_at(robot, limits, q, period))
        )
        counts[solution.status] = counts.get(solution.status, 0) + 1
        limits.update(solution.v)
        q = robot.integrate(q, solution.v, period)
    return counts


def closed_loop(
    robot: Robot, solver: str, hd: np.ndarray, period: float = DEFAULT_PERIOD
) -> Callable[[], np.ndarray]:
    """f(): run len(hd) − 1 control steps from home with ``solver``; returns the visited q (K, nq)."""
    formation = Formation(robot)
    controller = NumericalMethodsController(period, DEFAULT_GAINS, solver=solver, **SOLVER_OPTIONS[solver])
    bounded = solver == "qp"
    limits, task = CombinedLimits(default_limits(robot)), FormationTask(robot)
    steps = hd.shape[0] - 1
    visited = np.empty((steps, robot.nq))

    def run() -> np.ndarray:
        if bounded:
            limits.reset(np.zeros(robot.nv))  # v(−1) = 0, as simulate starts a run
        q = robot.home
        for k in range(steps):
            visited[k] = q
            if bounded:  # the public per-call step: one Configuration for the task and the limits
                configuration = Configuration(robot, q)
                h, J = task.compute(configuration)
                v = controller.command(h, J, hd[k], hd[k + 1], limits.compute(configuration, period))
                limits.update(v)  # the ideal plant applies the command
            else:
                h, J = formation.task(q)
                v = controller.command(h, J, hd[k], hd[k + 1])
            q = robot.integrate(q, v, period)
        return visited

    return run


PAPER_STEPS = 600
"""Steps of ``simulate``'s contenders in every run, quick or full: the paper scenario, 30 s at T0 =
0.05 s (a run's fixed cost, checks and the Result record, is part of its per-step time)."""


def simulated(
    robot: Robot, solver: str, steps: int, period: float = DEFAULT_PERIOD, **scenario: Any
) -> Callable[[], Any]:
    """f(): ``simulate`` over ``steps`` periods of the paper scenario (``scenario``: options of
    :func:`dualmm.trajectories.paper`) with ``solver`` — the trusted loop with its checks at entry and
    its Result record, logging included; per call, the time of the whole run."""
    h0 = Formation(robot).coordinates(robot.home)
    trajectory = paper(h0, **scenario)
    controller = NumericalMethodsController(period, DEFAULT_GAINS, solver=solver, **SOLVER_OPTIONS[solver])

    def run() -> Any:
        # the paper's loop: the ideal plant (v_ref = v), as the figures of the goal were measured
        return simulate(
            robot, controller, trajectory, duration=steps * period, progress=False, plant=IdealPlant()
        )

    return run


def numpy_floor(robot: Robot, hd: np.ndarray, period: float = DEFAULT_PERIOD) -> Callable[[], np.ndarray]:
    """f(): the min_norm closed loop written flat — the same maths (Eq. (4), (6), (10), (11), spherical
    angles, ``pinocchio.integrate``) with no argument check, no intermediate object and LAPACK called
    directly: a lower bound for any numpy implementation of the step, not a proposal. Returns the
    visited q (K, nq), to be compared with :func:`closed_loop`'s."""
    model, data = robot.model, robot.data
    frame1, frame2 = robot.tool_frame_ids
    world = pin.LOCAL_WORLD_ALIGNED
    gains_over_period = DEFAULT_GAINS / period
    steps = hd.shape[0] - 1
    visited = np.empty((steps, robot.nq))

    def wrap_angles(e: np.ndarray) -> np.ndarray:
        e[4:] = math.pi - np.mod(math.pi - e[4:], 2.0 * math.pi)
        return e

    def run() -> np.ndarray:
        q = robot.home
        for k in range(steps):
            visited[k] = q
            pin.computeJointJacobians(model, data, q)
            J1 = pin.getFrameJacobian(model, data, frame1, world)[:3]
            J2 = pin.getFrameJacobian(model, data, frame2, world)[:3]
            p1, p2 = data.oMf[frame1].translation, data.oMf[frame2].translation
            rx, ry, rz = (p2 - p1).tolist()
            rho2 = rx * rx + ry * ry
            d2 = rho2 + rz * rz
            d, rho = math.sqrt(d2), math.sqrt(rho2)
            shape_gradient = np.array(
                [
                    [rx / d, ry / d, rz / d],
                    [-rz * rx / (rho * d2), -rz * ry / (rho * d2), rho / d2],
                    [-ry / rho2, rx / rho2, 0.0],
                ]
            )
            J = np.empty((6, J1.shape[1]))
            np.add(J1, J2, out=J[:3])
            J[:3] *= 0.5
            np.dot(shape_gradient, J2 - J1, out=J[3:])
            h = np.empty(6)
            h[:3] = 0.5 * (p1 + p2)
            h[3:] = d, math.atan2(rz, rho), math.atan2(ry, rx)
            b = wrap_angles(hd[k + 1] - h) / period - gains_over_period * wrap_angles(hd[k] - h)
            G = J.dot(J.T)
            lapack.dsyev(G, compute_v=0)  # σ_min, as the solver reports it
            v = J.T.dot(lapack.dposv(G, b)[1])
            q = pin.integrate(model, q, v * period)
        return visited

    return run


def run(robot: Robot, steps: int, repeat: int, period: float = DEFAULT_PERIOD) -> dict[str, Any]:
    """Per-step times [µs] of each solver's step and of the bare calls; ratios to the bare calls."""
    hd = desired_formation(robot, steps, period)
    loops = {solver: closed_loop(robot, solver, hd, period) for solver in SOLVER_OPTIONS}
    visited = loops["min_norm"]()  # (K, nq) the states the min_norm loop goes through
    bare = bare_pinocchio_calls(robot)
    contenders = {f"step_{solver}": function for solver, function in loops.items()}
    contenders["simulate_min_norm"] = simulated(robot, "min_norm", PAPER_STEPS, period)
    contenders["bare_pinocchio"] = loop(lambda i: bare(visited[i]), steps)
    floor = numpy_floor(robot, hd, period)
    floor_deviation = float(np.max(np.abs(floor() - visited)))  # the same loop: equal to round-off
    contenders["numpy_floor"] = floor
    calls = {name: PAPER_STEPS if name.startswith("simulate") else steps for name in contenders}
    timings = compare(contenders, calls=calls, repeat=repeat)

    formation = Formation(robot)
    controller = NumericalMethodsController(period, DEFAULT_GAINS)
    limits = CombinedLimits(default_limits(robot))
    tasks = [formation.task(q) for q in visited]
    velocities = [controller.command(h, J, hd[k], hd[k + 1]) for k, (h, J) in enumerate(tasks)]
    parts = compare(
        {
            "formation_task": loop(lambda i: formation.task(visited[i]), steps),
            "controller_command": loop(
                lambda i: controller.command(tasks[i][0], tasks[i][1], hd[i], hd[i + 1]), steps
            ),
            "robot_integrate": loop(lambda i: robot.integrate(visited[i], velocities[i], period), steps),
            "velocity_bounds": loop(lambda i: limits_at(robot, limits, visited[i], period), steps),
            "check_configuration": loop(lambda i: robot.check_configuration(visited[i]), steps),
        },
        calls=steps,
        repeat=repeat,
    )
    bare_us = timings["bare_pinocchio"].min_us
    return {
        "steps": steps,
        "period": period,
        "per_step": {name: t.as_dict() for name, t in timings.items()},
        "over_bare_pinocchio": {name: t.min_us / bare_us for name, t in timings.items()},
        "parts_of_min_norm_step": {name: t.as_dict() for name, t in parts.items()},
        "numpy_floor_max_deviation": floor_deviation,
    }
