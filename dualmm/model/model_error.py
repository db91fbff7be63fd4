"""Model mismatch: how the robot the plant moves differs from the model the controller keeps.

A :class:`ModelError` is one run's errors of the true robot against the nominal one
(``robot``, which the controller keeps):

==================  ==========  ===================================================================
field               shape       meaning (nominal value)
==================  ==========  ===================================================================
joint_origin        (nj, 3)     each one-DOF joint's placement in its parent, translation offset
                                δt [m] in the parent joint's frame: t_true = t + δt (a link-length
                                or joint-origin error; the URDF's ``<origin xyz>``) (0)
encoder_offset      (nj,)       the controller measures q_j + δ_j [rad] on joint j; the plant moves
                                the true q_j (a bounded one-DOF joint only) (0)
wheel_radius        ()          true wheel radius / nominal: the motors turn at the wheel speeds
                                ω_w = M v_p of the nominal map M ∝ 1/r (their limits hold on
                                those), the ground moves the platform by v_p,true = f v_p (1)
slip                (3,)        a factor on the applied platform twist [u_l, u_m, ω] (1)
tool_offset         (2, 6)      each tool's true placement in the nominal tool frame,
                                [translation (3) [m], rotation vector (3) [rad]]:
                                M_tool,true = M_tool · (exp₃(r), t) (0)
==================  ==========  ===================================================================

nj is the robot's number of one-DOF joints (v[3:]); the platform twist the plant integrates is
``twist_factor`` ∘ v_p, twist_factor = slip · wheel_radius (on the actuated plant, after the
actuators: wheel-speed limits, lags and accelerations act on the nominal wheel speeds, which are
the real ones; on the ideal plant the same factor applies to the commanded twist).

A :class:`ModelErrorSpread` gives the standard deviations of a Monte Carlo study: each entry of a
run's error drawn from N(mean, std²) (the mean a :class:`ModelError`, nominal by default).

Both read from a mapping (a TOML table)::

    [model_error]                       # the true robot's errors
    wheel_radius = 1.02
    slip = [0.95, 0.95, 1.0]            # or one number for the three
    encoder_offset = { arm1_joint2 = 0.01 }          # by joint; or one number for every joint
    joint_origin = { arm1_joint3 = [0.0, 0.0, 0.005] }
    tool_offset = { 0 = [0.0, 0.0, 0.01, 0.0, 0.0, 0.0] }   # by tool index (0, 1) or frame name

    [model_error_std]                   # a Monte Carlo spread, the same keys (one number: every entry)
    encoder_offset = 0.005
    wheel_radius = 0.02
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..core.user_files import read_user_toml
from ..errors import InvalidParameterError

if TYPE_CHECKING:
    from .robot import Robot

__all__ = [
    "FIELDS",
    "MAX_ENCODER_OFFSET",
    "MAX_LENGTH_OFFSET",
    "TOOL_COMPONENTS",
    "TWIST_COMPONENTS",
    "ModelError",
    "ModelErrorSpread",
    "check_ranges",
    "read_model_error_file",
]

FloatArray = npt.NDArray[np.float64]

FIELDS = ("joint_origin", "encoder_offset", "wheel_radius", "slip", "tool_offset")
"""The fields of a :class:`ModelError`, in order."""

TWIST_COMPONENTS = ("u_l", "u_m", "omega")
TOOL_COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")
"""The names of slip's and of a tool offset's components."""

MAX_LENGTH_OFFSET = 1.0
"""Largest |δt| of a joint origin or a tool translation [m]."""
MAX_ENCODER_OFFSET = math.pi
"""Largest |δ| of an encoder offset, and |r| of a tool rotation [rad]."""
_FACTOR_RANGE = (0.0, 2.0)
"""wheel_radius in (0, 2], slip in [0, 2]."""


@dataclass(frozen=True, eq=False)
class ModelError:
    """One run's model errors (the module docstring's table); build with :meth:`of`,
    :meth:`from_mapping` or :meth:`nominal`. Arrays are read-only."""

    joint_names: tuple[str, ...]
    tool_names: tuple[str, str]
    joint_origin: FloatArray
    encoder_offset: FloatArray
    wheel_radius: float
    slip: FloatArray
    tool_offset: FloatArray

    @classmethod
    def nominal(cls, robot: Robot) -> ModelError:
        """No error: the plant moves the controller's model."""
        return cls.of(robot)

    @classmethod
    def of(
        cls,
        robot: Robot,
        *,
        joint_origin: Mapping[str, Any] | npt.ArrayLike | None = None,
        encoder_offset: Mapping[str, Any] | npt.ArrayLike | None = None,
        wheel_radius: float = 1.0,
        slip: npt.ArrayLike = 1.0,
        tool_offset: Mapping[Any, Any] | npt.ArrayLike | None = None,
    ) -> ModelError:
        """The errors of ``robot``'s true model; each per-joint or per-tool field a mapping (joint
        name or tool index/frame name → value), an array of the field's shape, or one number for
        every entry.

        Raises:
            InvalidParameterError: an unknown joint or tool, a value of another shape, non-finite
                or out of range (|δt| ≤ 1 m, |δ|, |r| ≤ π rad, wheel_radius in (0, 2], slip in
                [0, 2]), or an encoder offset on a continuous joint.
        """
        names = tuple(robot.joint_names)
        tools = (str(robot.tools[0]), str(robot.tools[1]))
        nj = len(names)
        error = cls(
            joint_names=names,
            tool_names=tools,
            joint_origin=_entries("joint_origin", joint_origin, names, (nj, 3)),
            encoder_offset=_entries("encoder_offset", encoder_offset, names, (nj,)),
            wheel_radius=_number("wheel_radius", wheel_radius),
            slip=_entries("slip", slip, TWIST_COMPONENTS, (3,), fill=1.0),
            tool_offset=_entries("tool_offset", tool_offset, tools, (2, 6), indices=True),
        )
        error.check()
        continuous = [names[j] for j, joint in enumerate(robot.joints) if joint.continuous]
        offset_on = [name for name in continuous if error.encoder_offset[names.index(name)] != 0.0]
        if offset_on:
            raise InvalidParameterError(
                "model_error.encoder_offset: an encoder offset on a continuous joint "
                f"({', '.join(offset_on)}) "
                "is not modelled; expected offsets on bounded one-DOF joints only"
            )
        return error

    @classmethod
    def from_mapping(
        cls, robot: Robot, mapping: Mapping[str, Any], *, source: str = "model_error"
    ) -> ModelError:
        """The error of a mapping of :data:`FIELDS` (a TOML table, ``source`` names it in errors).

        Raises:
            InvalidParameterError: not a mapping, an unknown key, or a value :meth:`of` refuses.
        """
        return cls.of(robot, **_fields(mapping, source))

    def check(self) -> None:
        """Raise InvalidParameterError for a value out of its range (the class docstring)."""
        check_ranges(
            self.joint_origin,
            self.encoder_offset,
            np.asarray(self.wheel_radius),
            self.slip,
            self.tool_offset,
            source=f"model_error {self.record()}",
        )

    @property
    def twist_factor(self) -> FloatArray:
        """(3,) the factor on the platform twist [u_l, u_m, ω] the plant integrates: slip · wheel_radius."""
        return np.asarray(self.slip * self.wheel_radius, dtype=np.float64)

    @property
    def is_nominal(self) -> bool:
        """Whether the true robot is the nominal one."""
        return bool(
            not np.any(self.joint_origin)
            and not np.any(self.encoder_offset)
            and self.wheel_radius == 1.0
            and np.all(self.slip == 1.0)
            and not np.any(self.tool_offset)
        )

    def record(self) -> dict[str, Any]:
        """JSON-ready: the fields, the per-joint and per-tool ones by name, only the entries that
        differ from nominal (readable back by :meth:`from_mapping`)."""
        return {
            "joint_origin": {
                name: row.tolist() for name, row in zip(self.joint_names, self.joint_origin) if np.any(row)
            },
            "encoder_offset": {
                name: float(value) for name, value in zip(self.joint_names, self.encoder_offset) if value
            },
            "wheel_radius": float(self.wheel_radius),
            "slip": self.slip.tolist(),
            "tool_offset": {
                name: row.tolist() for name, row in zip(self.tool_names, self.tool_offset) if np.any(row)
            },
        }


