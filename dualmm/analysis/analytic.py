"""The paper's closed-form model, Eq. (1)–(3), differentiated by hand: an independent reference
for the Pinocchio path, and a batched evaluator for many configurations at once.

For arm i (i = 1, 2; s_1 = +1 front, s_2 = −1 rear), with α_i = q1i + ψ (Eq. (1)):

    r_i  = l2 cos q2i + l3 cos(q2i+q3i) + l4 cos(q2i+q3i+q4i)
    p_i  = [x + s_i a cos ψ + r_i cos α_i,
            y + s_i a sin ψ + r_i sin α_i,
            h_alt + l1 + l2 sin q2i + l3 sin(q2i+q3i) + l4 sin(q2i+q3i+q4i)]

and its derivatives with respect to [ẋ, ẏ, ψ̇, q̇]; the platform columns are then multiplied by
the rotation of Eq. (5), [ẋ, ẏ, ψ̇] = R(ψ) [u_l, u_m, ω], to give J with respect to v. The
parameters (a, h_alt, l1…l4, per arm) are read from the URDF with yourdfpy, so the URDF stays the
single source of truth. Configurations use Pinocchio's layout,
q = [x, y, cos ψ, sin ψ, q11..q41, q12..q42] (12,).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..core.checks import as_array
from ..core.compile import compiled
from ..errors import InvalidArrayError, URDFError
from ..robots.bundled import DEFAULT_URDF
from ..tasks._formation_kernels import convention_code, raise_if_singular, task_into, verdict
from ..tasks.formation import AngleConvention, check_angles

__all__ = ["AnalyticModel"]

_STRUCTURE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class AnalyticModel:
    """Eq. (1)–(3) of the paper for the dual-arm youBot structure.

    Attributes:
        mount_x: (2,) signed x of each arm's yaw axis in the platform frame [m]: (+a, −a).
        h_alt: (2,) height of each arm's base above the floor [m].
        lengths: (2, 4) link lengths l1..l4 of each arm [m] (l4 to the tool tip).
    """

    mount_x: npt.NDArray[np.float64]
    h_alt: npt.NDArray[np.float64]
    lengths: npt.NDArray[np.float64]

    nq = 12
    nv = 11

    @classmethod
    def from_urdf(
        cls, path: str | Path | None = None, arms: tuple[str, str] = ("arm1", "arm2")
    ) -> AnalyticModel:
        """Read a, h_alt and l1..l4 of each arm from a URDF of the dual-arm youBot structure.

        The URDF must have, for each arm prefix P, revolute joints ``P_joint1`` (axis z, origin
        (±a, 0, h_alt), no rotation), ``P_joint2`` (axis −y, origin (0, 0, l1)), ``P_joint3`` and
        ``P_joint4`` (axis −y, origins (l2, 0, 0), (l3, 0, 0)) and a fixed ``P_tool_joint``
        at (l4, 0, 0).

        Raises:
            URDFError: the file is missing or unreadable, or does not have that structure.
        """
        import yourdfpy

        path = DEFAULT_URDF if path is None else Path(path)
        if not path.is_file():
            raise URDFError(f"URDF file not found: {path}")
        try:
            urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
        except Exception as exc:  # yourdfpy raises lxml and its own errors alike
            raise URDFError(f"yourdfpy cannot read {path}: {exc}") from exc
        joints = {joint.name: joint for joint in urdf.robot.joints}
        mount_x, h_alt, lengths = [], [], []
        for arm in arms:
            yaw = _origin(joints, f"{arm}_joint1", (0, 0, 1), path)
            l1 = _origin(joints, f"{arm}_joint2", (0, -1, 0), path)
            l2 = _origin(joints, f"{arm}_joint3", (0, -1, 0), path)
            l3 = _origin(joints, f"{arm}_joint4", (0, -1, 0), path)
            l4 = _origin(joints, f"{arm}_tool_joint", None, path)
            _expect_axis_offset(f"{arm}_joint1", yaw, (1,), path)
            _expect_axis_offset(f"{arm}_joint2", l1, (0, 1), path)
            for name, offset in ((f"{arm}_joint3", l2), (f"{arm}_joint4", l3), (f"{arm}_tool_joint", l4)):
                _expect_axis_offset(name, offset, (1, 2), path)
            mount_x.append(yaw[0])
            h_alt.append(yaw[2])
            lengths.append([l1[2], l2[0], l3[0], l4[0]])
        return cls(np.array(mount_x), np.array(h_alt), np.array(lengths))

    def tool_positions_batch(self, Q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Tool positions (N, 2, 3) [m] of N configurations Q (N, 12), Eq. (1)."""
        return self._tools(as_array("Q", Q, (None, self.nq)), jacobian=False)[0].transpose(1, 0, 2)

    def task_batch(
        self, Q: npt.ArrayLike, angles: AngleConvention = "spherical"
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (N, 6), J (N, 6, 11)) for N configurations Q (N, 12), vectorised over N.

        Raises:
            InvalidArrayError: Q not (N, 12) or non-finite. SingularFormationError: see
                :func:`dualmm.tasks.formation.shape_gradient`.
        """
        angles = check_angles(angles)
        Q = np.ascontiguousarray(as_array("Q", Q, (None, self.nq)))
        H, J = np.empty((Q.shape[0], 6)), np.empty((Q.shape[0], 6, self.nv))
        mount_x, h_alt, lengths = self._parameters()
        # Eq. (1) and its derivatives, then Eq. (4) and the chain rule of Eq. (6) by the formation
        # layer's kernel (as Formation.task), per configuration in one compiled loop
        code, value, finite = _analytic_task(Q, mount_x, h_alt, lengths, convention_code(angles), H, J)
        raise_if_singular(code, value, angles)
        if not finite:
            raise InvalidArrayError(
                "the formation overflows float64: tool positions or Jacobians too large "
                "(beyond about 1e150); check the configurations"
            )
        return H, J

    def task(
        self, q: npt.ArrayLike, angles: AngleConvention = "spherical"
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(h (6,), J (6, 11)) at one configuration q (12,), J with respect to v."""
        h, J = self.task_batch(as_array("q", q, (self.nq,))[None], angles)
        return h[0], J[0]

    def _tools(
        self, Q: npt.NDArray[np.float64], jacobian: bool
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Tool positions (2, N, 3) and, if asked, their Jacobians (2, N, 3, 11) w.r.t. v (else an empty
        (2, 0, 3, 11) array), arm-major: Eq. (1) and its derivatives, one compiled loop over N
        (:func:`_analytic_tools`)."""
        n = Q.shape[0]
        p = np.empty((2, n, 3))
        J = np.empty((2, n, 3, 11)) if jacobian else np.empty((2, 0, 3, 11))
        _analytic_tools(np.ascontiguousarray(Q), *self._parameters(), jacobian, p, J)
        return p, J

    def _parameters(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(mount_x, h_alt, lengths) as C-ordered float64 arrays for the kernels."""
        mount_x, h_alt, lengths = (
            np.ascontiguousarray(value, dtype=np.float64)
            for value in (self.mount_x, self.h_alt, self.lengths)
        )
        return mount_x, h_alt, lengths


def _origin(
    joints: dict, name: str, axis: tuple[int, int, int] | None, path: Path
) -> npt.NDArray[np.float64]:
    """Translation of joint ``name``'s origin, after checking its axis and that it has no rotation."""
    if name not in joints:
        raise URDFError(f"{path}: no joint {name!r}; the analytic model needs the dual-arm youBot structure")
    joint = joints[name]
    origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin)
    if np.max(np.abs(origin[:3, :3] - np.eye(3))) > _STRUCTURE_TOLERANCE:
        raise URDFError(f"{path}: joint {name!r} has a rotated origin; the analytic model needs none")
    if axis is not None and np.max(np.abs(np.asarray(joint.axis, dtype=float) - axis)) > _STRUCTURE_TOLERANCE:
        raise URDFError(
            f"{path}: joint {name!r} has axis {list(joint.axis)}; the analytic model needs {list(axis)}"
        )
    return origin[:3, 3].copy()


