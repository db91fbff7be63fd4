"""Solvers for the velocity problem J v = b of Eq. (10): one solver a file.

- ``min_norm`` (:class:`MinNormSolver`): Eq. (11), the paper's minimum-norm inverse.
- ``damped`` (:class:`DampedSolver`): damped least squares, damping only near singularities.
- ``weighted`` (:class:`WeightedSolver`): minimum ½vᵀMv plus a null-space secondary velocity.
- ``qp`` (:class:`QPSolver`): least squares under box and linear (wheel-speed) bounds, by daqp.
"""

from __future__ import annotations

import inspect
from typing import Any

from ..core.checks import choice
from ..errors import InvalidParameterError
from .base import DEFAULT_SINGULAR_THRESHOLD, Solver
from .damped import DampedSolver
from .min_norm import MinNormSolver
from .problem import STATUSES, VelocityProblem, VelocitySolution
from .qp import QPSolver
from .weighted import WeightedSolver

__all__ = [
    "DEFAULT_SINGULAR_THRESHOLD",
    "SOLVERS",
    "STATUSES",
    "DampedSolver",
    "MinNormSolver",
    "QPSolver",
    "Solver",
    "VelocityProblem",
    "VelocitySolution",
    "WeightedSolver",
    "make_solver",
]

SOLVERS: dict[str, type[Solver]] = {
    cls.name: cls for cls in (MinNormSolver, DampedSolver, WeightedSolver, QPSolver)
}
"""The solvers by name."""


def make_solver(solver: str | Solver, **options: Any) -> Solver:
    """The solver named ``solver`` built with ``options``, or ``solver`` itself if it is a :class:`Solver`.

    Raises:
        InvalidParameterError: unknown solver name, an option the solver does not take, or
            options given together with a solver instance.
    """
    if isinstance(solver, Solver):
        if options:
            raise InvalidParameterError(
                f"solver options {sorted(options)} given with a solver instance {solver!r}; "
                "set them on the instance instead"
            )
        return solver
    cls = SOLVERS[choice("solver", solver, SOLVERS)]
    accepted = tuple(inspect.signature(cls).parameters)
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise InvalidParameterError(
            f"solver {solver!r} has no option {', '.join(map(repr, unknown))}; its options are: "
            + (", ".join(accepted) or "none")
        )
    return cls(**options)
