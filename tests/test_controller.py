"""NumericalMethodsController: Eq. (10) for b, the paper's contraction e(k+1) = W e(k), angle wrap, checks."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from dualmm.control.controller import NumericalMethodsController
from dualmm.errors import DualmmError, InvalidArrayError, InvalidParameterError
from dualmm.kinematics.configuration import Configuration
from dualmm.limits import VelocityBounds, default_limits
from dualmm.solvers import DampedSolver, MinNormSolver, VelocityProblem
from dualmm.tasks.formation import task_difference

NV = 11
PERIOD = 0.01  # [s]

SOLVER_CASES = {
    "min_norm": {},
    "damped": {},
    "weighted": {"weights": [20.0, 20.0, 5.0] + [1.0] * 8},
    "qp": {},
    "qp_far_bounds": {"solver": "qp", "weights": [3.0] * 3 + [1.0] * 8},
}


def _far_bounds() -> VelocityBounds:
    """Bounds no velocity of the linear-plant test comes near."""
    A = np.random.default_rng(9).normal(size=(8, NV))
    return VelocityBounds(-1e6 * np.ones(NV), 1e6 * np.ones(NV), A, -1e7 * np.ones(8), 1e7 * np.ones(8))


@pytest.mark.parametrize("case", sorted(SOLVER_CASES))
@pytest.mark.parametrize("with_secondary", [False, True])
def test_error_contracts_by_W_on_linear_plant(case: str, with_secondary: bool) -> None:
    """h(k+1) = h(k) + T0 J(k) v(k) with v from the controller gives e(k+1) = W e(k) (Eq. (12)–(15))."""
    rng = np.random.default_rng(42)
    options = dict(SOLVER_CASES[case])
    solver = options.pop("solver", case)
    gains = rng.uniform(0.05, 0.95, 6)
    controller = NumericalMethodsController(PERIOD, gains, solver=solver, **options)
    bounds = _far_bounds() if case == "qp_far_bounds" else None
    steps = 60
    t = np.arange(steps + 1) * PERIOD
    hd = np.column_stack(  # desired trajectory, φ sweeping through ±π several times
        [
            0.3 * np.sin(t),
            0.2 * np.cos(2 * t),
            0.5 + 0.1 * t,
            0.4 + 0.05 * np.sin(3 * t),
            0.3 * np.sin(5 * t),
            np.pi - 0.05 + 40.0 * t,
        ]
    )
    h = hd[0] + rng.normal(scale=0.2, size=6)
    for k in range(steps):
        J = rng.normal(size=(6, NV))  # a new full-rank J every step: a linear time-varying plant
        secondary = rng.normal(size=NV) if with_secondary else None
        solution = controller.solve(controller.build(h, J, hd[k], hd[k + 1], bounds, secondary))
        assert solution.status == "ok"
        error_now = task_difference(hd[k], h)
        h = h + PERIOD * J @ solution.v
        np.testing.assert_allclose(task_difference(hd[k + 1], h), gains * error_now, rtol=0, atol=1e-12)


def test_b_is_eq_10() -> None:
    """b = (hd(k+1) − W(hd(k) − h(k)) − h(k)) / T0, literally Eq. (10), when no angle wraps."""
    rng = np.random.default_rng(1)
    gains = rng.uniform(0.1, 0.9, 6)
    controller = NumericalMethodsController(0.04, gains)
    h, hd_now, hd_next = (rng.uniform(-1.0, 1.0, 6) for _ in range(3))
    J = rng.normal(size=(6, NV))
    problem = controller.build(h, J, hd_now, hd_next)
    expected = (hd_next - gains * (hd_now - h) - h) / 0.04
    np.testing.assert_allclose(problem.b, expected, rtol=1e-14, atol=1e-13)
    np.testing.assert_array_equal(problem.J, J)
    assert problem.bounds is None and problem.secondary is None


def test_scalar_gain_is_the_same_on_every_row_of_any_task() -> None:
    controller = NumericalMethodsController(0.01, 0.7)
    np.testing.assert_array_equal(controller.gains, 0.7)
    np.testing.assert_array_equal(controller.gains_for(6), np.full(6, 0.7))
    np.testing.assert_array_equal(controller.gains_for(3), np.full(3, 0.7))
    with pytest.raises(ValueError):
        controller.gains[...] = 0.5  # read-only
    with pytest.raises(ValueError):
        controller.gains_for(6)[0] = 0.5
    h, hd_next = np.zeros(3), np.full(3, 0.01)
    problem = controller.build(h, np.eye(3, NV), np.full(3, 0.02), hd_next, angle_rows=())
    np.testing.assert_allclose(problem.b, (0.01 - 0.7 * 0.02) / 0.01, rtol=1e-14)


@pytest.mark.parametrize("gains", [[0.5] * 5, [0.5] * 7])
def test_gains_of_another_length_than_the_task_rows_refused(gains: object) -> None:
    controller = NumericalMethodsController(0.01, gains)
    with pytest.raises(InvalidParameterError, match="gains has") as info:
        controller.command(**_good_inputs())
    assert "6 rows" in str(info.value)
    with pytest.raises(InvalidParameterError, match="gains has"):
        controller.gains_for(6)


@pytest.mark.parametrize("row", [4, 5])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_angle_across_pi_asks_for_a_small_turn(row: int, sign: float) -> None:
    """Desired angle just past +π, actual just below −π: a 0.03 rad turn, not 2π/T0."""
    gain = 0.5
    controller = NumericalMethodsController(PERIOD, gain)
    h = np.array([0.1, 0.2, 0.6, 0.5, 0.0, 0.0])
    hd = h.copy()
    h[row] = sign * (-np.pi - 0.01)
    hd[row] = sign * (np.pi + 0.02)
    problem = controller.build(h, np.eye(6, NV), hd, hd)
    expected = np.zeros(6)
    expected[row] = sign * 0.03 * (1.0 - gain) / PERIOD  # the true gap is 0.03 rad
    np.testing.assert_allclose(problem.b, expected, rtol=0, atol=1e-12)
    v = controller.command(h, np.eye(6, NV), hd, hd)
    assert np.max(np.abs(v)) < 2.0  # 1.5 rad/s, where the unwrapped gap would ask for ~314 rad/s


def test_command_is_solve_of_build() -> None:
    rng = np.random.default_rng(3)
    controller = NumericalMethodsController(0.02, 0.8, solver="damped", threshold=0.1, max_damping=0.2)
    assert isinstance(controller.solver, DampedSolver)
    assert controller.solver.threshold == 0.1 and controller.solver.max_damping == 0.2
    h, hd_now, hd_next = (rng.normal(size=6) for _ in range(3))
    J = rng.normal(size=(6, NV))
    v = controller.command(h, J, hd_now, hd_next)
    np.testing.assert_array_equal(v, controller.solve(controller.build(h, J, hd_now, hd_next)).v)


def test_solver_instance_is_accepted() -> None:
    solver = MinNormSolver(singular_threshold=1e-3)
    assert NumericalMethodsController(0.01, 0.5, solver=solver).solver is solver


def test_default_solver_is_the_papers() -> None:
    assert isinstance(NumericalMethodsController(0.01, 0.5).solver, MinNormSolver)


@pytest.mark.parametrize("period", [0, -1, 0.0, -1e-3, math.nan, math.inf, -math.inf, "x", None, [0.01]])
def test_bad_period_refused(period: object) -> None:
    with pytest.raises(InvalidParameterError, match="period") as info:
        NumericalMethodsController(period, 0.5)
    assert repr(period) in str(info.value) and "> 0" in str(info.value)


BAD_GAINS = [0, 1, 1.5, -0.2, 0.0, 1.0, math.nan, math.inf, [[0.5] * 6], [], "x", None]
BAD_GAINS += [
    [0.5, 0.5, 0.5, 0.5, 0.5, 1.0],
    [0.5, 0.5, math.nan, 0.5, 0.5, 0.5],
    [0.5, 0.0, 0.5, 0.5, 0.5, 0.5],
]


@pytest.mark.parametrize("gains", BAD_GAINS)
def test_bad_gains_refused(gains: object) -> None:
    with pytest.raises(InvalidParameterError, match="gains") as info:
        NumericalMethodsController(0.01, gains)
    assert "between 0 and 1" in str(info.value)


@pytest.mark.parametrize("solver", ["foo", "MIN_NORM", "", 3, None])
def test_unknown_solver_refused(solver: object) -> None:
    with pytest.raises(InvalidParameterError, match="min_norm"):
        NumericalMethodsController(0.01, 0.5, solver=solver)


def test_unknown_solver_option_refused() -> None:
    with pytest.raises(InvalidParameterError, match="max_damping"):
        NumericalMethodsController(0.01, 0.5, solver="damped", lambda_max=0.1)
    with pytest.raises(InvalidParameterError, match="no option 'weights'"):
        NumericalMethodsController(0.01, 0.5, solver="min_norm", weights=np.ones(NV))
    with pytest.raises(InvalidParameterError, match="instance"):
        NumericalMethodsController(0.01, 0.5, solver=MinNormSolver(), singular_threshold=1.0)


@pytest.mark.parametrize(
    ("solver", "options"),
    [
        ("damped", {"threshold": 0.0}),
        ("damped", {"max_damping": -1.0}),
        ("damped", {"threshold": math.nan}),
        ("min_norm", {"singular_threshold": 0.0}),
        ("qp", {"regularization": 0.0}),
        ("qp", {"primal_tol": math.inf}),
        ("weighted", {"singular_threshold": "x"}),
    ],
)
def test_bad_solver_option_value_refused(solver: str, options: dict) -> None:
    with pytest.raises(InvalidParameterError, match=next(iter(options))):
        NumericalMethodsController(0.01, 0.5, solver=solver, **options)


@pytest.mark.parametrize(
    "weights", [[1.0] * 10 + [0.0], [1.0] * 10 + [-1.0], [1.0] * 10 + [math.nan], [[1.0] * 11]]
)
@pytest.mark.parametrize("solver", ["weighted", "qp"])
def test_bad_weights_refused(solver: str, weights: list) -> None:
    with pytest.raises(InvalidArrayError, match="weights"):
        NumericalMethodsController(0.01, 0.5, solver=solver, weights=weights)


def _good_inputs() -> dict:
    rng = np.random.default_rng(5)
    return {
        "h": rng.normal(size=6),
        "J": rng.normal(size=(6, NV)),
        "hd_now": np.zeros(6),
        "hd_next": np.zeros(6),
    }


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("h", np.zeros(5)),
        ("h", np.zeros(7)),
        ("h", np.zeros((6, 1))),
        ("h", 0.0),
        ("h", [0, 0, 0, 0, math.nan, 0]),
        ("h", "abcdef"),
        ("hd_now", [0, 0, 0, math.inf, 0, 0]),
        ("hd_now", np.zeros(3)),
        ("hd_next", np.zeros((2, 6))),
        ("hd_next", [0, 0, 0, 0, 0, -math.inf]),
        ("J", np.zeros((5, NV))),
        ("J", np.zeros(6 * NV)),
        ("J", np.full((6, NV), math.nan)),
        ("J", np.where(np.eye(6, NV) > 0, math.inf, 0.0)),
    ],
)
def test_bad_inputs_refused(name: str, value: object) -> None:
    controller = NumericalMethodsController(0.01, 0.5)
    inputs = _good_inputs()
    inputs[name] = value
    with pytest.raises(InvalidArrayError, match=name):
        controller.command(**inputs)


def test_bounds_and_secondary_of_another_nv_refused() -> None:
    controller = NumericalMethodsController(0.01, 0.5, solver="qp")
    inputs = _good_inputs()
    with pytest.raises(InvalidArrayError, match="nv"):
        controller.command(**inputs, bounds=VelocityBounds.box(-np.ones(NV - 1), np.ones(NV - 1)))
    with pytest.raises(InvalidArrayError, match="secondary"):
        controller.command(**inputs, secondary=np.zeros(NV + 1))
    with pytest.raises(InvalidArrayError, match="secondary"):
        controller.command(**inputs, secondary=np.full(NV, math.nan))
    with pytest.raises(InvalidParameterError, match="VelocityBounds"):
        controller.command(**inputs, bounds=(-np.ones(NV), np.ones(NV)))


def test_weights_of_another_nv_refused_at_solve() -> None:
    controller = NumericalMethodsController(0.01, 0.5, solver="weighted", weights=np.ones(NV - 2))
    with pytest.raises(InvalidArrayError, match="weights has 9 entries"):
        controller.command(**_good_inputs())


def test_every_error_is_a_dualmm_error_and_a_value_error() -> None:
    for call in (
        lambda: NumericalMethodsController(0.0, 0.5),
        lambda: NumericalMethodsController(0.01, 1.0),
        lambda: NumericalMethodsController(0.01, 0.5).command(
            np.zeros(5), np.zeros((6, NV)), np.zeros(6), np.zeros(6)
        ),
        lambda: VelocityProblem(np.zeros((6, NV)), np.zeros(5)),
    ):
        with pytest.raises(DualmmError) as info:
            call()
        assert isinstance(info.value, ValueError)


def test_controller_knows_nothing_of_urdfs() -> None:
    """The controller and its solvers import only numpy, daqp and dualmm's task-space modules (the
    task and limit seams, for their types and the formation's default angle rows, and the
    refinement of issue 18, which predicts q ⊕ T0 v through the Configuration the loop hands to
    ``step``); imports for type checking only (``if TYPE_CHECKING:``) are not dependencies."""
    allowed = {
        "numpy",
        "numpy.typing",
        "daqp",
        "math",
        "inspect",
        "abc",
        "typing",
        "dataclasses",
        "__future__",
    }
    allowed_dualmm = {
        "_checks",
        "_compile",
        "angles",
        "errors",
        "limits",
        "refinement",
        "run_limits",
        "solvers",
        "tasks",
    }
    package = Path(__file__).resolve().parents[1] / "dualmm"
    for path in [package / "controller.py", *sorted((package / "solvers").glob("*.py"))]:
        tree = ast.parse(path.read_text())
        typing_only = {
            id(child)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING"
            for child in ast.walk(node)
        }
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level > 0:
                    is_in_solvers = path.parent.name == "solvers"
                    if node.level == 1 and is_in_solvers:
                        continue  # sibling solver modules
                    # `from ..x import y` imports x; `from .. import y` imports y
                    modules = [node.module] if node.module else [alias.name for alias in node.names]
                    for module in modules:
                        assert module.split(".")[0] in allowed_dualmm, f"{path.name} imports dualmm.{module}"
                    continue
                names = [node.module]
            else:
                continue
            for name in names:
                assert name in allowed, f"{path.name} imports {name}"


def test_qp_brings_a_youbot_joint_back_from_outside_its_limits() -> None:
    """Closed loop on the youBot from q outside a joint limit: the qp controller moves the joint back
    at its speed limit, never breaks a bound, and holds the formation once the joint is free."""
    from dualmm.robots.loading import load_robot

    from dualmm.model.actuators import NO_ACTUATOR_LIMITS
    from dualmm.tasks.formation import Formation

    robot = load_robot(actuators=NO_ACTUATOR_LIMITS)  # back "at its speed limit": no acceleration limit
    formation = Formation(robot)
    limits = default_limits(robot)
    controller = NumericalMethodsController(PERIOD, 0.5, solver="qp")
    lower, _, max_speed = robot.joint_limits()
    joint = 1  # arm 1, q2 (lower limit 0): v index 4, q index 5
    q = robot.home.copy()
    hd, _ = formation.task(q)
    q[4 + joint] = lower[joint] - 0.3  # 0.3 rad below the limit
    statuses, positions = [], []
    for _ in range(60):
        h, J = formation.task(q)
        configuration = Configuration(robot, q)
        bounds = VelocityBounds.combine([limit.compute(configuration, PERIOD) for limit in limits])
        solution = controller.solve(controller.build(h, J, hd, hd, bounds))
        assert np.all(np.isfinite(solution.v))
        assert bounds.violation(solution.v) <= 1e-8
        statuses.append(solution.status)
        q = robot.integrate(q, solution.v, PERIOD)
        positions.append(robot.split(q)[3][joint])
    steps_outside = int(np.ceil(0.3 / (max_speed[joint] * PERIOD)))  # 20 steps at π/2 rad/s
    forced = np.array(positions[: steps_outside - 1])
    expected = lower[joint] - 0.3 + max_speed[joint] * PERIOD * np.arange(1, steps_outside)
    np.testing.assert_allclose(forced, expected, rtol=0, atol=1e-9)  # back at full speed
    assert all(status == "constrained" for status in statuses[: steps_outside - 1])
    assert min(positions[steps_outside:]) >= lower[joint] - 1e-9  # inside from then on
    h, _ = formation.task(q)
    np.testing.assert_allclose(task_difference(hd, h), 0.0, atol=1e-3)  # and the formation is held
