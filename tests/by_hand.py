"""The closed loop stepped by hand from the public per-call API: the one reference of the composed
loop's tests.

Each step is ``Configuration(robot, q)`` → ``task.compute`` → (``limit.compute`` of each limit,
combined, for a controller that uses limits) → ``controller.step`` → ``plant.step`` →
``limit.update``: the seams a user would call, none of ``dualmm.loop``. What :func:`by_hand` returns
is compared with ``simulate``'s run (:func:`assert_by_hand`); for a compiled run, the per-call
Configuration computing the tool frames with the compiled table
(:func:`seam_comparison.seams_on_the_compiled_kinematics`: the two kinematics differ at round-off,
≤ 1e-15, which a constrained qp amplifies). :func:`kept_drivers` keeps the drivers ``simulate``
composes; :func:`cli_inputs` assembles a run as ``dualmm simulate`` does.
"""

from __future__ import annotations

import numpy as np

from dualmm.cli import build_parser
from dualmm.cli.scenario import simulate_inputs
from dualmm.control.controller import PlantFollowingController
from dualmm.core.bounds import VelocityBounds
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import default_limits
from dualmm.loop import simulation
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.tasks import FormationTask

TOLERANCE = 1e-12


def by_hand(
    robot, controller, trajectory, plant, duration, *, task=None, limits=None, q0=None, angles="spherical",
    integrator="lie",
):  # fmt: skip
    """(q (K, nq), v (K, nv) applied, h (K, dim), statuses (K,)) of ``duration`` [s] from ``q0``
    (robot.home), the trajectory sampled at k·T0 (the last row's v is what the plant applies over
    one more period from the final state, the state it reaches not recorded: ``simulate``'s
    records).

    ``task``: FormationTask(robot, angles) when None. ``limits``: for a controller that uses limits
    (``uses_limits``), default_limits(robot) when None; each is reset to v = 0 and told the applied
    v after every step. A PlantFollowingController follows the kinematic plant's integration, or
    ``integrator`` for any other plant (as ``simulate`` does).
    """
    period = controller.period
    rows = round(duration / period) + 1
    task = FormationTask(robot, angles) if task is None else task
    hd = trajectory.sample(np.arange(rows + 1) * period)
    if isinstance(controller, PlantFollowingController):
        kinematic = isinstance(plant, (IdealPlant, ActuatedPlant))
        controller.follow_plant(plant.integrator if kinematic else integrator)
    if limits is None:
        limits = default_limits(robot) if controller.uses_limits else []
    q = (robot.home if q0 is None else q0).copy()
    plant.reset(robot, q, period)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    Q, V, H, statuses = [], [], [], []
    for k in range(rows):
        configuration = Configuration(robot, q)
        h, J = task.compute(configuration)
        bounds = None
        if controller.uses_limits:
            bounds = VelocityBounds.combine([limit.compute(configuration, period) for limit in limits])
        solution = controller.step(configuration, task, h, J, hd[k], hd[k + 1], bounds)
        Q.append(q.copy())
        H.append(np.array(h))
        statuses.append(solution.status)
        q, v = plant.step(q.copy(), np.array(solution.v, dtype=np.float64), period)
        V.append(np.array(v, dtype=np.float64))
        for limit in limits:
            limit.update(V[-1])
    return np.array(Q), np.array(V), np.array(H), np.array(statuses)


def assert_by_hand(result, expected, tolerance=TOLERANCE, *, task=None, wrapped=True):
    """``simulate``'s Result equals :func:`by_hand`'s series: the same rows, statuses exactly, q, v,
    h to ``tolerance``. h: with ``task``, ``task.difference`` (its angle rows wrapped), and e against
    ``task.difference(result.hd, H)``; else the formation's angle rows 4: wrapped (``wrapped``) or
    compared as they are."""
    Q, V, H, statuses = expected
    assert len(result.t) == Q.shape[0]
    np.testing.assert_array_equal(result.solver_status, statuses)
    np.testing.assert_allclose(result.q, Q, rtol=0, atol=tolerance, err_msg="q")
    np.testing.assert_allclose(result.v, V, rtol=0, atol=tolerance, err_msg="v")
    if task is not None:
        np.testing.assert_allclose(task.difference(result.h, H), 0.0, rtol=0, atol=tolerance, err_msg="h")
        np.testing.assert_allclose(
            result.e, task.difference(result.hd, H), rtol=0, atol=tolerance, err_msg="e"
        )
        return
    difference = result.h - H
    if wrapped:
        difference[:, 4:] = (difference[:, 4:] + np.pi) % (2.0 * np.pi) - np.pi
    np.testing.assert_allclose(difference, 0.0, rtol=0, atol=tolerance, err_msg="h")


def kept_drivers(monkeypatch):
    """The drivers (:class:`dualmm.loop.driver.ComposedSteps`) ``simulate`` composes from now on,
    kept in the list returned."""
    drivers = []
    compose = simulation.compose

    def kept(**run):
        drivers.append(compose(**run))
        return drivers[-1]

    monkeypatch.setattr(simulation, "compose", kept)
    return drivers


def cli_inputs(argv, duration):
    """(robot, controller, trajectory, task or None, plant, q0, limits or None, args) of ``dualmm
    simulate ARGV --duration DURATION``, built by the CLI's own helpers (fresh objects every call)."""
    args = build_parser().parse_args(["simulate", *argv, "--duration", str(duration)])
    robot, controller, trajectory, task, plant, q0, limits = simulate_inputs(args)
    return robot, controller, trajectory, task, plant, q0, limits, args


def simulate_args(robot, controller, trajectory, task, plant, q0, limits, args, **options):
    """``simulate`` as ``dualmm simulate`` calls it (``options``: more of its keywords)."""
    return simulation.simulate(
        robot, controller, trajectory, q0=q0, duration=args.duration, task=task, integrator=args.integrator,
        angles=args.angles, plant=plant, limits=limits, **options,
    )  # fmt: skip
