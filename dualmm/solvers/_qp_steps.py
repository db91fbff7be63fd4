"""The qp solver's steps 2–3 on compiled data: one kernel, compiled once, for the composed loops.

:class:`~dualmm.solvers.qp.QPSolver` solves a period in up to three steps; the composed qp loop
(:mod:`dualmm.loop.qp_stages`) takes step 1 (the certified minimum-norm solution, kept when it holds
every bound exactly) inline, and, on the rare steps whose step-1 velocity breaks a bound (2 of the
paper run's 601 under the default limits), calls :func:`constrained_steps`:

- step 2: v* = argmin ½‖J v − b‖² + ½ε‖v‖²_M  s.t.  lower ≤ v ≤ upper, linear_lower ≤ A v ≤ linear_upper,
  by daqp (:func:`~dualmm.solvers._daqp_kernel.quadprog`) on H = JᵀJ + εM, f = −Jᵀb
  (:func:`~dualmm.solvers._kernels._least_squares_cost`);
- step 3: when ε₂ = κ ‖J v* − b‖ exceeds ε (the task is infeasible under the bounds), the same problem
  again with ε₂ in place of ε; a step 3 daqp does not solve keeps step 2's optimum.

These are ``QPSolver.solve``'s steps 2–3 (``_cost``, ``_daqp``, ``_damp_residual``), the same
floating-point operations in the same order; a step-2 exit flag other than an optimum (daqp's retry,
the recovery, the clipping: ``QPSolver``'s rarer paths) is the caller's to hand to the seams. Out of
line (:func:`~dualmm.core.compile.out_of_line`): one compiled copy shared by every qp loop and called,
not inlined into each, by numba or LLVM (a rare path: its inlined copy cost ≈ 0.6 s of CPU to
compile in every generated qp loop).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.compile import all_finite, copy_into, out_of_line
from ._daqp_kernel import is_optimal, quadprog
from ._kernels import _least_squares_cost, _residual_norm, _stack_bounds

__all__ = ["constrained_steps"]

FloatArray = npt.NDArray[np.float64]


@out_of_line
def constrained_steps(
    J: FloatArray,
    b: FloatArray,
    epsilon: float,
    kappa: float,
    weights: FloatArray,
    weighted: bool,
    lower: FloatArray,
    upper: FloatArray,
    linear_lower: FloatArray,
    linear_upper: FloatArray,
    stacked_lower: FloatArray,
    stacked_upper: FloatArray,
    H: FloatArray,
    f: FloatArray,
    x: FloatArray,
    kept: FloatArray,
    buffer: npt.NDArray[np.uint8],
) -> bool:
    """Steps 2–3 (module docstring) for J (m, nv), b (m,), ε = ``epsilon``, κ = ``kappa``, M =
    diag(``weights``) when ``weighted`` else I, the box [lower, upper] (nv,) and the rows
    [linear_lower, linear_upper] (r,) of the A inside daqp's ``buffer``
    (:class:`~dualmm.solvers._daqp_kernel.DaqpCall` over H (nv, nv), f (nv,), A, the stacked bounds
    (nv + r,) and x (nv,)); ``kept`` (nv,) is workspace.

    Returns:
        Whether x holds the step's finite solution; False (x unspecified) where step 2's daqp exit
        flag is not an optimum or x is not finite: the seams take that step.
    """
    _least_squares_cost(J, b, epsilon, weights, weighted, weights, False, H, f)
    _stack_bounds(lower, upper, linear_lower, linear_upper, stacked_lower, stacked_upper)
    flag, _ = quadprog(buffer)
    if not is_optimal(flag):
        return False
    damping = kappa * _residual_norm(J, x, b)
    if not damping <= epsilon:  # step 3: again with ε₂ = κ r*
        copy_into(x, kept)
        epsilon_2 = (damping / epsilon) * epsilon  # the solver's factor × ε, its bits
        _least_squares_cost(J, b, epsilon_2, weights, weighted, weights, False, H, f)
        _stack_bounds(lower, upper, linear_lower, linear_upper, stacked_lower, stacked_upper)
        flag, _ = quadprog(buffer)
        if not is_optimal(flag):  # a failed step 3 keeps step 2's optimum
            copy_into(kept, x)
    return all_finite(x)
