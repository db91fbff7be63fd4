"""The batch table's columns (:class:`dualmm.batch.result.BatchResult`): the parameters of each run
and its summary, from the compiled summaries of :func:`dualmm.batch._kernels.summarize_into`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..model.robot import Robot
from .mismatch import mismatch_parameter_columns
from .result import STOP_REASONS
from .variations import Variations

__all__ = ["CONVERGED", "parameter_columns", "summary_columns"]

FloatArray = npt.NDArray[np.float64]

CONVERGED = 0.1
"""A run converged when it completed with max_i |e_i| over its last quarter ≤ this × max_i |e_i(0)|."""


def parameter_columns(
    variations: Variations, labels: Sequence[str], robot: Robot
) -> dict[str, npt.NDArray[Any]]:
    """The table's parameter columns: run, W and σ per row, T0, d, seed, the stuck joint, the
    actuators' lags and limit, ‖δ‖ of the initial offset, and the varied model-error entries."""
    result: dict[str, npt.NDArray[Any]] = {"run": np.arange(variations.runs)}
    for i, label in enumerate(labels):
        result[f"gain_{label}"] = variations.gains[:, i]
    result.update(period=variations.period, delay_steps=variations.delay_steps, seed=variations.seed)
    for i, label in enumerate(labels):
        result[f"noise_{label}"] = variations.noise[:, i]
    result["stuck_index"] = variations.stuck_index
    for name in ("joint_time_constant", "wheel_time_constant", "joint_acceleration"):
        result[name] = getattr(variations, name)
    result["offset_norm"] = np.linalg.norm(variations.offset, axis=1)
    return result | mismatch_parameter_columns(variations, robot)


def summary_columns(
    table: FloatArray, codes: npt.NDArray[np.int64], reached: npt.NDArray[np.int64], labels: Sequence[str]
) -> dict[str, npt.NDArray[Any]]:
    """The table's summary columns from the compiled summaries ``table`` (:mod:`dualmm.batch._kernels`),
    the runs' stop ``codes`` and steps ``reached``: status and reason, final and max error per row,
    the law's residual, the limits' ratios, the quarter errors, ``converged`` and ``error_growth``."""
    dim = len(labels)
    result: dict[str, npt.NDArray[Any]] = {
        "status": np.where(codes == 0, "completed", "stopped"),
        "reason": np.array([STOP_REASONS.get(int(code), str(int(code))) for code in codes]),
        "steps": reached,
    }
    for i, label in enumerate(labels):
        result[f"final_error_{label}"] = table[:, i]
    for i, label in enumerate(labels):
        result[f"max_error_{label}"] = table[:, dim + i]
    result["max_law_residual"] = table[:, 2 * dim]
    result["max_joint_speed_ratio"] = table[:, 2 * dim + 1]
    result["max_wheel_speed_ratio"] = table[:, 2 * dim + 2]
    result["max_joint_position_violation"] = table[:, 2 * dim + 3]
    early, late = table[:, 2 * dim + 4], table[:, 2 * dim + 5]
    initial = table[:, 2 * dim + 6]
    result["initial_error"] = initial
    result["converged"] = (codes == 0) & (late <= CONVERGED * initial)
    result["error_second_quarter"], result["error_last_quarter"] = early, late
    with np.errstate(divide="ignore", invalid="ignore"):  # a run of < 4 steps, or no error at all
        span = reached - 2 * (reached // 4)  # from the start of one window to the other
        result["error_growth"] = np.where(span > 0, (late / early) ** (1.0 / np.maximum(span, 1)), np.nan)
    result["limits_respected"] = (
        (table[:, 2 * dim + 1] <= 1.0 + 1e-9)
        & (table[:, 2 * dim + 2] <= 1.0 + 1e-9)
        & (table[:, 2 * dim + 3] <= 1e-9)
    )
    return result
