"""Plants: what the robot does with a command over one period, one class a file.

- :class:`Plant` (``plant.py``): the interface, ``step(q, v_command, period) -> (q_next, v_applied)``.
- :class:`IdealPlant` (``ideal.py``): the robot moves exactly as commanded (the paper's v_ref = v).
- :class:`ActuatedPlant` (``actuated.py``): the command through the robot's actuators (speed and
  acceleration saturation, speed-loop lags, position stops); the default of ``simulate``.
- :class:`LinearPlant` (``linear.py``): the linearised plant of Eq. (8) in task space, with the
  :class:`LinearisedTask` that reads its state.
- :class:`~dualmm.plants.mujoco.MujocoPlant` (``mujoco.py``, the optional extra ``dualmm[mujoco]``):
  a physics plant, imported on first use so that ``import dualmm`` works without MuJoCo.
"""

from __future__ import annotations

from ..core.lie import INTEGRATORS, Integrator, check_integrator, integrate
from .actuated import ActuatedPlant
from .ideal import IdealPlant
from .internal_peaks import internal_peaks
from .internal_wrench import InternalWrench, internal_wrench
from .linear import LinearisedTask, LinearPlant
from .plant import Plant

__all__ = [
    "INTEGRATORS",
    "ActuatedPlant",
    "IdealPlant",
    "Integrator",
    "InternalWrench",
    "LinearPlant",
    "LinearisedTask",
    "MujocoPlant",
    "Plant",
    "check_integrator",
    "integrate",
    "internal_peaks",
    "internal_wrench",
]


def __getattr__(name: str) -> object:
    """``dualmm.plants.MujocoPlant``, imported on first use (it needs the ``mujoco`` package)."""
    if name == "MujocoPlant":
        from .mujoco import MujocoPlant

        return MujocoPlant
    raise AttributeError(f"module 'dualmm.plants' has no attribute {name!r}")
