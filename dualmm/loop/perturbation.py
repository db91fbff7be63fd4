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

The composed stages (:func:`measurement_stage`, :func:`prediction_stage`, :func:`command_stage`)
rebind the loop's locals ``h`` and ``J_task`` (the law and the solver read the measurement) and ``q``
(the limits read the prediction; the plant the true state again): the stages of
:mod:`dualmm.loop.stages` stay as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model.robot import Robot
from .stages import Stage

__all__ = ["Perturbation", "command_stage", "measurement_stage", "prediction_stage"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Perturbation:
    """The perturbations of one run, drawn and allocated once.

    Attributes:
        noise_offsets: (K, dim) σ ∘ N(k) added to the measured h at step k, or None.
        delay_steps: d, periods of measurement delay.
        stuck_index: the index into v forced to 0, or None.
        V_sent: (K, nv) the commands as sent (row k written at step k) when d > 0, else None.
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
            offsets = noise_std * np.random.default_rng(seed).standard_normal((rows, dim))
        V_sent = np.zeros((rows, nv)) if delay_steps else None
        return cls(offsets, int(delay_steps), stuck_index, V_sent, predict_euler)

    @property
    def active(self) -> bool:
        """Whether anything perturbs the run."""
        return self.noise_offsets is not None or bool(self.delay_steps) or self.stuck_index is not None


def measurement_stage(perturbation: Perturbation, dim: int, nv: int) -> Stage | None:
    """After the task: ``h`` ← h(j) + n(k) (a buffer; H[k] keeps the true h) and ``J_task`` ← J(j),
    j = max(0, k − d); None without noise or delay."""
    noise, d = perturbation.noise_offsets is not None, perturbation.delay_steps
    if not noise and not d:
        return None
    lines = []
    arguments: dict[str, object] = {}
    if d:
        arguments.update(delay_steps=d, J_ring=np.zeros((d + 1, dim, nv)))
        lines.append(
            """
            copy_matrix_into(J_task, J_ring[k % (delay_steps + 1)])
            seen = k - delay_steps if k >= delay_steps else 0
            if seen != k:
                copy_matrix_into(J_ring[seen % (delay_steps + 1)], J_task)
            copy_into(H[seen], h_seen)
            """
        )
    else:
        lines.append(
            """
            copy_into(h, h_seen)
            """
        )
    if noise:
        arguments["noise_offsets"] = perturbation.noise_offsets
        lines.append(
            """
            for i in range(h_seen.shape[0]):
                h_seen[i] = h_seen[i] + noise_offsets[k, i]
            """
        )
    lines.append(
        """
        h = h_seen
        """
    )
    return Stage(
        "measurement (noise, delay)",
        (("dualmm.core.compile", ("copy_into", "copy_matrix_into")),),
        arguments,
        setup="""
        h_seen = np.empty(H.shape[1])
        """,
        body="".join(_dedent(line) for line in lines),
    )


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
    """After the solver: ``q`` ← Q[k] again (``predicted``), V_sent[k] ← v, then v_i ← 0 for a
    stuck joint i (i ≥ 0: a batch of runs passes −1 for the runs without); None when there is
    nothing to do."""
    lines = []
    arguments: dict[str, object] = {}
    if predicted and perturbation.delay_steps:
        lines.append(
            """
            q = Q[k]
            """
        )
    if perturbation.V_sent is not None:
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


def _dedent(source: str) -> str:
    import textwrap

    return textwrap.dedent(source).strip("\n") + "\n"
