"""Noise, measurement delay and a stuck joint as stages of the composed loop (dualmm/loop/perturbation.py):
the loop of seams to 1e-12 for every solver family and both plants, and a plain Python loop written here
from the per-call API (Configuration, Task.compute, Limit.compute, Controller.step, Plant.step), stepped
by hand, to 1e-12.

As in tests/test_composed_qp.py, every Configuration of the seams and of the hand loop computes the tools
with the compiled kinematics (``seams_on_the_compiled_kinematics``): what is compared is the stages.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from seam_comparison import assert_close
from test_composed_qp import seams_on_the_compiled_kinematics

from dualmm.control.controller import NumericalMethodsController
from dualmm.core.lie import integrate
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.loop.simulation import simulate
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

PLANTS = {"ideal": IdealPlant, "actuated": ActuatedPlant}
PERTURBED = {"noise": 2e-3, "delay_steps": 2, "stuck_joint": "arm1_joint2", "seed": 11}
DURATION = 8.0


@pytest.fixture(scope="module")
def trajectory(robot):
    return paper(Formation(robot).coordinates(robot.home), duration=DURATION, length=3.0)


def _controller(solver, refine):
    """The runs' controller; refined without the early stop (every correction made: no stop decided
    at round-off, tests/test_composed_refine.py's docstring)."""
    return NumericalMethodsController(0.05, 0.8, solver=solver, refine=refine, refine_tolerance=1e-300)


def _run(robot, trajectory, solver, plant, kinematics, refine=0, **perturbation):
    controller = _controller(solver, refine)
    return simulate(
        robot, controller, trajectory, plant=PLANTS[plant](), kinematics=kinematics, duration=DURATION,
        **perturbation,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("solver", "plant", "perturbation"),
    [
        ("min_norm", "actuated", PERTURBED),
        ("min_norm", "ideal", {"noise": 1e-3, "seed": 4}),
        ("weighted", "actuated", {"delay_steps": 3}),
        ("weighted", "ideal", {"stuck_joint": 7}),
        ("qp", "actuated", PERTURBED),
        ("qp", "ideal", {"delay_steps": 1, "noise": 1e-3}),
    ],
)
def test_a_perturbed_run_is_composed_and_is_the_loop_of_seams(
    robot, trajectory, solver, plant, perturbation, monkeypatch
):
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    composed = _run(robot, trajectory, solver, plant, "auto", **perturbation)
    seams = _run(robot, trajectory, solver, plant, "pinocchio", **perturbation)
    assert composed.parameters["kinematics"] == "compiled"
    assert composed.status == seams.status == "completed"
    assert_close(composed, seams)
    if "stuck_joint" in perturbation:
        index = perturbation["stuck_joint"]
        index = index if isinstance(index, int) else 3 + list(robot.joint_names).index(index)
        np.testing.assert_array_equal(composed.v[:, index], 0.0)
        assert np.max(np.abs(composed.v[:, index - 1])) > 0.0


def _by_hand(robot, trajectory, solver, plant, *, noise, delay_steps, stuck_joint, seed, refine=0):
    """The run written from the per-call API: h measured d periods late, plus the noise drawn per step
    from default_rng(seed); the limits (qp) at the state the commands sent since lead to; the stuck
    joint's velocity zeroed after the controller (refined from the configuration seen, its law's
    e(k) the measured one: ``controller.step``'s refinement); the plant steps the true state."""
    period = 0.05
    controller = _controller(solver, refine)
    task = FormationTask(robot)
    plant = PLANTS[plant]()
    limits = default_limits(robot) if solver == "qp" else []
    rows = round(DURATION / period) + 1
    hd = trajectory.sample(np.arange(rows + 1) * period)
    q = robot.home.copy()
    plant.reset(robot, q, period)
    for limit in limits:
        limit.reset(np.zeros(robot.nv))
    rng = np.random.default_rng(seed)
    stuck = 3 + list(robot.joint_names).index(stuck_joint)
    measured, sent = deque(maxlen=delay_steps + 1), deque(maxlen=delay_steps)
    Q, V = [], []
    for k in range(rows):
        configuration = Configuration(robot, q)
        measured.append((configuration, *task.compute(configuration)))
        seen, h_seen, J_seen = measured[0]
        h_seen = h_seen + noise * rng.standard_normal(task.dim)
        bounds = None
        if limits:
            at = seen.q
            for command in sent:
                at = integrate(robot.model, at, command, period, "lie")
            at = Configuration(robot, at) if sent else configuration
            bounds = VelocityBounds.combine([limit.compute(at, period) for limit in limits])
        v = np.array(controller.step(seen, task, h_seen, J_seen, hd[k], hd[k + 1], bounds).v)
        sent.append(v.copy())
        v[stuck] = 0.0
        Q.append(q.copy())
        q, v = plant.step(q.copy(), v, period)  # the last row: applied over one more period
        for limit in limits:
            limit.update(v)
        V.append(np.array(v))
    return np.array(Q), np.array(V)


