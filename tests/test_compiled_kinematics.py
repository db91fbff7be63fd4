"""The compiled kinematics (dualmm.kinematics.compiled) against Pinocchio and finite differences.

Joint types exercised: the 4-DOF youBot (planar, RZ, RevoluteUnaligned about −y), the 5-DOF youBot
(planar, RZ, RX, RevoluteUnaligned, a rotated arm mount), PR2 (planar, RX, RY, RZ, RUBX: continuous
forearm and wrist rolls), PR2 with its torso free (PZ: prismatic), Baxter (planar, RZ under
rotated placements) and a synthetic chain built here (RevoluteUnaligned, RevoluteUnboundedUnaligned
and PrismaticUnaligned about general axes, PX, PY, RUBZ, rotated placements, a frame on the
universe).
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pinocchio as pin
import pytest

from dualmm.core.compile import compiled
from dualmm.core.trig import sin_cos
from dualmm.errors import InvalidArrayError, InvalidParameterError
from dualmm.kinematics.compiled import (
    PLANAR,
    PRISMATIC,
    REVOLUTE,
    REVOLUTE_UNBOUNDED,
    CompiledKinematics,
    KinematicsMismatchError,
    KinematicsTable,
    UnsupportedJointError,
    check_against_pinocchio,
    compiled_kinematics_supports,
    frames_into,
    kinematics_table,
    points_into,
    unsupported_joints,
)
from dualmm.kinematics.configuration import Configuration
from dualmm.model.robot import Robot
from dualmm.model.urdf import read_urdf
from dualmm.robots.bundled import EXAMPLE_ROBOTS, YOUBOT5_URDF, example_robot_urdf
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
TOLERANCE = 1e-12  # |compiled − Pinocchio| ≤ TOLERANCE · max(1, |Pinocchio|)
CONFIGURATIONS = 200


def _pr2_with_torso() -> Robot:
    """PR2 as :func:`load_example_robot` loads it, but with the prismatic torso_lift_joint free."""
    path, entry = example_robot_urdf("pr2"), EXAMPLE_ROBOTS["pr2"]
    movable = [
        str(joint.get("name"))
        for joint in read_urdf(path).root.findall("joint")
        if joint.get("type") in ("revolute", "continuous", "prismatic")
    ]
    locked = [j for j in movable if re.fullmatch(entry.locked, j) and j != "torso_lift_joint"]
    home = {j: entry.home.get(j, 0.0) for j in movable if j not in locked}
    home["torso_lift_joint"] = 0.1
    return load_robot(path, tools=entry.tools, locked_joints=locked, home=home)


ROBOTS = {
    "youbot": lambda: load_robot(visuals=False),
    "youbot5": lambda: load_robot(YOUBOT5_URDF, visuals=False),
    "pr2": lambda: load_example_robot("pr2"),
    "pr2_torso": _pr2_with_torso,
    "baxter": lambda: load_example_robot("baxter"),
}
KINDS = {  # the joint kinds each robot's table must hold (so each test exercises them)
    "youbot": {PLANAR, REVOLUTE},
    "youbot5": {PLANAR, REVOLUTE},
    "pr2": {PLANAR, REVOLUTE, REVOLUTE_UNBOUNDED},
    "pr2_torso": {PLANAR, REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC},
    "baxter": {PLANAR, REVOLUTE},
}


@pytest.fixture(scope="module", params=list(ROBOTS))
def named_robot(request: pytest.FixtureRequest) -> tuple[str, Robot]:
    return request.param, ROBOTS[request.param]()


def _random_placement(rng: np.random.Generator) -> pin.SE3:
    rotation = pin.exp3(rng.normal(size=3))
    return pin.SE3(rotation, rng.uniform(-0.3, 0.3, 3))


def _synthetic_model() -> tuple[pin.Model, tuple[int, ...]]:
    """A planar root and a branching chain of every supported joint type, with rotated placements
    and general axes; frames: two tools on the branches, one on the universe, one on the root."""
    rng = np.random.default_rng(5)
    model = pin.Model()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    joint_models = [
        pin.JointModelRevoluteUnaligned(axis),
        pin.JointModelRevoluteUnboundedUnaligned(),  # its default axis, e_x
        pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, -0.8])),
        pin.JointModelPX(),
        pin.JointModelRUBZ(),
        pin.JointModelRY(),
        pin.JointModelPY(),
        pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, -1.0])),
    ]
    root = model.addJoint(0, pin.JointModelPlanar(), _random_placement(rng), "root")
    parent, branch = root, 0
    for n, joint_model in enumerate(joint_models):
        if n == 4:  # the second branch starts from the joint after the root
            branch, parent = parent, root + 1
        parent = model.addJoint(parent, joint_model, _random_placement(rng), f"joint_{n}")
    tips = (branch, parent)
    frames = [
        model.addFrame(pin.Frame(f"tool_{k}", tip, _random_placement(rng), pin.FrameType.OP_FRAME))
        for k, tip in enumerate(tips)
    ]
    frames.append(model.addFrame(pin.Frame("fixed", 0, _random_placement(rng), pin.FrameType.OP_FRAME)))
    frames.append(model.addFrame(pin.Frame("on_root", root, _random_placement(rng), pin.FrameType.OP_FRAME)))
    return model, tuple(frames)


def _random_q(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    """A random q of the synthetic model: angles and lengths uniform in ±π, unit pairs uniform."""
    q = np.empty(model.nq)
    for joint in model.joints[1:]:
        i = joint.idx_q
        if joint.nq == 1:
            q[i] = rng.uniform(-math.pi, math.pi)
        else:
            angle = rng.uniform(-math.pi, math.pi)
            start = i + joint.nq - 2  # planar [x, y, cos, sin]; continuous [cos, sin]
            q[i:start] = rng.uniform(-1.0, 1.0, start - i)
            q[start : start + 2] = math.cos(angle), math.sin(angle)
    return q


def _compiled_frames(table: KinematicsTable, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k = len(table.frame_ids)
    p, R, J = np.full((k, 3), np.nan), np.full((k, 3, 3), np.nan), np.full((k, 6, table.nv), np.nan)
    frames_into(q, *table.arrays, np.full_like(table.workspace(), np.nan), p, R, J)
    return p, R, J


def _pinocchio_frames(
    model: pin.Model, frame_ids: tuple[int, ...], q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    p = np.array([data.oMf[f].translation for f in frame_ids])
    R = np.array([data.oMf[f].rotation for f in frame_ids])
    J = np.array([pin.getFrameJacobian(model, data, f, LWA) for f in frame_ids])
    return p, R, J


def _assert_close(ours: np.ndarray, theirs: np.ndarray, tolerance: float) -> float:
    difference = np.abs(ours - theirs) / np.maximum(1.0, np.abs(theirs))
    assert np.all(difference <= tolerance), f"largest relative difference {difference.max():.3g}"
    return float(difference.max())


def test_tools_equal_pinocchio_at_random_configurations(named_robot: tuple[str, Robot]) -> None:
    name, robot = named_robot
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    assert set(table.joints[1:, 1].tolist()) == KINDS[name]
    rng = np.random.default_rng(2026)
    for _ in range(CONFIGURATIONS):
        q = robot.random_configuration(rng)
        ours = _compiled_frames(table, q)
        theirs = _pinocchio_frames(robot.model, robot.tool_frame_ids, q)
        for our, their in zip(ours, theirs):
            _assert_close(our, their, TOLERANCE)


def test_synthetic_model_of_every_joint_type_equals_pinocchio() -> None:
    model, frame_ids = _synthetic_model()
    assert compiled_kinematics_supports(model)
    table = kinematics_table(model, frame_ids)
    assert set(table.joints[1:, 1].tolist()) == {PLANAR, REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC}
    assert set(table.joints[1:, 2].tolist()) == {0, 1, 2, 3}  # aligned x, y, z and general axes
    assert table.joints[1:, 5].all()  # every placement rotated
    rng = np.random.default_rng(7)
    for _ in range(CONFIGURATIONS):
        q = _random_q(model, rng)
        for our, their in zip(_compiled_frames(table, q), _pinocchio_frames(model, frame_ids, q)):
            _assert_close(our, their, TOLERANCE)


def test_points_are_the_frames_positions_and_linear_rows_bit_for_bit() -> None:
    """points_into (the refinement's kinematics) = frames_into's p and J[:, :3], bit for bit, and so
    Pinocchio's translations and linear Jacobian rows to TOLERANCE; on the synthetic model of every
    joint type and on the youBot's tools."""
    youbot = load_robot(visuals=False)
    cases = [(*_synthetic_model(), _random_q), (youbot.model, youbot.tool_frame_ids, None)]
    rng = np.random.default_rng(11)
    for model, frame_ids, draw in cases:
        table = kinematics_table(model, frame_ids)
        k = len(frame_ids)
        for _ in range(CONFIGURATIONS):
            q = draw(model, rng) if draw is not None else youbot.random_configuration(rng)
            p_frames, _, J_frames = _compiled_frames(table, q)
            p, J = np.full((k, 3), np.nan), np.full((k, 3, table.nv), np.nan)
            points_into(q, *table.arrays, np.full_like(table.workspace(), np.nan), p, J)
            assert np.array_equal(p, p_frames) and np.array_equal(J, J_frames[:, :3])
            p_pin, _, J_pin = _pinocchio_frames(model, frame_ids, q)
            _assert_close(p, p_pin, TOLERANCE)
            _assert_close(J, J_pin[:, :3], TOLERANCE)


def _finite_difference_jacobians(
    model: pin.Model, table: KinematicsTable, q: np.ndarray, step: float = 1e-6
) -> np.ndarray:
    """(k, 6, nv) central differences on the manifold: linear (p(q ⊕ εe_j) − p(q ⊖ εe_j)) / 2ε and
    angular log3(R(q ⊕ εe_j) R(q ⊖ εe_j)ᵀ) / 2ε (world-aligned), each from the compiled p and R."""
    J = np.empty((len(table.frame_ids), 6, model.nv))
    for j in range(model.nv):
        e = np.zeros(model.nv)
        e[j] = step
        p_plus, R_plus, _ = _compiled_frames(table, pin.integrate(model, q, e))
        p_minus, R_minus, _ = _compiled_frames(table, pin.integrate(model, q, -e))
        for f in range(len(table.frame_ids)):
            J[f, :3, j] = (p_plus[f] - p_minus[f]) / (2 * step)
            J[f, 3:, j] = pin.log3(R_plus[f] @ R_minus[f].T) / (2 * step)
    return J


@pytest.mark.parametrize("name", ["youbot", "pr2_torso", "synthetic"])
def test_jacobians_equal_finite_differences_on_the_manifold(name: str) -> None:
    if name == "synthetic":
        model, frame_ids = _synthetic_model()
        configurations = [_random_q(model, np.random.default_rng(seed)) for seed in range(4)]
    else:
        robot = ROBOTS[name]()
        model, frame_ids = robot.model, robot.tool_frame_ids
        rng = np.random.default_rng(11)
        configurations = [robot.random_configuration(rng) for _ in range(4)]
    table = kinematics_table(model, frame_ids)
    for q in configurations:
        _, _, J = _compiled_frames(table, q)
        _assert_close(J, _finite_difference_jacobians(model, table, q), 1e-6)


@pytest.mark.parametrize(
    "root, child",
    [
        (pin.JointModelFreeFlyer(), pin.JointModelRZ()),
        (pin.JointModelPlanar(), pin.JointModelSpherical()),
        (pin.JointModelPlanar(), pin.JointModelHZ(0.1)),
        (pin.JointModelPlanar(), pin.JointModelTranslation()),
    ],
)
def test_a_model_with_an_unsupported_joint_is_reported_not_computed(root, child) -> None:
    model = pin.Model()
    parent = model.addJoint(0, root, pin.SE3.Identity(), "root")
    tip = model.addJoint(parent, child, pin.SE3.Identity(), "child")
    frame = model.addFrame(pin.Frame("tool", tip, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert not compiled_kinematics_supports(model)
    reasons = unsupported_joints(model)
    assert any(child.shortname() in reason or root.shortname() in reason for reason in reasons)
    with pytest.raises(UnsupportedJointError, match="use Pinocchio"):
        kinematics_table(model, (frame,))


def test_check_against_pinocchio_passes_and_raises_on_a_corrupted_table(robot: Robot) -> None:
    rng = np.random.default_rng(3)
    q = robot.random_configuration(rng)
    assert check_against_pinocchio(robot, q) <= TOLERANCE
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    geometry = table.geometry.copy()
    geometry[4, 0] += 1e-9  # the placement of arm 1's joint 4, 1 nm off
    geometry.flags.writeable = False
    corrupted = dataclasses.replace(table, geometry=geometry)
    with pytest.raises(KinematicsMismatchError, match=r"frame 'arm1_tool' [pJ]\[") as raised:
        check_against_pinocchio(robot, q, table=corrupted)
    assert "> tolerance 1e-12" in str(raised.value)
    assert check_against_pinocchio(robot, q, table=corrupted, tolerance=1e-8) <= 1e-8


def test_the_mismatch_message_names_the_first_largest_entry_and_robot_data_is_untouched(robot: Robot) -> None:
    """The entry named is the first largest relative difference (frame by frame: p, then R, then J,
    each row by row), found here from the corrupted table's frames and a Pinocchio data of the
    test's own; the check leaves ``robot.data`` (a Configuration's) as it was."""
    q = robot.random_configuration(np.random.default_rng(4))
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    geometry = table.geometry.copy()
    geometry[4, 0] += 1e-6
    geometry.flags.writeable = False
    corrupted = dataclasses.replace(table, geometry=geometry)
    k, nv = len(table.frame_ids), table.nv
    p, R, J = np.empty((k, 3)), np.empty((k, 3, 3)), np.empty((k, 6, nv))
    frames_into(q, *corrupted.arrays, corrupted.workspace(), p, R, J)
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    worst, named = -1.0, ""
    for f, frame in enumerate(table.frame_ids):
        theirs = (
            ("p", data.oMf[frame].translation),
            ("R", data.oMf[frame].rotation),
            ("J", pin.getFrameJacobian(robot.model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)),
        )
        for (name, expected), ours in zip(theirs, (p[f], R[f], J[f]), strict=True):
            for entry in np.ndindex(expected.shape):
                difference = abs(ours[entry] - expected[entry]) / max(1.0, abs(expected[entry]))
                if difference > worst:
                    worst = difference
                    index = ", ".join(str(i) for i in entry)
                    named = (
                        f"frame {robot.model.frames[frame].name!r} {name}[{index}]: "
                        f"compiled {ours[entry]!r}, Pinocchio {expected[entry]!r}"
                    )
    before = [placement.copy() for placement in robot.data.oMi]
    with pytest.raises(KinematicsMismatchError) as raised:
        check_against_pinocchio(robot, q, table=corrupted)
    assert named in str(raised.value)
    assert f"(difference {worst:.3g} > tolerance 1e-12)" in str(raised.value)
    assert check_against_pinocchio(robot, q, table=corrupted, tolerance=1.0) == pytest.approx(
        worst, rel=1e-15
    )
    assert all(a.isApprox(b, 0.0) for a, b in zip(robot.data.oMi, before, strict=True))


@compiled
def _kernel_in_a_loop(Q, joints, geometry, path, frame_joints, frame_geometry, placements, p, R, J):
    """frames_into at each row of Q (n, nq) into p (n, k, 3), R (n, k, 3, 3), J (n, k, 6, nv)."""
    for n in range(Q.shape[0]):
        frames_into(Q[n], joints, geometry, path, frame_joints, frame_geometry, placements, p[n], R[n], J[n])


def test_kernel_called_from_a_compiled_loop_gives_the_same_numbers() -> None:
    model, frame_ids = _synthetic_model()
    table = kinematics_table(model, frame_ids)
    rng = np.random.default_rng(13)
    Q = np.array([_random_q(model, rng) for _ in range(20)])
    k = len(frame_ids)
    p, R, J = np.empty((20, k, 3)), np.empty((20, k, 3, 3)), np.empty((20, k, 6, model.nv))
    _kernel_in_a_loop(Q, *table.arrays, table.workspace(), p, R, J)
    for n, q in enumerate(Q):
        for ours, per_call in zip((p[n], R[n], J[n]), _compiled_frames(table, q)):
            np.testing.assert_array_equal(ours, per_call)


def test_wrapper_gives_the_tools_of_a_configuration(robot: Robot) -> None:
    kinematics = CompiledKinematics(robot)
    rng = np.random.default_rng(17)
    for _ in range(20):
        q = robot.random_configuration(rng)
        p, R, J = kinematics.tools(q)
        assert p.shape == (2, 3) and R.shape == (2, 3, 3) and J.shape == (2, 6, robot.nv)
        configuration = Configuration(robot, q)
        _assert_close(p, configuration.p_tools, TOLERANCE)
        _assert_close(R, configuration.R_tools, TOLERANCE)
        _assert_close(J, configuration.J_tools, TOLERANCE)


def test_wrapper_computes_extra_frames_after_the_tools(robot: Robot) -> None:
    kinematics = CompiledKinematics(robot, extra_frames=["arm1_link2", "world", "base_link"])
    q = robot.random_configuration(np.random.default_rng(19))
    ours = kinematics.frames(q)
    theirs = _pinocchio_frames(robot.model, kinematics.table.frame_ids, q)
    assert ours[0].shape == (5, 3)
    for our, their in zip(ours, theirs):
        _assert_close(our, their, TOLERANCE)


def test_wrapper_and_table_check_their_inputs(robot: Robot) -> None:
    kinematics = CompiledKinematics(robot)
    with pytest.raises(InvalidArrayError):
        kinematics.tools(np.zeros(robot.nq))  # [cos ψ, sin ψ] = [0, 0]
    with pytest.raises(InvalidArrayError):
        kinematics.tools(np.zeros(robot.nq + 1))
    with pytest.raises(InvalidParameterError, match="frame ids"):
        kinematics_table(robot.model, (robot.model.nframes,))
    with pytest.raises(InvalidParameterError, match="frame ids"):
        kinematics_table(robot.model, ())
    with pytest.raises(InvalidParameterError, match="tolerance"):
        check_against_pinocchio(robot, robot.home, tolerance=math.nan)
    other = kinematics_table(*_synthetic_model())
    with pytest.raises(InvalidParameterError, match="table is of a model"):
        check_against_pinocchio(robot, robot.home, table=other)


@compiled
def _sin_cos_of(x: np.ndarray, out: np.ndarray) -> None:
    for i in range(x.shape[0]):
        out[0, i], out[1, i] = sin_cos(x[i])


@pytest.mark.parametrize("scale", [1.0, math.pi, 100.0, 9.9e4, 1e7])
def test_sin_cos_is_libm_to_the_last_bit_or_so(scale: float) -> None:
    x = np.random.default_rng(23).uniform(-scale, scale, 100_000)
    x[:4] = 0.0, -math.pi / 4, math.pi / 2, -math.pi
    out = np.empty((2, x.size))
    _sin_cos_of(x, out)
    np.testing.assert_allclose(out[0], np.sin(x), rtol=0, atol=2.3e-16)
    np.testing.assert_allclose(out[1], np.cos(x), rtol=0, atol=2.3e-16)
    special = np.array([np.nan, np.inf, -np.inf])
    out = np.empty((2, 3))
    _sin_cos_of(special, out)
    assert np.isnan(out).all()
