"""Plants: what the controller's velocity command acts on (SEAMS.md).

:class:`Plant` is the seam; :class:`~dualmm.plants.mujoco.MujocoPlant` (the optional extra
``dualmm[mujoco]``) is a physics plant, imported on first use so that ``import dualmm`` works
without MuJoCo.
"""

from __future__ import annotations

from .internal_wrench import InternalWrench, internal_wrench
from .plant import Plant

__all__ = ["InternalWrench", "MujocoPlant", "Plant", "internal_wrench"]


def __getattr__(name: str) -> object:
    """``dualmm.plants.MujocoPlant``, imported on first use (it needs the ``mujoco`` package)."""
    if name == "MujocoPlant":
        from .mujoco import MujocoPlant

        return MujocoPlant
    raise AttributeError(f"module 'dualmm.plants' has no attribute {name!r}")
