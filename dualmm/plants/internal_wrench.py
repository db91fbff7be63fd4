"""The internal wrench of an object held at two grasps: what squeezes, shears and twists it.

An object grasped at p1 and p2 receives the wrenches (f1, m1) and (f2, m2) (forces on the object
[N], moments about the grasp points [N·m], world frame). Their resultant about the midpoint
c = (p1 + p2)/2,

    F = f1 + f2,    M_c = m1 + m2 − r × (f1 − f2)/2,    r = p2 − p1,

is what moves the object. The rest is internal: the wrench pairs with F = 0 and M_c = 0, i.e.
f2 = −f1 and m1 + m2 = r × f1. Splitting the resultant equally between the grasps (f_i = F/2,
m_i = M_c/2: the symmetric formulation of Uchiyama and Dauchez, 1988) leaves the internal part

    f_I = (f1 − f2)/2,    m_I = (m1 − m2)/2

(grasp 1 carries (f_I, m_I + r × f_I/2), grasp 2 (−f_I, −m_I + r × f_I/2)); f_I and m_I vanish
exactly when the two grasps share the resultant equally. With e = r/‖r‖ (from grasp 1 to grasp 2):

* squeeze = f_I·e [N]: positive when the grasps push the object together (compression), negative
  when they pull it apart (tension);
* shear = f_I − (f_I·e) e [N]: the opposed forces across the segment, balanced by moments (bending);
* twist = m_I·e [N·m]: opposite moments about the segment, twisting the object;
* bending = m_I − (m_I·e) e [N·m]: opposite moments across the segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..errors import InvalidArrayError

__all__ = ["InternalWrench", "internal_wrench"]


@dataclass(frozen=True)
class InternalWrench:
    """The internal part of two grasp wrenches (module docstring), world frame; shapes (..., 3) / (...)."""

    force: npt.NDArray[np.float64]  # f_I = (f1 − f2)/2 [N]
    moment: npt.NDArray[np.float64]  # m_I = (m1 − m2)/2 [N·m]
    squeeze: npt.NDArray[np.float64]  # f_I·e [N], > 0 compression
    shear: npt.NDArray[np.float64]  # f_I across e [N]
    twist: npt.NDArray[np.float64]  # m_I·e [N·m]
    bending: npt.NDArray[np.float64]  # m_I across e [N·m]


def internal_wrench(
    p1: npt.ArrayLike, p2: npt.ArrayLike, wrench1: npt.ArrayLike, wrench2: npt.ArrayLike
) -> InternalWrench:
    """The internal force and moment of an object held at p1 and p2.

    Args:
        p1, p2: (..., 3) grasp positions, world frame [m].
        wrench1, wrench2: (..., 6) wrench on the object at each grasp, [force [N]; moment about
            the grasp point [N·m]], world frame.

    Raises:
        InvalidArrayError: arrays of mismatched shapes, or grasps closer than 1e-9 m.
    """
    p1, p2, w1, w2 = (np.asarray(a, dtype=np.float64) for a in (p1, p2, wrench1, wrench2))
    if (
        p1.shape != p2.shape
        or p1.shape[-1:] != (3,)
        or w1.shape != w2.shape
        or w1.shape != (*p1.shape[:-1], 6)
    ):
        raise InvalidArrayError(
            f"expected p1, p2 of shape (..., 3) and wrenches (..., 6) alike; got {p1.shape}, {p2.shape}, "
            f"{w1.shape}, {w2.shape}"
        )
    r = p2 - p1
    length = np.linalg.norm(r, axis=-1, keepdims=True)
    if np.any(length < 1e-9):
        raise InvalidArrayError(f"the grasps must be apart; got a distance of {float(np.min(length)):.3g} m")
    e = r / length
    force = 0.5 * (w1[..., :3] - w2[..., :3])
    moment = 0.5 * (w1[..., 3:] - w2[..., 3:])
    squeeze = np.sum(force * e, axis=-1)
    twist = np.sum(moment * e, axis=-1)
    return InternalWrench(
        force=force,
        moment=moment,
        squeeze=squeeze,
        shear=force - squeeze[..., None] * e,
        twist=twist,
        bending=moment - twist[..., None] * e,
    )
