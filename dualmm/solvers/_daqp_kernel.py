"""daqp's C entry point called from compiled code: a QP solved inside a numba kernel, no Python between.

``daqp.solve`` (the Python interface :class:`~dualmm.solvers.QPSolver` calls) fills the three structs
of daqp's C API — ``DAQPProblem`` (sizes and pointers to H, f, A, the bounds and the working set),
``DAQPSettings`` (``daqp_default_settings`` with the caller's primal tolerance and iteration limit)
and ``DAQPResult`` (pointers to x and λ, the exit flag and iteration count) — and calls
``daqp_quadprog`` (setup, solve, free), which the daqp extension module exports.
:class:`DaqpCall` builds the same structs once, in one byte buffer, over preallocated arrays, and
:func:`quadprog` calls ``daqp_quadprog`` from a kernel: the same C function on the same inputs, so
the same bits as ``daqp.solve``. A kernel only writes H, f, A, the bounds and a cold working set
(``sense`` = 0) into those arrays, calls :func:`quadprog` and reads x.

The structs' layout is that of daqp's C headers (``types.h``, ``api.h``), checked for the versions
in :data:`LAYOUT_VERSIONS`; for any other installed daqp :func:`available` is False and callers keep
``daqp.solve``. :func:`available` also solves a few problems both ways once per process and
requires the same x, exit flag and iteration count, bit for bit.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from importlib import metadata
from typing import cast

import daqp
import llvmlite.binding as llvm
import numpy as np
import numpy.typing as npt
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ..core.compile import compiled, out_of_line

__all__ = [
    "EXIT_INFEASIBLE",
    "EXIT_OPTIMAL",
    "EXIT_SOFT_OPTIMAL",
    "LAYOUT_VERSIONS",
    "DaqpCall",
    "available",
    "is_optimal",
    "is_optimal_flag",
    "quadprog",
]

EXIT_OPTIMAL, EXIT_SOFT_OPTIMAL, EXIT_INFEASIBLE = 1, 2, -1
"""daqp's exit flags (api.h): an optimum (``EXIT_OPTIMAL``, ``EXIT_SOFT_OPTIMAL``), and primal
infeasibility (``EXIT_INFEASIBLE``)."""


def _is_optimal(flag: int) -> bool:
    """Whether daqp's exit ``flag`` is an optimum: optimal or soft-optimal (the one test of it: compiled
    for the kernels, :func:`is_optimal`; on the host, :func:`is_optimal_flag`)."""
    return flag == EXIT_OPTIMAL or flag == EXIT_SOFT_OPTIMAL


is_optimal = compiled(_is_optimal)


def is_optimal_flag(flag: int) -> bool:
    """:func:`_is_optimal` on the host: no compiled call for one comparison."""
    return _is_optimal(int(flag))


LAYOUT_VERSIONS = frozenset({"0.11.0"})
"""daqp versions whose C structs :class:`DaqpCall` lays out (read from their headers)."""

_int, _double, _pointer = ctypes.c_int, ctypes.c_double, ctypes.c_void_p


class _Problem(ctypes.Structure):
    """``DAQPProblem`` (types.h): min ½xᵀHx + fᵀx s.t. blower ≤ [x; A x] ≤ bupper, n variables,
    m constraints of which the first ms bound x itself."""

    _fields_ = [
        ("n", _int),
        ("m", _int),
        ("ms", _int),
        ("H", _pointer),
        ("f", _pointer),
        ("A", _pointer),
        ("bupper", _pointer),
        ("blower", _pointer),
        ("sense", _pointer),
        ("break_points", _pointer),
        ("nh", _int),
        ("problem_type", _int),
    ]


class _Settings(ctypes.Structure):
    """``DAQPSettings`` (types.h)."""

    _fields_ = [
        ("primal_tol", _double),
        ("dual_tol", _double),
        ("zero_tol", _double),
        ("pivot_tol", _double),
        ("progress_tol", _double),
        ("cycle_tol", _int),
        ("iter_limit", _int),
        ("fval_bound", _double),
        ("eps_prox", _double),
        ("eta_prox", _double),
        ("rho_soft", _double),
        ("rel_subopt", _double),
        ("abs_subopt", _double),
        ("sing_tol", _double),
        ("refactor_tol", _double),
        ("time_limit", _double),
        ("w_soft", _double),
        ("eq_reduction", _int),
        ("presolve", _int),
    ]


class _Result(ctypes.Structure):
    """``DAQPResult`` (api.h)."""

    _fields_ = [
        ("x", _pointer),
        ("lam", _pointer),
        ("fval", _double),
        ("soft_slack", _double),
        ("exitflag", _int),
        ("iter", _int),
        ("nodes", _int),
        ("solve_time", _double),
        ("setup_time", _double),
    ]


# the byte buffer of DaqpCall: the three structs, then the working set (int32, m)
_PROBLEM = 0
_SETTINGS = _PROBLEM + ctypes.sizeof(_Problem)
_RESULT = _SETTINGS + ctypes.sizeof(_Settings)
_SENSE = _RESULT + ctypes.sizeof(_Result)
_FLAG, _ITERATIONS = _Result.exitflag.offset // 4, _Result.iter.offset // 4  # int32 indices into the result

_quadprog = cast(  # daqp_quadprog(DAQPResult *, DAQPProblem *, DAQPSettings *), as kernels call it
    "Callable[[int, int, int], None]",
    types.ExternalFunction("daqp_quadprog", types.void(types.voidptr, types.voidptr, types.voidptr)),
)


def _version() -> str | None:
    try:
        return metadata.version("daqp")
    except metadata.PackageNotFoundError:
        return None


_LIBRARY = ctypes.CDLL(daqp.__file__) if _version() in LAYOUT_VERSIONS else None
if _LIBRARY is not None:  # the name the compiled kernels call, resolved in this process
    llvm.add_symbol("daqp_quadprog", ctypes.cast(_LIBRARY.daqp_quadprog, ctypes.c_void_p).value)


@intrinsic
def _address_of(typingctx, array):  # type: ignore[no-untyped-def]
    """The address of an array's first entry, as a C ``void *``."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, arguments):  # type: ignore[no-untyped-def]
        data = context.make_array(array)(context, builder, arguments[0]).data
        return builder.bitcast(data, cgutils.voidptr_t)

    return types.voidptr(array), codegen


