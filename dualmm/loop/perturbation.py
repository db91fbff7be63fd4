"""The run's perturbations (noise, measurement delay, a stuck joint), once, for both loops.

A :class:`Perturbation` is what the host stages (:mod:`dualmm.loop.host_stages`) and the
composed loop (:mod:`dualmm.loop.compose`) both read, so the two cannot disagree:

- **noise**: the measured task value is h_seen(k) = h(k − d) + n(k), n(k) = σ ∘ N(k), the (K, dim)
  offsets σ ∘ N drawn once on the host from ``numpy.random.default_rng(seed).standard_normal((K, dim))``
  (the same numbers, in the same order, as K draws of ``standard_normal(dim)``: numpy's Generator
  keeps no cached pair), row k read at step k;
- **delay** of d periods: the controller sees h(j), J(j) of step j = max(0, k − d) (a ring of the
  d + 1 last Jacobians in the compiled loop), and, with limits, computes them at the configuration
  predicted from q(j) by the commands sent since: q̂ = q(j) ⊕ T0 v_sent(j) ⊕ … ⊕ T0 v_sent(k − 1)
  (``V_sent`` (K, nv): the commands as the controller sent them, before a stuck joint or the
  actuators);
- **stuck joint** i: v_i ← 0 after the controller's command (a fault the controller does not know).

The composed stages (:func:`measurement_stages`, :func:`prediction_stage`, :func:`command_stage`)
rebind the loop's locals ``h`` and ``J_task`` (the task writes J(k) into the delay's ring, the law
and the solver read the measurement) and ``q`` (the limits read the prediction; the plant the true
state again): the stages of :mod:`dualmm.loop.stages` stay as they are. Under the refinement the
predictions start from the configuration seen, Q[j] (:func:`dualmm.loop.refine_stages.refinement`'s
``delayed``), as ``controller.step`` refines.

The ring's two bindings cost the delayed loop a few per cent (the task writing through a view that
changes every step); copying J(k) into the ring and J(j) out of it instead (two copies a step,
``J_task`` the one workspace) was measured faster on the ideal plant (1.03× against 1.15× the
loop without) but slower with noise, delay and a stuck joint on the actuated plant (1.28–1.35×
against 1.09–1.11×; ``benchmarks/composed_loop.py``'s run, load 3–4): kept as it is.
"""

from __future__ import annotations

import functools
import textwrap
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model.robot import Robot
from .stages import Stage

