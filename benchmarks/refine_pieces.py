"""Where a refinement of the composed loop goes: its pieces per correction, and what a chord correction
would cost (issue 22: refine 2 ≤ 2× refine 0).

A correction of the refinement stage (``dualmm/loop/refine_stages.py``) is Newton's method on the
discrete law: at the prediction q⁺ = q ⊕ T0 v it evaluates the tools' points and linear Jacobian
rows, h(q⁺) and J(q⁺), the residual r and ‖r‖, and solves J(q⁺) δ = r/T0 (Gram matrix, Cholesky,
the certificate σ_min ≥ ε, the two triangular solves). All but the prediction and the residual are
what the unrefined step computes too, so each correction costs about one unrefined step.

A chord (simplified Newton) correction would reuse J(q(k)) and its Cholesky factor from the step:
h(q⁺) from the tools' points alone (no Jacobian, no gradient of the formation), the residual, and
the two triangular solves with the factor it has. It converges linearly, not quadratically, and
gives other commands: it is not dualmm's refinement; its pieces are timed here so that its gain is
a measurement, not a guess.

Each piece is timed in a compiled loop over the 600 states of the default refined run (the paper
scenario, actuated plant, min_norm), process CPU time, round-robin repeats, medians [ns/state],
beside the composed loops with refine = 0, 1, 2 [ns/step] in the same process:

    python benchmarks/refine_pieces.py            # 15 repeats
    python benchmarks/refine_pieces.py --quick    # 3 repeats
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import composed_loop
import numba
import numpy as np

from dualmm.control.law import law_velocity_kernel
from dualmm.core.lie import configuration_error, integrate_into
from dualmm.kinematics._frame_kernels import _frame_point_into, _placements_into
from dualmm.kinematics.compiled import points_into
from dualmm.model.robot import Robot
from dualmm.robots.loading import load_robot
from dualmm.solvers._kernels import certified_minimum_norm, cholesky, cholesky_solve, gram_kernel
from dualmm.tasks._formation_kernels import _coordinates, _segment, formation_into

PIECES = (
    "prediction q⁺ and its check",
    "points + linear Jacobian rows at q⁺",
    "formation h, J at q⁺",
    "residual r/T0 and ‖r‖",
    "Gram matrix + Cholesky",
    "certificate σ_min ≥ ε",
    "triangular solves + M⁻¹Jᵀy",
    "chord: the tools' points at q⁺",
    "chord: formation h at q⁺",
)
"""The timed pieces, in the order of :func:`_piece`'s codes (code len(PIECES): the inputs alone,
subtracted from each piece)."""

NEWTON = PIECES[:7]
CHORD = (PIECES[0], PIECES[7], PIECES[8], PIECES[3], PIECES[6])


@numba.njit(cache=True)
def _piece(Q, V, H, HD, table, joints_q, pairs, convention, angle_rows, rates, code, repeat):  # type: ignore[no-untyped-def]
    """Piece ``code`` of :data:`PIECES` ``repeat`` times at each state k of Q (its inputs prepared
    once per state outside the repeats; code len(PIECES): nothing more); a checksum so that
    nothing is optimised away."""
    joints, geometry, path, frame_joints, frame_geometry = table
    nv = V.shape[1]
    P = np.zeros((joints.shape[0], 12))
    p, J3 = np.empty((2, 3)), np.empty((2, 3, nv))
    state, grad, h, J = np.empty(6), np.empty((3, 3)), np.empty(6), np.empty((6, nv))
    no_weights, G, L, y, delta = np.zeros(nv), np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(nv)
    q_plus, b = np.empty(Q.shape[1]), np.empty(6)
    checksum = 0.0
    for k in range(Q.shape[0] - 1):
        q, v = Q[k], V[k]
        points_into(q, joints, geometry, path, frame_joints, frame_geometry, P, p, J3)  # the inputs
        formation_into(p, J3, convention, state, grad, h, J)
        law_velocity_kernel(H[k], h, HD[k], HD[k + 1], angle_rows, 0.05, rates, b)
        gram_kernel(J, no_weights, False, G)
        cholesky(G, L)
        for _ in range(repeat):
            if code == 0:
                integrate_into(q, v, 0.05, False, joints_q, q_plus)
                checksum += configuration_error(q_plus, pairs, 1e-6)[0] + q_plus[0]
            elif code == 1:
                points_into(q, joints, geometry, path, frame_joints, frame_geometry, P, p, J3)
                checksum += J3[1, 2, nv - 1]
            elif code == 2:
                formation_into(p, J3, convention, state, grad, h, J)
                checksum += J[5, nv - 1]
            elif code == 3:
                law_velocity_kernel(H[k], h, HD[k], HD[k + 1], angle_rows, 0.05, rates, b)
                checksum += math.sqrt(np.dot(b, b))
            elif code == 4:
                gram_kernel(J, no_weights, False, G)
                cholesky(G, L)
                checksum += L[5, 5]
            elif code == 5:
                certified_minimum_norm(J, b, no_weights, False, no_weights, False, 1e-3, G, L, y, delta)
                checksum += delta[0]  # the whole solve: the certificate is its part beyond 4 and 6
            elif code == 6:
                cholesky_solve(J, L, b, no_weights, False, no_weights, False, y, delta)
                checksum += delta[0]
            elif code == 7:
                _placements_into(q, joints, geometry, path, P)
                _frame_point_into(0, frame_joints, frame_geometry, P, p)
                _frame_point_into(1, frame_joints, frame_geometry, P, p)
                checksum += p[1, 2]
            elif code == 8:
                d, theta, phi, _, _ = _segment(
                    p[1, 0] - p[0, 0], p[1, 1] - p[0, 1], p[1, 2] - p[0, 2], convention, False, grad
                )
                _coordinates(h, p[0], p[1], d, theta, phi)
                checksum += h[5]
    return checksum


def run(robot: Robot, repeat: int) -> dict[str, Any]:
    """The pieces [ns/state] and the composed loops with refine 0, 1, 2 [ns/step], one process."""
    steps = composed_loop.PAPER_STEPS
    loops = {n: composed_loop._default_run(robot, steps, refine=n)[0] for n in (0, 1, 2)}
    arguments = dict(zip(loops[2].names, loops[2].arguments, strict=True))
    table = tuple(arguments[n] for n in ("joints", "geometry", "path", "frame_joints", "frame_geometry"))
    inputs = (
        arguments["Q"], arguments["V"], arguments["H"], arguments["HD"], table,
        arguments["integration_joints"], arguments["unit_pairs"], arguments["convention"],
        arguments["angle_rows"], arguments["rates"],
    )  # fmt: skip
    inner = 50  # each piece 50 times a state: the inputs' cost amortised (and subtracted)
    contenders: dict[str, Any] = {
        f"refine {n}": (lambda loop=loop: loop.loop.run(0, steps + 1, *loop.arguments))
        for n, loop in loops.items()
    }
    units = {name: steps + 1 for name in contenders}
    for code, name in enumerate(PIECES):
        contenders[name] = lambda code=code: _piece(*inputs, code, inner)
        units[name] = steps * inner
    contenders["inputs"] = lambda: _piece(*inputs, len(PIECES), inner)
    units["inputs"] = steps * inner
    timings = composed_loop._cpu_compare(contenders, 1, repeat)
    ns = {name: timings[name]["median_us"] * 1e3 / units[name] for name in contenders}
    inputs_ns = ns.pop("inputs")  # the per-state inputs, amortised over the inner repeats
    for name in PIECES:
        ns[name] -= inputs_ns
    solve = ns[PIECES[5]]
    ns[PIECES[5]] = max(solve - ns[PIECES[4]] - ns[PIECES[6]], 0.0)  # the certificate alone
    newton = sum(ns[name] for name in NEWTON)
    chord = sum(ns[name] for name in CHORD)
    step = ns["refine 0"]
    return {
        "per_piece_ns": ns,
        "newton_correction_ns": newton,
        "chord_correction_ns": chord,
        "refine2_over_refine0": ns["refine 2"] / step,
        "per_correction_measured_ns": (ns["refine 2"] - step) / 2,
        "refine2_over_refine0_chord_estimate": (step + 2 * chord) / step,
        "refine2_over_refine0_newton_estimate": (step + 2 * newton) / step,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="3 repeats")
    figures = run(load_robot(visuals=False), 3 if parser.parse_args().quick else 15)
    print(json.dumps(figures, indent=2, ensure_ascii=False))


if __name__ == "__main__":
    main()
