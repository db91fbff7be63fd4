"""Plants: what the robot does with a command over one period, one class a file.

- :class:`Plant` (``plant.py``): the interface, ``step(q, v_command, period) -> (q_next, v_applied)``.
- :class:`IdealPlant` (``ideal.py``): the robot moves exactly as commanded.
"""

from __future__ import annotations

from .ideal import INTEGRATORS, IdealPlant, Integrator, check_integrator, integrate
from .plant import Plant

__all__ = ["INTEGRATORS", "IdealPlant", "Integrator", "Plant", "check_integrator", "integrate"]
