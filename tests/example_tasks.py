"""Two small tasks for the tests: a tool position (3 rows, no angle) and the platform heading
(1 row, an angle), each one class as a user would write one."""

from __future__ import annotations

import math

import numpy as np

from dualmm.kinematics.configuration import Configuration
from dualmm.tasks import Task


class ToolPositionTask(Task):
    """h = p_tool (3,) [m] in the world, J = its translational frame Jacobian (3, nv); tool 0 is
    arm 1's, tool 1 arm 2's."""

    def __init__(self, tool: int = 0) -> None:
        super().__init__(("px", "py", "pz"), ("m", "m", "m"), ())
        self.tool = tool

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        return configuration.p_tools[self.tool].copy(), configuration.J_tools[self.tool, :3].copy()


class HeadingTask(Task):
    """h = ψ (1,) [rad], the platform heading; ψ̇ = ω, so J = e_ω (1, nv)."""

    def __init__(self, nv: int) -> None:
        super().__init__(("psi",), ("rad",), (0,))
        self._jacobian = np.zeros((1, nv))
        self._jacobian[0, 2] = 1.0

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        q = configuration.q
        return np.array([math.atan2(q[3], q[2])]), self._jacobian.copy()
