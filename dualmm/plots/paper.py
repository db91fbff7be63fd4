"""The paper's figures (Figs. 3–8) and the wheel speeds, from a simulation result.

Every function takes a result record (duck-typed: arrays ``t`` (K,), ``q`` (K, nq), ``v`` (K, nv),
``h``, ``hd``, ``e`` (K, 6) and ``wheels`` (K, 4), as :class:`dualmm.results.result.Result` has) and
returns a :class:`matplotlib.figure.Figure` built without pyplot, so nothing stays open in a
global figure manager; :func:`save_figures` writes them all as PNG files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from matplotlib.figure import Figure

from ..control.refinement import law_residual
from ..core.atomic import atomic_open, output_errors
from ..results.collision_run import recorded_scene
from ..results.grasp import TOOL_RELATIVE_POSE
from ..tasks.formation_task import FORMATION_LABELS
from ._style import (
    COLORS,
    DESIRED,
    LOG_FLOOR,
    OBJECT_COLOR,
    OBSTACLE_COLOR,
    PLATFORM_MIN_FOOTPRINT,
    log_scale,
    new_figure,
    place_axes,
    tex,
    time_axes,
)
from .speeds import (
    plot_actuator_torques,
    plot_arm_speeds,
    plot_grasp_stress,
    plot_internal_wrench,
    plot_platform_speeds,
    plot_wheel_speeds,
)

__all__ = [  # and the speed figures of dualmm.plots.speeds, which FIGURES lists
    "FIGURES",
    "GENERIC_FIGURES",
    "PLANT_FIGURES",
    "draw_obstacles",
    "plot_law_residual",
    "plot_paths",
    "plot_position_errors",
    "plot_shape_errors",
    "plot_stroboscope",
    "plot_task_errors",
    "save_figures",
]

# --- kinematics of the drawing ---------------------------------------------------------------


def _skeleton(robot: Any, q: npt.NDArray[np.float64]) -> dict[str, Any]:
    """Points to draw the robot at q: link segments, platform outline, tool positions (world, [m])."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    platform = _platform_outline(robot, data)
    # an arm's mount on the base: a post down to the platform's top, or to the floor (the base
    # frame's height) for a robot whose visuals have no platform box (PR2, Baxter), which would
    # otherwise float in a box that starts above the floor
    mount = platform[0, 2] if platform is not None else data.oMi[1].translation[2]
    segments = []
    for joint in range(2, model.njoints):
        parent = model.parents[joint]
        end = data.oMi[joint].translation
        if parent >= 2:
            segments.append(np.stack([data.oMi[parent].translation, end]))
        else:  # the first joint of an arm, on the base
            segments.append(np.stack([[end[0], end[1], mount], end]))
    tools = []
    for frame_id in robot.tool_frame_ids:
        tool = data.oMf[frame_id].translation.copy()
        segments.append(np.stack([data.oMi[model.frames[frame_id].parentJoint].translation, tool]))
        tools.append(tool)
    return {"segments": segments, "platform": platform, "tools": tools}


def _platform_outline(robot: Any, data: pin.Data) -> npt.NDArray[np.float64] | None:
    """(5, 3) closed top edge of the platform's box of largest footprint in the world, or None if
    it has none of at least :data:`PLATFORM_MIN_FOOTPRINT` (a small box on the base, e.g. a
    sensor, is not the platform)."""
    boxes = [
        g
        for g in robot.visual_model.geometryObjects
        if g.parentJoint == 1
        and hasattr(g.geometry, "halfSide")
        and 4.0 * g.geometry.halfSide[0] * g.geometry.halfSide[1] >= PLATFORM_MIN_FOOTPRINT
    ]
    if not boxes:
        return None
    box = max(boxes, key=lambda g: float(g.geometry.halfSide[0] * g.geometry.halfSide[1]))
    hx, hy, hz = box.geometry.halfSide
    corners = np.array([[hx, hy, hz], [-hx, hy, hz], [-hx, -hy, hz], [hx, -hy, hz], [hx, hy, hz]])
    placement = data.oMi[1] * box.placement
    return corners @ placement.rotation.T + placement.translation


