"""The actuated plant: the command goes through what the robot's motors do before the robot moves."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled
from ..core.lie import check_integrator, integrate_into
from .plant import Plant

if TYPE_CHECKING:
    from ..model.actuators import Actuators
    from ..model.robot import Robot

__all__ = ["ActuatedPlant", "actuate_into", "actuated_step_into", "saturation_table", "stop_at_limits"]


class ActuatedPlant(Plant):
    """The robot's actuators between the controller and the motion: speed and acceleration
    saturation, first-order speed lags and the joints' position stops.

    Each period, from the command v_c(k) and the velocity v(k−1) applied over the previous period
    (0 before the run):

    1. Speed saturation of the reference. Each joint: clip(q̇_c, −q̇_max, q̇_max) (the URDF's
       limits). The platform twist v_p = [u_l, u_m, ω] is scaled by the largest s ∈ (0, 1] with
       every mecanum wheel speed |M s v_p| ≤ ω_w,max and |s v_p| ≤ the platform speed limits,
       so that its direction is kept, as a wheel controller does.
    2. First-order lag (``robot.actuators``' time constants τ, where τ > 0): τ v̇ + v = v_ref
       sampled at T0, v ← v(k−1) + (1 − e^(−T0/τ)) (v_ref − v(k−1)), the speed reached at the
       end of the period held over it; one τ for the four wheels, applied to the twist.
    3. Acceleration saturation (``robot.actuators``' limits): each joint's change clipped to
       |q̇ − q̇(k−1)| ≤ a T0; the twist's change Δv_p scaled (direction kept) so that every
       wheel's change |M Δv_p| ≤ a_w T0.
    4. Position stops: a bounded joint that would pass q_max (q_min) within the period moves
       only to it, q̇ = max(0, (q_max − q)/T0), and ends exactly there; at or beyond its stop,
       its velocity into the stop is zero. A stop is a hard stop: it may break step 3.

    Steps 2–3 keep the speeds within their limits (each is a convex combination of speeds that
    are). The robot then moves by v(k) over the period (:func:`~dualmm.core.lie.integrate_into`,
    the bits of ``pinocchio.integrate``). Where nothing saturates v(k) = v_c(k) exactly, so on a
    run that reaches no limit this plant and :class:`~dualmm.plants.IdealPlant` give the same result
    bit for bit.

    :meth:`records` gives ``v_command`` (K, nv), the commands received (row k the command of
    period k; the loop fills the last row, a state without a period, with the command computed
    there), while the result's ``v`` holds the applied velocities.

    Steps 1–4 are one compiled call, :func:`actuate_into`, on the table :attr:`saturation`; the
    composed loop (:mod:`dualmm.loop.compose`) makes the same call inside its step and hands
    the commands it received to :meth:`record_commands`.

    Args:
        integrator: ``"lie"`` (``pinocchio.integrate``, exact on SE(2)) or ``"euler"``.

    Attributes:
        saturation: after :meth:`reset`, the robot's limits and time constants as the table of
            :func:`actuate_into` (its layout beside it).
        joint_q_indices: after :meth:`reset`, (nv − 3,) each one-DOF joint's index into q.

    Raises:
        InvalidParameterError: an unknown integrator.
    """

    def __init__(self, integrator: str = "lie") -> None:
        self.integrator = check_integrator("integrator", integrator)
        self._commands: list[npt.NDArray[np.float64]] = []
        self._compiled_commands: npt.NDArray[np.float64] | None = None

    def reset(self, robot: Robot, q0: npt.NDArray[np.float64], period: float) -> None:
        """Read the robot's limits and actuators; v(−1) = 0."""
        super().reset(robot, q0, period)
        nv = robot.nv
        self.saturation = saturation_table(robot)
        self.joint_q_indices = robot.joint_q_indices.astype(np.int64)
        self._previous = np.zeros(nv)
        self._commands = []
        self._compiled_commands = None

    def step(
        self, q: npt.NDArray[np.float64], v_command: npt.NDArray[np.float64], period: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(q ⊕ T0 v, v) with v the command after steps 1–4 of the class docstring: the composed
        loop's plant kernel (:func:`actuated_step_into`, its integration the compiled twin of
        ``pinocchio.integrate``, the same bits), so that a step of the seams and of the loop are one
        computation, and a first run compiles it once."""
        q, v = self._copies(q, v_command)
        q_next, stopped = np.empty(q.shape[0]), np.empty(self.joint_q_indices.shape[0])
        actuated_step_into(
            q, v, self._previous, self.saturation, self.robot.integration_joints, float(period),
            self.integrator == "euler", q_next, stopped,
        )  # fmt: skip
        self._previous = v
        self._commands.append(np.array(v_command, dtype=np.float64))
        return q_next, v.copy()

    def continue_from(self, v_previous: npt.NDArray[np.float64]) -> None:
        """v(k−1) = ``v_previous`` (nv,) for the next :meth:`step`: a compiled loop applied the
        periods before it (:mod:`dualmm.loop.compose`, which hands a rare step to the seams)."""
        self._previous = np.array(v_previous, dtype=np.float64)

    @property
    def last_command(self) -> npt.NDArray[np.float64]:
        """(nv,) the command the last :meth:`step` received."""
        return self._commands[-1]

    def record_commands(self, commands: npt.NDArray[np.float64]) -> None:
        """The commands (n, nv) of the n periods a compiled loop ran in place of :meth:`step`
        (:mod:`dualmm.loop.compose`, the same arithmetic), for :meth:`records`."""
        self._compiled_commands = commands

    def records(self) -> dict[str, npt.NDArray[np.float64]]:
        """``v_command`` (K, nv): the commands received, and a last row of zeros for the loop to fill."""
        nv = self._previous.shape[0]
        if self._compiled_commands is not None:
            return {"v_command": np.concatenate([self._compiled_commands, np.zeros((1, nv))])}
        return {"v_command": np.array([*self._commands, np.zeros(nv)]).reshape(-1, nv)}

    def __repr__(self) -> str:
        return f"ActuatedPlant(integrator={self.integrator!r})"


def saturation_table(robot: Robot, actuators: Actuators | None = None) -> npt.NDArray[np.float64]:
    """The table of :func:`actuate_into` (its layout below) for ``robot``: its joint and wheel limits
    and the time constants and acceleration limits of ``actuators`` (the robot's own by default;
    another set models an actuator mismatch, e.g. a batch of runs with other lags)."""
    lower, upper, max_speed = robot.joint_limits()
    names = robot.joint_names
    actuators = robot.actuators if actuators is None else actuators
    wheel_matrix = np.zeros((0, 3)) if robot.base is None else np.array(robot.base.matrix)
    wheel_acceleration = actuators.wheel_acceleration
    return np.concatenate(
        [
            [
                math.inf if robot.base is None else float(robot.base.max_wheel_speed),
                math.inf if wheel_acceleration is None or robot.base is None else float(wheel_acceleration),
                wheel_matrix.shape[0],
            ],
            np.array(robot.platform_speed_limits, dtype=np.float64),
            np.full(3, np.inf),  # the platform's components: limited through the wheels
            max_speed,
            np.full(3, actuators.wheel_time_constant),
            actuators.joint_time_constants(names),
            np.full(3, np.inf),
            actuators.joint_accelerations(names),
            lower,  # ∓inf for continuous joints: never stopped
            upper,
            wheel_matrix.ravel(),
        ]
    )


# layout of ActuatedPlant.saturation, the table of actuate_into: [max wheel speed, wheel acceleration,
# number of wheels w, platform speed limits (3), speed limits (nv), time constants (nv),
# acceleration limits (nv), lower (nv − 3), upper (nv − 3), wheel matrix (w, 3)]; ∞ where unlimited
_MAX_WHEEL_SPEED, _WHEEL_ACCELERATION, _WHEELS, _PLATFORM_SPEED, _MAX_SPEED = 0, 1, 2, 3, 6


@compiled
def actuate_into(
    q: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
    previous: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    idx_q: npt.NDArray[np.int64],
    period: float,
    stopped: npt.NDArray[np.float64],
) -> None:
    """Steps 1–4 of :class:`ActuatedPlant` on the command v (nv,) in place, at q (nq,) after the
    applied velocity ``previous`` (nv,), with the robot's ``limits`` (:attr:`ActuatedPlant.saturation`)
    and its joints' indices into q ``idx_q`` (nv − 3,); ``stopped`` (nv − 3,), zeros on entry, is set
    to 1.0 for the joints whose step was clipped to a position limit. Components untouched where
    nothing saturates (no arithmetic on them)."""
    nv = v.shape[0]  # the table's sections by offset, no views (each view is reference counted)
    max_wheel_speed, wheel_acceleration = limits[_MAX_WHEEL_SPEED], limits[_WHEEL_ACCELERATION]
    max_speed, time_constant = _MAX_SPEED, _MAX_SPEED + nv  # offsets of the (nv,) sections
    acceleration, lower, upper = _MAX_SPEED + 2 * nv, _MAX_SPEED + 3 * nv, _MAX_SPEED + 4 * nv - 3
    wheels, wheel_matrix = int(limits[_WHEELS]), _MAX_SPEED + 5 * nv - 6  # (w, 3), row-major
    # 1. speed saturation: joints clipped, the twist scaled
    for i in range(3, nv):
        if v[i] > limits[max_speed + i]:
            v[i] = limits[max_speed + i]
        elif v[i] < -limits[max_speed + i]:
            v[i] = -limits[max_speed + i]
    scale = 1.0
    for i in range(3):
        if abs(v[i]) > limits[_PLATFORM_SPEED + i]:
            scale = min(scale, limits[_PLATFORM_SPEED + i] / abs(v[i]))
    for w in range(wheels):
        row = wheel_matrix + 3 * w
        speed = abs(limits[row] * v[0] + limits[row + 1] * v[1] + limits[row + 2] * v[2])
        if speed > max_wheel_speed:
            scale = min(scale, max_wheel_speed / speed)
    if scale < 1.0:
        for i in range(3):
            v[i] *= scale
    # 2. first-order lag, where τ > 0
    for i in range(nv):
        if limits[time_constant + i] > 0.0:
            v[i] = previous[i] + (1.0 - math.exp(-period / limits[time_constant + i])) * (v[i] - previous[i])
    # 3. acceleration saturation: joints clipped, the twist's change scaled
    for i in range(3, nv):
        step = limits[acceleration + i] * period
        if v[i] > previous[i] + step:
            v[i] = previous[i] + step
        elif v[i] < previous[i] - step:
            v[i] = previous[i] - step
    scale = 1.0
    wheel_step = wheel_acceleration * period
    for w in range(wheels):
        row = wheel_matrix + 3 * w
        change = abs(
            limits[row] * (v[0] - previous[0])
            + limits[row + 1] * (v[1] - previous[1])
            + limits[row + 2] * (v[2] - previous[2])
        )
        if change > wheel_step:
            scale = min(scale, wheel_step / change)
    if scale < 1.0:
        for i in range(3):
            v[i] = previous[i] + scale * (v[i] - previous[i])
    # 4. position stops
    for j in range(idx_q.shape[0]):
        i = 3 + j
        position = q[idx_q[j]]
        if v[i] > 0.0 and position + v[i] * period > limits[upper + j]:
            v[i] = max(0.0, (limits[upper + j] - position) / period)
            stopped[j] = 1.0 if v[i] > 0.0 else 0.0
        elif v[i] < 0.0 and position + v[i] * period < limits[lower + j]:
            v[i] = min(0.0, (limits[lower + j] - position) / period)
            stopped[j] = 1.0 if v[i] < 0.0 else 0.0


@compiled
def stop_at_limits(
    q_next: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    idx_q: npt.NDArray[np.int64],
    stopped: npt.NDArray[np.float64],
) -> None:
    """Step 4's end: each joint ``stopped`` by :func:`actuate_into` ends exactly on its limit in
    q_next (nq,) (no round-off past it), the upper one if it moved up (v > 0), else the lower."""
    nv = v.shape[0]
    lower, upper = _MAX_SPEED + 3 * nv, _MAX_SPEED + 4 * nv - 3  # offsets of the (nv − 3,) sections
    for j in range(idx_q.shape[0]):
        if stopped[j] != 0.0:
            q_next[idx_q[j]] = limits[upper + j] if v[3 + j] > 0.0 else limits[lower + j]


@compiled
def actuated_step_into(
    q: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
    previous: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    integration_joints: npt.NDArray[np.int64],
    period: float,
    euler: bool,
    q_next: npt.NDArray[np.float64],
    stopped: npt.NDArray[np.float64],
) -> None:
    """One period of the actuated plant on compiled data: v (nv,) ← the velocity the actuators apply
    under the command v after ``previous`` (:func:`actuate_into`), q_next (nq,) = q ⊕ T0 v
    (:func:`dualmm.core.lie.integrate_into` on ``integration_joints``, Lie or ``euler``), a stopped
    joint exactly on its limit (:func:`stop_at_limits`); ``stopped`` (nv − 3,) is workspace. The
    composed loop's plant stage and the batched engine's last row both take it."""
    for j in range(stopped.shape[0]):
        stopped[j] = 0.0
    idx_q = integration_joints[0]
    actuate_into(q, v, previous, limits, idx_q, period, stopped)
    integrate_into(q, v, period, euler, integration_joints, q_next)
    stop_at_limits(q_next, v, limits, idx_q, stopped)
