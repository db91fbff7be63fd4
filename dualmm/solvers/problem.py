"""The velocity problem a solver consumes and the record it returns (build separate from solve).

The controller builds a :class:`VelocityProblem` — J v = b of Eq. (10), optional bounds on v and an
optional secondary velocity — and a solver turns it into a :class:`VelocitySolution`. Keeping the
two apart lets a benchmark time the build and the solve on their own, as pink's ``build_ik`` /
``solve_ik`` do.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ..core.bounds import VelocityBounds
from ..core.checks import as_array
from ..core.compile import all_finite_pair
from ..errors import InvalidArrayError, InvalidParameterError

__all__ = [
    "STATUSES",
    "DampedSettings",
    "Levels",
    "MinimumNormSettings",
    "QPSettings",
    "SolverStage",
    "VelocityProblem",
    "VelocitySolution",
    "check_levels",
]

Levels = tuple[npt.NDArray[np.int64], ...]
"""The rows of each priority level of a problem, highest priority first."""

STATUSES = {
    "ok": "J v = b solved exactly (Eq. (11) or its weighted form); every bound given holds",
    "damped": "damped least squares near a singularity: J v ≈ b, ‖v‖ bounded",
    "constrained": "optimum of the bounded QP: bounds active or J singular, J v ≈ b (least squares)",
    "regularized": "qp without bounds on a singular J: the regularised least-squares velocity",
    "recovered": "bounds contradict each other: the box holds, the linear rows relaxed by the least amount",
    "clipped": "the QP solver failed: the regularised least-squares velocity clipped to the box",
    "relaxed": "priority levels: level 0 (the grasp) cannot be met within the bounds; the best the "
    "bounds allow for it, the levels below optimised in what is left",
}
"""Every status a solver may report, with its meaning."""


@dataclass(frozen=True)
class VelocityProblem:
    """Find v with J v = b (Eq. (10)), optionally within bounds and near a secondary velocity.

    Attributes:
        J: (m, nv) task Jacobian (m = the task's dim), with respect to v.
        b: (m,) required task velocity, b of Eq. (10).
        bounds: constraints on v, or None.
        secondary: (nv,) velocity v0 to follow in the null space of J, or None.
        levels: the rows of J of each priority level, highest first (the task's ``levels``,
            :class:`~dualmm.tasks.TaskStack`), solved lexicographically
            (:mod:`dualmm.solvers.priorities`); None: every row together (one level).

    Raises:
        InvalidArrayError: J or b not finite or of inconsistent shapes; bounds or secondary of
            another nv than J.
        InvalidParameterError: bounds not a :class:`VelocityBounds`; levels that do not split the
            rows (:func:`check_levels`).
    """

    J: npt.NDArray[np.float64]
    b: npt.NDArray[np.float64]
    bounds: VelocityBounds | None = None
    secondary: npt.NDArray[np.float64] | None = None
    levels: Levels | None = None

    def __post_init__(self) -> None:
        J, b = self.J, self.b
        fast = (  # float64 arrays of fitting shapes: one compiled pass over their values
            J.__class__ is np.ndarray
            and b.__class__ is np.ndarray
            and J.dtype == b.dtype == np.float64
            and J.ndim == 2
            and b.shape == (J.shape[0],)
            and all_finite_pair(J.ravel(), b)
        )
        if not fast:  # convert, or name the culprit
            J = as_array("J", self.J, (None, None))
            object.__setattr__(self, "J", J)
            object.__setattr__(self, "b", as_array("b", self.b, (J.shape[0],)))
        if self.bounds is not None or self.secondary is not None:
            self._check_options()
        if self.levels is not None:
            object.__setattr__(self, "levels", check_levels(self.levels, self.J.shape[0]))

    def _check_options(self) -> None:
        """Check bounds (type, nv) and secondary ((nv,), finite) against J."""
        nv = self.J.shape[1]
        if self.bounds is not None:
            if not isinstance(self.bounds, VelocityBounds):
                raise InvalidParameterError(f"bounds must be a VelocityBounds or None; got {self.bounds!r}")
            if self.bounds.nv != nv:
                raise InvalidArrayError(
                    f"bounds are for nv={self.bounds.nv} velocities but J has nv={nv} columns"
                )
        if self.secondary is not None:
            object.__setattr__(self, "secondary", as_array("secondary", self.secondary, (nv,)))

    @property
    def nv(self) -> int:
        """Number of velocity components (columns of J)."""
        return int(self.J.shape[1])


@dataclass(slots=True)
class VelocitySolution:
    """What a solver returns: a plain record, built by the solvers from their own results (no checks).

    Attributes:
        v: (nv,) velocity command [m/s, rad/s], always finite.
        status: one of :data:`STATUSES`.
        sigma_min: smallest singular value of J M^(-1/2) (of J itself when M = I).
        bounds_violation: largest amount by which v breaks the problem's bounds (0 without bounds;
            min_norm, damped and weighted do not enforce bounds, they only measure this).
        info: solver details (damping, QP exit flag, iterations, ...).
    """

    v: npt.NDArray[np.float64]
    status: str
    sigma_min: float
    bounds_violation: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)


class MinimumNormSettings(NamedTuple):
    """The compiled stage of a solver whose ``solve``, on a problem without bounds and without a
    secondary velocity, is exactly the minimum-(M-)norm solution v = M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹b and raises
    :class:`~dualmm.errors.SingularTaskError` when σ_min(J M^(-1/2)) is below the threshold
    (:meth:`MinNormSolver.compiled_stage`, :meth:`WeightedSolver.compiled_stage`): the kernel
    ``certified_minimum_norm`` of :mod:`dualmm.solvers._kernels`.

    Attributes:
        weights_inverse: (nv,) diagonal of M⁻¹, or None for M = I.
        threshold: the σ_min threshold.
    """

    weights_inverse: npt.NDArray[np.float64] | None
    threshold: float


@dataclass(frozen=True)
class DampedSettings:
    """The options of :class:`~dualmm.solvers.DampedSolver` (its docstring gives their meaning), as a
    compiled stage that runs the same kernel reads them (:meth:`DampedSolver.compiled_stage`).

    Attributes:
        threshold: ε, the σ_min below which damping starts.
        max_damping: λ_max, the damping at σ_min = 0.
    """

    threshold: float
    max_damping: float


@dataclass(frozen=True)
class QPSettings:
    """The options of :class:`QPSolver` (its docstring gives their meaning), as a compiled step
    that runs the same algorithm reads them (:meth:`QPSolver.compiled_stage`).

    Attributes:
        weights: (nv,) diagonal of M, or None for M = I.
        weights_inverse: (nv,) diagonal of M⁻¹, or None for M = I.
        regularization: ε.
        singular_threshold: σ_min(J M^(-1/2)) below which step 1 is skipped.
        primal_tol: daqp's primal feasibility tolerance.
        iter_limit: daqp's iteration limit.
        residual_damping: κ of step 3.
    """

    weights: npt.NDArray[np.float64] | None
    weights_inverse: npt.NDArray[np.float64] | None
    regularization: float
    singular_threshold: float
    primal_tol: float
    iter_limit: int
    residual_damping: float


SolverStage = MinimumNormSettings | DampedSettings | QPSettings
"""A solver's compiled stage (:meth:`dualmm.solvers.Solver.compiled_stage`): the settings of the
kernel the composed loop runs for it (:mod:`dualmm.loop.stages`, :mod:`dualmm.loop.qp_stages`)."""


def check_levels(levels: Sequence[Any] | None, m: int) -> Levels | None:
    """``levels`` as read-only int64 arrays, None for one level (every row together).

    Raises:
        InvalidParameterError: levels that do not partition the rows 0 … m − 1 (each row once,
            no empty level).
    """
    if levels is None:
        return None
    arrays = tuple(np.array(list(level), dtype=np.int64) for level in levels)
    rows = np.concatenate(arrays) if arrays else np.zeros(0, dtype=np.int64)
    if any(a.size == 0 for a in arrays) or np.sort(rows).tolist() != list(range(m)):
        raise InvalidParameterError(
            f"levels must split the {m} task rows into non-empty groups, each row once; got "
            f"{[a.tolist() for a in arrays]}"
        )
    for array in arrays:
        array.setflags(write=False)
    return None if len(arrays) == 1 else arrays
