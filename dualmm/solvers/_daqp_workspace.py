"""daqp's C structs for one more problem, built inside compiled code: one workspace per run of a batch.

A :class:`~dualmm.solvers._daqp_kernel.DaqpCall` lays out ``DAQPProblem``, ``DAQPSettings`` and
``DAQPResult`` in one byte buffer whose pointers name the arrays of ONE loop (H, f, A, the bounds, x,
λ, the working set). The batched engine (:mod:`dualmm.batch.engine`) runs many loops at once, one a
thread, so each run needs its own: :func:`daqp_workspace` copies a DaqpCall's buffer (sizes and
settings: the same bytes, hence the same daqp settings bit for bit) into a fresh buffer and points
its problem and result at the run's own arrays, with λ (n + mA,) and the working set (n + mA,)
inside the new buffer itself (so they live exactly as long as it does). :func:`quadprog` on it is
then ``daqp.solve`` on the run's arrays, as on a DaqpCall's.

Layout of the new buffer: the template's bytes (the three structs, then the working set, int32,
n + mA), zero padding to a multiple of 8 bytes, then λ (float64, n + mA).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt
from numba import types
from numba.extending import intrinsic

from ..core.compile import compiled
from ._daqp_kernel import _PROBLEM, _RESULT, _SENSE, _Problem, _Result

__all__ = ["daqp_workspace"]

FloatArray = npt.NDArray[np.float64]

# byte offsets in the buffer of the pointers a workspace rewrites
_H = _PROBLEM + _Problem.H.offset
_F = _PROBLEM + _Problem.f.offset
_A = _PROBLEM + _Problem.A.offset
_UPPER = _PROBLEM + _Problem.bupper.offset
_LOWER = _PROBLEM + _Problem.blower.offset
_SENSE_POINTER = _PROBLEM + _Problem.sense.offset
_X = _RESULT + _Result.x.offset
_LAM = _RESULT + _Result.lam.offset


@intrinsic
def _integer_address_of(typingctx, array):  # type: ignore[no-untyped-def]
    """The address of an array's first entry, as an int64 (to store it in a struct's pointer)."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, arguments):  # type: ignore[no-untyped-def]
        data = context.make_array(array)(context, builder, arguments[0]).data
        return builder.ptrtoint(data, context.get_value_type(types.int64))

    return types.int64(array), codegen


_address = cast("Callable[[npt.NDArray[np.generic]], int]", _integer_address_of)  # what mypy sees


@compiled
def _put_pointer(buffer: npt.NDArray[np.uint8], offset: int, address: int) -> None:
    """The 8-byte pointer at byte ``offset`` of ``buffer`` set to ``address``."""
    buffer[offset : offset + 8].view(np.int64)[0] = address


@compiled
def daqp_workspace(
    template: npt.NDArray[np.uint8],
    H: FloatArray,
    f: FloatArray,
    A: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    x: FloatArray,
) -> npt.NDArray[np.uint8]:
    """A buffer for :func:`~dualmm.solvers._daqp_kernel.quadprog`: the DaqpCall buffer ``template``
    (of arrays of these shapes) pointed at H (n, n), f (n,), A (mA, n; NULL when mA = 0, as
    ``daqp.solve``), lower, upper (n + mA,) and x (n,), C-contiguous float64, which the caller keeps
    alive as long as the buffer; λ and the working set inside the buffer (module docstring)."""
    m = lower.shape[0]
    sense_bytes = template.shape[0]
    lam_start = (sense_bytes + 7) // 8 * 8
    buffer = np.zeros(lam_start + 8 * m, dtype=np.uint8)
    buffer[:sense_bytes] = template
    _put_pointer(buffer, _H, _address(H))
    _put_pointer(buffer, _F, _address(f))
    _put_pointer(buffer, _A, _address(A) if A.shape[0] > 0 else 0)
    _put_pointer(buffer, _UPPER, _address(upper))
    _put_pointer(buffer, _LOWER, _address(lower))
    _put_pointer(buffer, _SENSE_POINTER, _address(buffer[_SENSE:]))
    _put_pointer(buffer, _X, _address(x))
    _put_pointer(buffer, _LAM, _address(buffer[lam_start:]))
    return buffer