def _expect_axis_offset(
    name: str, offset: npt.NDArray[np.float64], zero: tuple[int, ...], path: Path
) -> None:
    if np.max(np.abs(offset[list(zero)])) > _STRUCTURE_TOLERANCE:
        raise URDFError(f"{path}: joint {name!r} has origin {offset.tolist()}, off the structure of Eq. (1)")


@compiled
def _tools_into(
    q: npt.NDArray[np.float64],
    mount_x: npt.NDArray[np.float64],
    h_alt: npt.NDArray[np.float64],
    lengths: npt.NDArray[np.float64],
    jacobian: bool,
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
    J1: npt.NDArray[np.float64],
    J2: npt.NDArray[np.float64],
) -> None:
    """The tool positions p1, p2 (3,) and, if ``jacobian``, their Jacobians w.r.t. v J1, J2 (3, 11)
    of one youBot configuration q (12,), Eq. (1) differentiated by hand (cos α, sin α by the angle
    sum with q's [cos ψ, sin ψ]).

    Arm i (mount ±a = mount_x[i], links l1..l4 = lengths[i]), α = q1 + ψ, q23 = q2 + q3, q234 = q23 + q4:
    reach r = l2 cos q2 + l3 cos q23 + l4 cos q234, rise = l2 sin q2 + l3 sin q23 + l4 sin q234,
    p = [x + a cos ψ + r cos α, y + a sin ψ + r sin α, h_alt + l1 + rise]. Columns w.r.t.
    [ẋ, ẏ, ψ̇, q̇]: ∂p/∂ψ = [−a sin ψ − r sin α, a cos ψ + r cos α, 0], ∂p/∂q1 = [−r sin α, r cos α, 0],
    ∂p/∂q_j (j = 2..4) = [∂r/∂q_j cos α, ∂r/∂q_j sin α, ∂rise/∂q_j]; then the platform columns times
    R(ψ) of Eq. (5), [ẋ, ẏ] = R(ψ)[u_l, u_m]: ∂p/∂u_l = [cos ψ, sin ψ, 0], ∂p/∂u_m = [−sin ψ, cos ψ, 0].
    """
    x, y, cos_psi, sin_psi = q[0], q[1], q[2], q[3]
    for arm in range(2):
        P, J = (p1, J1) if arm == 0 else (p2, J2)
        l1, l2, l3, l4 = lengths[arm, 0], lengths[arm, 1], lengths[arm, 2], lengths[arm, 3]
        base = 4 + 4 * arm
        q1, q2 = q[base], q[base + 1]
        q23 = q2 + q[base + 2]
        q234 = q23 + q[base + 3]
        cos_1, sin_1 = math.cos(q1), math.sin(q1)
        cos_a = cos_1 * cos_psi - sin_1 * sin_psi  # α = q1 + ψ
        sin_a = sin_1 * cos_psi + cos_1 * sin_psi
        tip_cos, tip_sin = l4 * math.cos(q234), l4 * math.sin(q234)
        forearm_cos, forearm_sin = l3 * math.cos(q23) + tip_cos, l3 * math.sin(q23) + tip_sin
        reach = l2 * math.cos(q2) + forearm_cos
        rise = l2 * math.sin(q2) + forearm_sin
        mount_cos, mount_sin = mount_x[arm] * cos_psi, mount_x[arm] * sin_psi
        P[0] = x + mount_cos + reach * cos_a
        P[1] = y + mount_sin + reach * sin_a
        P[2] = h_alt[arm] + l1 + rise
        if not jacobian:
            continue
        J[:, :] = 0.0
        J[0, 0], J[1, 0] = cos_psi, sin_psi  # ∂p/∂u_l
        J[0, 1], J[1, 1] = -sin_psi, cos_psi  # ∂p/∂u_m
        J[0, 2] = -mount_sin - reach * sin_a  # ∂p/∂ω = ∂p/∂ψ
        J[1, 2] = mount_cos + reach * cos_a
        col = 3 + 4 * arm
        J[0, col], J[1, col] = -reach * sin_a, reach * cos_a  # ∂p/∂q1
        d_reach = (-rise, -forearm_sin, -tip_sin)  # ∂r/∂q2, ∂r/∂q3, ∂r/∂q4
        d_rise = (reach, forearm_cos, tip_cos)
        for j in range(3):
            J[0, col + 1 + j] = d_reach[j] * cos_a
            J[1, col + 1 + j] = d_reach[j] * sin_a
            J[2, col + 1 + j] = d_rise[j]


