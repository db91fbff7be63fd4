"""Run r of a batch's variations through :func:`dualmm.simulate`, as a user would write it: the
reference the batched engine's runs are compared with (tests/test_batch*.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.lie import integrate
from dualmm.loop.simulation import simulate
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.robots.loading import load_robot


def simulate_run(robot, trajectory, variations, r, plant, solver, duration):
    """Run r of ``variations`` through simulate: its controller (T0_r, W_r, ``solver``), its actuators
    on its own robot (its default limits' joint acceleration limit is the run's too), its start
    offset, noise, seed, delay and stuck joint, on the ``plant`` ("actuated" or "ideal")."""
    controller = NumericalMethodsController(
        float(variations.period[r]), variations.gains[r].copy(), solver=solver
    )
    tau, acceleration = variations.joint_time_constant[r], variations.joint_acceleration[r]
    if not np.isnan(tau):
        own = robot.actuators
        robot = load_robot(
            actuators=replace(own, joint_time_constant=float(tau), joint_acceleration=float(acceleration))
        )
    stuck = int(variations.stuck_index[r])
    return simulate(
        robot, controller, trajectory, duration=duration,
        q0=integrate(robot.model, robot.home, variations.offset[r], 1.0, "lie"),
        plant=ActuatedPlant() if plant == "actuated" else IdealPlant(),
        noise=variations.noise[r].copy(), seed=int(variations.seed[r]),
        delay_steps=int(variations.delay_steps[r]), stuck_joint=None if stuck < 0 else stuck,
    )  # fmt: skip
