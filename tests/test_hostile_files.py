"""Scene and robot TOML files generated from their schemas with hostile values (NaN, inf, negative
sizes, huge counts, special files, deep nesting): each is loaded or refused with a DualmmError, never
a traceback of another kind, never a hang (each case under 10 s), and a file that loads holds no
value its schema forbids."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from dualmm.errors import DualmmError
from dualmm.robots.robot_file import load_robot_file
from dualmm.scene.obstacles import MAX_BODIES, load_scene

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "robots" / "youbot_dual.urdf"

SETTINGS = settings(
    deadline=10_000,  # ms: no case may take longer
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    derandomize=True,
)

HOSTILE_NUMBERS = st.one_of(
    st.sampled_from(
        [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e-300, 1e308, -1e308, 10**30, -(10**30)]
    ),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
)


def _toml(value) -> str:
    """TOML text of a value (inline tables and arrays)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, _Deep):
        return "[" * value.depth + "1" + "]" * value.depth
    raise TypeError(value)


class _Deep:
    """An array nested ``depth`` levels deep (as text: no Python list that deep is built)."""

    def __init__(self, depth: int) -> None:
        self.depth = depth

    def __repr__(self) -> str:
        return f"_Deep({self.depth})"


def _hostile(good: st.SearchStrategy) -> st.SearchStrategy:
    """A valid value half of the time, else a hostile one of any kind."""
    return st.one_of(
        good,
        st.one_of(
            HOSTILE_NUMBERS,
            st.lists(HOSTILE_NUMBERS, max_size=5),
            st.text(max_size=8),
            st.booleans(),
            st.builds(_Deep, st.integers(min_value=1, max_value=30_000)),
            st.dictionaries(st.text(max_size=4), HOSTILE_NUMBERS, max_size=2),
        ),
    )


VECTOR3 = st.lists(st.floats(min_value=-3, max_value=3), min_size=3, max_size=3)
POSITIVE = st.floats(min_value=1e-3, max_value=2.0)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    motion = folder / "motion.csv"
    motion.write_text("t,x,y,z\n0,3,0,0.5\n30,3.5,0,0.5\n")
    fifo = folder / "fifo.csv"
    os.mkfifo(fifo)
    return {"folder": folder, "motion": motion, "fifo": fifo}


MOTIONS = st.sampled_from(
    ["MOTION", "/dev/zero", "/dev/null", "FOLDER", "FIFO", "missing.csv", "", "x" * 5000]
)


def _path(text: str, files: dict[str, Path]) -> str:
    named = {"MOTION": files["motion"], "FOLDER": files["folder"], "FIFO": files["fifo"]}
    return str(named.get(text, text))


SHAPE_KEYS = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",)}
GOOD = {"size": st.lists(POSITIVE, min_size=3, max_size=3), "radius": POSITIVE, "length": POSITIVE}


def _obstacle(shape: str) -> st.SearchStrategy:
    required = {key: _hostile(GOOD[key]) for key in SHAPE_KEYS[shape]}
    where = st.sampled_from(["position", "motion"])
    return where.flatmap(
        lambda key: st.fixed_dictionaries(
            {
                "name": st.text(min_size=1, max_size=6),
                "shape": st.one_of(st.just(shape), _hostile(st.just(shape))),
                **required,
                key: _hostile(VECTOR3) if key == "position" else MOTIONS,
            },
            optional={
                "rpy": _hostile(VECTOR3),
                **({} if "radius" in required else {"radius": _hostile(POSITIVE)}),  # another shape's key
                "colour": st.just("red"),  # an unknown key
            },
        )
    )


OBSTACLE = st.sampled_from(sorted(SHAPE_KEYS)).flatmap(_obstacle)


