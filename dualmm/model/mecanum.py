"""The mecanum-wheel platform: wheel speeds from the platform velocity [u_l, u_m, ω] (Eq. (5)).

For a platform whose four wheels of radius R sit at (±l_x, ±l_y) with 45° rollers (the youBot's
"X" arrangement), the wheel speeds [rad/s], in the order front-left, front-right, rear-left,
rear-right, are

    ω_w = (1/R) [[1, −1, −(l_x+l_y)],
                 [1,  1,  (l_x+l_y)],
                 [1,  1, −(l_x+l_y)],
                 [1, −1,  (l_x+l_y)]] [u_l, u_m, ω]ᵀ.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..core.checks import as_array, positive_finite

__all__ = ["YOUBOT_BASE", "MecanumBase", "wheel_speeds"]

WHEEL_NAMES = ("front_left", "front_right", "rear_left", "rear_right")


@dataclass(frozen=True)
class MecanumBase:
    """Geometry and speed limit of a four-wheel mecanum platform.

    Attributes:
        wheel_radius: R [m].
        half_length: l_x, longitudinal distance of the wheel axles from the centre [m].
        half_width: l_y, lateral distance of the wheels from the centre [m].
        max_wheel_speed: limit on |ω_w| of every wheel [rad/s].
    """

    wheel_radius: float
    half_length: float
    half_width: float
    max_wheel_speed: float
    matrix: npt.NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("wheel_radius", "half_length", "half_width", "max_wheel_speed"):
            object.__setattr__(self, name, positive_finite(name, getattr(self, name)))
        k = self.half_length + self.half_width
        matrix = np.array([[1, -1, -k], [1, 1, k], [1, 1, -k], [1, -1, k]]) / self.wheel_radius
        matrix.setflags(write=False)
        object.__setattr__(self, "matrix", matrix)  # (4, 3): wheel speeds from [u_l, u_m, ω]

    def wheel_speeds(self, v_platform: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Wheel speeds [rad/s] (..., 4) from platform velocities [u_l, u_m, ω] (..., 3).

        Raises:
            InvalidArrayError: last dimension is not 3, or non-finite entries.
        """
        v_platform = np.asarray(v_platform, dtype=np.float64)
        v_platform = as_array("v_platform", v_platform, (None,) * (v_platform.ndim - 1) + (3,))
        return v_platform @ self.matrix.T

    @property
    def max_platform_speed(self) -> npt.NDArray[np.float64]:
        """Largest |u_l|, |u_m| [m/s] and |ω| [rad/s] reachable alone within the wheel limit."""
        k = self.half_length + self.half_width
        r_w = self.wheel_radius * self.max_wheel_speed
        return np.array([r_w, r_w, r_w / k])


YOUBOT_BASE = MecanumBase(wheel_radius=0.0475, half_length=0.228, half_width=0.158, max_wheel_speed=10.0)
"""The KUKA youBot platform: R = 0.0475 m, wheels at (±0.228, ±0.158) m, 10 rad/s."""


def wheel_speeds(v_platform: npt.ArrayLike, base: MecanumBase = YOUBOT_BASE) -> npt.NDArray[np.float64]:
    """The four mecanum wheel speeds [rad/s] (FL, FR, RL, RR) from [u_l, u_m, ω] (..., 3).

    Raises:
        InvalidArrayError: last dimension is not 3, or non-finite entries.
    """
    return base.wheel_speeds(v_platform)
