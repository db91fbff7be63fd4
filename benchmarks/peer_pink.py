"""The nearest peer: pink (Pinocchio-based differential IK) on the same robot, same tool frames.

pink gets ``robot.model`` (a copy: pink attaches its limits to the model object) with the two
tool frames as position-only ``FrameTask`` s (position cost 1, orientation cost 0) whose targets
follow the desired tool positions of the paper scenario, p1,2 = c ∓ r/2 with
r = d [cos θ cos φ, cos θ sin φ, sin θ] from hd(k+1). Its default limits are the configuration
limit and the velocity limit of the model's joints (pink's ``ConfigurationLimit`` and
``VelocityLimit``; it leaves out the planar base, whose limits are unbounded); the QP is solved by
daqp through qpsolvers. A pink step is everything it does per period: two ``set_target``,
``pink.solve_ik(configuration, tasks, T0, solver="daqp")`` (limit check, QP build, solve) and
``configuration.integrate_inplace(v, T0)`` (which also recomputes the Jacobians for the next step),
like dualmm's step: the public per-call step (``dualmm_*``: task, command, integrate) and
``simulate``'s trusted loop (``simulate_*``, logging and the Result included). Both start from
``robot.home``, timed round-robin. Goals (issue 11): simulate's min_norm step ≤ 0.05× pink's step,
its qp step with the bounds active (the fast scenario) ≤ 0.25×.

Along the paper scenario the min-norm velocity satisfies every bound, so dualmm's qp solver
returns it without running daqp (its status "ok"); the fast scenario (the same path, faster than
the platform may go) makes the bounds active, so daqp runs in most steps (``qp_statuses_fast``),
and pink is timed on it too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pink
import pinocchio as pin
from control_step import PAPER_STEPS, closed_loop, desired_formation, qp_statuses, simulated
from pink.tasks import FrameTask
from timing import compare

from dualmm.loop.simulation import DEFAULT_PERIOD
from dualmm.model.robot import Robot


def tool_targets(hd: np.ndarray) -> list[tuple[pin.SE3, pin.SE3]]:
    """Desired tool poses (identity rotation: orientation is not tasked) for each hd (K, 6) (spherical)."""
    targets = []
    for c_x, c_y, c_z, d, theta, phi in hd:
        centre = np.array([c_x, c_y, c_z])
        half = 0.5 * d * np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), np.sin(theta)])
        targets.append((pin.SE3(np.eye(3), centre - half), pin.SE3(np.eye(3), centre + half)))
    return targets


def pink_loop(robot: Robot, hd: np.ndarray, period: float = DEFAULT_PERIOD) -> Callable[[], np.ndarray]:
    """f(): len(hd) − 1 pink steps from home toward the tool targets of hd(k+1); returns the last q."""
    model = robot.model.copy()
    tasks = [FrameTask(tool, position_cost=1.0, orientation_cost=0.0) for tool in robot.tools]
    targets = tool_targets(hd[1:])

    def run() -> np.ndarray:
        configuration = pink.Configuration(model, model.createData(), robot.home)
        for target1, target2 in targets:
            tasks[0].set_target(target1)
            tasks[1].set_target(target2)
            v = pink.solve_ik(configuration, tasks, period, solver="daqp")
            configuration.integrate_inplace(v, period)
        return configuration.q

    return run


FAST_SPEED = 0.4
"""Mean speed [m/s] of the fast scenario: the paper path stretched to FAST_SPEED × duration, its
peak (1.875 × the mean, minimum jerk) ≈ 0.75 m/s above the platform's 0.475 m/s, so the qp's bounds
are active (and daqp runs) during most of the run."""


def run(robot: Robot, steps: int, repeat: int, period: float = DEFAULT_PERIOD) -> dict[str, Any]:
    """Per-step times [µs] of pink, dualmm min_norm and dualmm qp, and dualmm's ratios to pink, on the
    paper scenario (qp bounds rarely active) and on the fast one (qp bounds active most steps)."""
    hd = desired_formation(robot, steps, period)
    duration = steps * period
    hd_fast = desired_formation(robot, steps, period, duration=duration, length=FAST_SPEED * duration)
    pink_run = pink_loop(robot, hd, period)
    q_pink = pink_run()
    tool_error = max(
        float(np.linalg.norm(p - target.translation))
        for p, target in zip(robot.tool_positions(q_pink), tool_targets(hd[-1:])[0])
    )
    paper_duration = PAPER_STEPS * period
    contenders = {
        "pink_daqp": pink_run,
        "dualmm_min_norm": closed_loop(robot, "min_norm", hd, period),
        "dualmm_qp": closed_loop(robot, "qp", hd, period),
        "pink_daqp_fast": pink_loop(robot, hd_fast, period),
        "dualmm_qp_fast": closed_loop(robot, "qp", hd_fast, period),
        "simulate_min_norm": simulated(robot, "min_norm", PAPER_STEPS, period),
        "simulate_qp": simulated(robot, "qp", PAPER_STEPS, period),
        "simulate_qp_fast": simulated(
            robot, "qp", PAPER_STEPS, period, duration=paper_duration, length=FAST_SPEED * paper_duration
        ),
    }
    calls = {name: PAPER_STEPS if name.startswith("simulate") else steps for name in contenders}
    timings = compare(contenders, calls=calls, repeat=repeat)
    pink_us = timings["pink_daqp"].min_us
    pink_fast_us = timings["pink_daqp_fast"].min_us
    return {
        "steps": steps,
        "period": period,
        "pink_version": pink.__version__,
        "pink_final_tool_error_m": tool_error,
        "qp_statuses": qp_statuses(robot, hd, period),
        "qp_statuses_fast": qp_statuses(robot, hd_fast, period),
        "per_step": {name: t.as_dict() for name, t in timings.items()},
        "over_pink": {
            name: t.min_us / (pink_fast_us if name.endswith("_fast") else pink_us)
            for name, t in timings.items()
        },
    }
