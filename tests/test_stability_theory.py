"""The law's linear theory under delay and noise (dualmm/control/stability.py) against the linear plant
h(k+1) = h(k) + T0 b(k) (Eq. (8) with J J⁺ = I) written here, b the law's own kernel on the delayed,
noisy measurement, and against simulate on dualmm's LinearPlant with the loop's delay and noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.control.law import task_velocity
from dualmm.control.stability import (
    characteristic_roots,
    is_stable,
    minimum_stable_gain,
    ramp_error,
    spectral_radius,
    steady_error_std,
)
from dualmm.errors import InvalidParameterError
from dualmm.loop.simulation import simulate
from dualmm.plants import LinearPlant
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import SampledTrajectory

PERIOD = 0.05
NO_ANGLES = np.zeros(0, dtype=np.int64)


def linear_plant(gain, delay, hd, e0, noise=None):
    """e (K, m) of the law on h(k+1) = h(k) + T0 b(k), b of Eq. (10) at h_seen = h(k − d) + n(k)."""
    rows, m = hd.shape[0] - 1, hd.shape[1]
    rates = np.full(m, gain / PERIOD)
    h = np.empty((rows, m))
    h[0] = hd[0] - e0
    for k in range(rows - 1):
        seen = h[max(0, k - delay)] + (0.0 if noise is None else noise[k])
        h[k + 1] = h[k] + PERIOD * task_velocity(seen, hd[k], hd[k + 1], NO_ANGLES, PERIOD, rates)
    return hd[:rows] - h


def test_the_roots_are_those_of_the_polynomial_and_d0_is_the_papers_contraction():
    for gain, delay in [(0.3, 0), (0.9, 1), (0.5, 2), (0.8, 5)]:
        roots = characteristic_roots(gain, delay)
        assert roots.shape == (delay + 1,)
        np.testing.assert_allclose(roots ** (delay + 1) - roots**delay + (1 - gain), 0.0, atol=1e-12)
    np.testing.assert_allclose(characteristic_roots(0.7, 0), [0.7], rtol=0, atol=1e-15)


@pytest.mark.parametrize("delay", [0, 1, 2, 3, 5, 8])
def test_the_closed_form_boundary_is_where_a_root_crosses_the_unit_circle(delay):
    w_min = minimum_stable_gain(delay)
    assert not is_stable(w_min - 1e-6, delay) and is_stable(w_min + 1e-6, delay)
    assert spectral_radius(w_min, delay) == pytest.approx(1.0, abs=1e-9)
    assert not is_stable(1.0, delay)  # a root at z = 1: no contraction at all
    if delay:
        assert math.isclose(minimum_stable_gain(delay), 1 - 2 * math.sin(math.pi / (4 * delay + 2)))


@pytest.mark.parametrize(("gain", "delay"), [(0.6, 0), (0.3, 1), (0.2, 2), (0.45, 2), (0.75, 5), (0.6, 5)])
def test_the_error_grows_or_decays_at_the_spectral_radius_on_the_linear_plant(gain, delay):
    hd = np.zeros((401, 3))  # constant hd
    e = linear_plant(gain, delay, hd, np.array([1e-3, -2e-3, 5e-4]))
    radius = spectral_radius(gain, delay)
    late = np.abs(e[300:]).max() / np.abs(e[200:300]).max()
    assert late ** (1 / 100) == pytest.approx(radius, rel=2e-2)
    assert (np.abs(e[-1]).max() < 1e-3) == is_stable(gain, delay)


@pytest.mark.parametrize(("gain", "delay"), [(0.6, 0), (0.9, 0), (0.5, 1), (0.6, 2), (0.85, 5)])
def test_the_steady_error_std_under_white_noise_is_the_closed_form(gain, delay):
    rng = np.random.default_rng(7)
    sigma = 1e-3
    steps, m = 40_000, 6
    noise = sigma * rng.standard_normal((steps, m))
    e = linear_plant(gain, delay, np.zeros((steps + 1, m)), np.zeros(m), noise)
    measured = e[2000:].std()
    assert measured == pytest.approx(steady_error_std(gain, delay, sigma), rel=0.02)
    if delay == 0:
        assert steady_error_std(gain, 0, sigma) == pytest.approx(sigma * math.sqrt((1 - gain) / (1 + gain)))


def test_a_ramp_settles_at_minus_d_periods_of_its_slope():
    rate = np.array([0.2, -0.1, 0.05])
    hd = np.arange(601)[:, None] * PERIOD * rate
    for delay in (0, 1, 3):
        e = linear_plant(0.8, delay, hd, np.zeros(3))
        np.testing.assert_allclose(e[-1], ramp_error(delay, PERIOD, rate), rtol=0, atol=1e-12)


def test_simulate_on_the_linear_plant_with_delay_and_noise_follows_the_theory(robot):
    """The loop's own delay and noise (the same run as a user's), on dualmm's LinearPlant: a small
    error about a constant hd decays at the spectral radius for d = 2, w = 0.6 (J barely changes),
    and the steady error std under noise is the closed form within 5 %."""
    task = FormationTask(robot)
    h0 = Formation(robot).coordinates(robot.home)
    target = h0 + np.array([2e-3, -1e-3, 1e-3, 1e-3, 2e-3, -2e-3])
    trajectory = SampledTrajectory([0.0, 1e3], [target, target])
    plant = LinearPlant(task)
    controller = NumericalMethodsController(PERIOD, 0.6)
    run = simulate(robot, controller, trajectory, duration=10.0, task=plant.task, plant=plant, delay_steps=2)
    e = np.abs(run.e).max(axis=1)
    assert (e[150] / e[50]) ** (1 / 100) == pytest.approx(spectral_radius(0.6, 2), rel=2e-2)
    plant = LinearPlant(task)
    sigma = 1e-4
    noisy = simulate(
        robot, controller, SampledTrajectory([0.0, 1e3], [h0, h0]), duration=400.0, task=plant.task,
        plant=plant, delay_steps=2, noise=sigma, seed=3,
    )  # fmt: skip
    assert noisy.e[200:].std() == pytest.approx(steady_error_std(0.6, 2, sigma), rel=0.05)


def test_bad_arguments_say_what_was_expected():
    with pytest.raises(InvalidParameterError, match="delay"):
        characteristic_roots(0.5, -1)
    with pytest.raises(InvalidParameterError, match="gain"):
        spectral_radius(math.nan, 1)
    with pytest.raises(InvalidParameterError, match="noise_std"):
        steady_error_std(0.5, 1, -1.0)
    assert steady_error_std(0.2, 2, 1.0) == math.inf
