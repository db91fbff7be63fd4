"""What varies from run to run in a batch: one column per parameter, one row per run.

:class:`Variations` holds N runs' parameters as arrays (O(N) memory, no object per run), each
checked at construction as :func:`dualmm.simulate` checks the same argument:

=====================  ==========  ============================================================
column                 shape       meaning (default)
=====================  ==========  ============================================================
gains                  (N, dim)    W's diagonal, each in (0, 1) (the controller's)
period                 (N,)        T0 [s] (the controller's)
delay_steps            (N,)        measurement delay d [periods] (0)
noise                  (N, dim)    white measurement noise std on h [m, rad] (0)
seed                   (N,)        the noise generator's seed (0, 1, …, N − 1)
offset                 (N, nv)     initial offset δ: q0 ⊕ δ [m, rad] (0)
stuck_index            (N,)        the index into v of a stuck joint, −1 for none (−1)
joint_time_constant    (N,)        every joint's speed lag τ [s], NaN: the robot's (NaN)
wheel_time_constant    (N,)        the wheels' lag τ [s], NaN: the robot's (NaN)
joint_acceleration     (N,)        every joint's |q̈| limit [rad/s²], NaN: the robot's, inf: none
joint_origin           (N, nj, 3)  the true joints' origin offsets δt [m] (0)
encoder_offset         (N, nj)     the encoders' offsets δ [rad] (0)
wheel_radius           (N,)        true / nominal wheel radius (1)
slip                   (N, 3)      the factor on the platform twist [u_l, u_m, ω] (1)
tool_offset            (N, 2, 6)   the tools' true placement [m, rad] (0)
=====================  ==========  ============================================================

The actuator columns act on the actuated plant only (the controller does not know them: an
actuator mismatch). The last five are a run's model mismatch (nj = nv − 3 joints:
:class:`dualmm.model.model_error.ModelError`'s fields; the controller keeps the nominal model).
:meth:`Variations.monte_carlo` draws a Monte Carlo table from seeded normals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.run_limits import MAX_DELAY_STEPS, MAX_NOISE_STD, MIN_PERIOD
from ..errors import InvalidParameterError
from ..model.model_error import ModelError, ModelErrorSpread, check_ranges

__all__ = ["Variations"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_ACTUATORS = ("joint_time_constant", "wheel_time_constant", "joint_acceleration")


@dataclass(frozen=True)
class Variations:
    """N runs' parameters (the module docstring's table); build with :meth:`of`."""

    gains: FloatArray
    period: FloatArray
    delay_steps: IntArray
    noise: FloatArray
    seed: IntArray
    offset: FloatArray
    stuck_index: IntArray
    joint_time_constant: FloatArray
    wheel_time_constant: FloatArray
    joint_acceleration: FloatArray
    joint_origin: FloatArray
    encoder_offset: FloatArray
    wheel_radius: FloatArray
    slip: FloatArray
    tool_offset: FloatArray

    @property
    def runs(self) -> int:
        """N."""
        return int(self.period.shape[0])

    @property
    def varies_actuators(self) -> bool:
        """Whether some run has its own actuator lags or limits."""
        return any(bool(np.any(~np.isnan(getattr(self, name)))) for name in _ACTUATORS)

    @property
    def varies_model(self) -> bool:
        """Whether some run's plant moves another robot than the nominal one (a model mismatch)."""
        return bool(
            np.any(self.joint_origin) or np.any(self.encoder_offset) or np.any(self.wheel_radius != 1.0)
            or np.any(self.slip != 1.0) or np.any(self.tool_offset)
        )  # fmt: skip

    def model_error(self, run: int, robot: Any) -> ModelError:
        """Run ``run``'s model mismatch on ``robot`` (whose joints the columns are)."""
        return ModelError.of(
            robot,
            joint_origin=self.joint_origin[run],
            encoder_offset=self.encoder_offset[run],
            wheel_radius=float(self.wheel_radius[run]),
            slip=self.slip[run],
            tool_offset=self.tool_offset[run],
        )

    @classmethod
    def of(
        cls,
        runs: int,
        *,
        dim: int,
        nv: int,
        gains: npt.ArrayLike,
        period: npt.ArrayLike,
        delay_steps: npt.ArrayLike = 0,
        noise: npt.ArrayLike = 0.0,
        seed: npt.ArrayLike | None = None,
        offset: npt.ArrayLike = 0.0,
        stuck_index: npt.ArrayLike = -1,
        joint_time_constant: npt.ArrayLike = np.nan,
        wheel_time_constant: npt.ArrayLike = np.nan,
        joint_acceleration: npt.ArrayLike = np.nan,
        joint_origin: npt.ArrayLike = 0.0,
        encoder_offset: npt.ArrayLike = 0.0,
        wheel_radius: npt.ArrayLike = 1.0,
        slip: npt.ArrayLike = 1.0,
        tool_offset: npt.ArrayLike = 0.0,
        model_error: ModelError | None = None,
    ) -> Variations:
        """``runs`` runs on a task of ``dim`` rows and a robot of ``nv`` velocities; each column a
        scalar (every run), a per-run vector (N,), or for gains, noise, offset and the mismatch
        columns also a row ((dim,), (nv,), (nj, 3), …) for every run or a table (N, ·).
        ``model_error``: every run's mismatch columns from one ModelError (instead of the five).

        Raises:
            InvalidParameterError: a column of another shape, or a value out of its range.
        """
        if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
            raise InvalidParameterError(f"runs must be an integer ≥ 1; got {runs!r}")
        n = int(runs)
        nj = nv - 3
        if model_error is not None:
            joint_origin, encoder_offset = model_error.joint_origin, model_error.encoder_offset
            wheel_radius, slip, tool_offset = (
                model_error.wheel_radius,
                model_error.slip,
                model_error.tool_offset,
            )
        table = cls(
            gains=_column("gains", gains, n, dim),
            period=_column("period", period, n),
            delay_steps=_column("delay_steps", delay_steps, n, integer=True),
            noise=_column("noise", noise, n, dim),
            seed=_column("seed", np.arange(n) if seed is None else seed, n, integer=True),
            offset=_column("offset", offset, n, nv),
            stuck_index=_column("stuck_index", stuck_index, n, integer=True),
            joint_time_constant=_column("joint_time_constant", joint_time_constant, n),
            wheel_time_constant=_column("wheel_time_constant", wheel_time_constant, n),
            joint_acceleration=_column("joint_acceleration", joint_acceleration, n),
            joint_origin=_column("joint_origin", joint_origin, n, (nj, 3)),
            encoder_offset=_column("encoder_offset", encoder_offset, n, nj),
            wheel_radius=_column("wheel_radius", wheel_radius, n),
            slip=_column("slip", slip, n, 3),
            tool_offset=_column("tool_offset", tool_offset, n, (2, 6)),
        )
        table._check(nv)
        return table

    @classmethod
    def monte_carlo(
        cls,
        runs: int,
        *,
        dim: int,
        nv: int,
        gains: npt.ArrayLike,
        period: float,
        seed: int = 0,
        offset_std: float = 0.0,
        model_error: ModelErrorSpread | None = None,
        **fixed: Any,
    ) -> Variations:
        """``runs`` runs with initial offsets δ ~ N(0, offset_std²) per velocity (seeded by ``seed``),
        noise seeds seed + 1, …, seed + N, and, with a ``model_error`` spread, each run's model
        mismatch drawn from it (:meth:`ModelErrorSpread.draw`, after the offsets, from the same
        generator); every other column as ``fixed`` (see :meth:`of`)."""
        rng = np.random.default_rng(seed)
        offset = offset_std * rng.standard_normal((int(runs), nv)) if offset_std else 0.0
        drawn: dict[str, Any] = {} if model_error is None else dict(model_error.draw(int(runs), rng))
        return cls.of(
            runs, dim=dim, nv=nv, gains=gains, period=period, offset=offset,
            seed=seed + 1 + np.arange(int(runs)), **drawn, **fixed,
        )  # fmt: skip

    def _check(self, nv: int) -> None:
        bad = []
        if not np.all((self.gains > 0.0) & (self.gains < 1.0)):
            bad.append("gains in (0, 1)")
        if not np.all(np.isfinite(self.period) & (self.period >= MIN_PERIOD)):
            bad.append(f"period finite and ≥ {MIN_PERIOD:g} s")
        if not np.all((self.delay_steps >= 0) & (self.delay_steps <= MAX_DELAY_STEPS)):
            bad.append(f"delay_steps in [0, {MAX_DELAY_STEPS}]")
        if not np.all((self.noise >= 0.0) & (self.noise <= MAX_NOISE_STD)):
            bad.append(f"noise in [0, {MAX_NOISE_STD:g}]")
        if not np.all(self.seed >= 0):
            bad.append("seed ≥ 0")
        if not np.all(np.isfinite(self.offset)):
            bad.append("offset finite")
        if not np.all((self.stuck_index >= -1) & (self.stuck_index < nv)):
            bad.append(f"stuck_index in [−1, {nv})")
        for name in ("joint_time_constant", "wheel_time_constant"):
            values = getattr(self, name)
            if not np.all(np.isnan(values) | ((values >= 0.0) & np.isfinite(values))):
                bad.append(f"{name} ≥ 0 (NaN: the robot's)")
        if not np.all(np.isnan(self.joint_acceleration) | (self.joint_acceleration > 0.0)):
            bad.append("joint_acceleration > 0 (NaN: the robot's, inf: none)")
        if bad:
            raise InvalidParameterError("variations out of range; expected " + "; ".join(bad))
        check_ranges(
            self.joint_origin, self.encoder_offset, self.wheel_radius, self.slip, self.tool_offset,
            source="variations' model mismatch",
        )  # fmt: skip


