"""The generated module of a batch: ``run`` calls the composed loop once per run of a block, its
runs spread over the threads (:func:`batch_source`; :mod:`dualmm.batch.engine` loads and calls it).

The series and the loop's state are reused from run to run on a thread, not allocated per run: a
process with glibc's ``MALLOC_TRIM_THRESHOLD_`` set low (a Dask worker's nanny sets 65536) returns
freed memory to the system at once, so a new run's arrays page-faulted in again (measured: the same
block took 12 % more thread CPU in a Dask worker than in the client with per-run arrays; the same
with reuse).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..loop.mismatch import MISMATCH_ARGUMENTS
from ..loop.stages import CONSTRAINED, SERIES
from . import qp

__all__ = ["PER_RUN", "STATE", "batch_source"]

PER_RUN = (
    "rates",
    "delay_steps",
    "noise_offsets",
    "stuck_index",
    "saturation",
    *MISMATCH_ARGUMENTS,
    *qp.PER_RUN,
)
"""The composed loop's arguments that a run of a batch has its own of (stacked on a leading axis)."""

STATE = ("V_command", "J_ring", "V_sent", "H_true", *qp.STATE)
"""The composed loop's arguments it writes: allocated per run, like the template's (the qp's daqp
structs built over the run's own arrays, :mod:`dualmm.batch.qp`)."""

_SUPPORTED = {*SERIES, *PER_RUN, *STATE, *qp.SHARED}


def batch_source(single: str, names: Sequence[str]) -> str:
    """The module of the batched ``run`` over the composed loop module ``single`` whose ``run``
    takes ``names`` after (k_start, k_stop). On the actuated plant a completed run's last row of V
    is what the actuators apply over one more period from the final state (the command computed
    there after V[K − 2]; the state reached not kept), as :func:`dualmm.simulate` records it."""
    loop_names = [name for name in names if name not in SERIES]
    shared = [name for name in loop_names if name not in PER_RUN and not qp.is_state(name, STATE)]
    per_run = [name for name in loop_names if name in PER_RUN]
    state = [name for name in loop_names if qp.is_state(name, STATE)]
    parameters = [f"s_{n}" for n in shared] + [f"b_{n}" for n in per_run] + [f"t_{n}" for n in state]
    allocated = [n for n in state if n != "qp_buffer"]
    allocations = "".join(f"    r_{n} = np.zeros_like(t_{n})\n" for n in allocated)
    cleared = "".join(f"            r_{n}.fill(0)\n" for n in allocated)
    workspace_import, workspace = qp.workspace_lines(names, " " * 8)
    counted = ""
    if "solver_codes" in loop_names:  # the steps daqp solved (the bounds active)
        counted = f"        daqp_steps[r] = np.sum(r_solver_codes[:done] == {CONSTRAINED})\n"
    passed = {**{n: f"s_{n}" for n in shared}, **{n: f"b_{n}[r]" for n in per_run}}
    passed.update({n: f"r_{n}" for n in state})
    call = ", ".join(["progress", "Q", "V", "H", "HD", "P", *(passed[n] for n in loop_names)])
    mismatched = "H_true" in state  # a model mismatch: the true task value summarized and kept
    summarized = "r_H_true" if mismatched else "H"
    keep_true = ", keep_H_true" if mismatched else ""
    kept_true = "            copy_matrix_into(r_H_true, keep_H_true[slot])\n" if mismatched else ""
    applied_at_end = ""
    if "saturation" in loop_names:  # the actuated plant: v's last row applied, as simulate records it
        joints, saturation, period = (passed[n] for n in ("integration_joints", "saturation", "period"))
        applied_at_end = f"""        if done == rows and rows > 1:
            joints, saturation, period = {joints}, {saturation}, {period}
            last, q_end, stopped_end = V[rows - 1].copy(), np.empty(nq), np.zeros(joints.shape[1])
            actuated_step_into(
                Q[rows - 1], last, V[rows - 2], saturation, joints, period, {passed["euler"]}, q_end,
                stopped_end,
            )
            copy_into(last, V[rows - 1])
"""
    return f'''"""A batch of composed loops of dualmm (dualmm.batch.engine), generated; do not edit."""

import numba
import numpy as np

from dualmm.batch._kernels import summarize_into
from dualmm.core.compile import copy_into, copy_matrix_into
from dualmm.plants.actuated import actuated_step_into
{workspace_import}from {single} import run as single_run


@numba.njit(cache=True, nogil=True, error_model="numpy")
def run(
    thread, threads, n, rows, q0s, HD, angle_rows, gains, joint_q, lower, upper, max_speed, wheel_matrix,
    max_wheel_speed, table, codes, reached, daqp_steps, keep_slot, keep_Q, keep_V, keep_H{keep_true},
    {", ".join(parameters)}
):
    """Runs thread, thread + threads, … < n of the block (one host thread's share, the GIL released:
    :mod:`dualmm.batch.engine` calls it on ``threads`` threads); their summaries into table, their
    codes, steps done and steps daqp solved. The thread's series and loop state are allocated once."""
    nq, dim = q0s.shape[1], HD.shape[1]
    nv = joint_q.shape[0] + 3
    first = np.int64(0)  # k_start an int64 as simulate passes it, not Literal[int](0): one specialization
    Q = np.empty((rows, nq))
    V = np.zeros((rows, nv))
    H = np.zeros((rows, dim))
    P = np.empty((rows, 7))
    progress = np.zeros(1, dtype=np.int64)
{allocations}    for r in range(thread, n, threads):
        if r > thread:  # what the run before on this thread left: zeros, as a new run's arrays
            V.fill(0.0)
            H.fill(0.0)
            progress[0] = 0
{cleared}{workspace}        copy_into(q0s[r], Q[0])
        _, code, _, _ = single_run(first, rows, {call})
        done = progress[0]
        codes[r] = code
        reached[r] = done
{counted}{applied_at_end}        summarize_into(
            done, Q, V, {summarized}, HD, angle_rows, gains[r], joint_q, lower, upper, max_speed,
            wheel_matrix, max_wheel_speed, table[r],
        )
        slot = keep_slot[r]
        if slot >= 0:
            copy_matrix_into(Q, keep_Q[slot])
            keep_Q[slot, done + 1 :] = 0.0  # rows the run did not reach: not another run's
            copy_matrix_into(V, keep_V[slot])
            copy_matrix_into(H, keep_H[slot])
{kept_true}    return 0
'''
