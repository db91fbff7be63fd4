"""The figures' geometry: every drawn point of a 3D figure inside its axes' limits (youBot, PR2 and
Baxter, with a scene), each arm standing on its mount, and every label, title and legend of every
2D figure inside the canvas (the layout is fixed margins, not measured: this checks they
suffice)."""

from __future__ import annotations

import types

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.loop.simulation import simulate
from dualmm.plots import (
    FIGURES,
    plot_actuator_torques,
    plot_grasp_stress,
    plot_internal_wrench,
    plot_paths,
    plot_stroboscope,
    plot_task_errors,
)
from dualmm.plots._style import _decade
from dualmm.plots.paper import _skeleton
from dualmm.robots.examples import load_example_robot
from dualmm.scene.obstacles import load_scene
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper

pytestmark = pytest.mark.filterwarnings("error::UserWarning")  # matplotlib's layout warnings fail


def _run(robot, duration=6.0):
    h0 = Formation(robot).coordinates(robot.home)
    return simulate(robot, NumericalMethodsController(0.05, 0.9), paper(h0), duration=duration)


@pytest.fixture(scope="module")
def runs(robot):
    pr2, baxter = load_example_robot("pr2"), load_example_robot("baxter")
    return {"youbot": (robot, _run(robot)), "pr2": (pr2, _run(pr2)), "baxter": (baxter, _run(baxter, 2.0))}


def _drawn_points(ax) -> np.ndarray:
    """Every point the 3D axes draw: their lines' and scatters' data (N, 3) [m], NaN breaks left out."""
    points = [
        np.column_stack([np.asarray(a, dtype=float) for a in line.get_data_3d()]) for line in ax.get_lines()
    ]
    points += [np.column_stack(collection._offsets3d) for collection in ax.collections]
    drawn = np.vstack(points)
    return drawn[~np.isnan(drawn).any(axis=1)]  # a NaN row breaks a line between two segments


def _inside_limits(ax, points: np.ndarray) -> None:
    limits = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()])  # (3, 2)
    below, above = points < limits[:, 0] - 1e-12, points > limits[:, 1] + 1e-12
    outside = np.flatnonzero(np.any(below | above, axis=1))
    assert outside.size == 0, f"{outside.size} points outside {limits.tolist()}: {points[outside[:3]]}"


@pytest.mark.parametrize("name", ["youbot", "pr2", "baxter"])
def test_every_point_of_the_3d_figures_is_inside_their_axes(runs, name):
    robot, result = runs[name]
    for figure in (plot_stroboscope(result, robot), plot_paths(result, robot)):
        (ax,) = figure.axes
        points = _drawn_points(ax)
        assert len(points) > 3 * len(result.t)  # the paths and the robot, not an empty figure
        _inside_limits(ax, points)


def test_the_obstacles_of_a_scene_are_inside_the_stroboscope_too(runs):
    robot, result = runs["youbot"]
    figure = plot_stroboscope(result, robot, scene=load_scene("pillar"))
    (ax,) = figure.axes
    pillar = load_scene("pillar").obstacles[0]
    points = _drawn_points(ax)
    _inside_limits(ax, points)
    assert points[:, 2].max() >= pillar.vertical_extent(0.0)[1] - 1e-12  # the pillar's top is drawn


@pytest.mark.parametrize("name", ["youbot", "pr2", "baxter"])
def test_each_arm_stands_on_the_platform_or_on_the_floor(runs, name):
    """PR2's and Baxter's visuals have no platform box: their arms' mounts go down to the floor
    (the base frame's height), so the box of the stroboscope holds the floor, not arms in mid-air."""
    robot, result = runs[name]
    drawing = _skeleton(robot, robot.home)
    model = robot.model
    roots = [j for j in range(2, model.njoints) if model.parents[j] == 1]  # each arm's first joint
    assert len(roots) == 2
    mounts = [s for s in drawing["segments"] if s[0, 2] != s[1, 2] and np.allclose(s[0, :2], s[1, :2])]
    root_points = [robot.data.oMi[j].translation for j in roots]
    for point in root_points:
        assert any(np.allclose(segment[1], point) for segment in mounts), point
    floor = robot.data.oMi[1].translation[2]
    expected = floor if drawing["platform"] is None else drawing["platform"][0, 2]
    for segment in mounts:
        if any(np.allclose(segment[1], point) for point in root_points):
            assert segment[0, 2] == pytest.approx(expected, abs=1e-12)
    if drawing["platform"] is None:
        (ax,) = plot_stroboscope(result, robot).axes
        assert ax.get_zlim()[0] <= floor


@pytest.mark.parametrize("name", ["youbot", "pr2"])
def test_every_label_title_and_legend_of_every_figure_is_inside_the_canvas(runs, name):
    robot, result = runs[name]
    for stem, build in FIGURES.items():
        figure = build(result, robot)
        if figure.axes[0].name == "3d":
            continue  # saved cropped to its ink (bbox_inches="tight"): nothing can be cut off
        _ink_inside(stem, figure)


def test_the_plant_task_and_grasp_figures_are_inside_their_canvas_too(runs):
    """The figures of other tasks, of the grasp's stress and of a physics plant's records (a record
    with the series they read, of MuJoCo's sizes: the legends of five columns inside the axes)."""
    robot, result = runs["youbot"]
    k = len(result.t)
    rng = np.random.default_rng(3)
    record = types.SimpleNamespace(
        t=result.t,
        v=result.v,
        e=result.e,
        labels=result.labels,
        task={"units": ["m", "m", "m", "m", "rad", "rad"]},
        extras={
            "internal_force": 40.0 * rng.standard_normal((k, 3)),
            "internal_moment": 5.0 * rng.standard_normal((k, 3)),
            "internal_squeeze": rng.standard_normal(k),
            "internal_twist": rng.standard_normal(k),
            "actuator_torque": rng.standard_normal((k, robot.nv)),
        },
    )
    figures = {
        "task_errors": plot_task_errors(record),
        "grasp_stress": plot_grasp_stress(result),
        "internal_wrench": plot_internal_wrench(record),
        "actuator_torques": plot_actuator_torques(record, robot),
    }
    for stem, figure in figures.items():
        _ink_inside(stem, figure)


def _ink_inside(stem, figure) -> None:
    renderer = figure.canvas.get_renderer()
    figure.draw(renderer)
    ink = figure.get_tightbbox(renderer)  # [in]: every label, title, tick label and legend
    width, height = figure.get_size_inches()
    assert ink.x0 >= -0.02 and ink.y0 >= -0.02, (stem, ink)
    assert ink.x1 <= width + 0.02 and ink.y1 <= height + 0.02, (stem, ink, width, height)


def test_log_axes_read_decades_as_plain_text_powers_of_ten():
    assert [_decade(v) for v in (1e-16, 1e-3, 1.0, 10.0, 1e5)] == ["10⁻¹⁶", "10⁻³", "1", "10¹", "10⁵"]
    assert _decade(2e-3) == "0.002" and _decade(0.0) == "0"
