"""The library's names and bounds that the command line's options show and check, as plain data.

The parser imports nothing heavy (numpy, numba, Pinocchio, matplotlib, Meshcat, Dask, MuJoCo), so
``dualmm --help`` and every refusal of a bad argument answer at once; these copies of the
library's constants let it (those the sweep's options share are :mod:`dualmm.sweep.options`',
re-exported here). ``tests/test_cli_fast.py`` checks that each equals the library's own.
"""

from __future__ import annotations

from ..sweep.options import (  # the names and bounds the sweep's checks share, held there once
    ANGLE_CONVENTIONS,
    LIBRARY,
    MAX_DELAY_STEPS,
    MAX_NOISE_STD,
    MAX_REFINE,
    MAX_SEED,
    MIN_PERIOD,
    SOLVERS,
)

__all__ = [
    "ANGLE_CONVENTIONS",
    "BUNDLED_ROBOTS",
    "DEFAULT_GAINS",
    "DEFAULT_OBJECT_RADIUS",
    "DEFAULT_PERIOD",
    "EXAMPLE_ROBOT_NAMES",
    "FORMATION_DIM",
    "GRASPS",
    "LIBRARY",
    "MAX_DELAY_STEPS",
    "MAX_NOISE_STD",
    "MAX_REFINE",
    "MAX_SEED",
    "MIN_PERIOD",
    "NAMED_TASKS",
    "PLANTS",
    "RESULT_MAX_BYTES",
    "SIMULATE_OUTPUTS",
    "SOLVERS",
    "TASK_PRIORITIES",
]

FORMATION_DIM = 6
"""``len(dualmm.tasks.formation.FORMATION_LABELS)``: rows of the formation task."""

NAMED_TASKS = {
    "formation": "the paper's h = [x, y, z, d, theta, phi] (6 rows)",
    "formation+twist": "the formation and the grasps' twist about the segment (7 rows; 4-DOF youBot)",
    "object-pose": "the formation and the object's roll, relative rotation and relative translation "
    "across the segment (12 rows: the full pose of both grasps; needs 12 DOF, e.g. youbot5)",
}
"""``dualmm.tasks.NAMED_TASKS``: ``--task`` choices and what each tracks."""

TASK_PRIORITIES = {
    "grasp": "the grasp rows (twist; roll, relative rotation and translation) and the formation's d "
    "at level 0, met as equalities, the rest of the formation at level 1 in their null space (the "
    "default)",
    "formation": "the formation at level 0, the grasp rows at level 1 in its null space",
    "flat": "every row in one least-squares problem, the grasp traded against the tracking",
}
"""``dualmm.tasks.TASK_PRIORITIES``: ``--task-priorities`` choices."""

DEFAULT_PERIOD = 0.05
"""``dualmm.loop.simulation.DEFAULT_PERIOD`` [s]."""

DEFAULT_GAINS = 0.9
"""``dualmm.loop.simulation.DEFAULT_GAINS``."""

DEFAULT_OBJECT_RADIUS = 0.02
"""``dualmm.scene.carried_object.DEFAULT_OBJECT_RADIUS`` [m]."""

RESULT_MAX_BYTES = 2**31
"""``dualmm.results.result.RESULT_MAX_BYTES``."""

BUNDLED_ROBOTS = ("youbot", "youbot5")
"""``dualmm.robots.bundled.BUNDLED_ROBOTS``' names."""

EXAMPLE_ROBOT_NAMES = ("pr2", "baxter")
"""The robots of ``dualmm.robots.examples.load_example_robot``."""

PLANTS = ("actuated", "ideal", "mujoco")
"""``--plant`` choices: ``actuated`` (the robot's actuators: speed and acceleration saturation, position
stops), ``ideal`` (v applied exactly, the paper's assumption), ``mujoco`` (physics)."""

GRASPS = ("weld", "connect")
"""``--grasp`` choices (``dualmm.plants.mujoco_model.GRASPS``)."""

SIMULATE_OUTPUTS = (
    "result.npz",
    "summary.json",
    "replay.html",
    "fig3_stroboscope.png",
    "fig4_paths.png",
    "fig5_position_errors.png",
    "fig6_shape_errors.png",
    "law_residual.png",
    "grasp_stress.png",
    "fig7_platform_speeds.png",
    "fig8_arm_speeds.png",
    "wheel_speeds.png",
    "task_errors.png",
    "platform_speeds.png",
    "arm_speeds.png",
    "internal_wrench.png",
    "actuator_torques.png",
)
"""Every file ``dualmm simulate`` may write (the figures are those of :data:`dualmm.plots.FIGURES`,
``GENERIC_FIGURES`` and ``PLANT_FIGURES``)."""
