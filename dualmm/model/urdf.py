"""A URDF file read and checked before Pinocchio sees it, and Pinocchio's build of it.

Checks made on the XML, each refused with a :class:`~dualmm.errors.URDFError` naming the file and
what to change:

- size at most :data:`MAX_URDF_BYTES` (20 MB) and :data:`MAX_URDF_LINKS` (2000) links, tested before
  any parse by Pinocchio (whose tree building is quadratic in the number of links);
- well-formed XML whose root element is ``<robot>``, with at least one movable joint;
- no zero joint axis, no lower > upper limit;
- every link's inertial values finite, its mass ≥ 0;
- every mesh resolvable (``package://``, ``file://``, absolute or relative to the URDF's folder),
  unless visuals are not loaded.

``mimic`` joints are reported (:attr:`UrdfDocument.mimics`); :func:`~dualmm.robots.loading.load_robot`
accepts them only locked together with the joint they follow.

Pinocchio's URDF parser (urdfdom) prints its own ``Error:`` lines on the process's stderr from
C++; :func:`build_models` redirects file descriptor 2 around the parse and folds what was printed
into the error it raises, so a caller sees one message.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import pinocchio as pin

from ..core.user_files import check_regular_file, read_user_bytes
from ..errors import URDFError

__all__ = [
    "MAX_URDF_BYTES",
    "MAX_URDF_LINKS",
    "Mimic",
    "MissingMeshError",
    "UrdfDocument",
    "build_models",
    "read_urdf",
]

MAX_URDF_BYTES = 20_000_000
"""Largest URDF file accepted [bytes]: 20 MB (a real robot's expanded xacro is well under 1 MB)."""

MAX_MESH_BYTES = 512 * 2**20
"""Largest mesh file accepted [bytes]: 512 MiB (checked before Pinocchio reads it)."""

MAX_URDF_LINKS = 2000
"""Most links accepted in a URDF (PR2 has 82; Pinocchio's tree building grows as links²)."""

MOVABLE_TYPES = ("revolute", "continuous", "prismatic", "planar", "floating")
AXIS_TYPES = ("revolute", "continuous", "prismatic")


class MissingMeshError(URDFError):
    """A mesh of the URDF that cannot be found (the message says where it was looked for)."""


@dataclass(frozen=True)
class Mimic:
    """A URDF ``<mimic>``: ``q[joint] = multiplier · q[leader] + offset``."""

    joint: str
    leader: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class UrdfDocument:
    """A URDF read from disk (or rebuilt from a saved text) and checked.

    Attributes:
        path: the file (Pinocchio resolves relative mesh paths against its folder).
        text: its content.
        sha256: hex digest of the content (identifies a bundled robot whatever the path).
        root: the parsed ``<robot>`` element.
        mimics: the ``<mimic>`` joints.
        planar_root: True if the one joint below the root link is planar (kept as the base).
    """

    path: Path
    text: str
    sha256: str
    root: ET.Element = field(repr=False)
    mimics: tuple[Mimic, ...]
    planar_root: bool

    def mesh_filenames(self) -> list[tuple[str, str, str]]:
        """(link, "visual"|"collision", filename) of every ``<mesh>`` of the URDF."""
        meshes = []
        for link in self.root.findall("link"):
            for kind in ("visual", "collision"):
                for element in link.findall(f"{kind}/geometry/mesh"):
                    meshes.append((link.get("name", "?"), kind, element.get("filename", "")))
        return meshes


def read_urdf(path: str | Path) -> UrdfDocument:
    """Read and check the URDF at ``path`` (see the module's list of checks, meshes excepted).

    Raises:
        URDFError: missing, too large, not a URDF, no movable joint, a zero axis, lower > upper.
    """
    path = Path(path)
    if not path.exists():
        raise URDFError(f"URDF file not found: {path}")
    data = read_user_bytes(path, what="URDF", max_bytes=MAX_URDF_BYTES, error=URDFError)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise URDFError(f"{path} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise URDFError(f"{path} is not a URDF: the root element is <{root.tag}>, expected <robot>")
    links = root.findall("link")
    if len(links) > MAX_URDF_LINKS:
        raise URDFError(f"{path} has {len(links)} links; dualmm loads URDFs of at most {MAX_URDF_LINKS}")
    joints = root.findall("joint")
    movable = [j for j in joints if j.get("type") in MOVABLE_TYPES]
    if not movable:
        raise URDFError(
            f"{path} has no movable joint (revolute, continuous or prismatic): nothing to control"
        )
    for joint in movable:
        _check_joint(path, joint)
    for link in links:
        _check_inertial(path, link)
    return UrdfDocument(
        path=path,
        text=data.decode("utf-8", errors="replace"),
        sha256=hashlib.sha256(data).hexdigest(),
        root=root,
        mimics=tuple(_mimics(path, joints)),
        planar_root=_root_joint_is_planar(root),
    )


def _check_joint(path: Path, joint: ET.Element) -> None:
    name, kind = joint.get("name"), joint.get("type")
    if kind in AXIS_TYPES:
        axis_element = joint.find("axis")
        axis = _floats(path, name, "axis xyz", "1 0 0" if axis_element is None else axis_element.get("xyz"))
        if len(axis) != 3 or math.hypot(*axis) < 1e-9:
            raise URDFError(f"{path}: joint {name!r} has axis xyz={axis}; expected a non-zero 3-vector")
    limit = joint.find("limit")
    if kind in ("revolute", "prismatic") and limit is not None:
        lower = _floats(path, name, "limit lower", limit.get("lower", "0"))[0]
        upper = _floats(path, name, "limit upper", limit.get("upper", "0"))[0]
        if lower > upper:
            raise URDFError(
                f"{path}: joint {name!r} has limit lower={lower:g} > upper={upper:g}; expected lower ≤ upper"
            )


def _check_inertial(path: Path, link: ET.Element) -> None:
    """A link's ``<inertial>``: finite origin, a finite mass ≥ 0 and finite inertia entries (a NaN mass
    passed Pinocchio's parser with a warning and reached the torques and MuJoCo)."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    name = link.get("name")
    origin = inertial.find("origin")
    if origin is not None:
        for key in ("xyz", "rpy"):
            _floats(path, name, f"inertial origin {key}", origin.get(key, "0 0 0"), owner="link")
    mass = inertial.find("mass")
    if mass is not None:
        value = _floats(path, name, "mass value", mass.get("value"), owner="link")[0]
        if value < 0.0:
            raise URDFError(f"{path}: link {name!r} has mass value={value:g}; expected a mass ≥ 0 [kg]")
    inertia = inertial.find("inertia")
    if inertia is not None:
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            _floats(path, name, f"inertia {key}", inertia.get(key, "0"), owner="link")


def _floats(path: Path, joint: str | None, what: str, text: str | None, owner: str = "joint") -> list[float]:
    try:
        values = [float(token) for token in (text or "").split()]
    except ValueError:
        raise URDFError(f"{path}: {owner} {joint!r} has {what}={text!r}; expected numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise URDFError(f"{path}: {owner} {joint!r} has {what}={text!r}; expected finite numbers")
    return values


def _mimics(path: Path, joints: Sequence[ET.Element]) -> Iterator[Mimic]:
    for joint in joints:
        element = joint.find("mimic")
        if element is not None:
            name = joint.get("name", "?")
            yield Mimic(
                name,
                element.get("joint", ""),
                _floats(path, name, "mimic multiplier", element.get("multiplier", "1"))[0],
                _floats(path, name, "mimic offset", element.get("offset", "0"))[0],
            )


def _root_joint_is_planar(root: ET.Element) -> bool:
    """True if the URDF's only joint from its root link is a planar joint."""
    joints = root.findall("joint")
    children = {child.get("link") for j in joints if (child := j.find("child")) is not None}
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    from_root = [
        j for j in joints if (parent := j.find("parent")) is not None and parent.get("link") in roots
    ]
    return len(from_root) == 1 and from_root[0].get("type") == "planar"


# --- meshes ------------------------------------------------------------------------------------


def pinocchio_package_dirs(package_dirs: Sequence[Path]) -> list[str]:
    """The folders to give Pinocchio: each folder, and the parent of each (a ROS package folder
    itself, e.g. ``.../youbot_description``, resolves ``package://youbot_description/...``)."""
    dirs: list[str] = []
    for folder in package_dirs:
        dirs += [str(folder), str(folder.parent)]
    return list(dict.fromkeys(dirs))


def check_meshes(document: UrdfDocument, package_dirs: Sequence[Path]) -> None:
    """Refuse a URDF whose meshes cannot be found, saying where each was looked for.

    ``package://PKG/REST`` is looked up as ``DIR/PKG/REST`` and (DIR being the package folder)
    ``DIR/REST`` when DIR is named PKG, for each DIR of ``package_dirs`` and ``ROS_PACKAGE_PATH``;
    ``file://`` and absolute paths as they are; other paths relative to the URDF's folder.

    Raises:
        MissingMeshError: the first missing mesh: its link, filename, the places looked at, and the fix.
    """
    search = list(package_dirs) + [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(":") if p]
    for link, kind, filename in document.mesh_filenames():
        candidates = _mesh_candidates(document.path.parent, filename, search)
        found = [candidate for candidate in candidates if candidate.exists()]
        if found:  # a folder, a device or a huge file is refused before Pinocchio reads it
            check_regular_file(found[0], what=f"{kind} mesh", max_bytes=MAX_MESH_BYTES, error=URDFError)
        else:
            looked = ", ".join(str(c) for c in candidates) or "(no package folder given)"
            raise MissingMeshError(
                f"{document.path}: the {kind} mesh {filename!r} of link {link!r} was not found; looked "
                f"at: {looked}. Give the folder that holds the package (package_dirs = [...] in the "
                "robot file, package_dirs=... in load_robot, --package-dir on the command line), or "
                "load the kinematics only (visuals = false, visuals=False, --no-visuals)"
            )


def _mesh_candidates(urdf_folder: Path, filename: str, search: Sequence[Path]) -> list[Path]:
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        candidates = []
        for folder in search:
            candidates.append(folder / package / rest)
            if folder.name == package:
                candidates.append(folder / rest)
        return list(dict.fromkeys(candidates))
    if filename.startswith("file://"):
        return [Path(filename[len("file://") :])]
    path = Path(filename)
    return [path if path.is_absolute() else urdf_folder / path]


# --- Pinocchio ---------------------------------------------------------------------------------


def build_models(
    document: UrdfDocument, package_dirs: Sequence[Path], visuals: bool
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Pinocchio's model (planar root added unless the URDF has one) and its visual and collision
    geometry (empty models when ``visuals`` is False).

    Raises:
        URDFError: Pinocchio refused the file; the message carries what its parser printed.
    """
    path = str(document.path)

    def build() -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
        if document.planar_root:
            model = pin.buildModelFromUrdf(path)
        else:
            model = pin.buildModelFromUrdf(path, pin.JointModelPlanar())
        if not visuals:
            return model, pin.GeometryModel(), pin.GeometryModel()
        dirs = pinocchio_package_dirs(package_dirs)
        visual = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL, package_dirs=dirs)
        collision = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION, package_dirs=dirs)
        return model, visual, collision

    return _quiet(build, f"Pinocchio cannot build a model from {path}")


_T = TypeVar("_T")


def _quiet(call: Callable[[], _T], failure: str) -> _T:
    """``call()`` with the process's stderr (fd 2) captured: what the C++ parser printed becomes part
    of the URDFError on failure, and a warning on success."""
    with _captured_stderr() as captured:
        try:
            value = call()
        except (RuntimeError, ValueError) as exc:
            error: Exception | None = exc
        else:
            error = None
    printed = " ".join(captured.text.split())
    if error is not None:
        detail = f"{error}" + (f" (the URDF parser said: {printed})" if printed else "")
        raise URDFError(f"{failure}: {detail}") from error
    if printed:
        warnings.warn(f"the URDF parser said: {printed}", stacklevel=3)
    return value


class _Captured:
    text = ""


@contextmanager
def _captured_stderr() -> Iterator[_Captured]:
    """Redirect file descriptor 2 to a temporary file for the duration (process-wide)."""
    captured = _Captured()
    with tempfile.TemporaryFile() as sink:
        sys.stderr.flush()  # Python's own buffered output goes where it was meant to
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", errors="replace")
