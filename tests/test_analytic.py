"""The analytic model reads its parameters from the URDF and refuses URDFs of another structure."""

from __future__ import annotations

import numpy as np
import pytest
from dualmm.robots.bundled import DEFAULT_URDF

from dualmm.analysis.analytic import AnalyticModel
from dualmm.errors import InvalidArrayError, URDFError


def test_parameters_are_the_design_figures():
    model = AnalyticModel.from_urdf()
    np.testing.assert_allclose(model.mount_x, [0.147, -0.147], atol=1e-15)
    np.testing.assert_allclose(model.h_alt, [0.1275, 0.1275], atol=1e-15)
    np.testing.assert_allclose(model.lengths, [[0.115, 0.155, 0.135, 0.2175]] * 2, atol=1e-15)


def test_a_urdf_of_another_structure_is_refused(tmp_path):
    text = DEFAULT_URDF.read_text().replace(
        '<origin xyz="0 0 0.115" rpy="0 0 0"/>', '<origin xyz="0.01 0 0.115" rpy="0 0 0"/>', 1
    )
    changed = tmp_path / "offset.urdf"
    changed.write_text(text)
    with pytest.raises(URDFError, match="arm1_joint2"):
        AnalyticModel.from_urdf(changed)
    with pytest.raises(URDFError, match="not found"):
        AnalyticModel.from_urdf(tmp_path / "missing.urdf")


def test_changed_link_length_in_the_urdf_reaches_the_analytic_model(tmp_path):
    text = DEFAULT_URDF.read_text().replace('<origin xyz="0.155 0 0"', '<origin xyz="0.2 0 0"', 1)
    changed = tmp_path / "long.urdf"
    changed.write_text(text)
    model = AnalyticModel.from_urdf(changed)
    assert model.lengths[0, 1] == pytest.approx(0.2) and model.lengths[1, 1] == pytest.approx(0.155)


def test_bad_batches_are_refused():
    model = AnalyticModel.from_urdf()
    with pytest.raises(InvalidArrayError, match=r"\(N, 12\)"):
        model.task_batch(np.zeros((3, 11)))


def test_task_batch_is_the_formation_of_the_batched_tools_and_refuses_an_overflow():
    from dualmm.robots.loading import load_robot

    from dualmm.tasks.formation import formation_task

    robot = load_robot()
    model = AnalyticModel.from_urdf()
    rng = np.random.default_rng(11)
    Q = np.array([robot.random_configuration(rng) for _ in range(300)])
    p, J_tools = model._tools(Q, jacobian=True)
    for angles in ("spherical", "paper"):
        H, J = model.task_batch(Q, angles)
        H_ref, J_ref = formation_task(p[0], p[1], J_tools[0], J_tools[1], angles)
        np.testing.assert_array_equal(H, H_ref)
        np.testing.assert_array_equal(J, J_ref)
    Q[7, 0] = 1e308  # c = (p1 + p2)/2 overflows
    with pytest.raises(InvalidArrayError, match="overflows float64"):
        model.task_batch(Q)