def _tool_paths(robot: Any, q: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], ...]:
    """(K, 3) world paths [m] of the two tools over the configurations q (K, nq)."""
    model, data = robot.model, robot.data
    paths = np.empty((2, q.shape[0], 3))
    for k, q_k in enumerate(q):
        pin.forwardKinematics(model, data, q_k)
        for i, frame_id in enumerate(robot.tool_frame_ids):
            paths[i, k] = pin.updateFramePlacement(model, data, frame_id).translation
    return paths[0], paths[1]


def _set_limits_3d(ax: Any, points: npt.NDArray[np.float64], to_scale: bool) -> None:
    """Fit the axes of a 3D plot to ``points`` (N, 3): to scale (one metre is as long on every
    axis), or each axis stretched to its own range."""
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * max(float(np.max(high - low)), 1e-3)
    low, high = low - pad, high + pad
    if not to_scale:  # widen flat ranges so that a constant coordinate does not fill the box
        centre, half = 0.5 * (low + high), np.maximum(0.5 * (high - low), 0.1 * pad / 0.05)
        low, high = centre - half, centre + half
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(high - low) if to_scale else (1.0, 1.0, 0.7))


_AXES_3D = {"left": 0.0, "right": 0.5, "bottom": 0.1, "top": 0.6}
"""Margins [in] of a 3D figure: its axes draw their box, ticks and labels in about their own area
(:func:`save_figures` crops the file to what is drawn: the room they take depends on the box's
aspect, a flat youBot run or a tall PR2 one)."""


def _label_3d(ax: Any) -> None:
    ax.set_xlabel("x [m]", labelpad=12)  # clear of the tick labels
    ax.set_ylabel("y [m]", labelpad=12)
    ax.set_zlabel("z [m]", labelpad=10)


