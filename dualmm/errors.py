"""The exceptions of dualmm: one root, :class:`DualmmError`, and a child per kind of failure.

Every message says what was received, what was expected and, where it helps, what to do.
Children that signal a bad argument also derive from :class:`ValueError` (or :class:`LookupError`
for names), so ``except ValueError`` keeps working for callers who do not know dualmm.
"""

from __future__ import annotations

__all__ = [
    "ClusterError",
    "DualmmError",
    "InfeasibleProblemError",
    "InvalidArrayError",
    "InvalidParameterError",
    "KinematicsMismatchError",
    "MissingDependencyError",
    "OutputError",
    "PayloadError",
    "ResultFileError",
    "SceneFileError",
    "SimulationError",
    "SingularFormationError",
    "SingularGraspError",
    "SingularTaskError",
    "TrajectoryFileError",
    "URDFError",
    "UnknownFrameError",
    "UnknownJointError",
    "UnsupportedJointError",
    "ViewerServerError",
    "XacroError",
    "XacroPackageNotFoundError",
]


class DualmmError(Exception):
    """Root of every error raised by dualmm."""


class InvalidParameterError(DualmmError, ValueError):
    """A scalar or option (period, gain, solver name, ...) outside its valid range."""


class InvalidArrayError(DualmmError, ValueError):
    """An array argument (configuration q, velocity v, task h, Jacobian J, ...) of the wrong
    shape, or holding NaN or infinite values."""


class MissingDependencyError(DualmmError, ImportError):
    """An optional dependency that a feature needs is not installed; the message says what to
    ``pip install``."""


class URDFError(DualmmError):
    """A URDF file that is missing, malformed, or not of the structure expected."""


class XacroError(URDFError):
    """A xacro robot description that cannot be expanded to URDF: a syntax error, an undefined
    property or macro, a ``name:=value`` argument that is malformed or that the description does not
    declare (:mod:`dualmm.model.xacro`)."""


class XacroPackageNotFoundError(XacroError, LookupError):
    """A ROS package a xacro needs (``$(find pkg)``) found nowhere; the message names the package and
    every place looked at."""

    def __str__(self) -> str:  # LookupError would quote the message like a dict key
        return str(self.args[0]) if self.args else ""


class UnknownFrameError(DualmmError, LookupError):
    """A frame name the model does not have (a tool, a tool's parent link); the message lists the
    names it has."""

    def __str__(self) -> str:  # LookupError would quote the message like a dict key
        return str(self.args[0]) if self.args else ""


class UnknownJointError(UnknownFrameError):
    """A joint name the model does not have (a locked, home, fixed or stuck joint); the message
    lists the joints it has. A child of :class:`UnknownFrameError`: Pinocchio gives every joint a
    frame of its name, so an unknown joint is an unknown frame too, and ``except
    UnknownFrameError`` keeps catching both."""


class UnsupportedJointError(DualmmError, ValueError):
    """A model with a joint the compiled kinematics do not compute
    (:func:`dualmm.kinematics.compiled.unsupported_joints`); the message names the joints. Such a
    model keeps Pinocchio's kinematics."""


class KinematicsMismatchError(DualmmError):
    """The compiled kinematics and Pinocchio disagree at a configuration
    (:func:`dualmm.kinematics.compiled.check_against_pinocchio`); the message names the largest difference."""


class SingularTaskError(DualmmError):
    """The task is singular here: its value is not differentiable (a task raises it, or a child),
    or its Jacobian J is rank-deficient, so the minimum-norm inverse of Eq. (11) does not exist.
    Use the ``damped`` solver to pass through singular configurations of J."""


class SingularFormationError(SingularTaskError):
    """The formation coordinates h are not differentiable here: the tools coincide (d → 0) or
    the object points along the singular direction of the angle convention (a singular task)."""


class SingularGraspError(SingularTaskError):
    """A grasp coordinate of the carried object is not differentiable here (the object-twist,
    relative-orientation and object-pose tasks): the tools coincide, a tool axis lies along the
    segment between them, the object is vertical (its roll), or the relative rotation is a half
    turn from its reference (the log map's cut)."""


class InfeasibleProblemError(DualmmError):
    """The constrained (QP) velocity problem has no solution the solver could find."""


class PayloadError(InvalidParameterError):
    """A payload the robot's joints cannot hold: the quasi-static torque exceeds a joint's limit."""


class TrajectoryFileError(DualmmError, ValueError):
    """A trajectory CSV file that cannot be read; the message names the file, line and problem."""


class OutputError(DualmmError, OSError):
    """A file dualmm writes (result, summary, figure, replay, table) could not be written: disk
    full, no permission, a read-only file system, ... The message names the file and the system's
    reason; the file it would have replaced, and the rest of its run folder, are left as they were.
    ``errno``, ``strerror`` and ``filename`` are those of the underlying :class:`OSError`. The
    command line exits with status 4."""

    def __init__(
        self, message: str, errno: int | None = None, strerror: str | None = None, filename: str | None = None
    ) -> None:
        super().__init__(message)
        self.message = message
        self.errno = errno
        self.strerror = strerror
        self.filename = filename

    def __str__(self) -> str:  # OSError would format (errno, strerror)
        return self.message


class SceneFileError(DualmmError, ValueError):
    """A scene (obstacles) file or table that cannot be read; the message names the file, the
    obstacle and the key."""


class SimulationError(DualmmError):
    """A closed-loop run that cannot start or go on; what it computed is kept on the result."""


class ResultFileError(DualmmError, ValueError):
    """A result file (``result.npz``) that cannot be read: missing, not a dualmm result, or damaged;
    the message names the file and the problem. Not a :class:`SimulationError`: the run that
    wrote it may have been fine."""


class ClusterError(DualmmError):
    """The Dask cluster of a sweep cannot be reached, has no workers, or cannot run dualmm."""


class ViewerServerError(DualmmError):
    """The Meshcat server process could not be started (its stderr is in the message)."""
