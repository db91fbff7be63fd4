"""Figures of what the robot did: platform, arm and wheel speeds against their limits (commanded
and applied), the grasp stress, and the plant's records (internal wrench, actuator torques).

Each takes a result record (duck-typed as :mod:`dualmm.plots.paper` describes) and returns a
:class:`matplotlib.figure.Figure` built without pyplot.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..results.grasp import TOOL_RELATIVE_POSE, grasp_deviation
from ._style import (
    COLORS,
    LEGEND_OUTSIDE,
    new_figure,
    place_axes,
    time_axes,
)

__all__ = [
    "plot_actuator_torques",
    "plot_arm_speeds",
    "plot_grasp_stress",
    "plot_internal_wrench",
    "plot_platform_speeds",
    "plot_wheel_speeds",
]


def _limit_lines(ax: Any, limit: float | None, label: str) -> None:
    if limit is not None and np.isfinite(limit):
        ax.axhline(limit, color="k", ls=":", lw=1, label=label)
        ax.axhline(-limit, color="k", ls=":", lw=1)


def _limit_or_note(ax: Any, values: Any, limit: float, unit: str) -> None:
    """The ±limit lines when ``values`` come within half of it, else a note that it is off scale."""
    if not np.isfinite(limit):
        return
    if np.max(np.abs(values), initial=0.0) > 0.5 * limit:
        _limit_lines(ax, limit, f"limit ±{limit:.3g} {unit}")
    else:
        ax.text(0.01, 0.03, f"limit ±{limit:.3g} {unit}, off scale", transform=ax.transAxes, fontsize="small")


def _commanded(result: Any) -> Any:
    """The commanded velocities (K, nv) where they differ from the applied ones, else None."""
    extras = getattr(result, "extras", None) or {}
    command = extras.get("v_command")
    if command is None or np.array_equal(np.asarray(command)[:-1], np.asarray(result.v)[:-1]):
        return None
    return np.asarray(command)


def _plot_commanded(ax: Any, t: Any, values: Any, color: str, first: bool) -> None:
    """The commanded series as a thin dashed line over the applied one (labelled once)."""
    ax.plot(t, values, color=color, ls="--", lw=0.8, alpha=0.8, label="commanded (dashed)" if first else None)


def plot_platform_speeds(result: Any, robot: Any | None = None) -> Figure:
    """Fig. 7: platform speeds u_l, u_m [m/s] and ω [rad/s] (Eq. (5) inputs) over time.

    With ``robot``, its platform speed limits are drawn as dotted lines when a speed comes within
    half of them.
    """
    figure = new_figure(9.0, 5.5)
    ax_linear, ax_angular = time_axes(figure, 2)
    t, v = np.asarray(result.t), np.asarray(result.v)
    limits = None if robot is None else np.asarray(robot.platform_speed_limits)
    ax_linear.plot(t, v[:, 0], color=COLORS[0], label="$u_l$ (forward)")
    ax_linear.plot(t, v[:, 1], color=COLORS[1], label="$u_m$ (left)")
    ax_linear.set_ylabel("linear speed [m/s]")
    ax_angular.plot(t, v[:, 2], color=COLORS[2], label=r"$\omega$")
    ax_angular.set_ylabel("angular speed [rad/s]")
    command = _commanded(result)
    if command is not None:
        for row, ax in ((0, ax_linear), (1, ax_linear), (2, ax_angular)):
            _plot_commanded(ax, t, command[:, row], COLORS[row], row != 1)
    if limits is not None:
        _limit_or_note(ax_linear, v[:, :2], float(np.min(limits[:2])), "m/s")
        _limit_or_note(ax_angular, v[:, 2], float(limits[2]), "rad/s")
    ax_linear.legend(**LEGEND_OUTSIDE)
    ax_angular.legend(**LEGEND_OUTSIDE)
    ax_linear.set_title("Omnidirectional platform speeds")
    place_axes(figure)
    return figure


def plot_arm_speeds(result: Any, robot: Any | None = None) -> Figure:
    """Fig. 8: joint speeds of each arm [rad/s] over time, one panel per arm.

    With ``robot``, the arms' joints are found from ``robot.arm_velocity_indices`` and the joint
    speed limit is drawn (or noted, when the speeds stay below half of it); without it,
    v[:, 3:7] and v[:, 7:11] are taken as the two arms.
    """
    figure = new_figure(9.0, 6.0)
    axes = time_axes(figure, 2)
    t, v = np.asarray(result.t), np.asarray(result.v)
    command = _commanded(result)
    if robot is not None:
        arms = [np.asarray(i) for i in robot.arm_velocity_indices]
        max_speed = robot.joint_limits()[2]
    else:
        arms, max_speed = [np.arange(3, 7), np.arange(7, 11)], None
    for arm, (ax, indices) in enumerate(zip(axes, arms), start=1):
        lines = [
            ax.plot(t, v[:, index], label=rf"$\dot q_{{{n + 1}{arm}}}$")[0] for n, index in enumerate(indices)
        ]
        if command is not None:
            for n, (index, line) in enumerate(zip(indices, lines)):
                _plot_commanded(ax, t, command[:, index], line.get_color(), n == 0)
        if max_speed is not None:
            _limit_or_note(ax, v[:, indices], float(np.min(max_speed[indices - 3])), "rad/s")
        ax.set_ylabel(f"arm {arm} joint speed [rad/s]")
        ax.legend(**LEGEND_OUTSIDE)
    axes[0].set_title("Robotic arm joint speeds")
    place_axes(figure)
    return figure


def plot_wheel_speeds(result: Any, robot: Any | None = None) -> Figure:
    """The four mecanum wheel speeds [rad/s] over time, with the wheel-speed limit.

    Wheels in the order front-left, front-right, rear-left, rear-right (:mod:`dualmm.model.mecanum`).
    """
    figure = new_figure(9.0, 4.5)
    (ax,) = time_axes(figure, 1)
    t, wheels = np.asarray(result.t), np.asarray(result.wheels)
    base = None if robot is None else robot.base
    command = _commanded(result)
    for n, name in enumerate(("front left", "front right", "rear left", "rear right")):
        ax.plot(t, wheels[:, n], color=COLORS[n], label=name)
    if base is not None:
        _limit_lines(ax, float(base.max_wheel_speed), f"limit ±{base.max_wheel_speed:g} rad/s")
        if command is not None:
            commanded_wheels = base.wheel_speeds(command[:, :3])
            for n in range(4):
                _plot_commanded(ax, t, commanded_wheels[:, n], COLORS[n], n == 0)
    ax.set_ylabel("wheel speed [rad/s]")
    ax.set_title("Mecanum wheel speeds" + ("" if base is not None or robot is None else " (no mecanum base)"))
    ax.legend(**LEGEND_OUTSIDE)
    place_axes(figure)
    return figure


def plot_grasp_stress(result: Any) -> Figure:
    """What a rigidly grasped object would absorb: the drift of the tools' relative pose T1⁻¹T2
    from the start (:func:`dualmm.results.grasp.grasp_deviation`), translation along and across the segment
    [m] and rotation, twist, bending [rad], over time. Needs ``result.extras["tool_relative_pose"]``.
    """
    figure = new_figure(8.0, 5.5)
    ax_translation, ax_rotation = time_axes(figure, 2)
    t, deviation = np.asarray(result.t), grasp_deviation(result.extras[TOOL_RELATIVE_POSE])
    ax_translation.plot(t, deviation["along"], color=COLORS[0], label="along the segment")
    ax_translation.plot(t, deviation["across"], color=COLORS[1], label="across")
    ax_translation.set_ylabel("relative translation drift [m]")
    for n, name in enumerate(("rotation", "twist", "bending")):
        ax_rotation.plot(t, deviation[name], color=COLORS[n + 1], label=name)
    ax_rotation.set_ylabel("relative rotation drift [rad]")
    for ax in (ax_translation, ax_rotation):
        ax.legend(fontsize="small")
    ax_translation.set_title("Grasp stress: the tools' relative pose since the start")
    place_axes(figure)
    return figure


def plot_internal_wrench(result: Any) -> Figure:
    """The internal force f_I [N] and moment m_I [N·m] in the carried object over time, world frame.

    Needs ``result.extras["internal_force"]`` and ``["internal_moment"]`` (K, 3) (a physics plant's
    records, :mod:`dualmm.plants.internal_wrench`); draws their x, y, z components, their norms,
    and, when recorded, the squeeze (f_I along the object, > 0 compression) and the twist (m_I about
    it).
    """
    extras = result.extras
    figure = new_figure(8.0, 6.0)
    ax_force, ax_moment = time_axes(figure, 2)
    t = np.asarray(result.t)
    panels = (
        (ax_force, "internal_force", "internal_squeeze", "f", "squeeze", "internal force [N]"),
        (ax_moment, "internal_moment", "internal_twist", "m", "twist", "internal moment [N·m]"),
    )
    for ax, name, along, symbol, along_label, ylabel in panels:
        series = np.asarray(extras[name])
        for row, axis in enumerate("xyz"):
            ax.plot(t, series[:, row], color=COLORS[row], lw=1, label=f"${symbol}_{{I,{axis}}}$")
        ax.plot(t, np.linalg.norm(series, axis=1), color="k", lw=1.5, label=f"$\\|{symbol}_I\\|$")
        if along in extras:
            ax.plot(t, np.asarray(extras[along]), color=COLORS[3], ls="--", lw=1, label=along_label)
        ax.set_ylabel(ylabel)
        ax.legend(ncol=5, fontsize="small", loc="upper right")
    ax_force.set_title("Internal wrench of the carried object (world frame)")
    place_axes(figure)
    return figure


def plot_actuator_torques(result: Any, robot: Any | None = None) -> Figure:
    """The arm joints' servo torques [N·m] over time, one panel per arm, with the torque limits.

    Needs ``result.extras["actuator_torque"]`` (K, nv) in the order of v (a physics plant's
    record). With ``robot``, the arms are ``robot.arm_velocity_indices`` and each joint's limit
    ``robot.model.effortLimit`` is drawn dotted in its colour; without it, v[:, 3:7] and v[:, 7:11].
    """
    torque = np.asarray(result.extras["actuator_torque"])
    figure = new_figure(8.0, 6.0)
    axes = time_axes(figure, 2)
    t = np.asarray(result.t)
    if robot is not None:
        arms = [np.asarray(i) for i in robot.arm_velocity_indices]
        effort = np.asarray(robot.model.effortLimit)
    else:
        arms, effort = [np.arange(3, 7), np.arange(7, 11)], None
    for arm, (ax, indices) in enumerate(zip(axes, arms), start=1):
        for n, index in enumerate(indices):
            (line,) = ax.plot(t, torque[:, index], lw=1, label=rf"$\tau_{{{n + 1}{arm}}}$")
            if effort is not None and np.isfinite(effort[index]) and effort[index] > 0:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * effort[index], color=line.get_color(), ls=":", lw=1)
        ax.set_ylabel(f"arm {arm} joint torque [N·m]")
        ax.legend(ncol=5, fontsize="small", loc="upper right")
    axes[0].set_title("Arm servo torques (dotted: each joint's torque limit)")
    place_axes(figure)
    return figure
