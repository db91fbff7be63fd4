"""Figures and the numbers behind them for the notebooks: Jacobian checks, singular sets, the
contraction e(k+1) = W e(k), solver comparisons.

:mod:`dualmm.plots` draws the paper's Figs. 3–8 from one run; this module draws what the paper
does not show but a reader needs to trust it: how well the task Jacobian of Eq. (6) is computed,
where the formation coordinates of Eq. (3) are singular, how the error contracts, and how the
solvers compare near singularities and limits. Each ``plot_*`` function returns a
:class:`matplotlib.figure.Figure` built without pyplot; the functions that compute the plotted
numbers are public too, so that tests and notebooks can print them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from ._checks import as_array, positive_finite
from .analytic import AnalyticModel
from .configuration import Configuration
from .errors import InvalidArrayError, InvalidParameterError, SingularFormationError
from .formation import (
    ANGLE_CONVENTIONS,
    AngleConvention,
    Formation,
    check_angles,
    formation_coordinates,
    shape_gradient,
    task_difference,
)
from .robot import Robot

__all__ = [
    "LITERAL",
    "JacobianComparison",
    "compare_task_jacobians",
    "contraction_residual",
    "finite_difference_task_jacobian",
    "limit_ratios",
    "linear_plant_errors",
    "literal_centroid_task",
    "motion_split",
    "path_split",
    "plot_error_contraction",
    "plot_jacobian_errors",
    "plot_motion_split",
    "plot_shape_conditioning_maps",
    "plot_solver_comparison",
    "plot_task_sigma_min",
    "plot_task_singular_values",
    "shape_conditioning",
    "shape_conditioning_map",
    "task_sigma_min",
    "task_singular_values",
]

LITERAL = "literal"
"""Name of the paper's Eq. (3) read literally: θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) of the
centroid (not a usable convention: its task Jacobian has rank 4; see :func:`literal_centroid_task`)."""

_DPI = 100
_TEX = ("x", "y", "z", "d", r"\theta", r"\phi")
_COLORS = {"spherical": "tab:blue", "paper": "tab:orange", LITERAL: "tab:red"}

FloatArray = npt.NDArray[np.float64]

TASK_DIM = 6  # the formation task's rows, h = [c, d, θ, φ]


# --- the task Jacobian three ways --------------------------------------------------------------


def finite_difference_task_jacobian(formation: Formation, q: npt.ArrayLike, step: float = 1e-6) -> FloatArray:
    """Central differences of h(q) along each velocity direction, on the configuration manifold.

    Column i is ``wrap(h(q ⊕ ε e_i) − h(q ⊖ ε e_i)) / 2ε`` with ``q ⊕ δ = pinocchio.integrate(q, δ)``,
    so it approximates J of Eq. (6) with respect to v (platform velocity in the platform frame),
    with an error O(ε²) + O(1e-16/ε).

    Args:
        formation: the formation whose coordinates h (6,) are differentiated.
        q: (nq,) configuration.
        step: ε, finite and > 0.

    Returns:
        (6, nv) the finite-difference task Jacobian.

    Raises:
        InvalidArrayError: bad q. InvalidParameterError: bad step.
    """
    robot = formation.robot
    q = robot.check_configuration(q)
    step = positive_finite("step", step)
    J = np.empty((TASK_DIM, robot.nv))
    for i in range(robot.nv):
        dv = np.zeros(robot.nv)
        dv[i] = step
        h_plus = formation.coordinates(pin.integrate(robot.model, q, dv))
        h_minus = formation.coordinates(pin.integrate(robot.model, q, -dv))
        J[:, i] = task_difference(h_plus, h_minus) / (2.0 * step)
    return J


@dataclass(frozen=True)
class JacobianComparison:
    """Largest entry-wise differences between three computations of J at N configurations.

    Attributes:
        angles: the angle convention.
        pinocchio_vs_analytic: (N,) max |J_pinocchio − J_analytic| (Eq. (1)–(3) by hand).
        pinocchio_vs_finite_difference: (N,) max |J_pinocchio − J_fd|.
        analytic_vs_finite_difference: (N,) max |J_analytic − J_fd|.
        jacobian_scale: (N,) max |J_pinocchio|, the scale the errors compare with.
    """

    angles: str
    pinocchio_vs_analytic: FloatArray
    pinocchio_vs_finite_difference: FloatArray
    analytic_vs_finite_difference: FloatArray
    jacobian_scale: FloatArray

    def table(self) -> dict[str, dict[str, float]]:
        """Median and maximum of each comparison: ``{name: {"median": …, "max": …}}``."""
        return {
            name: {"median": float(np.median(values)), "max": float(np.max(values))}
            for name, values in self._series().items()
        }

    def _series(self) -> dict[str, FloatArray]:
        return {
            "Pinocchio vs analytic": self.pinocchio_vs_analytic,
            "Pinocchio vs finite differences": self.pinocchio_vs_finite_difference,
            "analytic vs finite differences": self.analytic_vs_finite_difference,
        }


def compare_task_jacobians(
    robot: Robot,
    configurations: npt.ArrayLike,
    angles: AngleConvention = "spherical",
    analytic: AnalyticModel | None = None,
    step: float = 1e-6,
) -> JacobianComparison:
    """J (6 × nv) at each configuration from Pinocchio frame Jacobians (:class:`Formation`), from
    Eq. (1)–(3) differentiated by hand (:class:`AnalyticModel`) and by finite differences.

    Args:
        robot: the robot (the analytic model needs the dual-arm youBot structure).
        configurations: (N, nq) configurations.
        angles: the angle convention.
        analytic: the analytic model; default ``AnalyticModel.from_urdf(robot.urdf_path)``.
        step: finite-difference step ε (see :func:`finite_difference_task_jacobian`).

    Raises:
        InvalidArrayError: configurations not (N, nq). URDFError: a robot the analytic model
            does not describe. SingularFormationError: a configuration at a singular formation.
    """
    angles = check_angles(angles)
    Q = as_array("configurations", configurations, (None, robot.nq))
    model = AnalyticModel.from_urdf(robot.urdf_path) if analytic is None else analytic
    formation = Formation(robot, angles)
    _, J_analytic = model.task_batch(Q, angles)  # (N, 6, nv)
    J_pinocchio = np.array([formation.task(q)[1] for q in Q])
    J_fd = np.array([finite_difference_task_jacobian(formation, q, step) for q in Q])

    def largest(A: FloatArray, B: FloatArray) -> FloatArray:
        return np.abs(A - B).max(axis=(1, 2))

    return JacobianComparison(
        angles=angles,
        pinocchio_vs_analytic=largest(J_pinocchio, J_analytic),
        pinocchio_vs_finite_difference=largest(J_pinocchio, J_fd),
        analytic_vs_finite_difference=largest(J_analytic, J_fd),
        jacobian_scale=np.abs(J_pinocchio).max(axis=(1, 2)),
    )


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
        series = comparison._series()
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


# --- the literal centroid formula -----------------------------------------------------------------


def literal_centroid_task(robot: Robot, q: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The paper's Eq. (3) read literally, θ = arctan(h_z/h_x), φ = arctan(h_y/h_x) of the centroid.

    h = [c, d, atan2(c_z, c_x), atan2(c_y, c_x)]: the angle rows are functions of the centroid c
    alone, so rows 5–6 of J are combinations of rows 1–3, rank J ≤ 4 and J Jᵀ of Eq. (11) is
    singular at every configuration. (The angles are those of the ``"paper"`` convention applied
    to c instead of the segment r = p2 − p1.)

    Args:
        robot: the robot.
        q: (nq,) configuration.

    Returns:
        (h (6,), J (6, nv)).

    Raises:
        InvalidArrayError: bad q. SingularFormationError: c on the world Y or Z axis.
    """
    configuration = Configuration(robot, q)
    (p1, p2), (J1, J2) = configuration.p_tools, configuration.J_tools[:, :3]
    centroid = 0.5 * (p1 + p2)
    J_centroid = 0.5 * (J1 + J2)  # (3, nv)
    h = formation_coordinates(p1, p2, "spherical")
    h[4:] = formation_coordinates(np.zeros(3), centroid, "paper")[4:]
    _, J_task = Formation(robot, "spherical").task(q)
    J_task[4:] = shape_gradient(centroid, "paper")[1:] @ J_centroid
    return h, J_task


