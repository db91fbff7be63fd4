"""The scene drawn: obstacle outlines on Fig. 3 and the obstacles' Meshcat nodes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure

from dualmm.model.robot import Robot
from dualmm.plots import draw_obstacles, plot_stroboscope
from dualmm.scene.obstacles import Obstacle, ObstacleMotion, Scene, load_scene


def test_stroboscope_draws_each_obstacle_outline_at_its_bottom_and_top(robot: Robot) -> None:
    figure = Figure()
    ax = figure.add_subplot(projection="3d")
    (pillar,) = load_scene("pillar").obstacles
    (drawn,) = draw_obstacles(ax, load_scene("pillar"))
    np.testing.assert_allclose(drawn[:, 2].min(), 0.0, atol=1e-12)  # 1 m high, centred at z = 0.5
    np.testing.assert_allclose(drawn[:, 2].max(), 1.0, atol=1e-12)
    radii = np.linalg.norm(drawn[:, :2] - pillar.position[:2], axis=1)
    np.testing.assert_allclose(radii, 0.1, atol=1e-12)
    assert len(ax.lines) == 2 + 8  # two rings, eight vertical edges


def test_tilted_box_vertical_extent() -> None:
    box = Obstacle("b", "box", [0.0, 0.0, 1.0], size=[1.0, 1.0, 1.0], rpy=[np.pi / 4, 0.0, 0.0])
    low, high = box.vertical_extent()
    np.testing.assert_allclose([low, high], [1.0 - np.sqrt(0.5), 1.0 + np.sqrt(0.5)], atol=1e-12)
    moving = Obstacle("m", "sphere", radius=0.2, motion=ObstacleMotion([0.0, 1.0], [[0, 0, 0], [0, 0, 1]]))
    np.testing.assert_allclose(moving.vertical_extent(0.5), [0.3, 0.7])


def test_plot_stroboscope_takes_a_scene(robot: Robot) -> None:
    h = np.tile([0.0, 0.37, 0.27, 0.29, 0.0, 0.0], (3, 1))
    result = SimpleNamespace(t=np.arange(3) * 0.05, q=np.tile(robot.home, (3, 1)), h=h, hd=h)
    figure = plot_stroboscope(
        result, robot, frames=2, scene=Scene([Obstacle("ball", "sphere", [1, 1, 1], radius=0.5)])
    )
    ax = figure.axes[0]
    assert ax.get_xlim()[1] >= 1.5 and ax.get_zlim()[1] >= 1.5  # the axes hold the obstacle


def test_viewer_draws_the_scene_and_moves_moving_obstacles_in_replays(robot: Robot) -> None:
    from dualmm.viewer import Visualizer

    motion = ObstacleMotion([0.0, 2.0], [[1.0, 0.0, 0.2], [1.0, 1.0, 0.2]])
    scene = Scene([Obstacle("ball", "sphere", radius=0.1, motion=motion), *load_scene("pillar").obstacles])
    t = np.linspace(0.0, 2.0, 5)
    h = np.tile([0.0, 0.37, 0.27, 0.29, 0.0, 0.0], (5, 1))
    run = SimpleNamespace(t=t, q=np.tile(robot.home, (5, 1)), h=h, hd=h)
    with Visualizer(robot) as viz:
        viz.show_scene(scene)
        assert viz._scene is not None
        nodes = viz._scene.nodes
        assert [node.split("/")[-1] for node in nodes] == ["ball", "pillar"]
        animation = viz.record(run, max_frames=5)
        clips = {str(path.lower()): clip for path, clip in animation.clips.items()}
        ball = clips[f"/meshcat/{nodes[0]}".lower()].tracks["position"]
        np.testing.assert_allclose(ball.frames, t)
        np.testing.assert_allclose(ball.values, [[1.0, y, 0.2] for y in t / 2.0], atol=1e-12)
        assert f"/meshcat/{nodes[1]}".lower() not in clips  # the pillar stands still: no track