def _check_scene(scene) -> None:
    """What a scene that loaded may hold: positive finite sizes, finite placements, a bounded count."""
    assert len(scene.bodies) <= MAX_BODIES
    for obstacle in scene.obstacles:
        for value in (obstacle.size, obstacle.radius, obstacle.length):
            if value is not None:
                assert np.all(np.isfinite(value)) and np.all(np.asarray(value) > 0), obstacle
        assert np.all(np.isfinite(obstacle.position)), obstacle
        assert np.all(np.isfinite(obstacle.rotation)), obstacle


@settings(SETTINGS, max_examples=80)
@given(
    obstacles=st.one_of(
        st.lists(OBSTACLE, max_size=4), st.integers(min_value=MAX_BODIES + 1, max_value=3000)
    ),
    world=st.one_of(st.none(), st.sampled_from(["/dev/zero", "FOLDER", "missing.urdf"])),
    extra=st.one_of(st.none(), st.builds(_Deep, st.integers(min_value=1, max_value=30_000))),
)
@pytest.mark.filterwarnings("ignore")
def test_hostile_scene_files_load_checked_or_are_refused(files, obstacles, world, extra):
    lines = []
    if isinstance(obstacles, int):  # a huge count of valid obstacles
        lines += [
            f'[[obstacle]]\nname = "s{i}"\nshape = "sphere"\nradius = 0.1\nposition = [{10 + i}, 0, 0]'
            for i in range(obstacles)
        ]
    else:
        for obstacle in obstacles:
            entry = dict(obstacle)
            if "motion" in entry:
                entry["motion"] = _path(entry["motion"], files)
            lines.append(
                "[[obstacle]]\n" + "\n".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in entry.items())
            )
    if extra is not None:
        lines.insert(0, f"deep = {_toml(extra)}")
    if world is not None:
        lines.append(f"[world]\nurdf = {json.dumps(_path(world, files))}")
    path = files["folder"] / "scene.toml"
    path.write_text("\n".join(lines) + "\n")
    try:
        scene = load_scene(path)
    except DualmmError as exc:
        assert str(exc).strip()
        event(f"refused: {type(exc).__name__}")
        return
    event("loaded")
    assert extra is None, "a deep value under an unknown key was accepted"
    _check_scene(scene)


ROBOT_DOCUMENT = st.fixed_dictionaries(
    {
        "urdf": st.one_of(st.just("URDF"), st.sampled_from(["/dev/zero", "FOLDER", "FIFO", "missing.urdf"])),
        "tools": _hostile(
            st.just(
                [
                    {"name": "ta", "parent": "arm1_link4", "offset": [0.0, 0.0, 0.1]},
                    {"name": "tb", "parent": "arm2_link4", "offset": [0.0, 0.0, 0.1]},
                ]
            )
        ),
    },
    optional={
        "visuals": _hostile(st.just(False)),
        "default_speed_limit": _hostile(POSITIVE),
        "unknown": st.one_of(st.just(1.0), st.builds(_Deep, st.integers(min_value=1, max_value=30_000))),
    },
)


@pytest.mark.slow
@settings(SETTINGS, max_examples=60)
@given(document=ROBOT_DOCUMENT)
@pytest.mark.filterwarnings("ignore")
def test_hostile_robot_files_load_checked_or_are_refused(files, document):
    named = {"URDF": URDF, "FOLDER": files["folder"], "FIFO": files["fifo"]}
    document = {**document, "urdf": str(named.get(document["urdf"], document["urdf"]))}
    document.setdefault("visuals", False)
    path = files["folder"] / "robot.toml"
    path.write_text("\n".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in document.items()) + "\n")
    try:
        robot = load_robot_file(path)
    except DualmmError as exc:
        assert str(exc).strip()
        event(f"refused: {type(exc).__name__}")
        return
    event("loaded")
    assert "unknown" not in document, "an unknown key was accepted"
    assert document["urdf"] == str(URDF)
    limit = document.get("default_speed_limit")
    if limit is not None:
        assert isinstance(limit, (int, float)) and math.isfinite(limit) and limit > 0
    assert np.all(np.isfinite(robot.home))
