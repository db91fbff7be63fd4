"""A run whose plant moves another robot than the controller's model: the composed loop's stages.

With a :class:`~dualmm.model.model_error.ModelError` the composed loop (:mod:`dualmm.loop.compose`)
becomes, at step k on the true state q = Q[k]::

    state check     q finite, unit pairs
    true task       H_true[k] = h_true(q)              the TRUE robot's kinematics (joint origins,
                                                       tools; :mod:`dualmm.kinematics.true_model`)
                                                       and formation, Eq. (4)
    encoders        q ← q + δ_enc                      what the controller measures
    kinematics … solver                                the NOMINAL model at the measured q: H[k] is
                                                       the h the controller believes, e = hd − h its error
    plant           Q[k+1] = Q[k] ⊕ T0 [c ∘ v_p; v_j]  c = slip · wheel radius factor
                                                       (:mod:`dualmm.plants.slip`)

so the controller never sees the true robot, and the result records both: ``h``/``e`` (what the
controller believed) and ``extras["h_true"]``, ``extras["e_true"]`` = hd − h_true (the true task
error). A run's summary then reports the true error as ``final_error``/``max_error`` (the verdict's
``tracked`` reads it) and the believed one beside it (:meth:`dualmm.results.result.Result.summary`).

Covered: the composed loop of a minimum-norm solver (min_norm, weighted) without refinement, on
the ideal or the actuated plant, with noise, delay and a stuck joint; a run the loop of seams would
take part of (qp, damped, refined, Pinocchio's kinematics) is refused (:func:`check_mismatch`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control.controller import Controller, NumericalMethodsController
from ..errors import InvalidParameterError
from ..kinematics.compiled import KinematicsTable, compiled_kinematics_supports, kinematics_table
from ..kinematics.true_model import true_geometry
from ..model.model_error import ModelError
from ..model.robot import Robot
from ..tasks import Task
from .stages import Stage

__all__ = ["MISMATCH_ARGUMENTS", "Mismatch", "check_mismatch", "check_mismatch_run"]

FloatArray = npt.NDArray[np.float64]

MISMATCH_ARGUMENTS = ("true_geometry", "true_frame_geometry", "encoder_offsets", "twist_factor")
"""The loop's arguments a mismatched run has its own of (a batch stacks them per run)."""


@dataclass(frozen=True)
class Mismatch:
    """One run's model error as the composed loop's arrays.

    Attributes:
        error: the :class:`ModelError`.
        table: the nominal robot's compiled table (the tools as frames 0, 1).
        true_geometry, true_frame_geometry: the true robot's table arrays (njoints, 16), (k, 12).
        encoder_offsets: (nq,) δ_enc added to q on the joints' entries (0 elsewhere).
        twist_factor: (3,) c on the platform twist [u_l, u_m, ω].
        H_true: (K, dim) the true task value, row k written at step k.
    """

    error: ModelError
    table: KinematicsTable
    true_geometry: FloatArray
    true_frame_geometry: FloatArray
    encoder_offsets: FloatArray
    twist_factor: FloatArray
    H_true: FloatArray

    @classmethod
    def of(cls, robot: Robot, error: ModelError, rows: int, dim: int) -> Mismatch:
        """The arrays of ``error`` on ``robot`` for a run of ``rows`` steps of a ``dim``-row task."""
        table = kinematics_table(robot.model, robot.tool_frame_ids)
        geometry, frame_geometry = true_geometry(robot, table, error)
        offsets = np.zeros(robot.nq)
        offsets[robot.joint_q_indices] = error.encoder_offset
        return cls(
            error, table, geometry, frame_geometry, offsets, error.twist_factor.copy(), np.zeros((rows, dim))
        )

    def stages(self, stages: list[Stage]) -> list[Stage]:
        """``stages`` (a composed loop's, in order) with the true task after the state check, the
        encoders before the kinematics and the plant replaced by the slipping one (module docstring)."""
        names = [stage.name for stage in stages]
        if names[:2] != ["state check", "kinematics (compiled)"] or names[-1] not in _PLANTS:
            raise InvalidParameterError(
                f"a mismatched run composes the minimum-norm loop; got stages {names}"
            )
        convention = next(s.arguments["convention"] for s in stages if s.name == "formation task")
        return [
            stages[0],
            self._true_task(convention),
            self._encoders(),
            *stages[1:-1],
            _slipping(stages[-1], self.twist_factor),
        ]

    def _true_task(self, convention: int) -> Stage:
        joints, _, path, frame_joints, _ = self.table.arrays
        return Stage(
            "true task (the plant's robot)",
            (
                ("dualmm.core.compile", ("read_only",)),
                ("dualmm.kinematics.compiled", ("frames_into",)),
                ("dualmm.tasks._formation_kernels", ("formation_into",)),
            ),
            {
                "joints": joints,
                "path": path,
                "frame_joints": frame_joints,
                "true_geometry": self.true_geometry,
                "true_frame_geometry": self.true_frame_geometry,
                "convention": convention,
                "H_true": self.H_true,
            },
            setup="""
            true_placements = np.zeros((joints.shape[0], 12))
            p_true = np.empty((frame_joints.shape[0], 3))
            R_true = np.empty((frame_joints.shape[0], 3, 3))
            J_true = np.empty((frame_joints.shape[0], 6, nv))
            true_state = np.empty(6)
            true_grad = np.empty((3, 3))
            J_true_task = np.empty((6, nv))
            """,
            body="""
            frames_into(
                q, joints, true_geometry, path, frame_joints, true_frame_geometry, true_placements, p_true,
                R_true, J_true,
            )
            code, value = formation_into(
                read_only(p_true), read_only(J_true), convention, true_state, true_grad, H_true[k],
                J_true_task,
            )
            if code != 0:
                return k, SINGULAR_FORMATION, code, value
            """,
        )

    def _encoders(self) -> Stage:
        return Stage(
            "encoders (the measured q)",
            (),
            {"encoder_offsets": self.encoder_offsets},
            setup="""
            q_measured = np.empty(Q.shape[1])
            """,
            body="""
            for i in range(q.shape[0]):
                q_measured[i] = q[i] + encoder_offsets[i]
            q = q_measured
            """,
        )

    def records(self, task: Task, hd: FloatArray, rows: int) -> dict[str, FloatArray]:
        """``h_true`` (rows, dim) and ``e_true`` = hd − h_true (the task's difference, angles wrapped)."""
        h_true = np.array(self.H_true[:rows])
        return {"h_true": h_true, "e_true": task.difference(hd[:rows], h_true)}