@dataclass(frozen=True, eq=False)
class ModelErrorSpread:
    """A Monte Carlo distribution of model errors: each entry ~ N(mean, std²), independently.

    Attributes:
        mean: the errors' means (a :class:`ModelError`; nominal by default).
        std: a :class:`ModelError`-shaped record of standard deviations, by field: joint_origin
            (nj, 3) [m], encoder_offset (nj,) [rad], wheel_radius () and slip (3,) [factor],
            tool_offset (2, 6) [m, rad]; all ≥ 0.
    """

    mean: ModelError
    std: dict[str, FloatArray]

    @classmethod
    def of(
        cls,
        robot: Robot,
        std: Mapping[str, Any],
        mean: ModelError | None = None,
        *,
        source: str = "model_error_std",
    ) -> ModelErrorSpread:
        """The spread of ``std`` (a mapping of :data:`FIELDS`, each value one number for every entry,
        an array of the field's shape or by name as in :meth:`ModelError.of`) about ``mean``.

        Raises:
            InvalidParameterError: an unknown key or name, a value of another shape, negative or
                non-finite, or a std above the field's range.
        """
        given = _fields(std, source)
        names = tuple(robot.joint_names)
        tools = (str(robot.tools[0]), str(robot.tools[1]))
        shapes = {
            "joint_origin": (names, (len(names), 3), False),
            "encoder_offset": (names, (len(names),), False),
            "wheel_radius": ((), (), False),
            "slip": (TWIST_COMPONENTS, (3,), False),
            "tool_offset": (tools, (2, 6), True),
        }
        spread: dict[str, FloatArray] = {}
        for name, (keys, shape, indices) in shapes.items():
            value = given.get(name)
            if shape == ():
                spread[name] = np.array(0.0 if value is None else _number(f"{source}.{name}", value))
            else:
                spread[name] = _entries(f"{source}.{name}", value, keys, shape, indices=indices)
            if not np.all(spread[name] >= 0.0):
                raise InvalidParameterError(
                    f"{source}.{name}: standard deviations must be ≥ 0; got {value!r}"
                )
        limits = {
            "joint_origin": MAX_LENGTH_OFFSET,
            "encoder_offset": MAX_ENCODER_OFFSET,
            "wheel_radius": 0.5,
            "slip": 0.5,
            "tool_offset": MAX_LENGTH_OFFSET,
        }
        too_wide = [f"{name} ≤ {limit:g}" for name, limit in limits.items() if np.any(spread[name] > limit)]
        if too_wide:
            raise InvalidParameterError(
                f"{source}: standard deviations too wide; expected " + ", ".join(too_wide)
            )
        return cls(ModelError.nominal(robot) if mean is None else mean, spread)

    @property
    def varies(self) -> bool:
        """Whether some std is > 0."""
        return any(bool(np.any(value > 0.0)) for value in self.std.values())

    def draw(self, runs: int, rng: np.random.Generator) -> dict[str, FloatArray]:
        """``runs`` draws: field → (runs, *shape) mean + std ∘ N(0, 1), the fields in the order of
        :data:`FIELDS`, each one ``rng.standard_normal((runs, *shape))`` (drawn even where std = 0,
        so that a field's draws do not depend on the others' spreads). Factors are clipped to
        [0.01, 2] (wheel radius) and [0, 2] (slip), offsets to their ranges (a tool rotation's angle to π)."""
        drawn: dict[str, FloatArray] = {}
        for name in FIELDS:
            mean = np.asarray(getattr(self.mean, name), dtype=np.float64)
            drawn[name] = mean + self.std[name] * rng.standard_normal((runs, *mean.shape))
        drawn["wheel_radius"] = np.clip(drawn["wheel_radius"], 0.01, 2.0)
        drawn["slip"] = np.clip(drawn["slip"], 0.0, 2.0)
        drawn["encoder_offset"] = np.clip(drawn["encoder_offset"], -MAX_ENCODER_OFFSET, MAX_ENCODER_OFFSET)
        drawn["joint_origin"] = np.clip(drawn["joint_origin"], -MAX_LENGTH_OFFSET, MAX_LENGTH_OFFSET)
        drawn["tool_offset"][..., :3] = np.clip(
            drawn["tool_offset"][..., :3], -MAX_LENGTH_OFFSET, MAX_LENGTH_OFFSET
        )
        angle = np.linalg.norm(drawn["tool_offset"][..., 3:], axis=-1, keepdims=True)
        drawn["tool_offset"][..., 3:] *= np.minimum(1.0, MAX_ENCODER_OFFSET / np.maximum(angle, 1e-300))
        return drawn