def task_singular_values(
    robot: Robot,
    configurations: npt.ArrayLike,
    conventions: Iterable[str] = ("spherical", "paper", LITERAL),
) -> dict[str, FloatArray]:
    """Singular values (N, 6), descending, of the task Jacobian at each configuration.

    Args:
        robot: the robot.
        configurations: (N, nq).
        conventions: ``"spherical"``, ``"paper"`` and/or :data:`LITERAL`.

    Returns:
        ``{convention: (N, 6)}``; rows of configurations where the formation is singular in
        that convention are NaN.

    Raises:
        InvalidArrayError: configurations not (N, nq). InvalidParameterError: unknown convention.
    """
    Q = as_array("configurations", configurations, (None, robot.nq))
    values = {}
    for convention in conventions:
        if convention == LITERAL:
            task = lambda q: literal_centroid_task(robot, q)  # noqa: E731
        else:
            task = Formation(robot, check_angles(convention)).task
        sigma = np.full((len(Q), TASK_DIM), np.nan)
        for n, q in enumerate(Q):
            try:
                sigma[n] = np.linalg.svd(task(q)[1], compute_uv=False)
            except SingularFormationError:
                pass
        values[convention] = sigma
    return values


def plot_task_singular_values(values: Mapping[str, npt.ArrayLike]) -> Figure:
    """The six singular values of J, one box per index, for each convention (log scale).

    Args:
        values: ``{convention: (N, 6)}`` from :func:`task_singular_values`.
    """
    figure = Figure(figsize=(7.5, 3.6), dpi=_DPI, layout="constrained")
    ax = figure.subplots()
    width = 0.8 / max(1, len(values))
    floor = 1e-18
    for n, (name, sigma) in enumerate(values.items()):
        sigma = np.asarray(sigma, dtype=np.float64)
        sigma = np.maximum(sigma[~np.isnan(sigma).any(axis=1)], floor)
        positions = np.arange(1, TASK_DIM + 1) + (n - (len(values) - 1) / 2) * width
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
    ax.set_xticks(np.arange(1, TASK_DIM + 1), [rf"$\sigma_{i}$" for i in range(1, TASK_DIM + 1)])
    ax.axhline(np.finfo(np.float64).eps, color="k", ls=":", lw=1)
    ax.text(0.6, 2 * np.finfo(np.float64).eps, "machine ε", fontsize="small")
    ax.set_ylabel("singular value of J")
    ax.set_title("Singular values of the 6 × nv task Jacobian at random configurations")
    ax.legend(fontsize="small", loc="center left")
    ax.grid(True, axis="y", alpha=0.3)
    return figure


