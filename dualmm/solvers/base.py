"""The solver interface, and the right-inverse core shared by the min_norm, damped, weighted and qp solvers.

Every solver here computes, or starts from, the minimum-(M-)norm solution of J v = b,

    v = v0 + M⁻¹Jᵀ (J M⁻¹Jᵀ + λ²I)⁻¹ (b − J v0),

with M = I for Eq. (11), λ = 0 away from singularities, and v0 = 0 without a secondary velocity.
The 6 × 6 Gram matrix G = J M⁻¹Jᵀ gives both the singularity test (σ_min(J M^(-1/2))² is its smallest
eigenvalue, a symmetric eigensolver on the 6 × 6 costs less than the SVD of the 6 × nv J) and the linear
solve (one Cholesky solve, :mod:`dualmm.solvers._kernels`: the one right-inverse path).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from ..core.bounds import bounds_violation as violation_of
from ..core.checks import as_array, positive_finite
from ..core.compile import all_finite
from ..errors import InvalidArrayError, SingularTaskError
from . import _kernels as kernels
from .problem import SolverStage, VelocityProblem, VelocitySolution

__all__ = ["DEFAULT_SINGULAR_THRESHOLD", "Solver"]

DEFAULT_SINGULAR_THRESHOLD = 1e-6
"""σ_min below which J is treated as rank-deficient. The Gram solve loses about
log10(σ_max²/σ_min²) digits, so at 1e-6 (σ_max ~ 1) about 4 significant digits remain; below, the
eigenvalue itself is no longer resolved (its absolute error is ~1e-16 σ_max²)."""


class Solver(ABC):
    """Turns a :class:`VelocityProblem` into a :class:`VelocitySolution`."""

    name: ClassVar[str]
    """Name the controller knows the solver by."""
    enforces_bounds: ClassVar[bool] = False
    """Whether ``problem.bounds`` are constraints (qp) or only measured (the others)."""

    @abstractmethod
    def solve(self, problem: VelocityProblem) -> VelocitySolution:
        """Solve ``problem``.

        Raises:
            SingularTaskError: J rank-deficient and the solver cannot pass singularities.
            InvalidArrayError: the problem does not fit the solver's options (e.g. weights of another nv).
        """

    def velocity(self, problem: VelocityProblem) -> npt.NDArray[np.float64]:
        """v (nv,) alone: ``solve(problem).v``, bit for bit (what ``controller.command`` returns). A
        solver whose record costs more than its velocity overrides this to skip that cost (min_norm
        and weighted: the exact σ_min, see :func:`certified_velocity`).

        Raises:
            As :meth:`solve`.
        """
        return self.solve(problem).v

    def compiled_stage(self) -> SolverStage | None:
        """The settings of the compiled kernel that computes this solver's ``solve`` in the composed
        loop (:class:`~dualmm.solvers.problem.MinimumNormSettings`,
        :class:`~dualmm.solvers.problem.DampedSettings` or :class:`~dualmm.solvers.problem.QPSettings`);
        None (the default, and any subclass that overrides what the kernel computes): the run's
        solver runs on the host stages."""
        return None

    def _inherits(self, owner: type[Solver], names: tuple[str, ...]) -> bool:
        """Whether this solver's class takes the methods ``names`` from ``owner`` (a subclass that
        overrides one computes otherwise than ``owner``'s kernel)."""
        cls = type(self)
        return all(getattr(cls, name) is getattr(owner, name) for name in names)

    def __repr__(self) -> str:
        options = ", ".join(
            f"{key}={value!r}" for key, value in vars(self).items() if not key.startswith("_")
        )
        return f"{type(self).__name__}({options})"


def check_singular_threshold(value: float) -> float:
    """Checked ``singular_threshold`` option (finite, > 0)."""
    return positive_finite("singular_threshold", value)


def check_weights(weights: npt.ArrayLike | None) -> npt.NDArray[np.float64] | None:
    """The diagonal of M as a finite vector with every entry > 0 (None for M = I).

    Raises:
        InvalidArrayError: weights not a finite vector with every entry > 0.
    """
    if weights is None:
        return None
    weights = as_array("weights", weights, (None,))
    if np.any(weights <= 0.0):
        i = int(np.argmax(weights <= 0.0))
        raise InvalidArrayError(
            f"weights must all be > 0 (M positive definite); got weights[{i}]={weights[i]}"
        )
    return weights


def check_weights_fit(inverse: npt.NDArray[np.float64] | None, nv: int) -> None:
    """Raise :class:`InvalidArrayError` unless the weights have one entry per column of J."""
    if inverse is not None and inverse.shape[0] != nv:
        raise InvalidArrayError(f"weights has {inverse.shape[0]} entries but J has nv={nv} columns")


def gram(J: npt.NDArray[np.float64], inverse: npt.NDArray[np.float64] | None) -> npt.NDArray[np.float64]:
    """G = J M⁻¹ Jᵀ, (m, m), a fresh array."""
    return kernels.gram(J=J, weights_inverse=inverse)


def smallest_singular_value(G: npt.NDArray[np.float64]) -> float:
    """σ_min of the matrix whose Gram matrix is G: √(smallest eigenvalue of G), clamped at 0
    (LAPACK from compiled code).

    Raises:
        InvalidArrayError: G is not finite (J so large that J M⁻¹Jᵀ overflows float64).
    """
    try:
        return kernels.smallest_singular_value(G=G)
    except np.linalg.LinAlgError as exc:  # LAPACK refuses a G with inf entries
        raise gram_overflow_error() from exc


def gram_overflow_error() -> InvalidArrayError:
    return InvalidArrayError(
        "the Gram matrix J M⁻¹Jᵀ of the task Jacobian overflows float64 (entries of J beyond about "
        "1e154): rescale the task or check J"
    )