def _column(
    name: str,
    value: npt.ArrayLike,
    n: int,
    width: int | tuple[int, ...] | None = None,
    *,
    integer: bool = False,
) -> Any:
    """``value`` broadcast to (n,) or (n, width), float64 or int64 (a shape ``width``: (n, *width),
    from a scalar, (*width,) or (n, *width))."""
    array = np.asarray(value)
    if isinstance(width, tuple):
        try:
            return np.array(np.broadcast_to(np.asarray(value, dtype=np.float64), (n, *width)))
        except (ValueError, TypeError):
            raise InvalidParameterError(
                f"variations: {name} must be a number, {width} or {(n, *width)}; got {value!r}"
            ) from None
    if integer and array.dtype.kind not in "iu":
        if array.dtype.kind != "f" or not np.all(np.isfinite(array)) or np.any(array != np.round(array)):
            raise InvalidParameterError(f"variations: {name} must be integers; got {value!r}")
    if array.dtype.kind not in "iuf":
        raise InvalidParameterError(f"variations: {name} must be numbers; got {value!r}")
    shape = (n,) if width is None else (n, width)
    if array.ndim == 1 and width is not None and array.shape[0] == n and n != width:
        array = array[:, None]  # one value a run
    try:
        broadcast = np.broadcast_to(array, shape)
    except ValueError:
        raise InvalidParameterError(
            f"variations: {name} must be a scalar, ({n},)"
            + ("" if width is None else f", ({width},) or ({n}, {width})")
            + f"; got shape {array.shape}"
        ) from None
    return np.array(broadcast, dtype=np.int64 if integer else np.float64)
