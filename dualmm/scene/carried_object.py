"""The carried object as a collision body: a capsule, cylinder or box held between the two tools.

Placement rule, from the two tool positions p1, p2 (world frame) at every instant:

    c = (p1 + p2) / 2,    e = (p2 − p1) / d,    d = ‖p2 − p1‖

the object's centre is c and its own z axis is e; its x axis is the world vertical projected
across e (the world x axis when e is vertical), y = z × x. Its length L (full extent along e) is
fixed, by default the tool distance d of the start configuration, so that it reaches from tool to
tool while the formation keeps d.

Velocity. The rule makes the object a rigid body moving with

    ċ = (J1 + J2) v / 2,    ω = e × ė = e × (J2 − J1) v / d

(J1, J2 the (3, nv) translational tool Jacobians, world-aligned, with respect to v), so a point w
of the object moves at ẇ = ċ + ω × (w − c), i.e.

    J(w) = (J1 + J2)/2 − [w − c]× [e]× (J2 − J1) / d.

On the axis, at the fraction s of the segment from tool 1 to tool 2 when L = d, this is
J = (1 − s) J1 + s J2, the interpolation of the tool Jacobians. It is exact for the placement
rule except for the twist about e: the rule turns the object about its axis as e tilts (to keep x
vertical), a rotation ω_e e this Jacobian leaves out. A capsule or cylinder is symmetric about e,
so its distances do not depend on that twist and their Jacobian is exact; a box's is exact to that
twist (zero while the object stays horizontal).
"""

from __future__ import annotations

import math

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..core.checks import as_array, choice, positive_finite
from ..core.compile import compiled, read_only_view
from ..errors import InvalidParameterError, SingularFormationError

__all__ = ["DEFAULT_OBJECT_RADIUS", "OBJECT_SHAPES", "CarriedObject"]

OBJECT_SHAPES = ("capsule", "cylinder", "box")
"""Shapes of the carried object."""

DEFAULT_OBJECT_RADIUS = 0.02
"""Default radius of the carried object [m] (a box: half its width)."""

_MIN_TOOL_DISTANCE = 1e-9  # [m]: below, the object's axis p2 − p1 is undefined


