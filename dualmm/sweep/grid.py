"""The sweep's grid: the parameter axes, their checks, and the list of runs they expand to.

A sweep is the Cartesian product of its axes — trajectories × solvers × periods T0 × gains W ×
measurement noises × delays × refinements — times ``samples`` Monte Carlo draws. Draw ``s`` offsets the start
configuration by Gaussian noise (``q0_noise`` [rad] on every arm joint, ``platform_noise`` [m] on
x, y and [rad] on ψ) and seeds the measurement noise; the draw depends only on ``(seed, s)``, so
every cell of the grid meets the same draws (common random numbers: cells differ by their
parameters only).

Everything is checked here, on the client, before a cluster is started or a task is sent: first
by :mod:`dualmm.sweep.options` (the checks ``dualmm sweep`` makes before the library is imported),
then what needs the library (a CSV trajectory's contents, the memory of the longest run).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass
from typing import Any

from ..core.run_limits import check_run_size
from ..trajectories import from_csv
from .options import (
    GRID_OPTIONS,
    check_grid,
    check_scheduler_address,
    grid_size,
    is_csv_trajectory,
    parse_list,
)

__all__ = ["RunSpec", "SweepGrid", "check_scheduler_address", "parse_list"]


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run: the small, picklable parameters a task carries (no arrays, no robot).

    Attributes:
        index: position of the run in the grid (the row of the table).
        trajectory: library name or CSV path of hd(t).
        solver: velocity solver name (``min_norm``, ``damped``, ``weighted``, ``qp``).
        period: T0 [s].
        gain: W, the same on all six task rows, in (0, 1).
        noise: standard deviation of the measurement noise on h [m, rad].
        delay: measurement delay [periods].
        sample: Monte Carlo draw, 0 ≤ sample < samples.
        seed: the sweep's seed; the draw is a function of (seed, sample).
        q0_noise: standard deviation of the arm-joint start offsets [rad].
        platform_noise: standard deviation of the platform start offsets, x, y [m] and ψ [rad].
        duration: simulated time [s], or None for the trajectory's own.
        tol_position: convergence threshold on the position rows x, y, z, d [m].
        tol_angle: convergence threshold on the angle rows θ, φ [rad].
        angles: formation angle convention, ``spherical`` or ``paper``.
        integrator: state update, ``lie`` or ``euler``.
        plant: ``actuated`` (the robot's actuators, the default) or ``ideal`` (the paper's v_ref = v).
        refine: Gauss–Newton corrections per period (``NumericalMethodsController(refine=)``).
    """

    index: int
    trajectory: str
    solver: str
    period: float
    gain: float
    noise: float
    delay: int
    sample: int
    seed: int
    q0_noise: float
    platform_noise: float
    duration: float | None
    tol_position: float
    tol_angle: float
    angles: str = "spherical"
    integrator: str = "lie"
    refine: int = 0
    plant: str = "actuated"

    def as_dict(self) -> dict[str, Any]:
        """The parameters as a flat dict (the first columns of the table)."""
        return asdict(self)


@dataclass(frozen=True)
class SweepGrid:
    """The axes of a sweep, checked; :meth:`runs` expands them in a fixed order.

    Args:
        gains: W values, each strictly in (0, 1).
        periods: T0 values [s], each > 0.
        solvers: solver names (see :data:`dualmm.solvers.SOLVERS`).
        trajectories: library names (see :data:`dualmm.trajectories.LIBRARY`) or CSV files.
        noises: measurement-noise standard deviations [m, rad], each ≥ 0.
        delays: measurement delays [periods], each an integer ≥ 0.
        samples: Monte Carlo draws per grid cell, ≥ 1.
        seed: seed of the draws, an integer ≥ 0.
        q0_noise: arm-joint start offsets' standard deviation [rad], ≥ 0.
        platform_noise: platform start offsets' standard deviation [m, rad], ≥ 0.
        duration: simulated time [s] (> 0), or None for each trajectory's own.
        tol_position: convergence threshold [m] (> 0).
        tol_angle: convergence threshold [rad] (> 0).
        angles: formation angle convention of every run (``spherical`` or ``paper``).
        integrator: state update of every run (``lie`` or ``euler``).
        plant: the plant of every run, ``actuated`` or ``ideal``.
        refines: Gauss–Newton corrections per period, each an integer ≥ 0.

    Raises:
        InvalidParameterError: an empty axis, a repeated value, or a value out of range; the
            message names the option, the value and what is expected.
    """

    gains: tuple[float, ...]
    periods: tuple[float, ...]
    solvers: tuple[str, ...] = ("min_norm",)
    trajectories: tuple[str, ...] = ("paper",)
    noises: tuple[float, ...] = (0.0,)
    delays: tuple[int, ...] = (0,)
    samples: int = 1
    seed: int = 0
    q0_noise: float = 0.0
    platform_noise: float = 0.0
    duration: float | None = None
    tol_position: float = 1e-3
    tol_angle: float = 1e-3
    angles: str = "spherical"
    integrator: str = "lie"
    refines: tuple[int, ...] = (0,)
    plant: str = "actuated"

    def __post_init__(self) -> None:
        for option in GRID_OPTIONS:
            if option.axis:
                object.__setattr__(self, option.field, tuple(getattr(self, option.field)))
        check_grid(self.__dict__)  # the checks the command line makes before importing the library
        self._check_files_and_memory()

    def _check_files_and_memory(self) -> None:
        """Read every CSV trajectory (TrajectoryFileError, a ValueError, names the file and the
        problem) and refuse a grid whose longest run (longest duration, shortest period) does not
        fit in memory."""
        durations = [
            from_csv(name).duration if is_csv_trajectory(name) else _LIBRARY_DURATION
            for name in self.trajectories
        ]
        longest = self.duration if self.duration is not None else max(durations)
        check_run_size(longest, min(self.periods), *_BUNDLED_ROBOT_SIZE)

    @property
    def size(self) -> int:
        """Number of runs: the product of the axes' lengths times ``samples``."""
        return grid_size(self.__dict__)

    def runs(self) -> list[RunSpec]:
        """Every run, index 0 … size − 1, in the order trajectory, solver, period, gain, noise,
        delay, refine, sample (the last varies fastest)."""
        product = itertools.product(
            self.trajectories,
            self.solvers,
            self.periods,
            self.gains,
            self.noises,
            self.delays,
            self.refines,
            range(self.samples),
        )
        return [
            RunSpec(
                index=index,
                trajectory=trajectory,
                solver=solver,
                period=float(period),
                gain=float(gain),
                noise=float(noise),
                delay=int(delay),
                sample=sample,
                seed=self.seed,
                q0_noise=float(self.q0_noise),
                platform_noise=float(self.platform_noise),
                duration=None if self.duration is None else float(self.duration),
                tol_position=float(self.tol_position),
                tol_angle=float(self.tol_angle),
                angles=self.angles,
                integrator=self.integrator,
                refine=int(refine),
                plant=self.plant,
            )
            for index, (trajectory, solver, period, gain, noise, delay, refine, sample) in enumerate(product)
        ]

    def as_dict(self) -> dict[str, Any]:
        """The axes and settings, JSON-ready (for ``summary.json``)."""
        return {
            key: list(value) if isinstance(value, tuple) else value for key, value in asdict(self).items()
        }


_BUNDLED_ROBOT_SIZE = (12, 11)
"""(nq, nv) of the bundled youBot, the robot of every sweep run."""

_LIBRARY_DURATION = 60.0
"""Upper bound [s] of a library trajectory's own duration (paper 30 s, circle 40 s, line ~12 s)."""