def _polyline(segments: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(3S − 1, 3) points drawing the S segments (S, 2, 3) as one line: each pair of ends, then a
    NaN row where the line breaks (one matplotlib artist rather than S)."""
    breaks = np.full((len(segments), 1, 3), np.nan)
    return np.concatenate([segments, breaks], axis=1).reshape(-1, 3)[:-1]


def _frame_indices(count: int, frames: int) -> npt.NDArray[np.intp]:
    return np.unique(np.linspace(0, count - 1, max(2, min(frames, count))).round().astype(int))


# --- the figures -----------------------------------------------------------------------------


def draw_obstacles(ax: Any, scene: Any, t: float = 0.0) -> list[np.ndarray]:
    """Draw the obstacles of a :class:`dualmm.scene.obstacles.Scene` on 3D axes at time t [s]: each one's
    footprint (:meth:`~dualmm.scene.obstacles.Obstacle.footprint`) at its lowest and highest z, joined by
    vertical edges. Returns the points drawn, (N, 3) per obstacle, to size the axes."""
    drawn = []
    for obstacle in scene.obstacles:
        outline = obstacle.footprint(t)
        z_min, z_max = obstacle.vertical_extent(t)
        rings = [np.column_stack([outline, np.full(len(outline), z)]) for z in (z_min, z_max)]
        for ring in rings:
            ax.plot(*ring.T, color=OBSTACLE_COLOR, lw=1.0)
        for corner in outline[:-1][:: max(1, (len(outline) - 1) // 8)]:  # at most 8 edges (a box: 4)
            ax.plot([corner[0]] * 2, [corner[1]] * 2, [z_min, z_max], color=OBSTACLE_COLOR, lw=0.6)
        drawn.append(np.vstack(rings))
    return drawn


def plot_stroboscope(result: Any, robot: Any, frames: int = 10, scene: Any = None) -> Figure:
    """Fig. 3: stroboscopic 3D view of the robot carrying the object.

    Draws the robot (links as lines from the Pinocchio joint placements, the platform's top
    outline, each arm's mount as a post down to the platform's top or, without a platform box in
    the visuals, to the floor) and the object (the bar between the tools) at ``frames`` evenly
    spaced instants, later instants darker, over the desired and actual paths of the point of
    interest.

    Args:
        result: the result record (uses ``t``, ``q``, ``h``, ``hd``).
        robot: the :class:`dualmm.model.robot.Robot` that was simulated.
        frames: number of instants drawn.
        scene: a :class:`dualmm.scene.obstacles.Scene` whose obstacles are drawn (at t = 0), or None.
    """
    figure = new_figure(8.0, 6.5)
    ax = figure.add_subplot(projection="3d")
    points = [np.asarray(result.h)[:, :3], np.asarray(result.hd)[:, :3]]
    if scene is not None:
        points.extend(draw_obstacles(ax, scene))
    indices = _frame_indices(len(result.t), frames)
    for n, k in enumerate(indices):
        shade = 0.25 + 0.75 * n / max(1, len(indices) - 1)
        drawing = _skeleton(robot, np.asarray(result.q[k]))
        links = np.concatenate(drawing["segments"])  # (2S, 3): one line per instant, broken by NaN rows
        ax.plot(*_polyline(links.reshape(-1, 2, 3)).T, color=(0.1, 0.1, 0.5), alpha=shade, lw=1.5)
        points.append(links)
        if drawing["platform"] is not None:
            ax.plot(*drawing["platform"].T, color="0.3", alpha=shade, lw=1.2)
            points.append(drawing["platform"])
        bar = np.stack(drawing["tools"])
        ax.plot(
            *bar.T, color=OBJECT_COLOR, alpha=shade, lw=4, label="object" if n == len(indices) - 1 else None
        )
    ax.plot(*np.asarray(result.hd)[:, :3].T, **DESIRED, label="desired point of interest")
    ax.plot(*np.asarray(result.h)[:, :3].T, color="tab:red", lw=1.2, label="point of interest")
    _set_limits_3d(ax, np.concatenate(points), to_scale=True)
    _label_3d(ax)
    ax.set_title(f"Stroboscopic movement ({len(indices)} instants over {result.t[-1]:.1f} s)")
    ax.legend(loc="upper left", fontsize="small")
    place_axes(figure, **_AXES_3D)
    return figure


def plot_paths(result: Any, robot: Any) -> Figure:
    """Fig. 4: paths of the two tools and of the point of interest against the desired path [m]."""
    figure = new_figure(8.0, 6.5)
    ax = figure.add_subplot(projection="3d")
    tool1, tool2 = _tool_paths(robot, np.asarray(result.q))
    h, hd = np.asarray(result.h), np.asarray(result.hd)
    ax.plot(*hd[:, :3].T, **DESIRED, label="desired point of interest")
    ax.plot(*h[:, :3].T, color="tab:red", lw=1.2, label="point of interest")
    ax.plot(*tool1.T, color=COLORS[0], lw=1.2, label=f"tool 1 ({robot.tools[0]})")
    ax.plot(*tool2.T, color=COLORS[1], lw=1.2, label=f"tool 2 ({robot.tools[1]})")
    for path, marker in ((h[:, :3], "o"), (tool1, "o"), (tool2, "o")):
        ax.scatter(*path[0], marker=marker, s=15, color="k")
    _set_limits_3d(ax, np.concatenate([hd[:, :3], h[:, :3], tool1, tool2]), to_scale=False)
    _label_3d(ax)
    ax.set_title("Paths of the tools and of the point of interest\n(dots: start; axes not to scale)")
    ax.legend(loc="upper left", fontsize="small")
    place_axes(figure, **_AXES_3D)
    return figure


def _labels(result: Any) -> tuple[str, ...]:
    """The names of the rows of ``result.e``: the task's (:attr:`dualmm.results.result.Result.labels`),
    the formation's for a record without them."""
    return tuple(getattr(result, "labels", FORMATION_LABELS))


def _error_panels(figure: Figure, rows: int) -> tuple[list[Any], list[Any]]:
    """``rows`` panels of errors over time on a linear scale (left) and of |e| on a log scale
    (right, where the w^k decay is a straight line and the steady-state floor shows)."""
    axes = figure.subplots(rows, 2, sharex=True, squeeze=False)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.4)
    for ax in axes[:, 1]:
        log_scale(ax)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return list(axes[:, 0]), list(axes[:, 1])


