"""The steady error under measurement noise, measured over many seeded runs beside the closed form.

For each (noise std σ, delay d) ``runs`` runs hold the robot's home formation h0 (a constant hd) on
the ideal plant with white noise of std σ on every row of the measured h, each run with its own
seed, for ``steps`` periods, all in one batch per delay (:func:`~dualmm.batch.blocks.simulate_blocks`).
The robot moves by about σ, so the loop is the linear one of docs/DESIGN.md §4b and e(K − 1) has
zero mean; the measured steady error std is the ensemble RMS of e_i(K − 1) over the runs and the
position rows i = x, y, z, d [m] (the angle rows' noise is the same σ in rad; they are left out so
that the figure has one unit), beside :func:`dualmm.control.stability.steady_error_std` (σ √((1 − w)/
(1 + w)) for d = 0). ``steps`` must let the transient die: the error's impulse response decays as
ρ^k, ρ the spectral radius.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.controller import NumericalMethodsController
from ..control.stability import is_stable, steady_error_std
from ..core.run_limits import MAX_NOISE_STD
from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..tasks.formation import Formation
from ..trajectories import SampledTrajectory
from .blocks import simulate_blocks
from .variations import Variations

__all__ = ["NOISE_COLUMNS", "POSITION_ROWS", "noise_table"]

NOISE_COLUMNS = ("noise", "delay", "gain", "period", "runs", "measured_std", "theory_std", "ratio")
"""noise.csv's columns: σ [m], d [periods], w, T0 [s], runs, the measured and closed-form std [m],
their ratio."""

POSITION_ROWS = ("x", "y", "z", "d")


def noise_table(
    robot: Robot,
    noises: Sequence[float],
    delays: Sequence[int],
    *,
    gain: float = 0.6,
    period: float = 0.05,
    runs: int = 1000,
    steps: int = 200,
    client: Any = None,
    progress: bool | None = None,
) -> dict[str, np.ndarray]:
    """The rows (:data:`NOISE_COLUMNS`), noise fastest, for the delays at which w is stable (the
    others have no steady state: left out); on ``client``'s Dask cluster when given.

    Raises:
        InvalidParameterError: no noise or delay, a σ not in (0, MAX_NOISE_STD], runs < 2, steps < 8,
            no delay stable at this gain.
    """
    noises, delays = [float(s) for s in np.ravel(noises)], [int(d) for d in np.ravel(delays)]  # or arrays
    if not noises or not delays:
        raise InvalidParameterError("the noise figure needs at least one noise std and one delay")
    if any(not 0.0 < float(sigma) <= MAX_NOISE_STD for sigma in noises):
        raise InvalidParameterError(f"noise stds must be in (0, {MAX_NOISE_STD:g}]; got {list(noises)}")
    if runs < 2 or steps < 8:
        raise InvalidParameterError(f"the noise figure needs runs ≥ 2 and steps ≥ 8; got {runs}, {steps}")
    stable = [int(d) for d in delays if is_stable(gain, int(d))]
    if not stable:
        raise InvalidParameterError(
            f"gain {gain:g} is unstable at every delay {list(delays)}: no steady state"
        )
    h0 = Formation(robot).coordinates(robot.home)
    trajectory = SampledTrajectory([0.0, 1e6], [h0, h0])
    controller = NumericalMethodsController(period, gain)
    sigma = np.repeat(np.asarray(noises, dtype=np.float64), runs)
    rows: dict[str, list[Any]] = {name: [] for name in NOISE_COLUMNS}
    for delay in stable:
        variations = Variations.of(
            sigma.shape[0], dim=6, nv=robot.nv, gains=gain, period=period, noise=sigma, delay_steps=delay,
            seed=np.arange(sigma.shape[0]) + 1_000_003 * delay,
        )  # fmt: skip
        batch = simulate_blocks(
            robot,
            controller,
            trajectory,
            variations,
            duration=(steps - 1) * period,
            plant="ideal",
            client=client,
        )
        final = np.array([batch.columns[f"final_error_{row}"] for row in POSITION_ROWS])  # (4, N)
        for i, noise in enumerate(noises):
            measured = float(np.sqrt(np.mean(final[:, i * runs : (i + 1) * runs] ** 2)))
            theory = steady_error_std(gain, delay, float(noise))
            for name, value in zip(NOISE_COLUMNS, (float(noise), delay, gain, period, runs, measured, theory,
                                                   measured / theory), strict=True):  # fmt: skip
                rows[name].append(value)
    return {name: np.asarray(values) for name, values in rows.items()}
