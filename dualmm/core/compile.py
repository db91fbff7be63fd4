"""How dualmm compiles its small numerical kernels (numba), and the one kernel every check uses.

numpy's per-call overhead dominates on arrays of a few entries (docs/DESIGN.md §8), so the loop's
small formulas are compiled, each beside its concept (the formation kernels with the formation
task, the solver kernels with the solvers, the bound kernels with the limits). A compiled kernel
takes positional arrays, output buffers included; callers use the typed, keyword-only wrapper next
to it, which allocates the outputs and turns codes into exceptions.

Compiled code is cached on disk (numba's ``cache=True``): in ``NUMBA_CACHE_DIR`` when set, else
next to the module (``__pycache__``), else, where the package directory is read-only, in the
user's cache directory (``~/.cache/numba``); with no writable directory at all the kernels are
compiled once per process.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt
from numba.core import cgutils, types
from numba.extending import intrinsic

from . import numba_cache  # noqa: F401  sets numba's cache folder before any kernel is decorated

__all__ = [
    "all_finite",
    "all_finite_pair",
    "borrowed",
    "compiled",
    "copy_into",
    "copy_matrix_into",
    "keep_alive",
    "out_of_line",
]

Function = TypeVar("Function", bound=Callable[..., Any])


def compiled(function: Function) -> Function:
    """``function`` compiled by numba in nopython mode on its first call (its signature kept for
    mypy), cached on disk when some cache directory is writable (else compiled once per process);
    division by zero gives inf/NaN as in numpy rather than raising. Called from another kernel it
    is inlined there (numba's ``inline``, :func:`_inlined`): a compiled call passes every array as a
    reference-counted view, which costs more than the small formulas these kernels compute."""
    return cast("Function", _njit(function, error_model="numpy", inline=_inlined))


def _njit(function: Callable[..., Any], **options: Any) -> Any:
    """numba's ``njit(nogil=True, **options)`` of ``function``, cached on disk when some cache
    directory is writable, else compiled once per process."""
    try:
        return numba.njit(cache=True, nogil=True, **options)(function)
    except RuntimeError:  # numba found no writable cache directory
        return numba.njit(nogil=True, **options)(function)


def _inlined(call: Any, caller: Any, callee: Any) -> bool:
    """numba's inlining decision for a call of a kernel from another kernel: every call but one
    that unpacks ``*args`` (which numba's inliner does not take)."""
    return call.vararg is None


@intrinsic
def borrowed(typingctx: Any, array: Any) -> Any:
    """Inside a compiled function: the same array (data, shape, strides) without a reference to its
    memory, so that neither it nor any view of it (``A[k]``, ``A[i:j]``, an argument of an inlined
    kernel) is reference counted. numba counts every view's reference with an atomic increment and a
    decrement (``NRT_incref``/``NRT_decref``); in the composed loop, whose stages take a few dozen views
    a step, they were more than half of the step's time (benchmarks/README.md, issue 22).

    Safe only while something else holds the array: an argument of the function (its caller holds
    it for the call), or a local array the function keeps alive past its last borrowed use
    (:func:`keep_alive`). A borrowed array must not leave the function (returned, stored, boxed)."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, arguments: Any) -> Any:
        source = context.make_array(array)(context, builder, value=arguments[0])
        view = context.make_array(array)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(view, name, getattr(source, name))
        view.meminfo = cgutils.get_null_value(view.meminfo.type)  # NRT_incref/decref skip NULL
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return array(array), codegen


def _keep_alive(array: npt.NDArray[Any]) -> None:
    """Nothing: a use of ``array`` that keeps a local array alive until this call (numba releases a
    local after its last use), past the loop that reads it through :func:`borrowed` views. Never
    inlined, so that the use stays."""


keep_alive = _njit(_keep_alive, inline="never")


@compiled
def copy_into(source: npt.NDArray[np.float64], target: npt.NDArray[np.float64]) -> None:
    """target[i] = source[i] for the (n,) arrays: ``target[:] = source`` without numba's shape check,
    whose error message alone took 1.5 s to compile in each loop that assigned an array."""
    for i in range(target.shape[0]):
        target[i] = source[i]


@compiled
def copy_matrix_into(source: npt.NDArray[np.float64], target: npt.NDArray[np.float64]) -> None:
    """target[i, j] = source[i, j] for the (m, n) arrays (:func:`copy_into`'s, in two dimensions)."""
    for i in range(target.shape[0]):
        for j in range(target.shape[1]):
            target[i, j] = source[i, j]


def out_of_line(function: Function) -> Function:
    """:func:`compiled` but never inlined: compiled once and called, not compiled again inside every
    kernel and generated loop that calls it. For a kernel on a rare path (σ_min by LAPACK, the qp's
    steps 2–3), and for the tools' kinematics (:func:`dualmm.kinematics.compiled.frames_into`): its
    inlined copy cost 2.5–3.5 s of CPU to compile in every generated loop, its call 1.5–2.5 % of the
    default run's step (``benchmarks/out_of_line.py frames_into``)."""
    return cast("Function", _njit(function, error_model="numpy", inline="never"))


@compiled
def all_finite(flat: npt.NDArray[np.float64]) -> bool:
    """Whether every entry of the 1-D array ``flat`` is finite (no NaN, no ±inf)."""
    for value in flat:
        if not math.isfinite(value):
            return False
    return True


@compiled
def all_finite_pair(first: npt.NDArray[np.float64], second: npt.NDArray[np.float64]) -> bool:
    """Whether every entry of both 1-D arrays is finite: one compiled pass over two arrays."""
    return all_finite(first) and all_finite(second)
