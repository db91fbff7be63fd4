"""The plant of a model mismatch: the platform moves by a factor of the twist its wheels give.

With a wheel-radius error f (true / nominal) and a slip s (a factor per component of the platform
twist v_p = [u_l, u_m, ω]), the wheels turn at the speeds the nominal map gives (the actuators'
limits, lags and accelerations act on those: the real wheel speeds) while the ground moves the
platform by

    v_p,moved = c ∘ v_p,   c = s · f   (``ModelError.twist_factor``)

so that q(k+1) = q(k) ⊕ T0 [c ∘ v_p; v_joints]. The velocity the result records (``v``) is the
applied one as the robot's odometry reports it (before c): the actuated plant's state v(k − 1).
With c = (1, 1, 1) both kernels compute what :func:`dualmm.core.lie.integrate_into` and
:func:`dualmm.plants.actuated.actuated_step_into` compute, bit for bit (x · 1.0 = x).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.compile import compiled
from ..core.lie import integrate_into
from .actuated import actuate_into, stop_at_limits

__all__ = ["slipping_actuated_step_into", "slipping_integrate_into"]

FloatArray = npt.NDArray[np.float64]


@compiled
def slipping_integrate_into(
    q: FloatArray,
    v: FloatArray,
    twist_factor: FloatArray,
    period: float,
    euler: bool,
    integration_joints: npt.NDArray[np.int64],
    v_moved: FloatArray,
    q_next: FloatArray,
) -> None:
    """q_next (nq,) = q ⊕ T0 v_moved, v_moved (nv,) = v with its platform twist v[:3] scaled by
    ``twist_factor`` (3,) (module docstring); v untouched."""
    v_moved[:] = v
    for i in range(3):
        v_moved[i] = v[i] * twist_factor[i]
    integrate_into(q, v_moved, period, euler, integration_joints, q_next)


@compiled
def slipping_actuated_step_into(
    q: FloatArray,
    v: FloatArray,
    previous: FloatArray,
    limits: FloatArray,
    integration_joints: npt.NDArray[np.int64],
    period: float,
    euler: bool,
    twist_factor: FloatArray,
    v_moved: FloatArray,
    q_next: FloatArray,
    stopped: FloatArray,
) -> None:
    """One period of the actuated plant (:func:`~dualmm.plants.actuated.actuated_step_into`'s
    steps) whose platform moves by ``twist_factor`` ∘ the applied twist: v (nv,) ← the velocity the
    actuators apply (:func:`actuate_into`), q_next = q ⊕ T0 v_moved (:func:`slipping_integrate_into`),
    a stopped joint exactly on its limit (:func:`stop_at_limits`: joints only, which c leaves as they
    are)."""
    stopped[:] = 0.0
    actuate_into(q, v, previous, limits, integration_joints[0], period, stopped)
    slipping_integrate_into(q, v, twist_factor, period, euler, integration_joints, v_moved, q_next)
    stop_at_limits(q_next, v, limits, integration_joints[0], stopped)