# --- where each angle convention is singular ---------------------------------------------------


def shape_conditioning(r: npt.ArrayLike, angles: AngleConvention = "spherical") -> FloatArray:
    """Inverse condition number σ_min/σ_max of diag(1, d, d)·∂(d, θ, φ)/∂r, for r (..., 3) [m].

    The factor d makes the angle rows dimensionless, so the number depends on the direction of r
    only: 1 where a small change of r moves (d, θ, φ) equally in every direction, 0 on the
    convention's singular set — where ∂(d, θ, φ)/∂r loses rank or one of its rows blows up.
    Spherical: cos(elevation) (0 only for a vertical object). Paper: 0 on the whole great
    circle r_x = 0, where θ = ±90° and φ = ±90° both hold whatever r_y/r_z is.

    Returns:
        (...,) values in [0, 1]; 0 where :func:`~dualmm.formation.shape_gradient` refuses r.

    Raises:
        InvalidArrayError: r not (..., 3) or not finite.
    """
    angles = check_angles(angles)
    r = np.asarray(r, dtype=np.float64)
    if r.shape[-1:] != (3,) or not np.all(np.isfinite(r)):
        raise InvalidArrayError(f"r must be a finite array of shape (..., 3); got shape {r.shape}")
    flat = r.reshape(-1, 3)
    values = np.zeros(len(flat))
    for n, direction in enumerate(flat):
        try:
            gradient = shape_gradient(direction, angles)
        except SingularFormationError:
            continue
        gradient[1:] *= np.linalg.norm(direction)
        sigma = np.linalg.svd(gradient, compute_uv=False)
        values[n] = sigma[-1] / sigma[0]
    return values.reshape(r.shape[:-1])


