"""A run through a scene: the command line's --scene, the distances in summary.json, the scene kept
with the result (replay, Fig. 3), and the qp solver's recovery when collision rows contradict."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualmm import NumericalMethodsController, paper, simulate
from dualmm.cli import main
from dualmm.errors import InvalidParameterError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import CollisionAvoidanceLimit, VelocityBounds, default_limits
from dualmm.model.robot import Robot
from dualmm.results.collision_report import collision_distances
from dualmm.results.collision_run import collisions_kept, record_collisions, recorded_scene
from dualmm.results.result import Result
from dualmm.scene.carried_object import CarriedObject
from dualmm.scene.obstacles import Obstacle, Scene, load_scene
from dualmm.solvers import QPSolver, VelocityProblem
from dualmm.tasks.formation import Formation

PERIOD = 0.05


def test_scene_without_qp_is_refused_with_what_to_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", "--scene", "pillar", "--out", str(tmp_path), "--no-plots", "--no-html"]) == 2
    error = capsys.readouterr().err
    assert "collision avoidance needs --solver qp" in error and "--no-collision-avoidance" in error
    assert error.count("\n") == 1


@pytest.mark.slow
def test_run_through_the_pillar_without_avoidance_warns_and_reports_the_collision(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], robot: Robot
) -> None:
    status = main(
        ["simulate", "--scene", "pillar", "--no-collision-avoidance", "--out", str(tmp_path), "--no-html"]
    )
    assert status == 3
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if line.startswith("dualmm: warning: collisions")]
    assert len(warnings) == 1 and "object-scene" in warnings[0] and "not kept" in warnings[0]
    assert "NOT KEPT" in captured.out
    summary = json.loads((tmp_path / "summary.json").read_text())
    entry = summary["collisions"]["object-scene"]
    assert entry["min_distance"] < -0.1 and entry["kept"] is False
    assert summary["parameters"]["scene"]["source"] == "pillar"
    assert summary["parameters"]["scene"]["collision_avoidance"] is False
    result = Result.load(tmp_path / "result.npz")  # the distances, recomputed independently
    carried = CarriedObject.between_tools(Configuration(robot, robot.home).p_tools)
    distances, model = collision_distances(robot, result.q, load_scene("pillar"), carried, t=result.t)
    columns = model.pair_class == "object-scene"
    assert entry["min_distance"] == pytest.approx(distances[:, columns].min(), abs=1e-9)
    assert (tmp_path / "fig3_stroboscope.png").is_file()


def test_run_through_the_pillar_with_qp_keeps_every_pair_apart_and_replays_the_scene(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], robot: Robot
) -> None:
    status = main(
        [
            "simulate",
            "--scene",
            "pillar",
            "--solver",
            "qp",
            "--duration",
            "35",
            "--out",
            str(tmp_path),
            "--no-plots",
            "--no-html",
        ]
    )
    assert status == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert all(entry["kept"] and entry["min_distance"] >= 0.02 for entry in summary["collisions"].values())
    # (the acceleration rows may be relaxed where they contradict the distance rows: warned, not failing)
    assert "dualmm: warning: collisions" not in capsys.readouterr().err
    result = Result.load(tmp_path / "result.npz")
    assert collisions_kept(result) is True
    scene = recorded_scene(result.parameters)
    assert scene is not None and [o.name for o in scene.obstacles] == ["pillar"]
    from dualmm.viewer import Visualizer

    with Visualizer(robot) as viz:  # what `dualmm view` and the replay page draw
        viz.load(result)
        assert viz._scene is not None
        assert [node.split("/")[-1] for node in viz._scene.nodes] == ["pillar"]


def test_scenes_built_in_code_cannot_be_recorded(robot: Robot) -> None:
    h0 = Formation(robot).coordinates(robot.home)
    result = simulate(robot, NumericalMethodsController(PERIOD, 0.9), paper(h0), duration=0.2)
    with pytest.raises(InvalidParameterError, match="built in code"):
        record_collisions(
            result,
            robot,
            Scene([Obstacle("b", "sphere", [5, 5, 5], radius=0.1)]),
            None,
            collision_avoidance=False,
            safety_distance=0.02,
        )
    assert collisions_kept(result) is None and recorded_scene(result.parameters) is None


def test_contradicting_collision_rows_are_relaxed_least_and_the_status_says_recovered(robot: Robot) -> None:
    """The platform pinched between two walls closer than d_s on both sides: each wall's rows ask it
    to move away, together infeasible. The qp solver stays feasible: the box (joint and platform
    limits) holds, the wheel rows hold, the collision rows are relaxed by the least amount in the
    least-squares sense (against an independent minimisation with scipy), status "recovered"."""
    optimize = pytest.importorskip("scipy.optimize")
    walls = Scene(
        [  # the platform's box spans y in [−0.18, 0.18] at home: each wall 0.01 m from it
            Obstacle(name, "box", [0.0, sign * 0.24, 0.08], size=[3.0, 0.1, 0.05])
            for name, sign in (("wall_left", 1.0), ("wall_right", -1.0))
        ]
    )
    limit = CollisionAvoidanceLimit(robot, walls, pairs=["platform-scene"])
    configuration = Configuration(robot, robot.home)
    rows = limit.compute(configuration, PERIOD)
    sides = {str(limit.collision_model.names[limit.collision_model.second[k]]) for k in limit.active.pairs}
    assert sides == {"wall_left", "wall_right"} and np.all(rows.linear_lower > 0.0)  # all push away
    bounds = VelocityBounds.combine(
        [*(each.compute(configuration, PERIOD) for each in default_limits(robot)), rows]
    )
    J = np.zeros((6, robot.nv))
    J[:, 3:9] = np.eye(6)  # a task on arm joints only: the conflict is the rows'
    solution = QPSolver().solve(VelocityProblem(J, np.zeros(6), bounds))
    assert solution.status == "recovered"
    v = solution.v
    assert np.all(v >= bounds.lower - 1e-12) and np.all(v <= bounds.upper + 1e-12)  # the box holds
    m = rows.A.shape[0]
    Av = bounds.A @ v
    wheels = slice(0, bounds.A.shape[0] - m)
    assert np.all(Av[wheels] >= bounds.linear_lower[wheels] - 1e-9)
    assert np.all(Av[wheels] <= bounds.linear_upper[wheels] + 1e-9)

    def shortfall(x: np.ndarray) -> np.ndarray:  # how far each linear row is broken
        Ax = bounds.A @ x
        return np.maximum(0.0, bounds.linear_lower - Ax) + np.maximum(0.0, Ax - bounds.linear_upper)

    reference = optimize.minimize(
        lambda x: 0.5 * float(shortfall(x) @ shortfall(x)),
        np.zeros(robot.nv),
        method="L-BFGS-B",
        bounds=list(zip(bounds.lower, bounds.upper)),
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    least = float(np.sqrt(2.0 * reference.fun))  # ‖shortfall‖ at the least relaxation
    assert least > 0.01  # a real conflict
    assert np.linalg.norm(shortfall(v)) == pytest.approx(least, rel=1e-3)
    assert solution.info["linear_violation"] == pytest.approx(shortfall(v).max(), rel=1e-6)