def _plot_error(ax: Any, ax_log: Any, t: Any, error: Any, color: str, label: str) -> None:
    ax.plot(t, error, color=color, label=label)
    ax_log.plot(t, np.maximum(np.abs(error), LOG_FLOOR), color=color, label=f"|{label}|")


def plot_position_errors(result: Any) -> Figure:
    """Fig. 5: position errors of the point of interest e_x, e_y, e_z [m] over time, and |e| on
    a log scale."""
    figure = new_figure(11.0, 4.5)
    (ax,), (ax_log,) = _error_panels(figure, 1)
    t, e, labels = np.asarray(result.t), np.asarray(result.e), _labels(result)
    for row in range(3):
        _plot_error(ax, ax_log, t, e[:, row], COLORS[row], f"$e_{{{tex(labels[row])}}}$")
    ax.set_ylabel("position error [m]")
    ax_log.set_ylabel("|position error| [m]")
    figure.suptitle("Errors of position of the point of interest (hd − h)")
    ax.legend()
    ax_log.legend()
    place_axes(figure, top=0.6)
    return figure


def plot_shape_errors(result: Any) -> Figure:
    """Fig. 6: shape errors of the object: e_d [m] and e_θ, e_φ [rad] over time, and their
    magnitudes on a log scale."""
    figure = new_figure(11.0, 5.5)
    (ax_d, ax_angles), (log_d, log_angles) = _error_panels(figure, 2)
    t, e, labels = np.asarray(result.t), np.asarray(result.e), _labels(result)
    _plot_error(ax_d, log_d, t, e[:, 3], COLORS[0], f"$e_{{{tex(labels[3])}}}$")
    ax_d.set_ylabel("distance error [m]")
    log_d.set_ylabel("|distance error| [m]")
    for row, color in ((4, COLORS[1]), (5, COLORS[2])):
        _plot_error(ax_angles, log_angles, t, e[:, row], color, f"$e_{{{tex(labels[row])}}}$")
    ax_angles.set_ylabel("angle error [rad]")
    log_angles.set_ylabel("|angle error| [rad]")
    for ax in (ax_d, ax_angles, log_d, log_angles):
        ax.legend()
    figure.suptitle("Errors of shape of the object (hd − h, angles wrapped)")
    place_axes(figure, top=0.6)
    return figure


def plot_law_residual(result: Any) -> Figure:
    """Beside Figs. 5–6: max_i |e_i(k+1) − W_i e_i(k)| per period (log scale), how far the robot's
    step is from the contraction e(k+1) = W e(k) of Eq. (8), with the refinement of the run
    (``result.extras["law_residual"]``, :func:`dualmm.control.refinement.law_residual`).

    A result without the series (saved before it existed) has it computed from ``e`` and the
    gains in its parameters.
    """
    figure = new_figure(8.0, 4.0)
    (ax,) = time_axes(figure, 1)
    t, extras = np.asarray(result.t), getattr(result, "extras", {})
    residual = np.asarray(
        extras["law_residual"]
        if "law_residual" in extras
        else law_residual(result.e, result.parameters["gains"], result.task["angle_rows"]),
        dtype=np.float64,
    )
    shown = np.isfinite(residual)
    floor = np.finfo(np.float64).tiny  # an exact step (0) at the bottom of the log axis
    ax.plot(t[shown], np.maximum(residual[shown], floor), color=COLORS[0], lw=1)
    log_scale(ax)
    refinement = result.parameters.get("refinement") or {}
    corrections = refinement.get("iterations", 0)
    ax.set_ylabel(r"$\max_i |e_i(k+1) - W_i e_i(k)|$ [m, rad]")
    ax.set_title(
        f"Residual of the discrete law e(k+1) = W e(k) ({corrections} Gauss–Newton corrections a period)"
    )
    place_axes(figure)
    return figure