def _finite(v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``v`` itself if finite: no solver returns a non-finite velocity.

    Raises:
        InvalidArrayError: v is not finite (J or b so large, or J so nearly singular, that the
            solve overflowed float64).
    """
    if not all_finite(v):
        raise velocity_overflow_error()
    return v


def velocity_overflow_error() -> InvalidArrayError:
    """The error for a solve whose v is not finite (see :func:`_finite`)."""
    return InvalidArrayError(
        "the velocity is not finite: J or b is too large (or J too close to singular) for float64 "
        "arithmetic; rescale the task or check J and b"
    )


def minimum_norm(
    problem: VelocityProblem, inverse: npt.NDArray[np.float64] | None, threshold: float
) -> tuple[npt.NDArray[np.float64] | None, float]:
    """(v, σ_min): v = v0 + M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹(b − J v0) (Eq. (11) when M = I and v0 = 0) and σ_min of
    J M^(-1/2); v is None when σ_min < threshold (or the Gram matrix is not numerically positive
    definite). One compiled call: Gram matrix, σ_min, Cholesky solve.

    Raises:
        InvalidArrayError: the Gram matrix or v overflows float64 (see :func:`_finite`).
    """
    try:
        v, sigma_min = kernels.minimum_norm(
            J=problem.J,
            b=problem.b,
            threshold=threshold,
            weights_inverse=inverse,
            secondary=problem.secondary,
        )
    except np.linalg.LinAlgError as exc:  # LAPACK refuses a G with inf entries
        raise gram_overflow_error() from exc
    return (None if v is None else _finite(v)), sigma_min


def certified_velocity(
    problem: VelocityProblem, inverse: npt.NDArray[np.float64] | None, threshold: float, solver: str
) -> npt.NDArray[np.float64]:
    """The v of :func:`minimum_norm` (the same bits), its singularity test certified from the
    Cholesky factor of J M⁻¹Jᵀ (λ_min ≥ 1/‖L⁻¹‖²_F) so that σ_min is computed only when that proof
    fails (σ_min within a factor √m of the threshold, or J singular).

    Raises:
        SingularTaskError: σ_min < threshold, as :func:`minimum_norm` and the solver would.
        InvalidArrayError: the Gram matrix or v overflows float64 (see :func:`_finite`).
    """
    try:
        v = kernels.minimum_norm_velocity(
            J=problem.J,
            b=problem.b,
            threshold=threshold,
            weights_inverse=inverse,
            secondary=problem.secondary,
        )
    except np.linalg.LinAlgError as exc:  # LAPACK refuses a G with inf entries
        raise gram_overflow_error() from exc
    if v is None:
        _, sigma_min = minimum_norm(problem, inverse, threshold)
        raise singular_task_error(sigma_min, threshold, solver)
    return _finite(v)


def singular_task_error(sigma_min: float, threshold: float, solver: str) -> SingularTaskError:
    """The :class:`SingularTaskError` to raise when :func:`minimum_norm` gave no v."""
    if sigma_min >= threshold:  # σ_min passed, the Cholesky factorisation did not
        return SingularTaskError(
            f"the Gram matrix J Jᵀ of the {solver} solver is not numerically positive definite "
            f"(smallest singular value {sigma_min:.3e}, threshold {threshold:.3e}); use solver='damped'"
        )
    return SingularTaskError(
        f"the task Jacobian is singular for the {solver} solver: smallest singular value "
        f"{sigma_min:.3e} < threshold {threshold:.3e}; use solver='damped' (or 'qp') to pass "
        "through singular configurations"
    )


def right_inverse(
    problem: VelocityProblem,
    G: npt.NDArray[np.float64],
    inverse: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.float64]:
    """v = v0 + M⁻¹Jᵀ G⁻¹ (b − J v0) for a positive definite G (J M⁻¹Jᵀ, possibly damped).

    Without v0 this is Eq. (11) (M = I) or its weighted form; with v0 it is the minimiser of
    ‖v − v0‖²_M subject to J v = b, i.e. v0 projected with the M-weighted null-space projector
    I − M⁻¹Jᵀ G⁻¹ J, so J v does not depend on v0.

    Raises:
        SingularTaskError: G is not numerically positive definite (its Cholesky factorisation fails).
        InvalidArrayError: v overflows float64 (see :func:`_finite`).
    """
    v = kernels.right_inverse(
        J=problem.J, G=G, b=problem.b, weights_inverse=inverse, secondary=problem.secondary
    )
    if v is None:
        raise SingularTaskError(
            "the (damped) Gram matrix of the task Jacobian is not numerically positive definite; "
            "increase the damping"
        )
    return _finite(v)


def solve_linear(
    A: npt.NDArray[np.float64], b: npt.NDArray[np.float64], what: str
) -> npt.NDArray[np.float64]:
    """x of A x = b by LU (numpy), the matrix ``what`` named in the error.

    Raises:
        SingularTaskError: A is exactly singular in float64 (e.g. J with entries so far apart in
            magnitude that the damping or regularisation added to it is lost).
    """
    try:
        return np.asarray(np.linalg.solve(A, b), dtype=np.float64)
    except np.linalg.LinAlgError as exc:
        raise SingularTaskError(
            f"{what} is singular in float64 arithmetic even with the damping or regularisation added: "
            "J is degenerate or badly scaled; check the task Jacobian"
        ) from exc


def bounds_violation(problem: VelocityProblem, v: npt.NDArray[np.float64]) -> float:
    """How far v breaks ``problem.bounds`` (0 without bounds)."""
    return 0.0 if problem.bounds is None else violation_of(problem.bounds, v)