def read_model_error_file(
    robot: Robot, path: str | Path
) -> tuple[ModelError | None, ModelErrorSpread | None]:
    """The ``[model_error]`` (a :class:`ModelError`) and ``[model_error_std]`` (its Monte Carlo
    :class:`ModelErrorSpread` about it) tables of a TOML file (module docstring), None for a table
    the file does not have.

    Raises:
        InvalidParameterError: an unreadable file, invalid TOML, another top-level key, no table,
            or a value :meth:`ModelError.of` or :meth:`ModelErrorSpread.of` refuses (the file named).
    """
    document = read_user_toml(path, what="model error file", error=InvalidParameterError)
    unknown = sorted(set(document) - {"model_error", "model_error_std"})
    if unknown or not document:
        raise InvalidParameterError(
            f"{path}: unknown top-level keys {unknown}; expected the tables [model_error] and/or "
            "[model_error_std]"
        )
    try:
        error = (
            None if "model_error" not in document else ModelError.from_mapping(robot, document["model_error"])
        )
        spread = None
        if "model_error_std" in document:
            spread = ModelErrorSpread.of(robot, document["model_error_std"], error)
    except InvalidParameterError as exc:
        raise InvalidParameterError(f"{path}: {exc}") from None
    return error, spread


def check_ranges(
    joint_origin: FloatArray,
    encoder_offset: FloatArray,
    wheel_radius: FloatArray,
    slip: FloatArray,
    tool_offset: FloatArray,
    *,
    source: str,
) -> None:
    """Raise InvalidParameterError naming ``source`` when a field of one or more errors (any leading
    shape: (…, nj, 3), (…, nj), (…), (…, 3), (…, 2, 6)) is non-finite or out of its range."""
    bad = []
    if not np.all(np.abs(joint_origin) <= MAX_LENGTH_OFFSET):
        bad.append(f"joint_origin: |δt| ≤ {MAX_LENGTH_OFFSET:g} m")
    if not np.all(np.abs(encoder_offset) <= MAX_ENCODER_OFFSET):
        bad.append("encoder_offset: |δ| ≤ π rad")
    if not np.all((wheel_radius > _FACTOR_RANGE[0]) & (wheel_radius <= _FACTOR_RANGE[1])):
        bad.append("wheel_radius in (0, 2] (true / nominal)")
    if not np.all((slip >= _FACTOR_RANGE[0]) & (slip <= _FACTOR_RANGE[1])):
        bad.append("slip in [0, 2] per component")
    if not (
        np.all(np.abs(tool_offset[..., :3]) <= MAX_LENGTH_OFFSET)
        and np.all(np.linalg.norm(tool_offset[..., 3:], axis=-1) <= MAX_ENCODER_OFFSET)
    ):
        bad.append(f"tool_offset: |translation| ≤ {MAX_LENGTH_OFFSET:g} m, |rotation| ≤ π rad")
    if bad:
        raise InvalidParameterError(f"{source} out of range; expected " + "; ".join(bad))


