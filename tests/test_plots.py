"""The figures: written, non-empty, with labelled axes and units, from real or duck-typed results."""

from __future__ import annotations

import types

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dualmm.control.controller import NumericalMethodsController
from dualmm.loop.simulation import simulate
from dualmm.plots import (
    FIGURES,
    plot_arm_speeds,
    plot_platform_speeds,
    plot_position_errors,
    plot_shape_errors,
    plot_stroboscope,
    plot_wheel_speeds,
    save_figures,
)
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper


@pytest.fixture(scope="module")
def result(robot):
    h0 = Formation(robot).coordinates(robot.home)
    return simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=8.0)


def test_save_figures_writes_every_figure_as_a_non_empty_png(tmp_path, robot, result):
    paths = save_figures(result, robot, tmp_path / "figures")
    # every run records the tools' relative pose: its grasp-stress figure comes after the paper's
    assert [p.name for p in paths] == [f"{name}.png" for name in FIGURES] + ["grasp_stress.png"]
    assert {p.stem for p in paths} >= {
        "fig3_stroboscope",
        "fig4_paths",
        "fig5_position_errors",
        "fig6_shape_errors",
        "fig7_platform_speeds",
        "fig8_arm_speeds",
        "wheel_speeds",
    }
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
        image = mpimg.imread(path)[..., :3]  # (H, W, 3) in [0, 1]
        height, width = image.shape[:2]
        assert height >= 400 and width >= 600, (path, image.shape)
        assert image.std() > 0.05, path  # not a blank page
        not_white = np.any(image < 0.9, axis=2).mean()
        assert 0.01 < not_white < 0.9, (path, not_white)  # ink, but not a solid block
        colour = np.abs(image[..., 0] - image[..., 2]).max()
        assert colour > 0.2, path  # coloured curves were drawn, not only black axes


def test_time_plots_label_their_axes_with_units(robot, result):
    for build in (plot_position_errors, plot_shape_errors):
        figure = build(result)
        assert isinstance(figure, Figure)
        for ax in figure.axes:
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel()
        assert figure.axes[-1].get_xlabel() == "t [s]"
    units = {
        plot_platform_speeds: ["[m/s]", "[rad/s]"],
        plot_arm_speeds: ["[rad/s]", "[rad/s]"],
        plot_wheel_speeds: ["[rad/s]"],
    }
    for build, expected in units.items():
        figure = build(result, robot)
        assert [u in ax.get_ylabel() for ax, u in zip(figure.axes, expected)] == [True] * len(expected)


def test_curves_plot_the_recorded_series(robot, result):
    ax = plot_position_errors(result).axes[0]
    for row, line in enumerate(ax.get_lines()[:3]):
        np.testing.assert_array_equal(line.get_xdata(), result.t)
        np.testing.assert_array_equal(line.get_ydata(), result.e[:, row])
    wheel_ax = plot_wheel_speeds(result, robot).axes[0]
    np.testing.assert_array_equal(wheel_ax.get_lines()[2].get_ydata(), result.wheels[:, 2])
    limits = [line.get_ydata()[0] for line in wheel_ax.get_lines() if line.get_linestyle() == ":"]
    assert sorted(limits) == [-10.0, 10.0]  # the wheel-speed limit is drawn
    arm_ax = plot_arm_speeds(result, robot).axes[1]
    np.testing.assert_array_equal(
        arm_ax.get_lines()[0].get_ydata(), result.v[:, robot.arm_velocity_indices[1][0]]
    )


def test_stroboscope_draws_the_robot_and_the_object_at_each_instant(robot, result):
    figure = plot_stroboscope(result, robot, frames=4)
    ax = figure.axes[0]
    bars = [line for line in ax.get_lines() if line.get_linewidth() == 4]
    assert len(bars) == 4
    p1, p2 = robot.tool_positions(result.q[-1])
    x, y, z = (np.asarray(a) for a in bars[-1].get_data_3d())
    np.testing.assert_allclose(np.stack([x, y, z], axis=1), np.stack([p1, p2]), atol=1e-12)
    assert ax.get_xlabel() == "x [m]" and ax.get_zlabel() == "z [m]"


def test_plots_build_without_pyplot_and_accept_any_record_with_the_arrays():
    before = plt.get_fignums()
    t = np.linspace(0.0, 1.0, 11)
    record = types.SimpleNamespace(
        t=t,
        v=np.tile(np.linspace(-0.1, 0.1, 11), (11, 1)),
        e=np.outer(np.exp(-t), np.arange(1, 7)),
        wheels=np.zeros((11, 4)),
    )
    figures = [plot_position_errors(record), plot_shape_errors(record), plot_platform_speeds(record)]
    figures += [plot_arm_speeds(record), plot_wheel_speeds(record)]
    assert all(isinstance(f, Figure) for f in figures)
    assert plt.get_fignums() == before
    angles = figures[1].axes[2]  # Fig. 6: [e_d, |e_d| (log)], [angles, |angles| (log)], row by row
    np.testing.assert_array_equal(angles.get_lines()[1].get_ydata(), record.e[:, 5])