@pytest.mark.parametrize("solver", ["min_norm", "qp"])
def test_the_composed_perturbed_run_is_the_per_call_api_stepped_by_hand(
    robot, trajectory, solver, monkeypatch
):
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    composed = _run(robot, trajectory, solver, "actuated", "auto", **PERTURBED)
    assert composed.parameters["kinematics"] == "compiled"
    Q, V = _by_hand(robot, trajectory, solver, "actuated", **PERTURBED)
    np.testing.assert_allclose(composed.q, Q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(composed.v, V, rtol=0, atol=1e-12)


def test_a_perturbed_refined_run_is_composed_and_is_the_per_call_api_stepped_by_hand(
    robot, trajectory, monkeypatch
):
    """Noise, delay and a stuck joint with two corrections a step: the refinement's predictions start
    from the configuration seen (q(k − d)) and its law's e(k) is the noisy, delayed one, as
    ``controller.step`` refines. The hand loop's refinement evaluates its predictions with Pinocchio,
    the composed loop with the compiled kinematics: round-off (≤ 1e-15) divided by T0 σ_min in each
    correction, hence tests/test_composed_refine.py's tolerance of a refined run, 2e-12."""
    seams_on_the_compiled_kinematics(robot, monkeypatch)
    composed = _run(robot, trajectory, "min_norm", "actuated", "compiled", refine=2, **PERTURBED)
    assert composed.parameters["kinematics"] == "compiled" and composed.status == "completed"
    assert "refinement" in composed.parameters["stages"]["compiled"]
    Q, V = _by_hand(robot, trajectory, "min_norm", "actuated", refine=2, **PERTURBED)
    np.testing.assert_allclose(composed.q, Q, rtol=0, atol=2e-12)
    np.testing.assert_allclose(composed.v, V, rtol=0, atol=2e-12)
    unrefined = _run(robot, trajectory, "min_norm", "actuated", "compiled", **PERTURBED)
    assert np.max(np.abs(composed.v - unrefined.v)) > 1e-6  # the corrections did something


def test_the_noise_is_the_generators_stream_whatever_the_rows(robot, trajectory):
    """The (K, dim) offsets drawn at once are the K draws of standard_normal(dim) one a step: the
    measured h − h of a noisy run without delay is σ × that stream, row by row."""
    from dualmm.loop.perturbation import Perturbation

    drawn = Perturbation.of(
        rows=50, dim=6, nv=robot.nv, noise_std=np.full(6, 0.3), seed=9, delay_steps=0, stuck_index=None,
        predict_euler=False,
    ).noise_offsets  # fmt: skip
    rng = np.random.default_rng(9)
    np.testing.assert_array_equal(drawn, np.array([0.3 * rng.standard_normal(6) for _ in range(50)]))


def test_a_scalar_noise_is_the_same_run_as_its_vector_and_bad_scalars_are_refused(robot, trajectory):
    """``noise=σ`` (a Python float: simulate's path without numpy's checks) runs as ``noise`` = (σ,)*6,
    bit for bit; a negative, too large or NaN scalar is refused as the vector path refuses it."""
    from dualmm.core.run_limits import MAX_NOISE_STD
    from dualmm.errors import InvalidArrayError, InvalidParameterError

    scalar = _run(robot, trajectory, "min_norm", "actuated", "auto", noise=2e-3, delay_steps=1, seed=3)
    vector = _run(
        robot, trajectory, "min_norm", "actuated", "auto", noise=np.full(6, 2e-3), delay_steps=1, seed=3
    )
    for name in ("q", "v", "h", "e"):
        np.testing.assert_array_equal(getattr(scalar, name), getattr(vector, name))
    assert scalar.parameters["perturbations"]["noise"] == [2e-3] * 6
    for bad, error, message in (
        (-1e-3, InvalidParameterError, "noise must be a standard deviation"),
        (2.0 * MAX_NOISE_STD, InvalidParameterError, "noise must be a standard deviation"),
        (float("nan"), InvalidArrayError, "noise"),
    ):
        with pytest.raises(error, match=message):
            _run(robot, trajectory, "min_norm", "actuated", "auto", noise=bad)
