"""Model mismatch (issue 25, item 2): the plant moves a robot the controller does not know.

Checked against independent references: Pinocchio's forward kinematics of the true model (built
here by hand from ``robot.model``), ``pinocchio.integrate`` for the slipping platform, a run
without mismatch for the zero error, and single ``simulate`` runs for the batch.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dualmm.batch import Variations, simulate_batch
from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import InvalidParameterError
from dualmm.kinematics.compiled import frames_into, kinematics_table
from dualmm.kinematics.true_model import true_geometry, true_model
from dualmm.loop.simulation import simulate
from dualmm.model.model_error import ModelError, ModelErrorSpread, read_model_error_file
from dualmm.plants import ActuatedPlant, IdealPlant
from dualmm.results.result import Result
from dualmm.tasks.formation import Formation, formation_coordinates, task_difference
from dualmm.trajectories import SampledTrajectory, paper

PERIOD = 0.05


def _controller(gain: float = 0.5) -> NumericalMethodsController:
    return NumericalMethodsController(PERIOD, gain, solver="min_norm")


def _hold(robot, step=(0.02, -0.01, 0.01, 0.0, 0.02, 0.0), duration=3.0) -> SampledTrajectory:
    """A constant target: the formation at home moved by ``step``."""
    target = Formation(robot).coordinates(robot.home) + np.array(step)
    return SampledTrajectory(np.array([0.0, duration]), np.array([target, target]), name="hold")


def _pinocchio_formation(model: pin.Model, robot, q: np.ndarray) -> np.ndarray:
    """h(q) of ``model`` by Pinocchio's forward kinematics (the tools' world positions) and Eq. (2)–(4)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    p1, p2 = (data.oMf[f].translation.copy() for f in robot.tool_frame_ids)
    return formation_coordinates(p1, p2)


def _hand_built_true_model(robot, joint: str, joint_offset, tool_offset) -> pin.Model:
    """The true model by hand: a copy of the nominal one, one joint origin moved, tool 0 displaced."""
    model = pin.Model(robot.model)
    i = model.getJointId(joint)
    model.jointPlacements[i] = pin.SE3(
        model.jointPlacements[i].rotation, model.jointPlacements[i].translation + np.asarray(joint_offset)
    )
    frame = model.frames[robot.tool_frame_ids[0]]
    frame.placement = frame.placement * pin.SE3(
        pin.exp3(np.asarray(tool_offset[3:])), np.asarray(tool_offset[:3])
    )
    model.frames[robot.tool_frame_ids[0]] = frame
    return model


@pytest.mark.parametrize("plant", [IdealPlant, ActuatedPlant])
def test_zero_mismatch_is_the_nominal_run_bit_for_bit(robot, plant):
    trajectory = paper(Formation(robot).coordinates(robot.home), duration=2.0, length=1.0)
    nominal = simulate(robot, _controller(0.9), trajectory, plant=plant())
    zero = simulate(robot, _controller(0.9), trajectory, plant=plant(), model_error=ModelError.nominal(robot))
    assert zero.parameters["kinematics"] == "compiled"
    for name in ("q", "v", "h", "e"):
        assert np.array_equal(getattr(nominal, name), getattr(zero, name)), name
    assert np.array_equal(zero.extras["h_true"], zero.h) and np.array_equal(zero.extras["e_true"], zero.e)
    assert zero.summary()["final_error"] == nominal.summary()["final_error"]