_PLANTS = ("ideal plant", "actuated plant")


def _slipping(plant: Stage, twist_factor: FloatArray) -> Stage:
    """The plant stage ``plant`` (ideal or actuated) moving the platform by c ∘ v_p, from the true
    state Q[k] (:mod:`dualmm.plants.slip`); its arguments are ``plant``'s and ``twist_factor``."""
    arguments: dict[str, Any] = {**plant.arguments, "twist_factor": twist_factor}
    if plant.name == "ideal plant":
        return Stage(
            "ideal plant (true platform)",
            (("dualmm.plants.slip", ("slipping_integrate_into",)),),
            arguments,
            setup="""
            v_moved = np.empty(nv)
            """,
            body="""
            q = Q[k]
            if k + 1 < rows:
                slipping_integrate_into(
                    q, v, twist_factor, period, euler, integration_joints, v_moved, Q[k + 1]
                )
            """,
        )
    return Stage(
        "actuated plant (true platform)",
        (("dualmm.plants.slip", ("slipping_actuated_step_into",)),),
        arguments,
        setup="""
        v_rest = np.zeros(nv)
        v_moved = np.empty(nv)
        stopped = np.zeros(integration_joints.shape[1])
        """,
        body="""
        q = Q[k]
        if k + 1 < rows:
            V_command[k] = v
            previous = V[k - 1] if k > 0 else v_rest
            slipping_actuated_step_into(
                q, v, previous, saturation, integration_joints, period, euler, twist_factor, v_moved,
                Q[k + 1], stopped,
            )
        """,
    )


def check_mismatch(
    robot: Robot, error: Any, controller: Controller, plan: Any, kinematics: str
) -> ModelError:
    """``error`` if the run can take it: a :class:`ModelError` of ``robot``'s joints and tools, on
    the composed loop of a minimum-norm solver without refinement (``plan`` a
    :data:`~dualmm.loop.compose.MinimumNormPlan`) and the compiled kinematics.

    Raises:
        InvalidParameterError: another kind of error, one of another robot, or a run the composed
            loop does not take whole.
    """
    if not isinstance(error, ModelError):
        raise InvalidParameterError(
            f"model_error must be a dualmm.model.model_error.ModelError; got {error!r}"
        )
    if error.joint_names != tuple(robot.joint_names) or error.tool_names != tuple(map(str, robot.tools)):
        raise InvalidParameterError(
            f"model_error is of a robot with joints {list(error.joint_names)} and tools "
            f"{list(error.tool_names)}; this robot has {list(robot.joint_names)} and {list(robot.tools)}: "
            "build it with ModelError.of(robot, …)"
        )
    check_mismatch_run(robot, controller, plan, kinematics)
    return error


def check_mismatch_run(robot: Robot, controller: Controller, plan: Any, kinematics: str) -> None:
    """Refuse a run the mismatch stages do not model: one off the composed loop of a minimum-norm
    solver (``plan`` a :data:`~dualmm.loop.compose.MinimumNormPlan`) without refinement on the
    compiled kinematics (:func:`check_mismatch`'s run check; :func:`dualmm.simulate_batch`'s too).

    Raises:
        InvalidParameterError: naming the controller, its solver and the kinematics.
    """
    refined = isinstance(controller, NumericalMethodsController) and controller.refinement.iterations
    if (
        not isinstance(plan, tuple)
        or refined
        or kinematics == "pinocchio"
        or not compiled_kinematics_supports(robot.model)
    ):
        solver = getattr(getattr(controller, "solver", None), "name", None)
        raise InvalidParameterError(
            "model_error runs on the composed loop of a minimum-norm solver (min_norm, weighted) without "
            "refinement, on the ideal or actuated plant, with the compiled kinematics; got "
            f"solver {solver!r}, controller {controller!r}, kinematics={kinematics!r}"
        )