def plot_task_errors(result: Any) -> Figure:
    """The tracking error e = wrap(hd − h) of every task row over time, one panel per unit
    (rows named by the task's labels, units from ``result.task["units"]``)."""
    t, e, labels = np.asarray(result.t), np.asarray(result.e), _labels(result)
    units = tuple(getattr(result, "task", {}).get("units", ("",) * len(labels)))
    groups = list(dict.fromkeys(units))
    figure = new_figure(8.0, 2.5 + 2.0 * len(groups))
    axes = time_axes(figure, len(groups))
    for row, (label, unit) in enumerate(zip(labels, units)):
        axes[groups.index(unit)].plot(t, e[:, row], label=f"$e_{{{tex(label)}}}$")
    for ax, unit in zip(axes, groups):
        ax.set_ylabel(f"error [{unit}]" if unit else "error")
        ax.legend(ncol=4, fontsize="small")
    axes[0].set_title("Task errors (hd − h, angles wrapped)")
    place_axes(figure)
    return figure


FIGURES = {
    "fig3_stroboscope": lambda result, robot: plot_stroboscope(
        result, robot, scene=recorded_scene(getattr(result, "parameters", None) or {})
    ),
    "fig4_paths": lambda result, robot: plot_paths(result, robot),
    "fig5_position_errors": lambda result, robot: plot_position_errors(result),
    "fig6_shape_errors": lambda result, robot: plot_shape_errors(result),
    "law_residual": lambda result, robot: plot_law_residual(result),
    "fig7_platform_speeds": lambda result, robot: plot_platform_speeds(result, robot),
    "fig8_arm_speeds": lambda result, robot: plot_arm_speeds(result, robot),
    "wheel_speeds": lambda result, robot: plot_wheel_speeds(result, robot),
}
"""File stem → function building the figure from (result, robot), for a formation task's result."""

GENERIC_FIGURES = {
    "task_errors": lambda result, robot: plot_task_errors(result),
    "platform_speeds": FIGURES["fig7_platform_speeds"],
    "arm_speeds": FIGURES["fig8_arm_speeds"],
    "wheel_speeds": FIGURES["wheel_speeds"],
}
"""The figures of a result of any other task (the paper's Figs. 3–6 draw the formation)."""

PLANT_FIGURES = {
    "internal_wrench": (
        ("internal_force", "internal_moment"),
        lambda result, robot: plot_internal_wrench(result),
    ),
    "actuator_torques": (("actuator_torque",), lambda result, robot: plot_actuator_torques(result, robot)),
}
"""File stem → (the ``result.extras`` it needs, its builder): drawn only for runs whose plant
recorded them (the MuJoCo plant)."""


def save_figures(result: Any, robot: Any, out_dir: str | Path) -> list[Path]:
    """Write every figure of :data:`FIGURES` (of :data:`GENERIC_FIGURES` for a task other than the
    formation), ``grasp_stress`` when the result records the tools' relative pose, and those of
    :data:`PLANT_FIGURES` whose records the run has, as
    ``out_dir/<name>.png``; returns the paths.

    A robot without a mecanum base gets no wheel-speed figure. The folder is created if needed;
    each file is replaced atomically (:func:`dualmm.core.atomic.atomic_open`).

    Raises:
        OutputError: a figure cannot be written.
    """
    out_dir = Path(out_dir)
    with output_errors(out_dir):
        out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    figures = FIGURES if _labels(result) == FORMATION_LABELS else GENERIC_FIGURES
    extras = getattr(result, "extras", {})
    plant_figures = {
        name: build for name, (needs, build) in PLANT_FIGURES.items() if set(needs) <= set(extras)
    }
    if TOOL_RELATIVE_POSE in extras:
        figures = {**figures, "grasp_stress": lambda result, robot: plot_grasp_stress(result)}
    for name, build in {**figures, **plant_figures}.items():
        if name == "wheel_speeds" and getattr(robot, "base", None) is None:
            continue  # no mecanum base: no wheels to draw
        path = out_dir / f"{name}.png"
        figure = build(result, robot)
        # a 2D figure is laid out by place_axes and drawn once, as it is; a 3D one's box, ticks
        # and labels take a room that depends on the box's aspect: cropped to its ink
        tight = "tight" if any(ax.name == "3d" for ax in figure.axes) else None
        with atomic_open(path, "wb") as stream:
            figure.savefig(stream, format="png", bbox_inches=tight)
        paths.append(path)
    return paths
