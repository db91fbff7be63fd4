"""Many closed loops of one composition in one compiled call a thread, the runs spread over the cores.

:func:`simulate_batch` composes the run's loop once (:func:`dualmm.loop.compose.compose`, with every
perturbation some run uses) and generates a second module whose ``run`` calls that composed loop once
per run of one host thread's share; the block's runs are spread over ``threads`` host threads
(``run`` releases the GIL)::

    run(t, threads, n, rows, q0s, HD, …, table, codes, reached, keep…, <shared>, <per-run arguments>)
        Q, V, H, P = the thread's series (K, ·)               allocated once per thread: O(threads · K)
        the loop's state (qp: v(k−1), ω_w(k−1), daqp's arrays) allocated once per thread
        for r in t, t + threads, …:                           the thread's runs, interleaved
          V, H, the loop's state ← 0; daqp's C structs over the thread's arrays, new per run
          the composed loop(0, K, progress, Q, V, H, HD, P, <its arguments; the run's own:
              rates W_r/T0, delay d_r, noise offsets σ_r ∘ N_r, stuck joint, actuator table,
              qp: the default limits' floats of the run's actuators>)
          table[r] = summarize_into(…)                       :mod:`dualmm.batch._kernels`
          the series of a kept run copied out (rows it did not reach: 0)

so a batched run computes exactly what :func:`dualmm.simulate` computes for the same parameters
(the same kernels, the same noise drawn on the host from ``default_rng(seed)``), and a run that
stops (a singular formation, a non-finite state) only ends its own row. The module is cached by
content like the composed loop (:mod:`dualmm.loop.generated`). Runs are grouped by period (each
group one composition, HD sampled once) and run in blocks (the noise offsets of a block drawn on the
host), so memory is O(N) for the table plus O(block · K) for the noise.
(The series reused from run to run on a thread: :mod:`dualmm.batch.source`.)

A plain compiled function on host threads rather than ``numba.prange``: numba's parfor lowering
types and optimises the loop body a second time, 5 s of CPU per batch module on this machine
(measured: ``tests/test_batch.py -k actuated`` on an empty cache, 32.1 → 22.3 s CPU).

Covered: the formation task, a minimum-norm solver (min_norm, weighted), the damped solver or the qp
solver under the default limits (:mod:`dualmm.batch.qp`: one daqp workspace and one limit state per
run, in its thread), the ideal or the actuated plant, no refinement; each run's model
mismatch with a minimum-norm solver (:mod:`dualmm.batch.mismatch`, :mod:`dualmm.loop.mismatch`). A
qp solver whose residual damping is the period's default (κ = 0.5 s⁻¹ · T0, ``solver="qp"``) takes
each group's T0. A run the compiled loop hands to the host (code HOST at step k: daqp not optimal at
step 2 — the solver's retry, recovery, clipping — or no daqp C entry point) stops there and runs
again, whole, through :func:`dualmm.simulate` after its block (:mod:`dualmm.batch.host_runs`): its
row is simulate's by construction, ``host_step`` = k in the table (−1 for every other run;
``daqp_steps``: the steps daqp solved). None on the paper scenario nor on the too-fast line
(measured).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, cast

import numba
import numpy as np
import numpy.typing as npt

from ..control.controller import NumericalMethodsController
from ..core.checks import positive_finite
from ..core.lie import Integrator, integrate
from ..core.run_limits import check_run_size
from ..errors import InvalidParameterError
from ..limits import Limit, default_limits
from ..loop import generated
from ..loop.compose import ComposedSteps, composable, compose
from ..loop.host_stages import host_stages
from ..loop.mismatch import Mismatch, check_mismatch_run
from ..loop.perturbation import Perturbation
from ..loop.simulation import HALTED
from ..loop.stages import HOST, SERIES
from ..model.model_error import ModelError
from ..model.robot import Robot
from ..plants import ActuatedPlant, IdealPlant
from ..plants.actuated import saturation_table
from ..tasks import FormationTask, check_angles
from ..trajectories import Trajectory
from . import qp
from ._kernels import columns
from .columns import parameter_columns, summary_columns
from .host_runs import rerun, run_actuators, summarize_result
from .mismatch import check_mismatch_columns, mismatch_columns
from .result import BatchResult
from .source import _SUPPORTED, PER_RUN, STATE, batch_source
from .variations import Variations

__all__ = ["PER_RUN", "STATE", "batch_source", "simulate_batch"]

FloatArray = npt.NDArray[np.float64]

BLOCK_BYTES = 64e6
"""The noise offsets of a block of runs, at most [bytes]."""


def simulate_batch(
    robot: Robot,
    controller: NumericalMethodsController,
    trajectory: Trajectory,
    variations: Variations | Mapping[str, Any],
    *,
    runs: int | None = None,
    duration: float | None = None,
    q0: npt.ArrayLike | None = None,
    plant: str = "actuated",
    angles: str = "spherical",
    integrator: Integrator = "lie",
    keep: Sequence[int] = (),
    threads: int | None = None,
) -> BatchResult:
    """N closed loops of the formation task (Eq. (10), the controller's solver) on ``plant``
    ("actuated" or "ideal"), each run with its row of ``variations`` (a :class:`Variations`, or a
    mapping of its columns for :meth:`Variations.of`, with ``runs`` runs; gains and period default
    to the controller's), spread over ``threads`` host threads (default
    ``numba.get_num_threads()``: every core).

    Run r equals ``simulate(robot, NumericalMethodsController(T0_r, W_r, solver), trajectory,
    q0=q0 ⊕ δ_r, plant=…, noise=σ_r, seed=seed_r, delay_steps=d_r, stuck_joint=i_r,
    model_error=variations.model_error(r, robot))`` (actuated plant with the run's actuators; with qp,
    the default limits of the robot with the run's actuators, and ``solver="qp"``'s κ = 0.5 s⁻¹ · T0_r
    when the controller's solver has its period's default) to the bit: the same composed loop, or
    ``simulate`` itself for a run the loop hands to the host. With a model mismatch
    (:mod:`dualmm.batch.mismatch`) the table's errors, ``converged`` and ``error_growth`` are the TRUE
    task error's (hd − h_true).

    Args:
        robot: the controller's robot (:func:`dualmm.load_robot`).
        controller: its solver, gains and period the runs' defaults (no refinement).
        trajectory: hd(t), a formation trajectory (dim 6).
        variations: the runs' rows (above).
        runs: with a mapping of columns, the number of runs (default 1).
        duration: simulated time of each run [s] (default: the trajectory's).
        q0: (nq,) the nominal start configuration, each run's ``δ_r`` added on the manifold (default:
            the robot's home).
        plant: "actuated" (the default, the CLI's) or "ideal".
        angles: the formation's angles, "spherical" or "paper" (Eq. (4)).
        integrator: the plants' state update, "lie" (exact on SE(2)) or "euler" (Eq. (5)).
        keep: the runs whose full series (t, q, v, h, hd, e) the result keeps.
        threads: host threads, 1 to every core (default: every core).

    Returns:
        The :class:`~dualmm.batch.result.BatchResult`.

    Raises:
        InvalidParameterError: a run the composed loop does not cover (refinement, another task,
            solver or plant, qp under limits of another layout than the nominal run's), variations
            out of range, keep indices out of range.
    """
    if not isinstance(robot, Robot):
        raise InvalidParameterError(f"robot must be a dualmm Robot; got {robot!r}")
    if not isinstance(controller, NumericalMethodsController):
        raise InvalidParameterError(f"controller must be a NumericalMethodsController; got {controller!r}")
    if not isinstance(trajectory, Trajectory) or trajectory.dim != 6:
        raise InvalidParameterError(f"trajectory must be a formation Trajectory (dim 6); got {trajectory!r}")
    task = FormationTask(robot, check_angles(angles))
    if not isinstance(variations, Variations):
        columns_given = dict(variations)
        columns_given.setdefault("gains", controller.gains_for(task.dim))
        columns_given.setdefault("period", controller.period)
        variations = Variations.of(1 if runs is None else runs, dim=task.dim, nv=robot.nv, **columns_given)
    n = variations.runs
    keep = [int(index) for index in keep]
    if any(not 0 <= index < n for index in keep) or len(set(keep)) != len(keep):
        raise InvalidParameterError(f"keep must be distinct run indices in [0, {n}); got {keep!r}")
    duration = positive_finite("duration", trajectory.duration if duration is None else duration)
    q0 = robot.check_configuration(robot.home if q0 is None else q0).copy()
    plants: dict[str, type[ActuatedPlant | IdealPlant]] = {"actuated": ActuatedPlant, "ideal": IdealPlant}
    if plant not in plants:
        raise InvalidParameterError(f"plant must be 'actuated' or 'ideal'; got {plant!r}")
    limits = default_limits(robot) if controller.uses_limits else None
    plan = composable(task, controller, plants[plant](integrator), limits, robot.nv)
    if plan is None or controller.refinement.iterations:
        raise InvalidParameterError(
            "simulate_batch runs the composed loop of a minimum-norm solver (min_norm, weighted), "
            f"the damped or the qp solver under the default limits, without refinement; got {controller!r}"
        )
    if variations.varies_model:  # refused as simulate(model_error=) refuses it
        check_mismatch_run(robot, controller, plan, "compiled")
    cores = _cores()
    if threads is not None:
        if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= cores:
            raise InvalidParameterError(f"threads must be an integer in [1, {cores}]; got {threads!r}")
    used_threads = numba.get_num_threads() if threads is None else threads
    result_columns = parameter_columns(variations, task.labels, robot)
    check_mismatch_columns(robot, variations)
    table = np.full((n, columns(task.dim)), np.nan)
    codes, reached = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    daqp_steps, host_step = np.zeros(n, dtype=np.int64), np.full(n, -1, dtype=np.int64)
    series: dict[int, dict[str, FloatArray]] = {}
    start = time.perf_counter()
    compile_seconds = [0.0]  # the first call's compilation or cache load, left out of wall_time
    for period in np.unique(variations.period):
        group = np.flatnonzero(variations.period == period)
        series.update(
            _group(robot, controller, trajectory, task, variations, group, float(period), duration, q0,
                   plants[plant](integrator), integrator, keep, table, codes, reached,
                   compile_seconds, used_threads, limits, daqp_steps, host_step, (plant, angles))
        )  # fmt: skip
    wall_time = time.perf_counter() - start - compile_seconds[0]
    result_columns.update(summary_columns(table, codes, reached, task.labels))
    result_columns.update(daqp_steps=daqp_steps, host_step=host_step)  # 0 and −1 without qp
    return BatchResult(result_columns, series, int(reached.sum()), wall_time, threads=used_threads)


def _cores() -> int:
    """The most threads a batch may use: numba's ``NUMBA_NUM_THREADS`` (every core unless set)."""
    cores: int = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    return cores


_POOL: dict[int, ThreadPoolExecutor] = {}
"""The process's host threads for the batches, by process id (a forked child makes its own)."""


def _spread(run: Callable[..., int], threads: int, call: tuple[Any, ...]) -> None:
    """A block's runs over ``threads`` host threads: ``run(thread, threads, n, …)`` for each thread
    on the process's pool (the compiled call releases the GIL; the pool is kept, so a small block
    does not pay for starting threads), or here when one thread or one run is enough."""
    threads = max(1, min(threads, int(call[0])))
    if threads == 1:
        run(0, 1, *call)
        return
    pool = _POOL.get(os.getpid())
    if pool is None:
        pool = _POOL[os.getpid()] = ThreadPoolExecutor(_cores(), thread_name_prefix="dualmm-batch")
    for done in [pool.submit(run, thread, threads, *call) for thread in range(threads)]:
        done.result()  # every thread's share finished (its error, if any, raised here)


def _group(
    robot: Robot,
    controller: NumericalMethodsController,
    trajectory: Trajectory,
    task: FormationTask,
    variations: Variations,
    group: npt.NDArray[np.int64],
    period: float,
    duration: float,
    q0: FloatArray,
    plant: ActuatedPlant | IdealPlant,
    integrator: Integrator,
    keep: list[int],
    table: FloatArray,
    codes: npt.NDArray[np.int64],
    reached: npt.NDArray[np.int64],
    compile_seconds: list[float],
    threads: int,
    limits: list[Limit] | None = None,
    daqp_steps: npt.NDArray[np.int64] | None = None,
    host_step: npt.NDArray[np.int64] | None = None,
    names_of_run: tuple[str, str] = ("actuated", "spherical"),
) -> dict[int, dict[str, FloatArray]]:
    """The runs ``group`` (one period): one composition, blocks of runs, the kept series; the time
    the batched loop's compilation (or cache load) took is added to ``compile_seconds[0]``. A run
    the compiled loop hands to the host (HOST at step k: ``host_step``) runs again through
    ``simulate`` (:mod:`dualmm.batch.host_runs`); ``names_of_run``: the plant's and angles' names."""
    rows = check_run_size(duration, period, robot.nq, robot.nv, task.dim)
    dim, nv = task.dim, robot.nv
    noisy = bool(np.any(variations.noise[group] > 0.0))
    delay = int(variations.delay_steps[group].max())
    stuck = bool(np.any(variations.stuck_index[group] >= 0))
    perturbation = Perturbation(
        np.zeros((rows, dim)) if noisy else None, delay, 0 if stuck else None,
        np.zeros((rows, nv)) if delay else None, integrator == "euler",
    )  # fmt: skip
    mismatch = None  # the template run's (nominal) arrays; each run's own from _per_run
    if variations.varies_model:
        mismatch = Mismatch.of(robot, ModelError.nominal(robot), rows, dim)
    group_controller = NumericalMethodsController(
        period, controller.gains, solver=qp.solver_for_period(controller, period)
    )
    composed = _compose(
        robot,
        group_controller,
        trajectory,
        task,
        plant,
        period,
        rows,
        q0,
        integrator,
        perturbation,
        mismatch,
        limits,
    )
    arguments = dict(zip(composed.names, composed.arguments, strict=True))
    names = composed.names
    unknown = [name for name in names if name not in _SUPPORTED and _written(name) and not qp.is_state(name)]
    if unknown:  # pragma: no cover - a stage that writes an argument the batch does not know
        raise InvalidParameterError(f"simulate_batch cannot give each run its own {unknown}")
    loop = generated.load(
        batch_source(cast(generated.GeneratedLoop, composed.loop).module.__name__, names),
        ("dualmm.batch._kernels",),
    )
    lower, upper, max_speed = robot.joint_limits()
    wheel_matrix = np.zeros((0, 3)) if robot.base is None else np.array(robot.base.matrix, dtype=np.float64)
    max_wheel = math.inf if robot.base is None else float(robot.base.max_wheel_speed)
    HD = arguments["HD"]
    joint_q = robot.joint_q_indices.astype(np.int64)
    angle_rows = np.array(task.angle_rows, dtype=np.int64)
    kept = [index for index in keep if index in set(group.tolist())]
    keep_Q, keep_V = np.zeros((len(kept), rows, robot.nq)), np.zeros((len(kept), rows, nv))
    keep_H = np.zeros((len(kept), rows, dim))
    keep_true: tuple[FloatArray, ...] = () if mismatch is None else (np.zeros((len(kept), rows, dim)),)
    block = max(1, min(len(group), int(BLOCK_BYTES / (8.0 * rows * dim)) if noisy else 4096))
    shared = [
        arguments[n] for n in names if n not in SERIES and n not in PER_RUN and not qp.is_state(n, STATE)
    ]
    template = [arguments[name] for name in names if qp.is_state(name, STATE)]
    for first in range(0, len(group), block):
        runs = group[first : first + block]
        per_run = _per_run(robot, variations, runs, names, arguments, rows, period)
        q0s = np.broadcast_to(q0, (len(runs), q0.shape[0])).copy()
        for i in np.flatnonzero(np.any(variations.offset[runs] != 0.0, axis=1)).tolist():
            q0s[i] = integrate(robot.model, q0, variations.offset[runs[i]], 1.0, "lie")
        keep_slot = np.array([kept.index(r) if r in kept else -1 for r in runs.tolist()], dtype=np.int64)
        block_table = np.empty((len(runs), table.shape[1]))
        block_codes, block_reached = np.zeros(len(runs), np.int64), np.zeros(len(runs), np.int64)
        block_daqp = np.zeros(len(runs), np.int64)
        call = (
            len(runs), rows, q0s, HD, angle_rows, variations.gains[runs],
            joint_q, lower, upper, max_speed, wheel_matrix, max_wheel, block_table, block_codes,
            block_reached, block_daqp, keep_slot, keep_Q, keep_V, keep_H, *keep_true, *shared, *per_run,
            *template,
        )  # fmt: skip
        if not loop.compiled:  # compiled (or loaded) on a block of no runs: not the engine's time
            started = time.perf_counter()
            generated.first_call(loop, (0, 1, 0, *call[1:]))
            compile_seconds[0] += time.perf_counter() - started
        _spread(loop.run, threads, call)
        table[runs], codes[runs], reached[runs] = block_table, block_codes, block_reached
        if daqp_steps is not None:
            daqp_steps[runs] = block_daqp
        for i in np.flatnonzero(block_codes == HOST).tolist():  # the host's step: the run again, whole
            run = int(runs[i])
            if host_step is not None:
                host_step[run] = block_reached[i]
            result = rerun(
                robot, run_actuators(robot, variations, run), group_controller, trajectory, variations, run,
                q0s[i], duration, names_of_run[0], integrator, names_of_run[1],
            )  # fmt: skip
            codes[run], reached[run] = summarize_result(
                result, variations.gains[run], angle_rows, joint_q, (lower, upper, max_speed),
                wheel_matrix, max_wheel, table[run],
            )  # fmt: skip
            if daqp_steps is not None:
                daqp_steps[run] = int(np.sum(result.solver_status == "constrained"))
            if run in kept:
                slot = kept.index(run)
                keep_Q[slot], keep_V[slot], keep_H[slot] = 0.0, 0.0, 0.0
                keep_Q[slot, : len(result.t)] = result.q
                keep_V[slot, : len(result.t)] = result.v
                keep_H[slot, : len(result.t)] = result.h
    t = np.arange(rows, dtype=np.float64) * period
    kept_series = {
        run: {
            "t": t, "q": keep_Q[slot], "v": keep_V[slot], "h": keep_H[slot], "hd": HD[:rows],
            "e": task.difference(HD[:rows], keep_H[slot]),
        }
        for slot, run in enumerate(kept)
    }  # fmt: skip
    for slot, run in enumerate(kept if keep_true else []):  # the true task value beside the believed
        kept_series[run].update(
            h_true=keep_true[0][slot], e_true=task.difference(HD[:rows], keep_true[0][slot])
        )
    return kept_series


def _written(name: str) -> bool:
    """Whether a composed loop's argument may be one its stages write (limits', qp and collision
    state): the batch must know it (:data:`STATE`, or read only: :data:`dualmm.batch.qp.SHARED`)."""
    return name.startswith(("limit_", "qp_", "solver_codes"))


def _compose(
    robot: Robot,
    controller: NumericalMethodsController,
    trajectory: Trajectory,
    task: FormationTask,
    plant: ActuatedPlant | IdealPlant,
    period: float,
    rows: int,
    q0: FloatArray,
    integrator: Integrator,
    perturbation: Perturbation,
    mismatch: Mismatch | None,
    limits: list[Limit] | None = None,
) -> ComposedSteps:
    """The composed loop of the group's template run (``controller``: the group's; every
    perturbation used; the qp solver's under ``limits``, the default limits of the robot; the
    mismatch stages when some run has a model error)."""
    group_controller = controller
    Q, V, H = np.empty((rows, robot.nq)), np.zeros((rows, robot.nv)), np.empty((rows, task.dim))
    HD, P = trajectory.sample(np.arange(rows + 1) * period), np.empty((rows, 7))
    Q[0] = q0
    plant.reset(robot, q0, period)
    statuses = np.full(rows, HALTED, dtype="<U16")
    host = host_stages(
        robot, task, group_controller, [] if limits is None else limits, plant, series=(Q, V, H, HD, P),
        statuses=statuses, period=period, integrator=integrator, perturbation=perturbation,
    )  # fmt: skip
    plan = composable(task, group_controller, plant, limits, robot.nv)
    composed = compose(
        robot=robot, task=task, controller=group_controller, plant=plant, options=plan,  # type: ignore[arg-type]
        series=(Q, V, H, HD, P), statuses=statuses, period=period, kinematics="compiled", host=host,
        perturbation=perturbation, mismatch=mismatch,
    )  # fmt: skip
    if not composed.compiled:  # pragma: no cover - kinematics="compiled" raises instead
        raise InvalidParameterError("simulate_batch needs the compiled kinematics")
    return composed


def _per_run(
    robot: Robot,
    variations: Variations,
    runs: npt.NDArray[np.int64],
    names: Sequence[str],
    arguments: dict[str, Any],
    rows: int,
    period: float,
) -> list[Any]:
    """The block's own arguments, stacked, in the order of ``names``."""
    values: dict[str, Any] = {
        "rates": variations.gains[runs] / period,
        "delay_steps": variations.delay_steps[runs],
        "stuck_index": variations.stuck_index[runs],
    }
    if "noise_offsets" in names:
        dim = variations.noise.shape[1]
        offsets = np.empty((len(runs), rows, dim))
        for i, r in enumerate(runs.tolist()):
            offsets[i] = variations.noise[r] * np.random.default_rng(variations.seed[r]).standard_normal(
                (rows, dim)
            )
        values["noise_offsets"] = offsets
    if "saturation" in names:
        nominal = arguments["saturation"]
        tables = np.broadcast_to(nominal, (len(runs), nominal.shape[0])).copy()
        if variations.varies_actuators:
            for i, r in enumerate(runs.tolist()):
                actuators = run_actuators(robot, variations, r)
                if actuators is not None:
                    tables[i] = saturation_table(robot, actuators)
        values["saturation"] = tables
    if "limit_floats" in names:  # the qp's limits: the run's joint acceleration limit
        values["limit_floats"] = qp.limit_floats(
            robot, runs.tolist(), lambda r: run_actuators(robot, variations, r), arguments
        )
    if "twist_factor" in names:
        values.update(mismatch_columns(robot, variations, runs, arguments["joints"].shape[0]))
    return [values[name] for name in names if name in PER_RUN]