def test_encoder_offset_converges_in_the_model_and_misses_by_its_effect(robot):
    joint = "arm1_joint2"
    delta = 0.03  # [rad]
    error = ModelError.of(robot, encoder_offset={joint: delta})
    result = simulate(robot, _controller(), _hold(robot), plant=IdealPlant(), model_error=error)
    # the controller converged in its own model: its believed error is gone (W = 0.5, 60 periods)
    assert np.abs(result.e[-1]).max() < 1e-9
    # the true error: the encoder offset's effect, by Pinocchio's kinematics of the (nominal) true model
    q_end = result.q[-1]
    measured = q_end.copy()
    measured[robot.model.joints[robot.model.getJointId(joint)].idx_q] += delta
    effect = task_difference(
        _pinocchio_formation(robot.model, robot, measured), _pinocchio_formation(robot.model, robot, q_end)
    )
    np.testing.assert_allclose(result.extras["e_true"][-1], effect, rtol=0, atol=1e-9)
    assert np.abs(effect).max() > 1e-3  # the offset is felt
    summary = result.summary()
    assert summary["final_error"]["z"] == pytest.approx(abs(result.extras["e_true"][-1, 2]), abs=0, rel=1e-15)
    assert summary["believed_error"]["final"]["z"] < 1e-9


def test_true_task_follows_pinocchio_of_the_true_model(robot):
    joint, joint_offset = "arm2_joint3", [0.004, -0.002, 0.006]
    tool_offset = [0.003, 0.0, -0.005, 0.02, -0.01, 0.03]
    error = ModelError.of(robot, joint_origin={joint: joint_offset}, tool_offset={0: tool_offset})
    result = simulate(robot, _controller(), _hold(robot), plant=IdealPlant(), model_error=error, duration=1.0)
    model = _hand_built_true_model(robot, joint, joint_offset, tool_offset)
    expected = np.array([_pinocchio_formation(model, robot, q) for q in result.q])
    np.testing.assert_allclose(result.extras["h_true"], expected, rtol=0, atol=1e-12)
    # the controller saw the nominal robot at the true q (no encoder error)
    nominal = np.array([_pinocchio_formation(robot.model, robot, q) for q in result.q])
    np.testing.assert_allclose(result.h, nominal, rtol=0, atol=1e-12)
    assert np.abs(result.extras["h_true"] - result.h).max() > 1e-3


