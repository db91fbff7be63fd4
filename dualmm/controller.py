"""The numerical-methods controller of the paper (Eq. (7)–(11)): task-space error → platform and joint speeds.

A pure function of task-space quantities — h(k), J(q(k)), hd(k), hd(k+1) — that knows nothing of
URDFs, so it runs on any robot with a task Jacobian, and on a linear plant in the tests.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ._checks import as_array, real_array
from ._kernels import task_velocity
from .angles import ANGLE_ROWS, TASK_DIM
from .bounds import VelocityBounds
from .errors import InvalidArrayError, InvalidParameterError
from .run_limits import check_period
from .solvers import Solver, VelocityProblem, VelocitySolution, make_solver

QP_RESIDUAL_DAMPING_PER_SECOND = 0.5
"""κ / T0 [1/s] for the qp solver's residual damping when the caller gives none."""

__all__ = ["NumericalMethodsController"]


class NumericalMethodsController:
    """v(k) from the control law h(k+1) = hd(k+1) − W (hd(k) − h(k)) (Eq. (7)–(8)).

    With the linearisation h(k+1) ≈ h(k) + T0 J v(k) the law becomes J v = b (Eq. (9)–(10)),

        b = (wrap(hd(k+1) − h(k)) − W e(k)) / T0,    e(k) = wrap(hd(k) − h(k)),

    angle rows (θ, φ) wrapped to (−π, π] (DESIGN.md §4), solved for v by the chosen solver —
    ``min_norm`` is Eq. (11), v = Jᵀ(JJᵀ)⁻¹b. On the linear plant the error then contracts
    exactly: e(k+1) = W e(k).

    Args:
        period: T0 [s], finite and ≥ :data:`dualmm.run_limits.MIN_PERIOD` (1e-6 s).
        gains: W, a scalar or 6 values (diagonal of W), each strictly in (0, 1).
        solver: "min_norm", "damped", "weighted" or "qp", or a :class:`~dualmm.solvers.Solver`.
        **solver_options: passed to the solver (e.g. ``weights=...`` for weighted / qp,
            ``threshold=``, ``max_damping=`` for damped). For ``"qp"``, ``residual_damping``
            defaults to κ = 0.5 s⁻¹ · T0 (κ = T0·L with L ≈ 0.4–0.5 m/rad², the curvature of h
            measured on the youBot while saturated).

    Raises:
        InvalidParameterError: period or gains out of range, unknown solver or solver option.

    Example:
        >>> import numpy as np
        >>> controller = NumericalMethodsController(period=0.01, gains=0.9)
        >>> J = np.eye(6, 11)  # (6, nv)
        >>> v = controller.command(np.zeros(6), J, np.zeros(6), np.full(6, 0.01))
        >>> v[:6]  # (0.01 − 0.9 · 0) / 0.01 on every row
        array([1., 1., 1., 1., 1., 1.])
    """

    def __init__(
        self, period: float, gains: npt.ArrayLike, solver: str | Solver = "min_norm", **solver_options: Any
    ) -> None:
        self.period = check_period("period", period)
        self.gains = _gains(gains)
        if solver == "qp":  # the saturation damping κ = T0·L of the qp solver (see its docstring)
            solver_options.setdefault("residual_damping", QP_RESIDUAL_DAMPING_PER_SECOND * self.period)
        self.solver = make_solver(solver, **solver_options)
        self._gains_over_period = self.gains / self.period  # (6,) W / T0 [1/s]
        self._gains_over_period.setflags(write=False)

    def __repr__(self) -> str:
        gains = self.gains.tolist()
        return f"NumericalMethodsController(period={self.period!r}, gains={gains!r}, solver={self.solver!r})"

    def build(
        self,
        h: npt.ArrayLike,
        J: npt.ArrayLike,
        hd_now: npt.ArrayLike,
        hd_next: npt.ArrayLike,
        bounds: VelocityBounds | None = None,
        secondary: npt.ArrayLike | None = None,
    ) -> VelocityProblem:
        """The problem J v = b of Eq. (10), without solving it.

        Args:
            h: (6,) formation coordinates h(k) = [c_x, c_y, c_z, d, θ, φ] [m, rad].
            J: (6, nv) task Jacobian ∂h/∂q · (dq/dv), with respect to v.
            hd_now: (6,) desired coordinates hd(k).
            hd_next: (6,) desired coordinates hd(k+1).
            bounds: constraints on v (enforced by qp, measured by the others), or None.
            secondary: (nv,) velocity to follow in the null space of J, or None.

        Raises:
            InvalidArrayError: an array of the wrong shape or not finite; bounds or secondary
                of another nv than J.
            InvalidParameterError: bounds not a VelocityBounds.
        """
        jacobian = _task_jacobian(J)
        vectors = (_task_vector("h", h), _task_vector("hd_now", hd_now), _task_vector("hd_next", hd_next))
        b = np.empty(TASK_DIM)
        # b = (wrap(hd(k+1) − h(k)) − W e(k)) / T0, e(k) = wrap(hd(k) − h(k)), and the finiteness
        # of J, h, hd(k), hd(k+1), in one compiled pass
        first, stop = ANGLE_ROWS[0], ANGLE_ROWS[-1] + 1
        if (
            jacobian is None
            or vectors[0] is None
            or vectors[1] is None
            or vectors[2] is None
            or not task_velocity(jacobian, *vectors, first, stop, self.period, self._gains_over_period, b)
        ):
            as_array("J", J, (TASK_DIM, None))  # raises, naming the bad array
            for name, value in (("h", h), ("hd_now", hd_now), ("hd_next", hd_next)):
                as_array(name, value, (TASK_DIM,))
            raise InvalidArrayError(
                f"J, h, hd_now and hd_next must be finite (6, nv), ({TASK_DIM},) arrays"
            )  # not reached
        J = jacobian
        return VelocityProblem._of_checked(J, b, bounds, secondary)  # J, b checked here

    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """v, status, σ_min and details for a problem from :meth:`build`.

        Raises:
            SingularTaskError: min_norm or weighted on a singular J.
            InvalidArrayError: the problem does not fit the solver (e.g. weights of another nv).
            InfeasibleProblemError: qp found no finite velocity.
        """
        return self.solver.solve(problem)

    def command(
        self,
        h: npt.ArrayLike,
        J: npt.ArrayLike,
        hd_now: npt.ArrayLike,
        hd_next: npt.ArrayLike,
        bounds: VelocityBounds | None = None,
        secondary: npt.ArrayLike | None = None,
    ) -> npt.NDArray[np.float64]:
        """v(k) (nv,) = [u_l, u_m, ω, q̇...] for one control period: :meth:`build` then :meth:`solve`.

        Raises:
            As :meth:`build` and :meth:`solve`.
        """
        return self.solver.solve(self.build(h, J, hd_now, hd_next, bounds, secondary)).v


