"""daqp's C entry point called from a kernel (dualmm/solvers/_daqp_kernel.py) is ``daqp.solve``, bit
for bit: the same x, exit flag and iteration count."""

from __future__ import annotations

import ctypes
import gc

import daqp
import numpy as np
import pytest

from dualmm.solvers import _daqp_kernel
from dualmm.solvers._daqp_kernel import DaqpCall, quadprog

pytestmark = pytest.mark.skipif(not _daqp_kernel.available(), reason="daqp's C layout is not known")


def _problem(rng: np.random.Generator, n: int, rows: int, kind: str) -> tuple[np.ndarray, ...]:
    """A least-squares QP of the qp solver's shape: H = JᵀJ + εI, a box and rows, active or contradicting."""
    J = rng.normal(size=(6, n))
    H = J.T @ J + 1e-8 * np.eye(n)
    f = -J.T @ rng.normal(scale=rng.uniform(0.1, 10.0), size=6)
    A = rng.normal(size=(rows, n))
    box = rng.uniform(0.05, 1.0, n)
    row_bound = rng.uniform(0.1, 2.0, rows)
    lower, upper = np.concatenate([-box, -row_bound]), np.concatenate([box, row_bound])
    if kind == "contradicting" and rows:  # x_0 ≥ 2 through a row, against the box |x_0| ≤ 1
        A[0] = 0.0
        A[0, 0], lower[n], upper[n] = 1.0, 2.0, 3.0
    if kind == "thin":  # a box entry of width 0 and a row of width 1e-12
        lower[0] = upper[0] = 0.0
        if rows:
            lower[n] = upper[n] - 1e-12
    return H, f, A, lower, upper


@pytest.mark.parametrize("kind", ["active", "contradicting", "thin"])
@pytest.mark.parametrize(("n", "rows"), [(11, 8), (11, 0), (13, 4)])
def test_quadprog_is_daqp_solve_bit_for_bit(kind, n, rows):
    rng = np.random.default_rng(n + rows + len(kind))
    flags = set()
    for _ in range(100):
        H, f, A, lower, upper = _problem(rng, n, rows, kind)
        x = np.empty(n)
        call = DaqpCall(H, f, A, lower, upper, x, 1e-10, 1000)
        flag, iterations = quadprog(call.buffer)
        sense = np.zeros(n + rows, dtype=np.int32)
        reference, _, reference_flag, info = daqp.solve(
            H, f, A, upper, lower, sense, primal_tol=1e-10, iter_limit=1000
        )
        assert (flag, iterations) == (reference_flag, info["iterations"])
        if flag > 0:
            np.testing.assert_array_equal(x, reference)
        flags.add(flag)
        # a second call on the same buffers (the working set made cold again) gives the same
        assert quadprog(call.buffer) == (flag, iterations)
    if kind == "active":
        assert flags <= {1, 2}
    if kind == "contradicting" and rows:
        assert -1 in flags


def test_the_iteration_limit_is_daqps():
    rng = np.random.default_rng(3)
    H, f, A, lower, upper = _problem(rng, 11, 8, "active")
    f *= 100.0
    x = np.empty(11)
    flag, iterations = quadprog(DaqpCall(H, f, A, lower, upper, x, 1e-10, 1).buffer)
    _, _, reference_flag, info = daqp.solve(
        H, f, A, upper, lower, np.zeros(19, dtype=np.int32), primal_tol=1e-10, iter_limit=1
    )
    assert (flag, iterations) == (reference_flag, info["iterations"]) and flag not in (1, 2)


def test_arrays_daqp_cannot_point_into_are_refused():
    H, f, A = np.eye(3), np.zeros(3), np.zeros((1, 3))
    lower, upper, x = -np.ones(4), np.ones(4), np.empty(3)
    with pytest.raises(ValueError, match="C-contiguous"):
        DaqpCall(np.asfortranarray(np.ones((3, 3))), f, A, lower, upper, x, 1e-10, 10)
    with pytest.raises(ValueError, match="C-contiguous"):
        DaqpCall(H, f, A, lower.astype(np.float32), upper, x, 1e-10, 10)
    frozen = upper.copy()
    frozen.setflags(write=False)
    with pytest.raises(ValueError, match="C-contiguous"):
        DaqpCall(H, f, A, lower, frozen, x, 1e-10, 10)


def test_what_daqp_writes_lives_in_the_buffer_the_loops_keep():
    """The composed loops keep ``DaqpCall(...).buffer`` alone: the multipliers λ daqp writes must be
    inside it (they were in an array of the discarded DaqpCall: daqp wrote them into freed memory,
    which corrupted the heap once a loop had many rows), and solving through the buffer alone after
    the DaqpCall is gone is still daqp.solve's answer."""
    rng = np.random.default_rng(3)
    H, f, A, lower, upper = _problem(rng, 11, 40, "active")
    x = np.zeros(11)
    buffer = DaqpCall(H, f, A, lower, upper, x, 1e-6, 1000).buffer
    gc.collect()
    lam_at = _daqp_kernel._RESULT + _daqp_kernel._Result.lam.offset
    lam = ctypes.c_void_p.from_buffer(buffer, lam_at).value
    start, end = buffer.ctypes.data, buffer.ctypes.data + buffer.nbytes
    assert lam is not None and start <= lam and lam + 8 * lower.shape[0] <= end
    flag, _ = quadprog(buffer)
    expected, _, flag_daqp, _ = daqp.solve(
        H, f, A, upper, lower, np.zeros(lower.shape[0], dtype=np.int32), primal_tol=1e-6, iter_limit=1000
    )
    assert flag == flag_daqp and np.array_equal(x, expected)
