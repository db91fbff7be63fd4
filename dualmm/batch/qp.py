"""The qp solver under the default limits inside a batch: what each run has its own of.

The composed qp loop (:mod:`dualmm.loop.qp_stages`) reads, besides the stages of the minimum-norm
loop, the default limits' packed arrays (:class:`~dualmm.limits.compiled_limits.CompiledLimits`:
``limit_integers``, ``limit_floats``, ``limit_layout``), their state (``limit_state<i>``: v(k−1) of
the joint acceleration limit, ω_w(k−1) of the wheel acceleration limit), daqp's arrays (``qp_H``,
``qp_f``, ``qp_A``, ``qp_lower``, ``qp_upper``, ``qp_x``), its C structs (``qp_buffer``,
:class:`~dualmm.solvers._daqp_kernel.DaqpCall`) and writes the step codes (``solver_codes``). In a
batch, in the thread that runs them:

- the state (:func:`is_state`) and daqp's arrays are allocated per run, zero (the limits'
  ``reset(0)``: v(−1) = 0, ω_w(−1) = 0, as :func:`dualmm.simulate` resets them) — :data:`STATE`;
- the structs are built per run by :func:`dualmm.solvers._daqp_workspace.daqp_workspace` over that
  run's arrays from the composed loop's buffer (the same sizes and settings) — :func:`workspace_lines`;
- ``limit_floats`` is per run (:data:`PER_RUN`): the limits of the run's robot, whose joint
  acceleration limit is the run's own (:func:`limit_floats`); its layout (``limit_integers``) must be
  (``limit_integers``, ``limit_layout``) must be the nominal one;
- the rest is shared, read only (:data:`SHARED`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.controller import QP_RESIDUAL_DAMPING_PER_SECOND, NumericalMethodsController
from ..errors import InvalidParameterError
from ..limits import default_limits
from ..limits.compiled_limits import CompiledLimits
from ..model.actuators import Actuators
from ..model.robot import Robot
from ..solvers import QPSolver, Solver, _daqp_kernel
from .host_runs import robot_with

__all__ = ["PER_RUN", "SHARED", "STATE", "is_state", "limit_floats", "solver_for_period", "workspace_lines"]

STATE = (
    "qp_H", "qp_f", "qp_A", "qp_lower", "qp_upper", "qp_x",
    "solver_codes", "qp_buffer",
)  # fmt: skip
"""The qp loop's arguments it writes besides the limits' states (:func:`is_state`): allocated per run
(``qp_buffer`` by :func:`workspace_lines`)."""

PER_RUN = ("limit_floats",)
"""The qp loop's arguments a run has its own of (stacked on a leading axis)."""

SHARED = ("limit_integers", "limit_layout", "qp_weights", "qp_weights_inverse", "qp_weighted", "qp_threshold",
          "qp_epsilon", "qp_kappa")  # fmt: skip
"""The qp loop's arguments every run reads as they are."""


def is_state(name: str, state: Sequence[str] = STATE) -> bool:
    """Whether the loop's argument ``name`` is state it writes: in ``state`` (default :data:`STATE`),
    or a limit's state array ``limit_state<i>`` (:func:`dualmm.loop.qp_stages.limit_bounds`)."""
    return name in state or (name.startswith("limit_state") and name[len("limit_state") :].isdigit())


def solver_for_period(controller: NumericalMethodsController, period: float) -> Solver:
    """The solver of the runs of period T0 = ``period``: the controller's, except a qp solver whose
    residual damping is the one ``NumericalMethodsController(T0_c, W, solver="qp")`` gives it,
    κ = 0.5 s⁻¹ · T0_c (T0_c the controller's period), which gets κ = 0.5 s⁻¹ · T0 for those runs —
    what ``NumericalMethodsController(T0, W_r, solver="qp")`` gives run r through ``simulate``. A qp
    solver with a κ of its own keeps it."""
    solver = controller.solver
    if type(solver) is not QPSolver or period == controller.period:
        return solver
    if solver.residual_damping != QP_RESIDUAL_DAMPING_PER_SECOND * controller.period:
        return solver
    own = copy.copy(solver)
    own.residual_damping = QP_RESIDUAL_DAMPING_PER_SECOND * period
    return own


def workspace_lines(names: Sequence[str], indent: str) -> tuple[str, str]:
    """(import line, allocation lines) of the generated batch for the run's daqp structs over its own
    arrays (``r_<name>``), after the per-run allocations; ("", "") when the loop has no daqp buffer,
    and the template itself (an empty buffer, never read) without daqp's C entry point."""
    if "qp_buffer" not in names:
        return "", ""
    if not _daqp_kernel.available():  # the loop's every daqp step is HOST: nothing points anywhere
        return "", f"{indent}r_qp_buffer = t_qp_buffer\n"
    arrays = ", ".join(f"r_qp_{name}" for name in ("H", "f", "A", "lower", "upper", "x"))
    return (
        "from dualmm.solvers._daqp_workspace import daqp_workspace\n",
        f"{indent}r_qp_buffer = daqp_workspace(t_qp_buffer, {arrays})\n",
    )


def limit_floats(
    robot: Robot,
    runs: Sequence[int],
    actuators: Callable[[int], Actuators | None],
    arguments: dict[str, Any],
) -> npt.NDArray[np.float64]:
    """(len(runs), F) the packed float arrays of the default limits of each run's robot (``robot``
    with ``actuators(run)``, None for its own), the composed loop's own for the runs without.

    Raises:
        InvalidParameterError: a run whose limits have another layout than the nominal run's (a
            joint acceleration limit of inf, i.e. none, where the robot has one, or the reverse).
    """
    nominal, integers, layout = (
        arguments["limit_floats"],
        arguments["limit_integers"],
        arguments["limit_layout"],
    )
    stacked = np.broadcast_to(nominal, (len(runs), nominal.shape[0])).copy()
    for i, run in enumerate(runs):
        own = actuators(run)
        if own is None:
            continue
        compiled = CompiledLimits.of(default_limits(robot_with(robot, own)))
        assert compiled is not None  # the default list always compiles
        if not (np.array_equal(compiled.integers, integers) and np.array_equal(compiled.layout, layout)):
            acceleration = own.joint_acceleration
            raise InvalidParameterError(
                "the qp runs of one batch share the default limits' layout: run "
                f"{run}'s joint acceleration {math.inf if acceleration is None else acceleration} "
                f"gives another (the robot's: {robot.actuators.joint_acceleration}); batch the runs with "
                "and without a joint acceleration limit apart"
            )
        stacked[i] = compiled.floats
    return stacked
