"""The refinement as a stage of the composed loop: N Gauss–Newton corrections of v(k) on the discrete law.

After the solver stage (v = V[k] of the linearised law, Eq. (10)–(11)), the stage corrects v as
:class:`dualmm.control.refinement.Refinement` does, on the compiled kinematics::

    q⁺ = q ⊕ T0 v                       the prediction, integrated as the plant (Lie or Euler)
    for i < N:
        q⁺ valid                        finite, unit [cos, sin] pairs (the state check's test)
        p, J_tools at q⁺                :func:`dualmm.kinematics.compiled.points_into` (the
                                        tools' points and linear Jacobian rows: the formation's)
        h(q⁺), J(q⁺)                    the formation (Eq. (4), (6)), regular and finite
        r/T0, stop, δ, v += δ, q⁺       :func:`dualmm.control._refinement_kernels.correct_into`,
                                        the one correction the per-call refinement runs too
                                        (the law's (W/T0) e(k) computed once a step, by
                                        :func:`dualmm.control.law.law_error_term_into`)

A correction the compiled stage cannot finish (q⁺ invalid, a singular formation or J, a non-finite
r or δ: where the seams report a stop or an error) hands the whole step to the seams (HOST, V[k]
left 0), which run the per-call refinement from the start of the step.
"""

from __future__ import annotations

import textwrap

import numpy as np
import numpy.typing as npt

from ..control._refinement_kernels import CONVERGED, TO_THE_SEAMS
from ..model.robot import Robot
from .stages import DAMPED, SOLVED, Stage

__all__ = ["refinement"]

FloatArray = npt.NDArray[np.float64]


def refinement(
    robot: Robot,
    *,
    iterations: int,
    tolerance: float,
    euler: bool,
    weights_inverse: FloatArray | None,
    threshold: float,
    max_damping: float | None,
    solver_codes: npt.NDArray[np.int8] | None,
    delayed: bool = False,
) -> Stage:
    """Up to ``iterations`` corrections of v = V[k] (module docstring), stopping when
    ‖r‖ ≤ ``tolerance`` (1 + ‖hd(k+1)‖); predicted with forward Euler (``euler``) or on SE(2). Each δ
    is the minimum-(M-)norm solution (M⁻¹ = diag(``weights_inverse``), or I when None; σ_min ≥
    ``threshold``) or, with ``max_damping``, the damped least squares (ε = ``threshold``); the last
    correction's code (SOLVED, DAMPED) into ``solver_codes[k]`` when given (the damped solver's).
    ``delayed``: under a measurement delay the predictions start from the configuration seen,
    Q[seen] (:func:`dualmm.loop.perturbation.measurement_stages`' ``seen``), as the per-call
    refinement starts from the configuration the controller is given; e(k) is always the law's
    measured one (``h``, the measurement's under noise or a delay)."""
    code, clear = "", "pass"
    if solver_codes is not None:
        code = f"if refine_corrected:\n    solver_codes[k] = {DAMPED} if refine_damped_now else {SOLVED}"
        clear = "solver_codes[k] = 0  # the seams write the status of the step they take"
    return Stage(
        "refinement",
        (
            ("dualmm.control._refinement_kernels", ("correct_into", "stop_threshold")),
            ("dualmm.control.law", ("law_error_term_into",)),
            ("dualmm.core.compile", ("all_finite", "read_only")),
            ("dualmm.core.lie", ("configuration_error", "integrate_into")),
            ("dualmm.kinematics.compiled", ("points_into",)),
            ("dualmm.tasks._formation_kernels", ("formation_into",)),
        ),
        {
            "refine_iterations": iterations,
            "refine_tolerance": tolerance,
            "refine_euler": euler,
            "refine_weights_inverse": np.zeros(robot.nv)
            if weights_inverse is None
            else np.array(weights_inverse, dtype=np.float64),
            "refine_weighted": weights_inverse is not None,
            "refine_threshold": threshold,
            "refine_damped": max_damping is not None,
            "refine_max_damping": 0.0 if max_damping is None else max_damping,
            "integration_joints": robot.integration_joints,
            "unit_pairs": robot.unit_pairs,
            **({} if solver_codes is None else {"solver_codes": solver_codes}),
        },
        setup="""
        refine_q = np.empty(Q.shape[1])
        refine_p = np.empty((frame_joints.shape[0], 3))
        refine_J_tools = np.empty((frame_joints.shape[0], 3, nv))
        refine_h = np.empty(H.shape[1])
        refine_J = np.empty((H.shape[1], nv))
        refine_b = np.empty(H.shape[1])
        refine_error_term = np.empty(H.shape[1])
        refine_G = np.empty((H.shape[1], H.shape[1]))
        refine_L = np.empty((H.shape[1], H.shape[1]))
        refine_y = np.empty(H.shape[1])
        refine_delta = np.empty(nv)
        """,
        body=f"""
        refine_from = {"Q[seen]" if delayed else "q"}
        refine_stop = stop_threshold(HD[k + 1], refine_tolerance)
        law_error_term_into(h, HD[k], angle_rows, rates, refine_error_term)
        integrate_into(refine_from, v, period, refine_euler, integration_joints, refine_q)
        refine_corrected, refine_damped_now = False, False
        for refine_i in range(refine_iterations):
            if configuration_error(refine_q, unit_pairs, unit_tolerance)[0] != 0:
                v[:] = 0.0
                {clear}
                return k, HOST, 0, 0.0
            points_into(
                refine_q, joints, geometry, path, frame_joints, frame_geometry, placements, refine_p,
                refine_J_tools,
            )
            refine_code, _ = formation_into(
                read_only(refine_p), read_only(refine_J_tools), convention, formation_state, formation_grad,
                refine_h, refine_J,
            )
            if refine_code != 0 or not all_finite(refine_h):  # a non-finite J fails the solve
                v[:] = 0.0
                {clear}
                return k, HOST, 0, 0.0
            refine_what, _, _, refine_was_damped = correct_into(
                refine_from, v, refine_error_term, HD[k + 1], angle_rows, period, refine_stop, refine_h,
                refine_J, refine_weights_inverse, refine_weighted, refine_threshold, refine_damped,
                refine_max_damping, refine_G, refine_L, refine_y, refine_b, refine_delta, refine_euler,
                integration_joints, refine_q, refine_i + 1 < refine_iterations, False,
            )
            if refine_what == {CONVERGED}:
                break
            if refine_what == {TO_THE_SEAMS}:
                v[:] = 0.0
                {clear}
                return k, HOST, 0, 0.0
            refine_corrected, refine_damped_now = True, refine_was_damped
{textwrap.indent(code, " " * 8)}
        """,
    )
