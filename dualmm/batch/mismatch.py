"""A batch's model mismatch: each run's true robot as the composed loop's per-run arrays, and the
columns of the result table that say which mismatch a run had.

Run r's arrays are those of :class:`dualmm.loop.mismatch.Mismatch` for
``variations.model_error(r, robot)``, computed for a block of runs at once
(:func:`dualmm.kinematics.true_model.true_geometries`): the same numbers as a single run's, so a
batched run with a mismatch equals ``simulate(…, model_error=…)`` to the bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from ..kinematics.compiled import kinematics_table
from ..kinematics.true_model import true_geometries
from ..model.model_error import TOOL_COMPONENTS, TWIST_COMPONENTS
from ..model.robot import Robot
from .variations import Variations

__all__ = ["MISMATCH_UNITS", "check_mismatch_columns", "mismatch_columns", "mismatch_parameter_columns"]

FloatArray = npt.NDArray[np.float64]

MISMATCH_UNITS = {
    "joint_origin": "m",
    "encoder_offset": "rad",
    "wheel_radius": "true / nominal",
    "slip": "factor",
    "tool_offset": "m",
    "tool_offset_rotation": "rad",
}
"""The unit of each kind of mismatch column (a tool offset's rx, ry, rz in rad)."""


def check_mismatch_columns(robot: Robot, variations: Variations) -> None:
    """Refuse what the mismatch stages do not model: an encoder offset on a continuous joint.

    Raises:
        InvalidParameterError: naming the joints.
    """
    continuous = [j for j, joint in enumerate(robot.joints) if joint.continuous]
    offset_on = [robot.joint_names[j] for j in continuous if np.any(variations.encoder_offset[:, j])]
    if offset_on:
        raise InvalidParameterError(
            f"variations: an encoder offset on a continuous joint ({', '.join(offset_on)}) is not modelled; "
            "expected offsets on bounded one-DOF joints only"
        )


def mismatch_columns(
    robot: Robot, variations: Variations, runs: npt.NDArray[np.int64], njoints: int
) -> dict[str, FloatArray]:
    """The runs' ``true_geometry`` (n, njoints, 16), ``true_frame_geometry`` (n, k, 12),
    ``encoder_offsets`` (n, nq) and ``twist_factor`` (n, 3)
    (:data:`dualmm.loop.mismatch.MISMATCH_ARGUMENTS`)."""
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    if table.geometry.shape[0] != njoints:  # pragma: no cover - one robot, one table
        raise InvalidParameterError("the composed loop's table is of another robot")
    geometry, frame_geometry = true_geometries(
        robot, table, variations.joint_origin[runs], variations.tool_offset[runs]
    )
    offsets = np.zeros((len(runs), robot.nq))
    offsets[:, robot.joint_q_indices] = variations.encoder_offset[runs]
    twist = variations.slip[runs] * variations.wheel_radius[runs][:, None]
    return {
        "true_geometry": geometry,
        "true_frame_geometry": frame_geometry,
        "encoder_offsets": offsets,
        "twist_factor": np.ascontiguousarray(twist),
    }


def mismatch_parameter_columns(variations: Variations, robot: Robot) -> dict[str, npt.NDArray[Any]]:
    """The result table's mismatch columns, one per entry some run has off nominal (none without a
    mismatch): ``joint_origin_<joint>_<x|y|z>`` [m], ``encoder_offset_<joint>`` [rad],
    ``wheel_radius``, ``slip_<u_l|u_m|omega>``, ``tool_offset_<tool index>_<x|y|z|rx|ry|rz>`` [m, rad]."""
    if not variations.varies_model:
        return {}
    columns: dict[str, npt.NDArray[Any]] = {}
    for j, name in enumerate(robot.joint_names):
        for c, axis in enumerate("xyz"):
            columns[f"joint_origin_{name}_{axis}"] = variations.joint_origin[:, j, c]
        columns[f"encoder_offset_{name}"] = variations.encoder_offset[:, j]
    columns["wheel_radius"] = variations.wheel_radius
    for c, component in enumerate(TWIST_COMPONENTS):
        columns[f"slip_{component}"] = variations.slip[:, c]
    for f in range(2):
        for c, component in enumerate(TOOL_COMPONENTS):
            columns[f"tool_offset_{f}_{component}"] = variations.tool_offset[:, f, c]
    nominal = {"wheel_radius": 1.0, **{f"slip_{c}": 1.0 for c in TWIST_COMPONENTS}}
    return {name: column for name, column in columns.items() if np.any(column != nominal.get(name, 0.0))}


def mismatch_unit(column: str) -> str:
    """The unit of a mismatch column of :func:`mismatch_parameter_columns`."""
    if column.startswith("tool_offset_") and column.rsplit("_", 1)[1] in ("rx", "ry", "rz"):
        return MISMATCH_UNITS["tool_offset_rotation"]
    for kind, unit in MISMATCH_UNITS.items():
        if column.startswith(kind):
            return unit
    raise InvalidParameterError(f"{column!r} is not a mismatch column")
