"""The scene: obstacles from the API and from TOML files, moving obstacles, the URDF world, errors."""

from __future__ import annotations

import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from dualmm.errors import InvalidArrayError, InvalidParameterError, SceneFileError
from dualmm.robots.bundled import DEFAULT_URDF
from dualmm.scene.obstacles import SCENES, Obstacle, ObstacleMotion, Scene, load_scene


def _write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_issue_example_file_gives_a_standing_cylinder(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        '[[obstacle]]\nname = "pillar"\nshape = "cylinder"\nradius = 0.1\nlength = 1.0\n'
        "position = [0.8, 0.25, 0.5]\n",
    )
    scene = load_scene(path)
    (pillar,) = scene.obstacles
    assert (pillar.name, pillar.shape, scene.name) == ("pillar", "cylinder", "scene")
    # full height along z, centred at position: a point 0.499 m above the centre is inside, 0.501 outside
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    probe = coal.Sphere(1e-6)
    for dz, inside in ((0.499, True), (0.501, False)):
        result.clear()
        point = pin.SE3(np.eye(3), np.array([0.8, 0.25, 0.5 + dz]))
        d = coal.distance(pillar.geometry, pillar.placement(), probe, point, request, result)
        assert (d < 0) == inside
    np.testing.assert_allclose(
        np.ptp(pillar.footprint(), axis=0), [0.2, 0.2], atol=1e-3
    )  # a circle of radius 0.1 [m]


def test_box_size_is_full_extents_and_rpy_turns_it() -> None:
    box = Obstacle("wall", "box", [1.0, 0.0, 0.5], size=[0.1, 2.0, 1.0], rpy=[0.0, 0.0, math.pi / 2])
    footprint = box.footprint()
    np.testing.assert_allclose(footprint.min(axis=0), [0.0, -0.05], atol=1e-12)  # turned 90° about z
    np.testing.assert_allclose(footprint.max(axis=0), [2.0, 0.05], atol=1e-12)
    np.testing.assert_allclose(box.geometry.halfSide, [0.05, 1.0, 0.5])