class CarriedObject:
    """A bar held by the two tools: its shape, size and the coal geometry (axis along its own z).

    Args:
        length: full extent along the axis [m] > 0 (a capsule's includes its two caps).
        radius: capsule and cylinder radius [m] > 0; a box's half width (square cross-section).
        shape: ``"capsule"`` (default), ``"cylinder"`` or ``"box"``.

    Raises:
        InvalidParameterError: length or radius not finite and > 0, a capsule shorter than its two
            caps (length < 2 radius), or an unknown shape.
    """

    def __init__(self, length: float, radius: float = DEFAULT_OBJECT_RADIUS, shape: str = "capsule") -> None:
        self.length = positive_finite("length", length)
        self.radius = positive_finite("radius", radius)
        self.shape = choice("shape", shape, OBJECT_SHAPES)
        if shape == "capsule":
            if self.length < 2.0 * self.radius:
                raise InvalidParameterError(
                    f"a capsule of radius {self.radius} m must be at least {2 * self.radius} m long "
                    f"(its two caps); got length {self.length}"
                )
            self.geometry: coal.CollisionGeometry = coal.Capsule(self.radius, self.length - 2.0 * self.radius)
        elif shape == "cylinder":
            self.geometry = coal.Cylinder(self.radius, self.length)
        else:
            self.geometry = coal.Box(2.0 * self.radius, 2.0 * self.radius, self.length)

    def __repr__(self) -> str:
        return f"CarriedObject(length={self.length!r}, radius={self.radius!r}, shape={self.shape!r})"

    @classmethod
    def between_tools(
        cls,
        p_tools: npt.ArrayLike,
        radius: float = DEFAULT_OBJECT_RADIUS,
        shape: str = "capsule",
    ) -> CarriedObject:
        """The object reaching from tool to tool: length d = ‖p2 − p1‖ of the (2, 3) tool positions [m].

        Raises:
            InvalidArrayError: p_tools not a finite (2, 3) array.
            InvalidParameterError: as the constructor (e.g. the tools coincide).
        """
        p = as_array("p_tools", p_tools, (2, 3))
        return cls(float(np.linalg.norm(p[1] - p[0])), radius, shape)

    def placement(self, p_tools: npt.NDArray[np.float64]) -> pin.SE3:
        """World placement of the object from the (2, 3) tool positions (the module's rule).

        Raises:
            SingularFormationError: the tools coincide (the axis is undefined).
        """
        frame = np.empty(12)
        self.placement_into(p_tools, frame)
        return pin.SE3(frame[:9].reshape(3, 3, order="F"), frame[9:])

    def placement_into(self, p_tools: npt.NDArray[np.float64], frame: npt.NDArray[np.float64]) -> None:
        """The world placement (the module's rule) written into ``frame`` (12,): the rotation's
        columns x, y, e (column-major, Pinocchio's layout of an SE3), then the centre c.

        Raises:
            SingularFormationError: the tools coincide (the axis is undefined).
        """
        if not object_frame_into(read_only_view(p_tools), frame):  # typed as a Configuration's tools
            raise _coincident_tools(p_tools)

    def motion_jacobian(
        self, p_tools: npt.NDArray[np.float64], J_tools: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(J6 (6, nv), centre c (3,)): the object's velocity Jacobian [ċ; ω] with respect to v.

        A point w of the object moves at J(w) v = (J6[:3] − [w − c]× J6[3:]) v (module docstring).

        Args:
            p_tools: (2, 3) tool positions [m].
            J_tools: (2, ≥3, nv) tool Jacobians, world-aligned; rows 0–2 (linear) are used.

        Raises:
            SingularFormationError: the tools coincide.
        """
        centre, axis, d = _axis(p_tools)
        J1, J2 = J_tools[0, :3], J_tools[1, :3]
        J6 = np.empty((6, J1.shape[1]))
        J6[:3] = 0.5 * (J1 + J2)
        J6[3:] = pin.skew(axis / d) @ (J2 - J1)  # ω = e × ė, ė = (I − eeᵀ)(J2 − J1) v / d
        return J6, centre


@compiled
def object_frame_into(p_tools: npt.NDArray[np.float64], frame: npt.NDArray[np.float64]) -> bool:
    """The object's world placement by the module's rule into ``frame`` (12,): the rotation's
    columns x, y = e × x, e (entries 0–8, column-major as Pinocchio stores it), then the centre c
    (9–11); False (frame unset) when the (2, 3) tool positions are less than 1e-9 m apart."""
    rx, ry, rz = p_tools[1, 0] - p_tools[0, 0], p_tools[1, 1] - p_tools[0, 1], p_tools[1, 2] - p_tools[0, 2]
    d = math.sqrt(rx * rx + ry * ry + rz * rz)
    if d < _MIN_TOOL_DISTANCE:
        return False
    ex, ey, ez = rx / d, ry / d, rz / d
    across = math.sqrt(max(0.0, 1.0 - ez * ez))  # ‖(I − eeᵀ) z‖, z the world vertical
    if across > 1e-9:
        xx, xy, xz = -ez * ex / across, -ez * ey / across, across
    else:  # vertical: the world x axis, projected across e
        norm = math.sqrt(max(1e-300, 1.0 - ex * ex))
        xx, xy, xz = (1.0 - ex * ex) / norm, -ex * ey / norm, -ex * ez / norm
    column = (xx, xy, xz, ey * xz - ez * xy, ez * xx - ex * xz, ex * xy - ey * xx, ex, ey, ez)
    for i in range(9):
        frame[i] = column[i]
    for i in range(3):
        frame[9 + i] = 0.5 * (p_tools[0, i] + p_tools[1, i])
    return True


def _axis(p_tools: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """(centre c, unit axis e, tool distance d) of the (2, 3) tool positions."""
    r = p_tools[1] - p_tools[0]
    d = math.sqrt(float(r @ r))
    if d < _MIN_TOOL_DISTANCE:
        raise _coincident_tools(p_tools)
    return 0.5 * (p_tools[0] + p_tools[1]), r / d, d


def _coincident_tools(p_tools: npt.NDArray[np.float64]) -> SingularFormationError:
    """The error of tool positions (2, 3) too close for the object to have an axis."""
    d = float(np.linalg.norm(p_tools[1] - p_tools[0]))
    return SingularFormationError(f"the tools coincide (d = {d:.3g} m): the carried object has no axis")
