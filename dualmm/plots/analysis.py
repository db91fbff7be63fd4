"""Figures of the analysis (:mod:`dualmm.analysis`): Jacobian checks, singular sets, the
contraction e(k+1) = W e(k), solver comparisons and the platform/arm split of the motion.

Each ``plot_*`` function returns a :class:`matplotlib.figure.Figure` built without pyplot; the
numbers come from :mod:`dualmm.analysis`, where tests and notebooks can print them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from ..analysis import (
    LITERAL,
    JacobianComparison,
    contraction_residual,
    limit_ratios,
    motion_split,
    path_split,
    shape_conditioning_map,
    task_sigma_min,
)
from ..model.robot import Robot
from ..tasks import ANGLE_CONVENTIONS, AngleConvention

__all__ = [
    "plot_error_contraction",
    "plot_jacobian_errors",
    "plot_motion_split",
    "plot_shape_conditioning_maps",
    "plot_solver_comparison",
    "plot_task_sigma_min",
    "plot_task_singular_values",
]

_DPI = 100
_TEX = ("x", "y", "z", "d", r"\theta", r"\phi")
_COLORS = {"spherical": "tab:blue", "paper": "tab:orange", LITERAL: "tab:red"}


def plot_jacobian_errors(comparisons: JacobianComparison | Sequence[JacobianComparison]) -> Figure:
    """Histograms of log10 of the largest Jacobian differences, one panel per angle convention.

    Args:
        comparisons: results of :func:`compare_task_jacobians`.
    """
    if isinstance(comparisons, JacobianComparison):
        comparisons = [comparisons]
    figure = Figure(figsize=(4.2 * len(comparisons), 3.4), dpi=_DPI, layout="constrained")
    axes = figure.subplots(1, len(comparisons), squeeze=False, sharey=True)[0]
    floor = np.finfo(np.float64).tiny
    for ax, comparison in zip(axes, comparisons):
        series = comparison.series()
        logs = {name: np.log10(np.maximum(values, floor)) for name, values in series.items()}
        low = min(float(v.min()) for v in logs.values())
        high = max(float(v.max()) for v in logs.values())
        bins = np.linspace(np.floor(max(low, -17.0)), np.ceil(high) + 0.01, 40)
        styles = (
            {"color": "tab:green", "alpha": 0.6},
            {"color": "tab:blue", "histtype": "step", "lw": 2.5},
            {"color": "tab:orange", "histtype": "step", "lw": 1.2, "ls": "--"},
        )
        for (name, values), style in zip(logs.items(), styles):
            ax.hist(np.maximum(values, bins[0]), bins=bins, label=name, **style)
        ax.set_xlabel(r"$\log_{10}\ \max_{ij} |\Delta J_{ij}|$")
        ax.set_title(f"angles = {comparison.angles!r}, {len(comparison.jacobian_scale)} configurations")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("configurations")
    axes[0].legend(fontsize="small")
    return figure


def plot_task_singular_values(values: Mapping[str, npt.ArrayLike]) -> Figure:
    """The six singular values of J, one box per index, for each convention (log scale).

    Args:
        values: ``{convention: (N, 6)}`` from :func:`task_singular_values`.
    """
    figure = Figure(figsize=(7.5, 3.6), dpi=_DPI, layout="constrained")
    ax = figure.subplots()
    width = 0.8 / max(1, len(values))
    floor = 1e-18
    dim = max((np.shape(sigma)[1] for sigma in values.values()), default=0)
    for n, (name, sigma) in enumerate(values.items()):
        sigma = np.asarray(sigma, dtype=np.float64)
        sigma = np.maximum(sigma[~np.isnan(sigma).any(axis=1)], floor)
        positions = np.arange(1, sigma.shape[1] + 1) + (n - (len(values) - 1) / 2) * width
        boxes = ax.boxplot(
            sigma,
            positions=positions,
            widths=0.9 * width,
            patch_artist=True,
            showfliers=False,
            medianprops={"color": "k"},
        )
        color = _COLORS.get(name, f"C{n}")
        for box in boxes["boxes"]:
            box.set(facecolor=color, alpha=0.6)
        ax.plot([], [], color=color, lw=6, alpha=0.6, label=f"{name} ({len(sigma)} configurations)")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(1, dim + 1), [rf"$\sigma_{i}$" for i in range(1, dim + 1)])
    ax.axhline(np.finfo(np.float64).eps, color="k", ls=":", lw=1)
    ax.text(0.6, 2 * np.finfo(np.float64).eps, "machine ε", fontsize="small")
    ax.set_ylabel("singular value of J")
    ax.set_title("Singular values of the 6 × nv task Jacobian at random configurations")
    ax.legend(fontsize="small", loc="center left")
    ax.grid(True, axis="y", alpha=0.3)
    return figure


def plot_shape_conditioning_maps(
    conventions: Sequence[AngleConvention] = ANGLE_CONVENTIONS, n_azimuth: int = 144, n_elevation: int = 72
) -> Figure:
    """Maps of :func:`shape_conditioning` over the directions of r, one panel per convention,
    with the exact singular sets drawn over them (dashed).

    Spherical: the poles (elevation ±90°, a vertical object). Paper: the meridians at azimuth
    ±90° (r_x = 0: the object in the world Y–Z plane), which contain the world Y axis and the poles.
    """
    figure = Figure(figsize=(5.0 * len(conventions), 3.4), dpi=_DPI, layout="constrained")
    axes = figure.subplots(1, len(conventions), squeeze=False, sharey=True)[0]
    floor = 1e-3
    norm = LogNorm(vmin=floor, vmax=1.0)
    images = []
    for ax, convention in zip(axes, conventions):
        azimuth, elevation, values = shape_conditioning_map(convention, n_azimuth, n_elevation)
        images.append(
            ax.pcolormesh(
                azimuth, elevation, np.maximum(values, floor), norm=norm, cmap="viridis", shading="nearest"
            )
        )
        for level in (-90.0, 90.0):
            ax.axhline(level, color="w", ls="--", lw=2)
            if convention == "paper":
                ax.axvline(level, color="w", ls="--", lw=2)
        if convention == "paper":
            ax.plot([-90, 90], [0, 0], "w*", ms=10)
        ax.set_xlabel(r"azimuth of $r$, atan2($r_y$, $r_x$) [deg]")
        ax.set_xticks(np.arange(-180, 181, 90))
        ax.set_yticks(np.arange(-90, 91, 45))
        ax.set_title(f"angles = {convention!r}")
    axes[0].set_ylabel("elevation of $r$ [deg]")
    figure.colorbar(
        images[-1], ax=list(axes), label=r"$\sigma_{min}/\sigma_{max}$ of diag(1,d,d) ∂(d,θ,φ)/∂r"
    )
    return figure


def plot_task_sigma_min(
    x: npt.ArrayLike, curves: Mapping[str, npt.ArrayLike], xlabel: str, title: str = ""
) -> Figure:
    """σ_min of J along a one-parameter family of configurations, one curve per label (log y).

    Args:
        x: (N,) the parameter.
        curves: ``{label: (N,) σ_min}`` (NaN: singular, not drawn).
        xlabel: the parameter's name and unit.
        title: the figure's title.
    """
    figure = Figure(figsize=(7.0, 3.2), dpi=_DPI, layout="constrained")
    ax = figure.subplots()
    x = np.asarray(x, dtype=np.float64)
    for n, (label, values) in enumerate(curves.items()):
        values = np.maximum(np.asarray(values, dtype=np.float64), 1e-18)
        ax.semilogy(x, values, color=_COLORS.get(label, f"C{n}"), label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$\sigma_{min}(J)$")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return figure


def plot_error_contraction(
    t: npt.ArrayLike, errors: Mapping[str, npt.ArrayLike], gains: npt.ArrayLike
) -> Figure:
    """|e_i(k)| against the prediction w_i^k |e_i(0)| of Eq. (14), and the residual of e(k+1) = W e(k).

    Args:
        t: (K,) times [s].
        errors: ``{label: (K, 6) errors}``, e.g. the linearised plant and the real kinematics.
        gains: W's diagonal, a scalar or (6,).
    """
    t = np.asarray(t, dtype=np.float64)
    dim = np.shape(next(iter(errors.values())))[1]
    w = np.broadcast_to(np.asarray(gains, dtype=np.float64), (dim,))
    tex = _TEX if dim == len(_TEX) else tuple(str(row + 1) for row in range(dim))
    figure = Figure(figsize=(8.0, 5.6), dpi=_DPI, layout="constrained")
    ax_error, ax_residual = figure.subplots(2, 1, sharex=True)
    floor = 1e-18
    styles = ("-", "--", ":")
    for n, (label, e) in enumerate(errors.items()):
        e = np.asarray(e, dtype=np.float64)
        for row in range(dim):
            ax_error.semilogy(
                t,
                np.maximum(np.abs(e[:, row]), floor),
                color=f"C{row}",
                ls=styles[n % 3],
                lw=1.2,
                label=f"$e_{{{tex[row]}}}$ ({label})" if n == 0 else None,
            )
        ax_residual.semilogy(
            t[1:], np.maximum(contraction_residual(e, w), floor), ls=styles[n % 3], color="k", label=label
        )
        ax_error.plot([], [], color="k", ls=styles[n % 3], label=label)
    first = np.asarray(next(iter(errors.values())), dtype=np.float64)
    k = np.arange(len(t))
    for row in range(dim):
        if first[0, row] != 0.0:
            prediction = np.abs(first[0, row]) * w[row] ** k
            ax_error.semilogy(t, np.maximum(prediction, floor), color=f"C{row}", lw=5, alpha=0.2)
    ax_error.plot([], [], color="0.5", lw=5, alpha=0.4, label=r"$w^k\,|e(0)|$ (Eq. (14))")
    ax_error.set_ylabel("|e| [m, rad]")
    ax_error.set_title("Error contraction: each coordinate against the prediction of Eq. (14)")
    ax_error.legend(fontsize="x-small", ncol=3)
    ax_residual.set_ylabel(r"$\max_i |e_i(k+1) - w_i e_i(k)|$")
    ax_residual.set_xlabel("t [s]")
    ax_residual.legend(fontsize="small")
    for ax in (ax_error, ax_residual):
        ax.grid(True, which="major", alpha=0.3)
    return figure


def plot_solver_comparison(results: Mapping[str, Any], title: str = "", robot: Robot | None = None) -> Figure:
    """Errors, speeds and limit margins of several runs of one scenario, one colour per run.

    Panels (shared time axis): ‖e_xyz‖ [m]; ‖(e_d, e_θ, e_φ)‖ [m, rad mixed]; with ``robot``,
    σ_min of the task Jacobian at each recorded state (in the run's angle convention); the
    joint-speed and wheel-speed ratios of :func:`limit_ratios` (1 = limit, dotted; the wheel panel
    only when a run has a mecanum base); the joint-position margin [rad] (0 = limit). A run that
    stopped ends early, marked with a cross.

    Args:
        results: ``{label: Result}``.
        title: the figure's title.
        robot: the robot that was simulated, to draw σ_min(J); None leaves that panel out.
    """
    names = ["position", "shape", "sigma", "joint_speed", "wheel_speed", "margin"]
    if robot is None:
        names.remove("sigma")
    if not any(result.limits.get("max_wheel_speed") for result in results.values()):
        names.remove("wheel_speed")  # no mecanum base in any run
    figure = Figure(figsize=(8.0, 1.7 * len(names)), dpi=_DPI, layout="constrained")
    axes = dict(zip(names, figure.subplots(len(names), 1, sharex=True)))
    floor = 1e-12
    for n, (label, result) in enumerate(results.items()):
        t, e = np.asarray(result.t), np.asarray(result.e)
        ratios = limit_ratios(result)
        series = {
            "position": np.maximum(np.linalg.norm(e[:, :3], axis=1), floor),
            "shape": np.maximum(np.linalg.norm(e[:, 3:], axis=1), floor),
            "joint_speed": ratios["joint_speed"],
            "wheel_speed": ratios["wheel_speed"],
            "margin": ratios["joint_position_margin"],
        }
        if robot is not None:
            series["sigma"] = task_sigma_min(robot, result.q, result.parameters.get("angles", "spherical"))
        status = "" if result.status == "completed" else f" — {result.status} at t = {t[-1]:.2f} s"
        for name, ax in axes.items():
            values = series[name]
            ax.plot(
                t, values, color=f"C{n}", lw=1.3, label=f"{label}{status}" if name == "position" else None
            )
            if result.status != "completed":
                ax.plot(t[-1], values[-1], "x", color=f"C{n}", ms=8, mew=2)
    labels = {
        "position": r"$\|e_{xyz}\|$ [m]",
        "shape": r"$\|(e_d, e_\theta, e_\phi)\|$",
        "sigma": r"$\sigma_{min}(J)$",
        "joint_speed": "joint speed / limit",
        "wheel_speed": "wheel speed / limit",
        "margin": "joint position\nmargin [rad]",
    }
    for name, ax in axes.items():
        if name in ("position", "shape", "sigma", "joint_speed", "wheel_speed"):
            ax.set_yscale("log")
        if name in ("joint_speed", "wheel_speed"):
            ax.axhline(1.0, color="k", ls=":", lw=1)
        if name == "margin":
            ax.axhline(0.0, color="k", ls=":", lw=1)
        ax.set_ylabel(labels[name])
        ax.grid(True, alpha=0.3)
    axes[names[-1]].set_xlabel("t [s]")
    axes["position"].legend(fontsize="small")
    axes["position"].set_title(title)
    return figure


def plot_motion_split(robot: Robot, results: Mapping[str, Any]) -> Figure:
    """The platform/arm split of the point of interest's motion, for runs with different weights.

    Left: ‖ċ‖ from the platform (solid) and from the arms (dashed) over time. Right: the share of
    the path ∫‖ċ‖dt that the platform delivers.

    Args:
        robot: the robot that was simulated.
        results: ``{label: Result}``.
    """
    figure = Figure(figsize=(9.0, 3.6), dpi=_DPI, layout="constrained")
    ax_time, ax_share = figure.subplots(1, 2, width_ratios=(2.2, 1))
    shares = []
    for n, (label, result) in enumerate(results.items()):
        from_platform, from_arms = motion_split(robot, result)
        speed_platform = np.linalg.norm(from_platform, axis=1)
        speed_arms = np.linalg.norm(from_arms, axis=1)
        ax_time.plot(result.t, speed_platform, color=f"C{n}", label=f"{label}: platform")
        ax_time.plot(result.t, speed_arms, color=f"C{n}", ls="--", label=f"{label}: arms")
        path_platform, path_arms = path_split(robot, result)
        shares.append(path_platform / max(path_platform + path_arms, np.finfo(np.float64).tiny))
    ax_time.set_xlabel("t [s]")
    ax_time.set_ylabel(r"$\|\dot c\|$ contributed [m/s]")
    ax_time.legend(fontsize="x-small", ncol=2)
    ax_time.grid(True, alpha=0.3)
    ax_share.bar(range(len(shares)), shares, color=[f"C{n}" for n in range(len(shares))])
    ax_share.set_xticks(range(len(shares)), list(results), rotation=20, fontsize="small")
    ax_share.set_ylim(0.0, 1.0)
    ax_share.set_ylabel("platform share of the path")
    ax_share.grid(True, axis="y", alpha=0.3)
    return figure