def shape_conditioning_map(
    angles: AngleConvention = "spherical", n_azimuth: int = 144, n_elevation: int = 72
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`shape_conditioning` over the sphere of directions of r.

    The grid holds cell centres: azimuth atan2(r_y, r_x) in (−180°, 180°), elevation
    atan2(r_z, √(r_x² + r_y²)) in (−90°, 90°) [deg], so no sample sits exactly on a singular set.

    Returns:
        (azimuth (n_azimuth,), elevation (n_elevation,), values (n_elevation, n_azimuth)).

    Raises:
        InvalidParameterError: a grid size < 2 or an unknown convention.
    """
    n_azimuth, n_elevation = _grid_size("n_azimuth", n_azimuth), _grid_size("n_elevation", n_elevation)
    azimuth = -180.0 + (np.arange(n_azimuth) + 0.5) * 360.0 / n_azimuth
    elevation = -90.0 + (np.arange(n_elevation) + 0.5) * 180.0 / n_elevation
    az, el = np.meshgrid(np.radians(azimuth), np.radians(elevation))
    directions = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    return azimuth, elevation, shape_conditioning(directions, angles)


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


def task_sigma_min(
    robot: Robot, configurations: npt.ArrayLike, angles: AngleConvention = "spherical"
) -> FloatArray:
    """Smallest singular value of the task Jacobian J (6 × nv) at each configuration (N,).

    NaN where :class:`~dualmm.formation.Formation` refuses the configuration as singular.

    Raises:
        InvalidArrayError: configurations not (N, nq). InvalidParameterError: unknown convention.
    """
    return task_singular_values(robot, configurations, (check_angles(angles),))[angles][:, -1]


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


# --- the contraction e(k+1) = W e(k) ----------------------------------------------------------------


def linear_plant_errors(
    robot: Robot,
    controller: Any,
    trajectory: Any,
    q0: npt.ArrayLike | None = None,
    duration: float | None = None,
    angles: AngleConvention = "spherical",
) -> tuple[FloatArray, FloatArray]:
    """Errors of the controller on the linearised plant of Eq. (8), h(k+1) = h(k) + T0 J(q(k)) v(k).

    The controller sees h(k) of the linear plant; the configuration q(k) that gives J follows the
    commanded v on the real robot (``robot.integrate``). Since J J⁺ = I, Eq. (12)–(14) give
    e(k+1) = W e(k) exactly, whatever J is: this run shows it to round-off.

    Args:
        robot: the robot.
        controller: a :class:`~dualmm.controller.NumericalMethodsController` (period T0, gains W).
        trajectory: the desired formation hd(t) (:class:`~dualmm.trajectories.Trajectory`).
        q0: (nq,) start configuration (default ``robot.home``); h(0) is its formation.
        duration: simulated time [s] (default ``trajectory.duration``).
        angles: formation angle convention.

    Returns:
        (t (K,) [s], e (K, 6) = wrap(hd(k) − h(k))).

    Raises:
        InvalidArrayError: bad q0. InvalidParameterError: bad duration or convention.
        SingularFormationError, SingularTaskError: the run meets a singular formation or J.
    """
    formation = Formation(robot, check_angles(angles))
    period = positive_finite("controller.period", controller.period)
    q = robot.check_configuration(robot.home if q0 is None else q0)
    duration = positive_finite("duration", trajectory.duration if duration is None else duration)
    rows = max(1, round(duration / period)) + 1
    t = np.arange(rows, dtype=np.float64) * period
    hd = trajectory.sample(np.arange(rows + 1) * period)  # (K + 1, 6)
    h = formation.coordinates(q)  # the linear plant's state
    e = np.empty((rows, TASK_DIM))
    for k in range(rows):
        e[k] = task_difference(hd[k], h)
        if k + 1 == rows:
            break
        _, J = formation.task(q)
        v = controller.command(h, J, hd[k], hd[k + 1])
        h = h + period * (J @ v)  # Eq. (8)
        q = robot.integrate(q, v, period)
    return t, e


def contraction_residual(e: npt.ArrayLike, gains: npt.ArrayLike) -> FloatArray:
    """max_i |e_i(k+1) − w_i e_i(k)| (K − 1,), angle rows wrapped: 0 when e(k+1) = W e(k) holds.

    Args:
        e: (K, 6) errors. gains: W's diagonal, a scalar or (6,).
    """
    e = as_array("e", e, (None, TASK_DIM))
    w = np.broadcast_to(np.asarray(gains, dtype=np.float64), (TASK_DIM,))
    return np.abs(task_difference(e[1:], w * e[:-1])).max(axis=1)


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
    w = np.broadcast_to(np.asarray(gains, dtype=np.float64), (TASK_DIM,))
    figure = Figure(figsize=(8.0, 5.6), dpi=_DPI, layout="constrained")
    ax_error, ax_residual = figure.subplots(2, 1, sharex=True)
    floor = 1e-18
    styles = ("-", "--", ":")
    for n, (label, e) in enumerate(errors.items()):
        e = np.asarray(e, dtype=np.float64)
        for row in range(TASK_DIM):
            ax_error.semilogy(
                t,
                np.maximum(np.abs(e[:, row]), floor),
                color=f"C{row}",
                ls=styles[n % 3],
                lw=1.2,
                label=f"$e_{{{_TEX[row]}}}$ ({label})" if n == 0 else None,
            )
        ax_residual.semilogy(
            t[1:], np.maximum(contraction_residual(e, w), floor), ls=styles[n % 3], color="k", label=label
        )
        ax_error.plot([], [], color="k", ls=styles[n % 3], label=label)
    first = np.asarray(next(iter(errors.values())), dtype=np.float64)
    k = np.arange(len(t))
    for row in range(TASK_DIM):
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


# --- solver comparisons ----------------------------------------------------------------------------


def limit_ratios(result: Any) -> dict[str, FloatArray]:
    """How close a run came to its limits, at each instant (K,).

    Returns:
        ``joint_speed``: max_i |q̇_i| / q̇_max,i (1 = at the limit); ``wheel_speed``:
        max |wheel speed| / limit (NaN without a mecanum base); ``joint_position_margin``:
        min_i distance of joint i to its nearer limit [rad] (negative = outside).
    """
    limits = result.limits
    lower = np.array([-np.inf if x is None else x for x in limits["lower"]], dtype=np.float64)
    upper = np.array([np.inf if x is None else x for x in limits["upper"]], dtype=np.float64)
    max_speed = np.array([np.inf if x is None else x for x in limits["max_speed"]], dtype=np.float64)
    v_joints = np.asarray(result.v, dtype=np.float64)[:, 3:]
    joints = np.asarray(result.joints, dtype=np.float64)
    wheel_limit = limits.get("max_wheel_speed")
    wheels = np.abs(np.asarray(result.wheels, dtype=np.float64)).max(axis=1)
    return {
        "joint_speed": (np.abs(v_joints) / max_speed).max(axis=1),
        "wheel_speed": wheels / wheel_limit if wheel_limit else np.full(len(wheels), np.nan),
        "joint_position_margin": np.minimum(joints - lower, upper - joints).min(axis=1),
    }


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


def motion_split(
    robot: Robot, result: Any, angles: AngleConvention | None = None
) -> tuple[FloatArray, FloatArray]:
    """What the platform and the arms each contribute to the point of interest's velocity.

    ċ = J_c v = J_c[:, platform] v_platform + J_c[:, arms] v_arms, J_c the first three rows of the
    task Jacobian (Eq. (6)) at each recorded q(k).

    Args:
        robot: the robot that was simulated.
        result: its :class:`~dualmm.result.Result` (uses ``q``, ``v``).
        angles: the convention (the centroid rows do not depend on it); default the run's.

    Returns:
        (ċ from the platform (K, 3), ċ from the arms (K, 3)) [m/s].
    """
    convention = angles or result.parameters.get("angles", "spherical")
    formation = Formation(robot, check_angles(convention))
    platform = np.asarray(robot.platform_velocity_indices)
    arms = np.concatenate(robot.arm_velocity_indices)
    from_platform = np.empty((len(result.t), 3))
    from_arms = np.empty((len(result.t), 3))
    for k, (q, v) in enumerate(zip(result.q, result.v)):
        J_centroid = formation.task(q)[1][:3]  # (3, nv)
        from_platform[k] = J_centroid[:, platform] @ v[platform]
        from_arms[k] = J_centroid[:, arms] @ v[arms]
    return from_platform, from_arms


def path_split(robot: Robot, result: Any) -> tuple[float, float]:
    """Path lengths [m] of the point of interest delivered by the platform and by the arms:
    Σ_k ‖ċ_platform(k)‖ T0 and Σ_k ‖ċ_arms(k)‖ T0 over the applied velocities (see :func:`motion_split`)."""
    from_platform, from_arms = motion_split(robot, result)
    dt = np.diff(np.asarray(result.t, dtype=np.float64))  # v(k) is applied from t_k to t_k+1
    return (
        float(np.linalg.norm(from_platform, axis=1)[:-1] @ dt),
        float(np.linalg.norm(from_arms, axis=1)[:-1] @ dt),
    )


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


def _grid_size(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 2:
        raise InvalidParameterError(f"{name} must be an integer ≥ 2; got {value!r}")
    return int(value)