_address = cast("Callable[[npt.NDArray[np.uint8]], int]", _address_of)  # what mypy sees of it


@out_of_line
def quadprog(buffer: npt.NDArray[np.uint8]) -> tuple[int, int]:
    """``daqp_quadprog`` on the problem a :class:`DaqpCall` ``buffer`` describes, its working set
    first made cold (sense = 0): (exit flag, iterations); x is written where the call points."""
    sense = buffer[_SENSE:].view(np.int32)
    sense[:] = 0
    _quadprog(_address(buffer[_RESULT:]), _address(buffer[_PROBLEM:]), _address(buffer[_SETTINGS:]))
    result = buffer[_RESULT:_SENSE].view(np.int32)
    return result[_FLAG], result[_ITERATIONS]


class DaqpCall:
    """The C structs of one daqp problem over preallocated arrays, for :func:`quadprog`.

    Args:
        H: (n, n) cost matrix; f: (n,) cost vector; A: (mA, n) rows (C-ordered);
        lower, upper: (n + mA,) bounds on [x; A x]; x: (n,) where the solution goes;
        primal_tol, iter_limit: daqp's settings, the others daqp's defaults (as ``daqp.solve``).

    Attributes:
        buffer: the uint8 buffer :func:`quadprog` takes (the structs, the working set and the
            multipliers λ daqp writes: the buffer alone keeps alive what daqp writes into).
    """

    def __init__(
        self,
        H: npt.NDArray[np.float64],
        f: npt.NDArray[np.float64],
        A: npt.NDArray[np.float64],
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
        x: npt.NDArray[np.float64],
        primal_tol: float,
        iter_limit: int,
    ) -> None:
        if _LIBRARY is None:
            raise RuntimeError(f"daqp {_version()} is not one of the layouts {sorted(LAYOUT_VERSIONS)}")
        n, rows = A.shape[1], A.shape[0]
        m = n + rows
        for array in (H, f, A, lower, upper, x):  # C pointers into them: contiguous float64
            if not (array.dtype == np.float64 and array.flags.c_contiguous and array.flags.writeable):
                raise ValueError("DaqpCall needs C-contiguous, writable float64 arrays")
        self._arrays = (H, f, A, lower, upper, x)  # kept alive: the structs point into them
        lam_at = (_SENSE + 4 * m + 7) // 8 * 8  # the multipliers, in the buffer too: a caller may keep
        self.buffer = np.zeros(lam_at + 8 * m, dtype=np.uint8)  # the buffer alone (daqp writes them)
        self._lam = self.buffer[lam_at:].view(np.float64)
        sense = self.buffer[_SENSE : _SENSE + 4 * m].view(np.int32)
        problem = _Problem.from_buffer(self.buffer.data, _PROBLEM)
        problem.n, problem.m, problem.ms = n, m, n
        problem.H, problem.f = H.ctypes.data, f.ctypes.data
        problem.A = A.ctypes.data if rows else None  # as daqp.solve: NULL without rows
        problem.bupper, problem.blower, problem.sense = (
            upper.ctypes.data,
            lower.ctypes.data,
            sense.ctypes.data,
        )
        problem.break_points, problem.nh, problem.problem_type = None, 0, 0
        settings = _Settings.from_buffer(self.buffer.data, _SETTINGS)
        _LIBRARY.daqp_default_settings(ctypes.byref(settings))
        settings.primal_tol, settings.iter_limit = primal_tol, iter_limit
        result = _Result.from_buffer(self.buffer.data, _RESULT)
        result.x, result.lam = x.ctypes.data, self._lam.ctypes.data


@functools.cache
def available() -> bool:
    """Whether :func:`quadprog` can stand for ``daqp.solve``: the installed daqp is one of
    :data:`LAYOUT_VERSIONS`, and problems with active box and row constraints, without rows, and
    with contradicting bounds give both ways the same x, exit flag and iterations."""
    if _LIBRARY is None:
        return False
    rng = np.random.default_rng(0)
    n, rows = 11, 8
    for case in range(3):
        J = rng.normal(size=(6, n))
        H, f = J.T @ J + 1e-8 * np.eye(n), -J.T @ rng.normal(scale=5.0, size=6)
        A = rng.normal(size=(rows if case != 1 else 0, n))
        lower = np.concatenate([-np.full(n, 0.3), -np.ones(A.shape[0])])
        upper = -lower
        if case == 2:  # x_0 ≥ 1 against a box x_0 ≤ 0.3 through the rows
            A[0] = 0.0
            A[0, 0], lower[n], upper[n] = 1.0, 1.0, 2.0
        x = np.empty(n)
        call = DaqpCall(H, f, A, lower, upper, x, 1e-10, 1000)
        flag, iterations = quadprog(call.buffer)
        sense = np.zeros(lower.shape[0], dtype=np.int32)
        reference, _, reference_flag, info = daqp.solve(
            H, f, A, upper, lower, sense, primal_tol=1e-10, iter_limit=1000
        )
        if flag != reference_flag or iterations != info["iterations"]:
            return False
        if flag > 0 and not np.array_equal(x, reference):
            return False
    return True