@compiled
def _analytic_tools(
    Q: npt.NDArray[np.float64],
    mount_x: npt.NDArray[np.float64],
    h_alt: npt.NDArray[np.float64],
    lengths: npt.NDArray[np.float64],
    jacobian: bool,
    P: npt.NDArray[np.float64],
    JT: npt.NDArray[np.float64],
) -> None:
    """Tool positions (2, N, 3) into ``P`` and, if ``jacobian``, their Jacobians w.r.t. v (2, N, 3, 11)
    into ``JT`` for N youBot configurations Q (N, 12), arm-major (each arm's block contiguous):
    :func:`_tools_into` per configuration."""
    unused = np.empty((3, 11))
    for n in range(Q.shape[0]):
        if jacobian:
            _tools_into(Q[n], mount_x, h_alt, lengths, True, P[0, n], P[1, n], JT[0, n], JT[1, n])
        else:
            _tools_into(Q[n], mount_x, h_alt, lengths, False, P[0, n], P[1, n], unused, unused)


@compiled
def _analytic_task(
    Q: npt.NDArray[np.float64],
    mount_x: npt.NDArray[np.float64],
    h_alt: npt.NDArray[np.float64],
    lengths: npt.NDArray[np.float64],
    convention: int,
    H: npt.NDArray[np.float64],
    J: npt.NDArray[np.float64],
) -> tuple[int, float, bool]:
    """h (N, 6) into ``H`` and J (N, 6, 11) into ``J`` for N configurations Q (N, 12):
    :func:`_tools_into`, then :func:`dualmm.tasks._formation_kernels.task_into` per configuration;
    the (code, value) of the batch's singularity test (``verdict``) and whether every h and J is
    finite."""
    state = np.array([0.0, np.inf, 0.0, np.inf, 0.0, np.inf])
    grad = np.empty((3, 3))
    p1, p2 = np.empty(3), np.empty(3)
    J1, J2 = np.empty((3, 11)), np.empty((3, 11))
    nothing = 0.0  # stays 0 unless some entry is inf or NaN (x · 0 is NaN for those)
    for n in range(Q.shape[0]):
        _tools_into(Q[n], mount_x, h_alt, lengths, True, p1, p2, J1, J2)
        task_into(p1, p2, J1, J2, convention, state, grad, H[n], J[n])
        for i in range(6):
            nothing += H[n, i] * 0.0
            for j in range(11):
                nothing += J[n, i, j] * 0.0
    code, value = verdict(state)
    return code, value, nothing == 0.0