def _fields(mapping: Any, source: str) -> dict[str, Any]:
    if not isinstance(mapping, Mapping):
        raise InvalidParameterError(f"{source} must be a table of {', '.join(FIELDS)}; got {mapping!r}")
    unknown = sorted(set(map(str, mapping)) - set(FIELDS))
    if unknown:
        raise InvalidParameterError(f"{source}: unknown keys {unknown}; expected some of {', '.join(FIELDS)}")
    return {str(key): value for key, value in mapping.items()}


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameterError(f"{name} must be a number; got {value!r}")
    if not math.isfinite(float(value)):
        raise InvalidParameterError(f"{name} must be finite; got {value!r}")
    return float(value)


def _entries(
    name: str,
    value: Any,
    keys: tuple[str, ...],
    shape: tuple[int, ...],
    *,
    fill: float = 0.0,
    indices: bool = False,
) -> FloatArray:
    """A field of ``shape`` (rows named by ``keys``) from None (``fill``), one number (every entry),
    an array of ``shape``, or a mapping key → row (a tool also by its index 0, 1)."""
    if value is None:
        array = np.full(shape, fill)
    elif isinstance(value, Mapping):
        array = np.full(shape, fill)
        row_shape = shape[1:]
        for key, row in value.items():
            label = str(key)
            if indices and label in ("0", "1"):
                index = int(label)
            elif label in keys:
                index = keys.index(label)
            else:
                expected = ", ".join(keys) + (" or 0, 1" if indices else "")
                raise InvalidParameterError(f"{name}: unknown name {label!r}; expected one of {expected}")
            entry = _finite(f"{name}.{label}", row)
            if entry.shape not in (row_shape, ()):
                raise InvalidParameterError(
                    f"{name}.{label} must have shape {row_shape or '()'}; got {entry.shape}"
                )
            array[index] = entry
    else:
        entry = _finite(name, value)
        if entry.shape not in (shape, ()):
            raise InvalidParameterError(
                f"{name} must be one number, an array of shape {shape} or a table by name; "
                f"got shape {entry.shape}"
            )
        array = np.broadcast_to(entry, shape).copy()
    array = np.asarray(array, dtype=np.float64)
    array.flags.writeable = False
    return array


def _finite(name: str, value: Any) -> FloatArray:
    """``value`` as float64: numbers (or arrays of numbers) only — a string such as ``"1.0"`` or a
    boolean, which numpy would convert, is refused."""
    given = np.asarray(value, dtype=object) if not isinstance(value, np.ndarray) else value
    if isinstance(value, (str, bytes, bool)) or any(
        isinstance(entry, (str, bytes, bool, np.bool_)) for entry in np.ravel(given)
    ):
        raise InvalidParameterError(f"{name} must be numbers; got {value!r}")
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be numbers; got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise InvalidParameterError(f"{name} must be finite numbers; got {value!r}")
    return array
