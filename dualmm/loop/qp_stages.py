"""The stages of a composed qp loop: the limits' combined bounds, the qp solve, the limits' update.

With the stages of :mod:`dualmm.loop.stages` they make the loop of the qp solver under any list of
limits with kernels (:meth:`dualmm.limits.Limit.kernels`), on the ideal or the actuated plant::

    ... law            b (6,) of Eq. (10)
    limits             lower ≤ v ≤ upper (nv,), linear_lower ≤ A v ≤ linear_upper (A (m, nv)): each
                       limit's kernel in the list's order, boxes intersected, rows stacked
                       (:class:`dualmm.limits.compiled_limits.CompiledLimits`)
    qp solve           QPSolver's steps 1–3: v* = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹b kept when it holds every bound
                       exactly ("ok"); else daqp on min ½‖Jv − b‖² + ½ε‖v‖²_M under the bounds, then
                       again with ε₂ = κ‖Jv* − b‖ when that exceeds ε ("constrained")
    plant              ideal or actuated: v ← the applied velocity
    limits' update     each stateful limit's update kernel: v(k−1) = v, ω_w(k−1) = M v[:3]

The limits' state arrays are the limit objects' own (``LimitKernel.state``), so the limits stay in step
with the loop. A step the compiled stages cannot finish — a bound check the seams' ``VelocityBounds``
would refuse, a non-finite J, b or v, daqp not optimal at step 2 (the solver's retry, recovery and
clipping), or any daqp step where daqp's C entry point is unavailable — returns :data:`HOST` before
it changes V[k], Q[k + 1] or a state array, and the driver (:class:`dualmm.loop.compose.ComposedSteps`)
runs that one step through the seams.
"""

from __future__ import annotations

import itertools
import textwrap

import numpy as np
import numpy.typing as npt

from ..limits.compiled_limits import SCRATCH, CompiledLimits
from ..solvers import _daqp_kernel
from ..solvers._daqp_kernel import DaqpCall
from ..solvers.problem import QPSettings
from .stages import CONSTRAINED, SOLVED, STATUSES, Stage

__all__ = ["CONSTRAINED", "SOLVED", "STATUSES", "limit_bounds", "limit_update", "qp_arrays", "qp_solve"]

FloatArray = npt.NDArray[np.float64]


def qp_arrays(nv: int, m: int) -> dict[str, FloatArray]:
    """The arrays daqp reads and writes, allocated once for nv velocities and m linear rows: H (nv, nv),
    f (nv,), A (m, nv) (the limits' rows, written by the limits' stage), the stacked bounds (nv + m,),
    x (nv,)."""
    return {
        "qp_H": np.zeros((nv, nv)),
        "qp_f": np.zeros(nv),
        "qp_A": np.zeros((m, nv)),
        "qp_lower": np.zeros(nv + m),
        "qp_upper": np.zeros(nv + m),
        "qp_x": np.zeros(nv),
    }


def limit_bounds(limits: CompiledLimits, arrays: dict[str, FloatArray]) -> Stage:
    """The combined bounds at q for T0 = ``period`` into box_lower, box_upper (nv,), qp_A (m, nv),
    rows_lower, rows_upper (m,): from the box (−inf, inf), each limit's kernel in order on its slice
    of the packed arrays (:class:`~dualmm.limits.compiled_limits.CompiledLimits`) and its own state
    array (``limit_state<i>``; consecutive stateless limits of one kernel in one loop, so that the
    kernel is compiled into the loop once), then the check of ``VelocityBounds.combine``; HOST where a
    kernel or that check says the seams' ``VelocityBounds`` would refuse them."""
    imports: dict[str, list[str]] = {"dualmm.core.bounds": ["_bounds_error"]}
    arguments: dict[str, object] = {
        "limit_floats": limits.floats,
        "limit_integers": limits.integers,
        "limit_layout": limits.layout,
        "qp_A": arrays["qp_A"],
    }
    calls = []

    # a run of stateless limits of one kernel (the default list's three boxes) is one call in a
    # loop over them: the kernel compiled into the loop once, not once per limit
    def kind(i: int) -> tuple[str, str, bool]:
        kernel = limits.kernels[i]
        return kernel.module, kernel.bounds, limits.states[i] is None

    for (module, bounds, stateless), run in itertools.groupby(range(len(limits.kernels)), key=kind):
        indices = list(run)
        names = imports.setdefault(module, [])
        if bounds not in names:
            names.append(bounds)
        if stateless and len(indices) > 1:
            loop = f"""
        for limit_j in range({indices[0]}, {indices[-1] + 1}):"""
            calls.append(loop + _bounds_call(bounds, "limit_j", "limit_scratch[0:0]", "    "))
            continue
        for i in indices:
            state = "limit_scratch[0:0]" if stateless else f"limit_state{i}"  # a writable empty state
            if not stateless:
                arguments[state] = limits.states[i]
            calls.append(_bounds_call(bounds, str(i), state, ""))
    return Stage(
        "the limits' bounds",
        tuple((module, tuple(names)) for module, names in imports.items()),
        arguments,
        setup=f"""
        box_lower = np.empty(nv)
        box_upper = np.empty(nv)
        rows_lower = np.empty(qp_A.shape[0])
        rows_upper = np.empty(qp_A.shape[0])
        limit_scratch = np.empty({SCRATCH} * nv)
        """,
        body="""
        for limit_i in range(nv):
            box_lower[limit_i], box_upper[limit_i] = -np.inf, np.inf"""
        + "".join(calls)
        + """
        if _bounds_error(box_lower, box_upper, qp_A.reshape(qp_A.size), rows_lower, rows_upper)[0]:
            return k, HOST, 0, 0.0
        """,
    )


