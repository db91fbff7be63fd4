"""The sweep's grid: the parameter axes, their checks, and the list of runs they expand to.

A sweep is the Cartesian product of its axes — trajectories × solvers × periods T0 × gains W ×
measurement noises × delays × refinements — times ``samples`` Monte Carlo draws. Draw ``s`` offsets the start
configuration by Gaussian noise (``q0_noise`` [rad] on every arm joint, ``platform_noise`` [m] on
x, y and [rad] on ψ) and seeds the measurement noise; the draw depends only on ``(seed, s)``, so
every cell of the grid meets the same draws (common random numbers: cells differ by their
parameters only).

Everything is checked here, on the client, before a cluster is started or a task is sent.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from ..core.checks import choice, non_negative, non_negative_int, positive_finite, positive_int
from ..core.run_limits import (
    MAX_DELAY_STEPS,
    MAX_NOISE_STD,
    MAX_REFINE,
    MAX_SEED,
    MAX_SWEEP_RUNS,
    check_period,
    check_run_size,
)
from ..errors import InvalidParameterError
from ..solvers import SOLVERS
from ..tasks.formation import ANGLE_CONVENTIONS
from ..trajectories import LIBRARY, from_csv

__all__ = ["RunSpec", "SweepGrid", "check_scheduler_address", "parse_list"]

_SCHEDULER_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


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
        for name in ("gains", "periods", "solvers", "trajectories", "noises", "delays", "refines"):
            values = tuple(getattr(self, name))
            object.__setattr__(self, name, values)
            if not values:
                raise InvalidParameterError(f"--{name} is empty; give at least one value")
            repeated = sorted({str(v) for v in values if values.count(v) > 1})
            if repeated:
                raise InvalidParameterError(f"--{name} repeats {', '.join(repeated)}; give each value once")
        for gain in self.gains:
            if not (isinstance(gain, (int, float)) and 0.0 < gain < 1.0):
                raise InvalidParameterError(f"--gains must be numbers strictly between 0 and 1; got {gain!r}")
        for period in self.periods:
            check_period("--periods", period)
        for solver in self.solvers:
            if solver not in SOLVERS:
                raise InvalidParameterError(
                    f"--solvers: unknown solver {solver!r}; the solvers are: {', '.join(SOLVERS)}"
                )
        for trajectory in self.trajectories:
            _check_trajectory(trajectory)
        for noise in self.noises:
            non_negative("--noise", noise, MAX_NOISE_STD)
        for delay in self.delays:
            non_negative_int("--delay", delay, MAX_DELAY_STEPS)
        for refine in self.refines:
            non_negative_int("--refines", refine, MAX_REFINE)
        non_negative_int("--seed", self.seed, MAX_SEED)
        positive_int("--samples", self.samples, MAX_SWEEP_RUNS)
        non_negative("--q0-noise", self.q0_noise)
        non_negative("--platform-noise", self.platform_noise)
        if self.duration is not None:
            positive_finite("--duration", self.duration)
        positive_finite("--tol-position", self.tol_position)
        positive_finite("--tol-angle", self.tol_angle)
        choice("--angles", self.angles, ANGLE_CONVENTIONS)
        choice("--integrator", self.integrator, ("lie", "euler"))
        choice("--plant", self.plant, ("actuated", "ideal"))
        if self.size > MAX_SWEEP_RUNS:
            raise InvalidParameterError(
                f"the sweep has {self.size:,} runs (the product of the axes' lengths × --samples); "
                f"a sweep may have at most {MAX_SWEEP_RUNS:,}: split it"
            )
        self._check_run_memory()

    def _check_run_memory(self) -> None:
        """Refuse a grid whose longest run (longest duration, shortest period) does not fit in memory."""
        durations = [
            self.duration if self.duration is not None else _trajectory_duration(name)
            for name in self.trajectories
        ]
        check_run_size(max(durations), min(self.periods), *_BUNDLED_ROBOT_SIZE)

    @property
    def size(self) -> int:
        """Number of runs: the product of the axes' lengths times ``samples``."""
        axes = (
            self.trajectories,
            self.solvers,
            self.periods,
            self.gains,
            self.noises,
            self.delays,
            self.refines,
        )
        return math.prod(len(axis) for axis in axes) * self.samples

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


def parse_list(name: str, text: str, kind: type = float) -> tuple[Any, ...]:
    """The comma-separated values of option ``name`` (``"0.5,0.7"`` → ``(0.5, 0.7)``).

    Args:
        name: the option, for the message (``"--gains"``).
        text: the option's text.
        kind: ``float``, ``int`` or ``str``.

    Raises:
        InvalidParameterError: an empty list, an empty item, or an item that is not a ``kind``.
    """
    items = [item.strip() for item in str(text).split(",")]
    if not any(items):
        raise InvalidParameterError(
            f"{name} is empty; give comma-separated values, e.g. {name} {_example(kind)}"
        )
    if not all(items):
        raise InvalidParameterError(f"{name} has an empty item in {text!r}; separate values by single commas")
    if kind is str:
        return tuple(items)
    values = []
    for item in items:
        try:
            value = kind(item)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise InvalidParameterError(f"{name}: {item!r} is not {what} (in {text!r})") from None
        if kind is float and not math.isfinite(value):
            raise InvalidParameterError(f"{name}: {item!r} is not a finite number (in {text!r})")
        values.append(value)
    return tuple(values)


def check_scheduler_address(address: str) -> str:
    """``address`` if it reads ``tcp://HOST:PORT`` (or ``tls://``) with 1 ≤ PORT ≤ 65535.

    Raises:
        InvalidParameterError: any other form.
    """
    match = _SCHEDULER_ADDRESS.match(address)
    if match is None or not 1 <= int(match.group(3)) <= 65535:
        raise InvalidParameterError(
            f"--scheduler must be a Dask scheduler address tcp://HOST:PORT (port 1-65535); got {address!r}"
        )
    return address


def _check_trajectory(trajectory: str) -> None:
    if trajectory.lower().endswith(".csv") or Path(trajectory).is_file():
        from_csv(trajectory)  # TrajectoryFileError (a ValueError) names the file and the problem
    elif trajectory not in LIBRARY:
        raise InvalidParameterError(
            f"--trajectories: unknown trajectory {trajectory!r}; the library has: {', '.join(LIBRARY)} "
            "(or give a .csv file)"
        )


_BUNDLED_ROBOT_SIZE = (12, 11)
"""(nq, nv) of the bundled youBot, the robot of every sweep run."""

_LIBRARY_DURATION = 60.0
"""Upper bound [s] of a library trajectory's own duration (paper 30 s, circle 40 s, line ~12 s)."""


def _trajectory_duration(trajectory: str) -> float:
    """The natural duration [s] of a sweep trajectory: a CSV file's last time, or a bound of the
    library's."""
    if trajectory.lower().endswith(".csv") or Path(trajectory).is_file():
        return from_csv(trajectory).duration
    return _LIBRARY_DURATION


def _example(kind: type) -> str:
    return {float: "0.5,0.7,0.9", int: "0,1,2", str: "paper,circle"}[kind]