__all__ = ["Perturbation", "command_stage", "measurement_stages", "prediction_stage"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Perturbation:
    """The perturbations of one run, drawn and allocated once.

    Attributes:
        noise_offsets: (K, dim) σ ∘ N(k) added to the measured h at step k, or None.
        delay_steps: d, periods of measurement delay.
        stuck_index: the index into v forced to 0, or None.
        V_sent: (K, nv) the commands as sent when d > 0, else None: row k written at step k by
            the host stages and by a composed loop with the limits' prediction (the qp solver's),
            the one reader in a composed loop.
        predict_euler: the prediction under delay integrates the platform by Eq. (5) (the run's
            ``integrator="euler"``) instead of on SE(2).
    """

    noise_offsets: FloatArray | None
    delay_steps: int
    stuck_index: int | None
    V_sent: FloatArray | None
    predict_euler: bool

    @classmethod
    def of(
        cls,
        *,
        rows: int,
        dim: int,
        nv: int,
        noise_std: FloatArray | None,
        seed: int,
        delay_steps: int,
        stuck_index: int | None,
        predict_euler: bool,
    ) -> Perturbation:
        """The perturbation of a run of ``rows`` steps on a task of ``dim`` rows, nv velocities."""
        offsets = None
        if noise_std is not None:
            offsets = np.random.default_rng(seed).standard_normal((rows, dim))
            offsets *= noise_std  # in place: σ ∘ N, the same products without a second (K, dim) array
        V_sent = np.zeros((rows, nv)) if delay_steps else None
        return cls(offsets, int(delay_steps), stuck_index, V_sent, predict_euler)

    @property
    def active(self) -> bool:
        """Whether anything perturbs the run."""
        return self.noise_offsets is not None or bool(self.delay_steps) or self.stuck_index is not None


def measurement_stages(perturbation: Perturbation, dim: int, nv: int) -> tuple[list[Stage], list[Stage]]:
    """The stages (before the task, after it) of the measurement: after the task, ``h`` ← h(j) + n(k)
    (H[k] keeps the true h) and ``J_task`` ← J(j), j = max(0, k − d); both empty without noise or
    delay. Under a delay the d + 1 last Jacobians are a ring (d + 1, dim, nv): the stage before the
    task binds ``J_task`` to slot k mod (d + 1), so that the task writes J(k) there, and the stage
    after it binds ``J_task`` to slot j mod (d + 1), the one the law's solver reads: no copy of a
    Jacobian in a step. The slot is counted (``ring_slot``, from k_start mod (d + 1) at the call's
    start), not divided for: (k − d) mod (d + 1) = (k + 1) mod (d + 1)."""
    noise, d = perturbation.noise_offsets is not None, perturbation.delay_steps
    if not noise and not d:
        return [], []
    before: list[Stage] = []
    arguments: dict[str, object] = {}
    if d:
        J_ring = np.zeros((d + 1, dim, nv))
        arguments.update(delay_steps=d, J_ring=J_ring)
        before.append(
            Stage(
                "the delay's ring of Jacobians",
                (),
                {"delay_steps": d, "J_ring": J_ring},
                setup="""
                ring_slot = k_start % (delay_steps + 1)
                """,
                body="""
                J_task = J_ring[ring_slot]
                """,
            )
        )
        lines = [
            """
            seen = k - delay_steps if k >= delay_steps else 0
            ring_slot = ring_slot + 1 if ring_slot < delay_steps else 0  # (k + 1) mod (d + 1)
            J_task = J_ring[ring_slot if k >= delay_steps else 0]  # (k − d) mod (d + 1) = (k + 1) mod (d + 1)
            """,
            """
            for i in range(h_seen.shape[0]):
                h_seen[i] = H[seen, i] + noise_offsets[k, i]
            h = h_seen
            """
            if noise
            else """
            h = H[seen]
            """,
        ]
    else:
        lines = [
            """
            for i in range(h_seen.shape[0]):
                h_seen[i] = h[i] + noise_offsets[k, i]
            h = h_seen
            """
        ]
    if noise:
        arguments["noise_offsets"] = perturbation.noise_offsets
    after = Stage(
        "measurement (noise, delay)",
        (),
        arguments,
        setup="""
        h_seen = np.empty(H.shape[1])
        """
        if noise
        else "",
        body="".join(_dedent(line) for line in lines),
    )
    return before, [after]


def prediction_stage(perturbation: Perturbation, robot: Robot, period: float) -> Stage | None:
    """Before the limits, under a delay: ``q`` ← q̂, q(j) integrated by the commands sent since
    (:func:`dualmm.core.lie.integrate_into`); None without a delay."""
    if not perturbation.delay_steps:
        return None
    return Stage(
        "prediction (the limits under a delay)",
        (("dualmm.core.compile", ("copy_into",)), ("dualmm.core.lie", ("integrate_into",))),
        {
            "delay_steps": perturbation.delay_steps,
            "V_sent": perturbation.V_sent,
            "predict_euler": perturbation.predict_euler,
            "integration_joints": robot.integration_joints,
            "period": period,
        },
        setup="""
        q_predicted = np.empty(Q.shape[1])
        q_scratch = np.empty(Q.shape[1])
        """,
        body="""
        if k > 0:
            seen = k - delay_steps if k >= delay_steps else 0
            copy_into(Q[seen], q_predicted)
            for j in range(seen, k):
                integrate_into(q_predicted, V_sent[j], period, predict_euler, integration_joints, q_scratch)
                copy_into(q_scratch, q_predicted)
            q = q_predicted
        """,
    )


def command_stage(perturbation: Perturbation, predicted: bool) -> Stage | None:
    """After the solver: with the limits' prediction under a delay (``predicted``), ``q`` ← Q[k] again
    and V_sent[k] ← v (the commands :func:`prediction_stage` integrates; nothing else in the loop
    reads them); then v_i ← 0 for a stuck joint i (i ≥ 0: a batch of runs passes −1 for the runs
    without); None when there is nothing to do."""
    lines = []
    arguments: dict[str, object] = {}
    if predicted and perturbation.delay_steps:
        lines.append(
            """
            q = Q[k]
            """
        )
    if predicted and perturbation.V_sent is not None:
        arguments["V_sent"] = perturbation.V_sent
        lines.append(
            """
            copy_into(v, V_sent[k])
            """
        )
    if perturbation.stuck_index is not None:
        arguments["stuck_index"] = perturbation.stuck_index
        lines.append(
            """
            if stuck_index >= 0:
                v[stuck_index] = 0.0
            """
        )
    if not lines:
        return None
    return Stage(
        "command (sent, stuck joint)",
        (("dualmm.core.compile", ("copy_into",)),),
        arguments,
        body="".join(_dedent(s) for s in lines),
    )


@functools.lru_cache(maxsize=64)
def _dedent(source: str) -> str:
    """``source`` dedented, one trailing newline (formatted once a source)."""
    return textwrap.dedent(source).strip("\n") + "\n"