def test_true_geometry_is_pinocchio_of_true_model(robot):
    error = ModelError.of(
        robot, joint_origin={"arm1_joint1": [0.01, 0.0, -0.02], "arm2_joint4": [0.0, 0.005, 0.0]},
        tool_offset=[[0.0, 0.01, 0.0, 0.1, 0.0, -0.2], [0.004, 0.0, 0.002, 0.0, 0.3, 0.0]],
    )  # fmt: skip
    table = kinematics_table(robot.model, robot.tool_frame_ids)
    geometry, frame_geometry = true_geometry(robot, table, error)
    model, reference = (
        true_model(robot, error),
        _hand_built_true_model(robot, "arm1_joint1", [0.01, 0.0, -0.02], [0.0] * 6),
    )
    assert model.jointPlacements[model.getJointId("arm1_joint1")].isApprox(
        reference.jointPlacements[reference.getJointId("arm1_joint1")], 1e-15
    )
    data = model.createData()
    p, R, J = np.empty((2, 3)), np.empty((2, 3, 3)), np.empty((2, 6, robot.nv))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = robot.random_configuration(rng) if hasattr(robot, "random_configuration") else robot.home
        frames_into(
            q,
            table.joints,
            geometry,
            table.path,
            table.frame_joints,
            frame_geometry,
            table.workspace(),
            p,
            R,
            J,
        )
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for f, frame in enumerate(robot.tool_frame_ids):
            np.testing.assert_allclose(p[f], data.oMf[frame].translation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(R[f], data.oMf[frame].rotation, rtol=0, atol=1e-12)
            lwa = pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(J[f], lwa, rtol=0, atol=1e-12)


@pytest.mark.parametrize("integrator", ["lie", "euler"])
def test_slip_scales_the_platform_twist_of_the_ideal_plant(robot, integrator):
    slip = np.array([0.8, 1.1, 0.7])
    error = ModelError.of(robot, slip=slip, wheel_radius=0.95)
    result = simulate(
        robot, _controller(), _hold(robot), plant=IdealPlant(integrator), model_error=error, duration=1.0
    )
    factor = slip * 0.95
    for k in range(len(result.t) - 1):  # the loop by hand: q(k+1) = q(k) ⊕ T0 [c ∘ v_p; v_joints]
        v = result.v[k].copy()
        v[:3] *= factor
        if integrator == "lie":
            expected = pin.integrate(robot.model, result.q[k], PERIOD * v)
        else:  # Eq. (5): forward Euler of the platform in the world frame
            x, y, c, s = result.q[k, :4]
            psi = np.arctan2(s, c) + PERIOD * v[2]
            expected = result.q[k].copy()
            expected[:4] = [
                x + PERIOD * (c * v[0] - s * v[1]),
                y + PERIOD * (s * v[0] + c * v[1]),
                np.cos(psi),
                np.sin(psi),
            ]
            expected[4:] = result.q[k, 4:] + PERIOD * v[3:]
        np.testing.assert_allclose(result.q[k + 1], expected, rtol=0, atol=1e-12)
    # the controller measures the true state: it still converges, its error the true one
    assert np.abs(result.e[-1]).max() < 0.05 * np.abs(result.e[0]).max()
    np.testing.assert_array_equal(result.extras["e_true"], result.e)


def test_batch_with_mismatch_equals_simulate(robot):
    trajectory = paper(Formation(robot).coordinates(robot.home), duration=2.0, length=1.0)
    spread = ModelErrorSpread.of(
        robot,
        {
            "encoder_offset": 0.01,
            "slip": 0.05,
            "wheel_radius": 0.02,
            "tool_offset": 0.004,
            "joint_origin": 0.003,
        },
    )
    variations = Variations.monte_carlo(
        3, dim=6, nv=robot.nv, gains=0.9, period=PERIOD, seed=4, model_error=spread, noise=1e-3, delay_steps=1
    )
    for plant in ("actuated", "ideal"):
        batch = simulate_batch(robot, _controller(0.9), trajectory, variations, plant=plant, keep=[0, 1, 2])
        for r in range(3):
            single = simulate(
                robot, _controller(0.9), trajectory,
                plant=ActuatedPlant() if plant == "actuated" else IdealPlant(),
                model_error=variations.model_error(r, robot), noise=1e-3, seed=int(variations.seed[r]),
                delay_steps=1,
            )  # fmt: skip
            kept = batch.series[r]
            for name in ("q", "v", "h", "e"):
                np.testing.assert_allclose(
                    kept[name], getattr(single, name), rtol=0, atol=1e-12, err_msg=name
                )
            np.testing.assert_allclose(kept["e_true"], single.extras["e_true"], rtol=0, atol=1e-12)
            for label in ("x", "theta"):  # the table's errors are the true ones
                assert batch.columns[f"final_error_{label}"][r] == pytest.approx(
                    single.summary()["final_error"][label], rel=1e-12, abs=1e-15
                )
    assert np.ptp(batch.columns["slip_u_l"]) > 0 and "encoder_offset_arm1_joint2" in batch.columns


@pytest.mark.parametrize("solver", ["damped", "qp"])
def test_a_mismatched_batch_of_another_solver_is_refused_as_simulate_refuses_it(robot, solver):
    """The mismatch stages model the minimum-norm loop only: a damped or qp batch with a model error
    is refused (its host reruns, through simulate, could not take the mismatch either)."""
    trajectory = paper(Formation(robot).coordinates(robot.home), duration=0.5, length=1.0)
    spread = ModelErrorSpread.of(robot, {"slip": 0.03})
    variations = Variations.monte_carlo(2, dim=6, nv=robot.nv, gains=0.6, period=PERIOD, model_error=spread)
    controller = NumericalMethodsController(PERIOD, 0.6, solver=solver)
    with pytest.raises(InvalidParameterError, match=f"minimum-norm solver.*got solver '{solver}'"):
        simulate_batch(robot, controller, trajectory, variations)
    with pytest.raises(InvalidParameterError, match="minimum-norm solver"):
        simulate(robot, controller, trajectory, model_error=variations.model_error(0, robot))


def test_result_file_keeps_the_true_error(robot, tmp_path):
    error = ModelError.of(robot, encoder_offset=0.01)
    result = simulate(robot, _controller(), _hold(robot), plant=IdealPlant(), model_error=error, duration=0.5)
    result.save(tmp_path / "result.npz")
    loaded = Result.load(tmp_path / "result.npz")
    np.testing.assert_array_equal(loaded.extras["e_true"], result.extras["e_true"])
    assert loaded.parameters["model_error"]["encoder_offset"]["arm2_joint4"] == 0.01
    assert loaded.summary()["final_error"] == result.summary()["final_error"]


def test_bad_model_errors_are_refused(robot, tmp_path):
    with pytest.raises(InvalidParameterError, match="unknown name 'arm3_joint1'"):
        ModelError.of(robot, encoder_offset={"arm3_joint1": 0.1})
    with pytest.raises(InvalidParameterError, match=r"shape \(3,\)"):
        ModelError.of(robot, slip=[0.9, 0.9])
    with pytest.raises(InvalidParameterError, match="finite"):
        ModelError.of(robot, joint_origin={"arm1_joint1": [0.0, float("nan"), 0.0]})
    with pytest.raises(InvalidParameterError, match=r"wheel_radius in \(0, 2\]"):
        ModelError.of(robot, wheel_radius=0.0)
    with pytest.raises(InvalidParameterError, match="encoder_offset"):
        ModelError.of(robot, encoder_offset=4.0)
    with pytest.raises(InvalidParameterError, match="unknown keys"):
        ModelError.from_mapping(robot, {"wheel_radius": 1.0, "radius": 2.0})
    with pytest.raises(InvalidParameterError, match="≥ 0"):
        ModelErrorSpread.of(robot, {"slip": -0.1})
    with pytest.raises(InvalidParameterError, match="model_error must be"):
        simulate(robot, _controller(), _hold(robot), model_error={"slip": 0.9})
    qp = NumericalMethodsController(PERIOD, 0.5, solver="qp")
    with pytest.raises(InvalidParameterError, match="minimum-norm solver"):
        simulate(robot, qp, _hold(robot), model_error=ModelError.nominal(robot))
    with pytest.raises(InvalidParameterError, match="model mismatch"):
        Variations.of(2, dim=6, nv=robot.nv, gains=0.5, period=PERIOD, slip=3.0)
    bad = tmp_path / "bad.toml"
    bad.write_text("[model_error]\nslip = [0.9, 0.9]\n", encoding="utf-8")
    with pytest.raises(InvalidParameterError, match=r"bad\.toml: slip"):
        read_model_error_file(robot, bad)
    (tmp_path / "other.toml").write_text("[errors]\nslip = 0.9\n", encoding="utf-8")
    with pytest.raises(InvalidParameterError, match="unknown top-level keys"):
        read_model_error_file(robot, tmp_path / "other.toml")


def test_model_error_file_round_trips(robot, tmp_path):
    path = tmp_path / "mismatch.toml"
    path.write_text(
        "[model_error]\nwheel_radius = 1.02\nslip = [0.95, 0.95, 1.0]\n"
        "encoder_offset = { arm1_joint2 = 0.01 }\njoint_origin = { arm1_joint3 = [0.0, 0.0, 0.005] }\n"
        "tool_offset = { arm2_tool = [0.0, 0.0, 0.01, 0.0, 0.0, 0.0] }\n"
        "[model_error_std]\nencoder_offset = 0.005\n",
        encoding="utf-8",
    )
    error, spread = read_model_error_file(robot, path)
    assert error is not None and spread is not None and spread.mean is error
    assert (
        error.encoder_offset[1] == 0.01
        and error.tool_offset[1, 2] == 0.01
        and error.joint_origin[2, 2] == 0.005
    )
    again = ModelError.from_mapping(robot, error.record())
    for name in ("joint_origin", "encoder_offset", "slip", "tool_offset"):
        np.testing.assert_array_equal(getattr(again, name), getattr(error, name))
    draws = spread.draw(4000, np.random.default_rng(0))
    assert draws["encoder_offset"][:, 1].mean() == pytest.approx(0.01, abs=3 * 0.005 / np.sqrt(4000))
    assert draws["encoder_offset"][:, 0].std() == pytest.approx(0.005, rel=0.05)
    np.testing.assert_array_equal(draws["slip"], np.broadcast_to(error.slip, (4000, 3)))


def test_cli_refuses_a_bad_model_error_file_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[model_error]\nencoder_offset = { nope = 0.1 }\n", encoding="utf-8")
    assert (
        main(["simulate", "--model-error", str(bad), "--out", str(tmp_path / "o"), "--no-plots", "--no-html"])
        == 2
    )
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "unknown name 'nope'" in lines[0]
    assert main(["sweep", "--monte-carlo", "2", "--solvers", "min_norm", "--model-error", "slip=x",
                 "--out", str(tmp_path / "s")]) == 2  # fmt: skip
    assert "the std must be a number" in capsys.readouterr().err


def test_mismatch_figure_draws_the_true_error_against_each_parameter(robot, tmp_path):
    from dualmm.plots.mismatch import mismatch_parameters, plot_mismatch

    trajectory = paper(Formation(robot).coordinates(robot.home), duration=1.0, length=1.0)
    spread = ModelErrorSpread.of(robot, {"wheel_radius": 0.05, "encoder_offset": {"arm1_joint2": 0.02}})
    variations = Variations.monte_carlo(
        8, dim=6, nv=robot.nv, gains=0.9, period=PERIOD, seed=1, model_error=spread
    )
    batch = simulate_batch(robot, _controller(0.9), trajectory, variations, plant="ideal")
    assert mismatch_parameters(batch.columns) == ["encoder_offset_arm1_joint2", "wheel_radius"]
    figure = plot_mismatch(batch.columns)
    panels, twins = figure.axes[:2], figure.axes[2:]  # the subplots, then their right-hand axes
    labels = [ax.get_xlabel() for ax in panels]
    assert labels == ["encoder_offset_arm1_joint2 [rad]", "wheel_radius [true / nominal]"]
    assert figure.axes[0].get_ylabel() == "final true max |e| [m]"
    assert [twin.get_ylabel() for twin in twins] == ["final true max |e| [rad]"] * 2
    figure.savefig(tmp_path / "mismatch.png")
    assert (tmp_path / "mismatch.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the dots are the table's true final errors
    x = figure.axes[0].collections[0].get_offsets()
    np.testing.assert_array_equal(x[:, 0], batch.columns["encoder_offset_arm1_joint2"])
    length = np.max([batch.columns[f"final_error_{r}"] for r in ("x", "y", "z", "d")], axis=0)
    np.testing.assert_array_equal(x[:, 1], length)
    with pytest.raises(InvalidParameterError, match="no model-mismatch parameter"):
        plot_mismatch(
            {k: v for k, v in batch.columns.items() if not k.startswith(("encoder", "wheel_radius"))}
        )


@pytest.mark.slow
def test_monte_carlo_sweep_with_a_model_error_writes_the_true_errors(tmp_path):
    import json

    import pyarrow.parquet as pq

    out = tmp_path / "mc"
    status = main([
        "sweep", "--monte-carlo", "6", "--solvers", "min_norm", "--gains", "0.9", "--periods", "0.05",
        "--duration", "1", "--plant", "ideal", "--model-error", "slip=0.05,encoder_offset=0.01",
        "--out", str(out),
    ])  # fmt: skip
    assert status == 0
    table = pq.read_table(out / "runs.parquet").to_pydict()
    assert len(table["slip_u_l"]) == 6 and np.ptp(table["encoder_offset_arm2_joint4"]) > 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["model_error"]["std"]["slip"] == [0.05, 0.05, 0.05]
    assert (out / "mismatch.png").read_bytes()[:4] == b"\x89PNG"