def _gains(gains: Any) -> npt.NDArray[np.float64]:
    """W's diagonal (6,), read-only, from a scalar or 6 values each strictly in (0, 1)."""
    expected = f"a number or {TASK_DIM} numbers, each strictly between 0 and 1"
    try:
        values = real_array("gains", gains).copy()
    except InvalidArrayError as exc:
        raise InvalidParameterError(f"gains must be {expected}; got {gains!r}") from exc
    if values.ndim == 0:
        values = np.full(TASK_DIM, float(values))
    if values.shape != (TASK_DIM,):
        raise InvalidParameterError(f"gains must be {expected}; got shape {values.shape}: {gains!r}")
    outside = ~((values > 0.0) & (values < 1.0))  # also catches NaN
    if np.any(outside):
        i = int(np.argmax(outside))
        raise InvalidParameterError(f"gains must be {expected}; got gains[{i}]={values[i]!r} in {gains!r}")
    values.setflags(write=False)
    return values


def _task_jacobian(value: Any) -> npt.NDArray[np.float64] | None:
    """``value`` as a float64 (6, nv) array, or None if it is not one (the caller then names it).

    Raises:
        InvalidArrayError: ``value`` does not hold real numbers (strings, complex, objects).
    """
    array = real_array("J", value)
    return array if array.ndim == 2 and array.shape[0] == TASK_DIM else None


def _task_vector(name: str, value: Any) -> npt.NDArray[np.float64] | None:
    """``value`` as a float64 (6,) array, or None if it is not one (the caller then names it).

    Raises:
        InvalidArrayError: ``value`` does not hold real numbers (strings, complex, objects).
    """
    array = real_array(name, value)
    return array if array.shape == (TASK_DIM,) else None