def _bounds_call(kernel: str, i: str, state: str, indent: str) -> str:
    """The source of the call of the bounds kernel ``kernel`` of limit ``i`` (its index, or the name
    of the loop variable holding it) on its slices of the packed arrays and ``state``, HOST where it
    refuses, at the body's indent plus ``indent``."""
    return textwrap.indent(
        f"""
        if not {kernel}(
            q, period, limit_floats[limit_layout[{i}, 0] : limit_layout[{i} + 1, 0]],
            limit_integers[limit_layout[{i}, 1] : limit_layout[{i} + 1, 1]], {state}, limit_scratch,
            box_lower, box_upper, qp_A, rows_lower, rows_upper, limit_layout[{i}, 2],
        ):
            return k, HOST, 0, 0.0""",
        indent,
    )


def qp_solve(
    settings: QPSettings, arrays: dict[str, FloatArray], solver_codes: npt.NDArray[np.int8]
) -> Stage:
    """v = V[k] by QPSolver's steps 1–3 (the module docstring), its code into solver_codes[k]; HOST
    for a step only the seams finish. Without daqp's C entry point (``settings`` aside, ``daqp`` is
    :func:`dualmm.solvers._daqp_kernel.available`) every step that needs daqp is HOST."""
    nv = arrays["qp_x"].shape[0]
    ones = np.ones(nv)
    daqp = _daqp_kernel.available()
    buffer = (
        DaqpCall(
            arrays["qp_H"], arrays["qp_f"], arrays["qp_A"], arrays["qp_lower"], arrays["qp_upper"],
            arrays["qp_x"], settings.primal_tol, settings.iter_limit,
        ).buffer
        if daqp
        else np.zeros(0, dtype=np.uint8)
    )  # fmt: skip
    step2 = (
        f"""
        if not constrained_steps(
            J_task, b, qp_epsilon, qp_kappa, qp_weights, qp_weighted, box_lower, box_upper, rows_lower,
            rows_upper, qp_lower, qp_upper, qp_H, qp_f, qp_x, qp_kept, qp_buffer,
        ):  # steps 2–3 (daqp); else the solver's retry, recovery, clipping
            return k, HOST, 0, 0.0
        v = V[k]
        copy_into(qp_x, v)
        solver_codes[k] = {CONSTRAINED}
        """
        if daqp
        else """
        return k, HOST, 0, 0.0
        """
    )
    imports = [
        ("dualmm.core.bounds", ("_violation",)),
        ("dualmm.core.compile", ("all_finite", "copy_into")),
        ("dualmm.solvers._kernels", ("certified_minimum_norm",)),
    ]
    if daqp:
        imports.append(("dualmm.solvers._qp_steps", ("constrained_steps",)))
    return Stage(
        "qp solve (steps 1–3)",
        tuple(imports),
        {
            **{name: arrays[name] for name in ("qp_H", "qp_f", "qp_A", "qp_lower", "qp_upper", "qp_x")},
            "qp_buffer": buffer,
            "qp_weights": ones if settings.weights is None else np.array(settings.weights, dtype=np.float64),
            "qp_weights_inverse": ones
            if settings.weights_inverse is None
            else np.array(settings.weights_inverse, dtype=np.float64),
            "qp_weighted": settings.weights is not None,
            "qp_threshold": settings.singular_threshold,
            "qp_epsilon": settings.regularization,
            "qp_kappa": settings.residual_damping,
            "solver_codes": solver_codes,
        },
        setup="""
        qp_gram = np.empty((H.shape[1], H.shape[1]))
        qp_factor = np.empty((H.shape[1], H.shape[1]))
        qp_y = np.empty(H.shape[1])
        qp_v = np.empty(nv)
        qp_kept = np.empty(nv)
        """,
        body=f"""
        if not (all_finite(J_task.ravel()) and all_finite(b)):  # the problem's check
            return k, HOST, 0, 0.0
        solved, _ = certified_minimum_norm(
            J_task, b, qp_weights_inverse, qp_weighted, qp_weights_inverse, False, qp_threshold,
            qp_gram, qp_factor, qp_y, qp_v,
        )
        if solved and not all_finite(qp_v):
            return k, HOST, 0, 0.0
        if solved and _violation(qp_v, box_lower, box_upper, qp_A, rows_lower, rows_upper) == 0.0:
            v = V[k]
            copy_into(qp_v, v)
            solver_codes[k] = {SOLVED}
        else:
"""
        + _indent(step2),
    )


def limit_update(limits: CompiledLimits) -> Stage | None:
    """Unless k is the last row: each stateful limit's update kernel with the applied v (v(k−1),
    ω_w(k−1)) on its own state array; None when no limit has a state."""
    imports: dict[str, list[str]] = {}
    calls = []
    for i, kernel in enumerate(limits.kernels):
        if kernel.update is None:
            continue
        imports.setdefault(kernel.module, []).append(kernel.update)
        calls.append(
            f"""
            {kernel.update}(
                v, limit_floats[limit_layout[{i}, 0] : limit_layout[{i + 1}, 0]],
                limit_integers[limit_layout[{i}, 1] : limit_layout[{i + 1}, 1]], limit_state{i},
            )"""
        )
    if not calls:
        return None
    return Stage(
        "the limits' update",
        tuple((module, tuple(dict.fromkeys(names))) for module, names in imports.items()),
        body="""
        if k + 1 < rows:"""
        + "".join(calls)
        + "\n",
    )


def _indent(source: str) -> str:
    """``source`` (at the body's indent) one level deeper, under the ``else:`` of step 1."""
    return textwrap.indent(textwrap.dedent(source).strip("\n"), " " * 12) + "\n"
