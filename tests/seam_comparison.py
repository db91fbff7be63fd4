"""The composed loop's Result against the loop of seams' (same run, Pinocchio's kinematics): the
compiled kinematics and Pinocchio's differ at round-off (≤ 1e-15), so the series agree to 1e-12,
with two amplifications accounted for by their factor."""

from __future__ import annotations

import numpy as np

from dualmm.core.lie import UNIT_COMPLEX_TOLERANCE, configuration_error
from dualmm.kinematics.compiled import frames_into, kinematics_table
from dualmm.kinematics.configuration import tool_kinematics

TOLERANCE = 1e-12


def angle_difference(a, b, rows, d):
    """a − b (K, m) of two formation series, the angle ``rows`` wrapped to [−π, π) and scaled by
    min(1, d(k)/d(0)): φ = atan2(r_y, r_x) at r_y = ±0 is ±π, one angle whatever sign the round-off
    gives r_y, and the angles' sensitivity to the tool points is 1/d (∂θ/∂r, ∂φ/∂r ∝ 1/d), so a
    round-off of the points shows ×d(0)/d(k) larger in them as the tools meet."""
    difference = np.array(a - b, dtype=np.float64).reshape(len(d), -1)
    difference[:, rows] = (difference[:, rows] + np.pi) % (2.0 * np.pi) - np.pi
    difference[:, rows] *= np.minimum(1.0, d / d[0])[:, None]
    return difference


def assert_close(composed, seams, rows=None):
    """The same rows and statuses; q, v, hd, joints, the relative pose and the commands to 1e-12; h,
    e and the law's residual to 1e-12 after :func:`angle_difference`; the wheel speeds to 1e-12 × the
    wheel matrix's gain (a linear map of v with entries ≈ 1/wheel radius). ``rows``: only the first
    rows (a run that turns ill-conditioned after them)."""
    assert len(composed.t) == len(seams.t)
    if rows is not None:
        composed, seams = _FirstRows(composed, rows), _FirstRows(seams, rows)
    np.testing.assert_array_equal(composed.t, seams.t)
    np.testing.assert_array_equal(composed.solver_status, seams.solver_status)
    rows = list(composed.parameters["task"]["angle_rows"])
    d = seams.h[:, 3]
    for name in ("h", "e"):
        difference = angle_difference(getattr(composed, name), getattr(seams, name), rows, d)
        np.testing.assert_allclose(difference, 0.0, rtol=0, atol=TOLERANCE, err_msg=name)
    for name in ("q", "v", "hd", "joints"):
        np.testing.assert_allclose(
            getattr(composed, name), getattr(seams, name), rtol=0, atol=TOLERANCE, err_msg=name
        )
    matrix = composed.limits["wheel_matrix"]
    gain = 1.0 if matrix is None else float(np.abs(np.array(matrix)).sum(axis=1).max())
    np.testing.assert_allclose(composed.wheels, seams.wheels, rtol=0, atol=TOLERANCE * gain, err_msg="wheels")
    assert composed.extras.keys() == seams.extras.keys()
    for name, series in composed.extras.items():
        if name == "law_residual":  # max_i |e_i(k+1) − W e_i(k)|: the angle rows' 1/d
            scaled = (series - seams.extras[name])[:-1] * np.minimum(1.0, d[1:] / d[0])
            np.testing.assert_allclose(scaled, 0.0, rtol=0, atol=2 * TOLERANCE, err_msg=name)
        else:
            np.testing.assert_allclose(series, seams.extras[name], rtol=0, atol=TOLERANCE, err_msg=name)


def assert_tree_close(ours, theirs, path="summary"):
    """Two summaries (nested dicts and lists): the same keys, strings and flags; the numbers to
    1e-10 (they include wheel speeds, ≈ 21 × v, and the margins derived from them)."""
    if isinstance(ours, dict):
        assert isinstance(theirs, dict) and ours.keys() == theirs.keys(), path
        for key in ours:
            if key in ("t", "where") and "value" in ours:
                continue  # where an extreme is reached: a plateau's (a saturated speed) ties at round-off
            assert_tree_close(ours[key], theirs[key], f"{path}[{key!r}]")
    elif isinstance(ours, (list, tuple)):
        assert isinstance(theirs, (list, tuple)) and len(ours) == len(theirs), path
        for i, (a, b) in enumerate(zip(ours, theirs)):
            assert_tree_close(a, b, f"{path}[{i}]")
    elif isinstance(ours, float) and not isinstance(theirs, bool):
        assert isinstance(theirs, (int, float)), path
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=100 * TOLERANCE, err_msg=path)
    else:
        assert ours == theirs, path


class _FirstRows:
    """The first rows of a Result, for assert_close."""

    def __init__(self, result, rows):
        self.t, self.parameters, self.limits = result.t[:rows], result.parameters, result.limits
        for name in ("q", "v", "h", "hd", "e", "wheels", "joints", "solver_status"):
            setattr(self, name, getattr(result, name)[:rows])
        self.extras = {name: series[:rows] for name, series in result.extras.items()}


def seams_on_the_compiled_kinematics(robot, monkeypatch):
    """The robot's tool kinematics (every Configuration's) computed by the compiled table
    (:func:`dualmm.kinematics.compiled.frames_into`), as the composed loop computes them."""
    tools = tool_kinematics(robot)
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    joints, geometry, path, frame_joints, frame_geometry = table.arrays
    placements = np.zeros((joints.shape[0], 12))

    def compute(q, p_tools, R_tools, J_tools):
        code = configuration_error(q, robot.unit_pairs, UNIT_COMPLEX_TOLERANCE)
        if code[0]:
            return int(code[0]), int(code[1])
        frames_into(
            q, joints, geometry, path, frame_joints, frame_geometry, placements, p_tools, R_tools, J_tools
        )
        return 0, 0

    monkeypatch.setattr(tools, "compute", compute)
