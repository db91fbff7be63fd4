"""The platform servo's heading inside MuJoCo's step: a compiled control callback, no Python per substep.

The platform's x, y servos track world-frame targets, the commanded platform-frame [u_l, u_m]
turned by the current heading ψ at every MuJoCo step (Eq. (5)):

    u_x = cos ψ u_l − sin ψ u_m,    u_y = sin ψ u_l + cos ψ u_m,

written to both halves of each servo (the velocity actuator's u and the integrator's ∫u dt). This
is the one part of the PI servos that MuJoCo's affine actuators cannot hold (it is bilinear in ψ
and u), so it runs in MuJoCo's control callback ``mjcb_control``, which ``mj_step`` calls before
the actuation of every step: a numba ``cfunc``, so ``mj_step(model, data, nstep=N)`` runs the N
substeps of a control period in C.

The callback is process-global (MuJoCo's design) and reads everything from the stepped model's
own ``mjData.userdata`` (:data:`USERDATA`: a marker, an on/off flag, the command, the addresses),
so it serves every MuJoCo plant at once and leaves any other model alone. It reaches
``d->qpos``, ``d->ctrl`` and ``d->userdata`` through their byte offsets in the ``mjData`` struct,
found once per process by :func:`_field_offsets` from a live ``MjData`` (the offsets are
MuJoCo-version dependent, never hard-coded).
"""

from __future__ import annotations

import ctypes
import functools
import math
from typing import Any

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

from ..errors import SimulationError

__all__ = ["MARKER", "USERDATA", "install"]

MARKER = 1234567.891
"""``userdata[0]`` of a model the callback drives (any other model is left alone)."""

USERDATA = ("marker", "active", "u_l", "u_m", "yaw_qpos", "ctrl_vx", "ctrl_vy", "ctrl_ix", "ctrl_iy")
"""The callback's slots at the start of ``mjData.userdata``: the marker, 1 while a period runs (0:
leave ctrl as it is), the command [m/s], the yaw's qpos address and the ctrl ids of the x, y
velocity and integral actuators."""


def _doubles_at_typing(typingctx: Any, address: Any) -> Any:
    """A float64 pointer from an integer address (LLVM ``inttoptr``)."""
    signature = types.CPointer(types.float64)(address)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return signature, codegen


_doubles_at: Any = intrinsic(_doubles_at_typing)


def _field_offsets() -> tuple[int, int, int]:
    """Byte offsets of ``qpos``, ``ctrl`` and ``userdata`` in ``mjData``, from a probe model.

    In the probe every one of the three arrays is non-empty; a zero-size array of MuJoCo's buffer
    points where the next one starts, and ``buffer`` where ``qpos`` does, so a field is the last
    pointer-aligned word of the struct holding its array's address.

    Raises:
        SimulationError: this MuJoCo's ``mjData`` does not hold the three pointers where expected.
    """
    import mujoco

    probe = mujoco.MjModel.from_xml_string(
        "<mujoco><size nuserdata='1'/><worldbody><body><joint name='j' type='slide'/>"
        "<geom size='0.1'/></body></worldbody><actuator><motor joint='j'/>"
        "<general joint='j' dyntype='integrator'/></actuator></mujoco>"
    )
    data = mujoco.MjData(probe)
    targets = [int(array.ctypes.data) for array in (data.qpos, data.ctrl, data.userdata)]
    words = 512  # read the struct 4 KiB at a time (blocks overlap by a word), never far past the pointers
    last_hit: dict[int, int] = {}
    start = 0
    while start < (1 << 22):
        block = np.ctypeslib.as_array((ctypes.c_uint64 * words).from_address(data._address + 8 * start))
        for target in targets:
            hits = np.flatnonzero(block == target)
            if hits.size:
                last_hit[target] = 8 * (start + int(hits[-1]))
        if len(last_hit) == 3 and max(last_hit.values()) < 8 * (start + words - 1):
            break
        start += words - 1
    offsets = [last_hit.get(target, -1) for target in targets]
    if min(offsets) < 0 or not offsets[0] < offsets[1] < offsets[2]:
        raise SimulationError(
            f"this MuJoCo ({mujoco.__version__}) keeps mjData's qpos, ctrl, userdata where dualmm cannot "
            f"find them (offsets {offsets}); the MuJoCo plant needs a MuJoCo whose mjData has them in order"
        )
    return offsets[0], offsets[1], offsets[2]


@functools.cache
def _callback() -> Any:
    """The compiled ``mjcb_control`` (module docstring), compiled once per process."""
    qpos_word, ctrl_word, user_word = (offset // 8 for offset in _field_offsets())

    @numba.cfunc(types.void(types.uintp, types.CPointer(types.uintp)), error_model="numpy")
    def platform_servo(model: int, data: Any) -> None:  # pragma: no cover - runs inside MuJoCo
        user = _doubles_at(data[user_word])
        if user[0] != MARKER or user[1] == 0.0:
            return
        psi = _doubles_at(data[qpos_word])[int(user[4])]
        c, s = math.cos(psi), math.sin(psi)
        target_x = c * user[2] - s * user[3]
        target_y = s * user[2] + c * user[3]
        ctrl = _doubles_at(data[ctrl_word])
        ctrl[int(user[5])] = target_x
        ctrl[int(user[6])] = target_y
        ctrl[int(user[7])] = target_x
        ctrl[int(user[8])] = target_y

    return platform_servo


@functools.cache
def _callback_pointer() -> Any:
    """The compiled callback as one ctypes function pointer (what ``mujoco.get_mjcb_control`` returns
    once it is installed)."""
    return _callback().ctypes


def install() -> None:
    """Install the callback as MuJoCo's ``mjcb_control`` (idempotent).

    Raises:
        SimulationError: another control callback is installed (MuJoCo holds one per process).
    """
    import mujoco

    callback = _callback_pointer()
    current = mujoco.get_mjcb_control()
    if current is None:
        mujoco.set_mjcb_control(callback)
        return
    if current is not callback:
        raise SimulationError(
            "MuJoCo already has a control callback (mujoco.set_mjcb_control); the MuJoCo plant needs "
            "its own: clear it with mujoco.set_mjcb_control(None)"
        )