def test_moving_obstacle_is_interpolated_linearly_and_held_at_the_ends(tmp_path: Path) -> None:
    _write(tmp_path, "# a ball rolling\nt,x,y,z\n0,0,0,0.1\n2,1,0,0.1\n4,1,2,0.1\n", "ball.csv")
    path = _write(
        tmp_path, '[[obstacle]]\nname = "ball"\nshape = "sphere"\nradius = 0.1\nmotion = "ball.csv"\n'
    )
    (ball,) = load_scene(path).obstacles
    assert ball.moving
    np.testing.assert_allclose(ball.position_at(1.0), [0.5, 0.0, 0.1])
    np.testing.assert_allclose(ball.position_at(3.0), [1.0, 1.0, 0.1])
    np.testing.assert_allclose(ball.position_at(9.0), [1.0, 2.0, 0.1])
    np.testing.assert_allclose(ball.velocity_at(1.0), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(ball.velocity_at(3.0), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(ball.velocity_at(9.0), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(ball.placement(3.0).translation, [1.0, 1.0, 0.1])


def test_world_urdf_geometries_become_fixed_obstacles(tmp_path: Path) -> None:
    urdf = _write(
        tmp_path,
        '<robot name="room"><link name="floor"><collision><origin xyz="0 0 -0.05"/>'
        '<geometry><box size="4 4 0.1"/></geometry></collision></link></robot>',
        "room.urdf",
    )
    path = _write(tmp_path, '[world]\nurdf = "room.urdf"\n')
    scene = load_scene(path)
    assert urdf.is_file() and len(scene.world) == 1 and not scene.moving
    np.testing.assert_allclose(scene.world[0].placement().translation, [0.0, 0.0, -0.05])
    assert scene.bodies == scene.world


def test_bundled_scenes_load_by_name() -> None:
    for name in SCENES:
        scene = load_scene(name)
        assert scene.name == name and len(scene.obstacles) >= 1
    (pillar,) = load_scene("pillar").obstacles
    np.testing.assert_allclose(pillar.position, [0.8, 0.25, 0.5])
    left, right = load_scene("doorway").obstacles
    opening = (right.position[0] - 0.5 * right.size[0]) - (left.position[0] + 0.5 * left.size[0])
    assert opening == pytest.approx(0.75, abs=1e-12)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[obstacle]]\nshape = "sphere"\nradius = 1\nposition = [0, 0, 0]\n', "missing key 'name'"),
        ('[[obstacle]]\nname = "a"\nradius = 1\nposition = [0, 0, 0]\n', "missing key 'shape'"),
        ('[[obstacle]]\nname = "a"\nshape = "cone"\nposition = [0, 0, 0]\n', "key 'shape' must be one of"),
        (
            '[[obstacle]]\nname = "a"\nshape = "cylinder"\nradius = 1\nposition = [0, 0, 0]\n',
            "missing key 'length'",
        ),
        ('[[obstacle]]\nname = "a"\nshape = "box"\nposition = [0, 0, 0]\n', "missing key 'size'"),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\nsize = [1, 1, 1]\n'
            "position = [0, 0, 0]\n",
            "unknown key 'size'",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\nposition = [0, 0, 0]\ncolour = 3\n',
            "unknown key 'colour'",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = -1\nposition = [0, 0, 0]\n',
            "key 'radius' must be a number > 0",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\nposition = [0, 0]\n',
            "key 'position' must be 3 numbers",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "box"\nsize = [1, 0, 1]\nposition = [0, 0, 0]\n',
            "key 'size' must be 3 numbers > 0",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\n',
            "exactly one of the keys 'position' and 'motion'",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\nposition = [0, 0, 0]\n'
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\nposition = [1, 0, 0]\n',
            "repeated: ['a']",
        ),
        (
            '[[obstacle]]\nname = "a"\nshape = "sphere"\nradius = 1\nmotion = "none.csv"\n',
            "cannot read the motion file",
        ),
        ("[room]\nsize = 3\n", "unknown key 'room'"),
        ("[world]\nmesh = 'x.stl'\n", "[world]: unknown key 'mesh'"),
        ("[world]\nurdf = 'missing.urdf'\n", "world URDF not found"),
        ("[[obstacle]\nname = 1\n", "is not valid TOML"),
    ],
)
def test_scene_file_mistakes_are_named(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(SceneFileError) as info:
        load_scene(path)
    assert message in str(info.value) and str(path) in str(info.value)


def test_an_obstacle_error_names_the_obstacle_and_its_index(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        '[[obstacle]]\nname = "ok"\nshape = "sphere"\nradius = 1\nposition = [0, 0, 0]\n'
        '[[obstacle]]\nname = "post"\nshape = "cylinder"\nradius = 0.1\nposition = [0, 0, 0]\n',
    )
    with pytest.raises(SceneFileError, match=r"obstacle 2 \('post'\): missing key 'length'"):
        load_scene(path)


@pytest.mark.parametrize(
    ("csv", "message"),
    [
        ("t,x,y\n0,0,0\n", "the header must be t,x,y,z"),
        ("t,x,y,z\n0,0,0,0\n1,0,zero,0\n", "line 3: expected 4 numbers"),
        ("t,x,y,z\n0,0,0,0\n0,1,0,0\n", "t must be strictly increasing"),
        ("t,x,y,z\n0,0,0,0\n", "at least 2 samples"),
        ("t,x,y,z\n0,0,0,0\n1,nan,0,0\n", "line 3: values must be finite"),
    ],
)
def test_motion_file_mistakes_are_named(tmp_path: Path, csv: str, message: str) -> None:
    path = _write(tmp_path, csv, "motion.csv")
    with pytest.raises(SceneFileError, match=message):
        ObstacleMotion.from_csv(path)


def test_unknown_scene_name_lists_the_bundled_ones() -> None:
    with pytest.raises(SceneFileError, match="pillar, doorway"):
        load_scene("no_such_scene")


def test_api_mistakes_raise_dualmm_errors() -> None:
    with pytest.raises(InvalidParameterError, match="a cylinder needs 'length'"):
        Obstacle("a", "cylinder", [0, 0, 0], radius=0.1)
    with pytest.raises(InvalidParameterError, match="a sphere has no 'size'"):
        Obstacle("a", "sphere", [0, 0, 0], radius=0.1, size=[1, 1, 1])
    with pytest.raises(InvalidParameterError, match="not both"):
        Obstacle("a", "sphere", [0, 0, 0], radius=0.1, motion=ObstacleMotion([0, 1], np.zeros((2, 3))))
    with pytest.raises(InvalidArrayError, match="position must have shape"):
        Obstacle("a", "sphere", [0, 0], radius=0.1)
    with pytest.raises(InvalidParameterError, match="unique"):
        Scene([Obstacle("a", "sphere", [0, 0, 0], radius=0.1)] * 2)
    with pytest.raises(InvalidParameterError, match="Obstacle objects"):
        Scene(["pillar"])  # type: ignore[list-item]


def test_bundled_robot_urdf_can_be_a_world() -> None:
    scene = Scene(world_urdf=DEFAULT_URDF)  # any URDF: its collision geometries at q = neutral
    assert len(scene.world) == 27
