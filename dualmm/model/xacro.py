"""xacro robot descriptions expanded to URDF, their ROS packages found without a ROS install.

:func:`expand_xacro` runs the ``xacro`` package (PyPI) on a ``.xacro`` file with ``name:=value``
arguments and returns the URDF text with what it was built from (:class:`XacroExpansion`).

**Packages.** ``$(find pkg)`` and ``package://pkg/...`` name a ROS package. A package is a folder
holding a ``package.xml`` whose ``<name>`` is the package's name. :class:`PackageSearch` looks for
it, first hit wins, in:

1. ``package_paths`` in order (``--package-path DIR``, then a robot file's ``package_paths``): a
   folder that is a package, or a folder searched below for packages;
2. ``ROS_PACKAGE_PATH`` (``:``-separated folders, searched the same way);
3. ``AMENT_PREFIX_PATH`` (``:``-separated install prefixes): ``<prefix>/share/<pkg>``, the ament
   index's layout.

A folder is searched below as ROS 1's ``rospack`` crawls: depth first, not into a package (packages
do not nest), nor into hidden folders or folders marked ``COLCON_IGNORE``, ``AMENT_IGNORE`` or
``CATKIN_IGNORE``, at most :data:`MAX_SEARCH_DEPTH` levels down. A package found nowhere is a
:class:`~dualmm.errors.XacroPackageNotFoundError` naming it and every place looked at.

**How xacro is given the lookup.** xacro resolves ``$(find pkg)`` by importing
``ament_index_python.packages`` and calling ``get_package_share_directory(pkg)``; it has no
parameter or hook for another lookup, and ``ament_index_python`` is not on PyPI. Rather than
patching xacro's functions, :func:`expand_xacro` supplies that interface: for the duration of the
expansion only (a context manager, under a lock, since xacro keeps its state in module globals and is
not re-entrant), ``sys.modules`` maps ``ament_index_python`` and ``ament_index_python.packages`` to a
small module whose ``get_package_share_directory`` is :meth:`PackageSearch.find`; whatever those
names mapped to before (a real ROS install's module, or nothing) is put back afterwards, also on
error. On a ROS machine this shadows the real index during the expansion so that the search order
above holds; ``AMENT_PREFIX_PATH`` (what the real index reads) is still searched, last.

**Meshes.** The packages found (``$(find)`` and the URDF's ``package://`` ones) are added to the
folders :func:`~dualmm.robots.loading.load_robot` looks meshes up in; ``package://pkg/rest`` resolves there
as ``FOLDER/rest`` when the package's folder is named ``pkg`` (the usual layout, and ament's
``share/<pkg>``), as :mod:`dualmm.model.urdf` does.

**Arguments.** ``args`` maps names to string values, as ``xacro file.xacro name:=value``. A name
the description neither declares (``<xacro:arg name=...>``) nor reads (``$(arg name)``) in any of
its files is refused (:class:`~dualmm.errors.XacroError`): a typo would otherwise be silently
ignored.

This module imports only the standard library, ``xacro`` and :mod:`dualmm.errors`.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import sys
import threading
import types
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.user_files import check_regular_file
from ..errors import MissingDependencyError, XacroError, XacroPackageNotFoundError

__all__ = [
    "MAX_SEARCH_DEPTH",
    "PackageSearch",
    "XacroExpansion",
    "expand_xacro",
    "is_xacro",
    "parse_xacro_arg",
    "xacro_arg_value",
]

MAX_SEARCH_DEPTH = 8
"""Deepest folder level searched below a package path for packages (a colcon workspace's
``src/<repo>/<group>/<pkg>`` is 3)."""

IGNORE_MARKERS = ("COLCON_IGNORE", "AMENT_IGNORE", "CATKIN_IGNORE")
"""Files that keep a folder out of the package search (as colcon and catkin do)."""

_ARG_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_ARG_USE = re.compile(r"\$\(\s*arg\s+([^\s)]+)\s*\)|xacro\.arg\(\s*['\"]([^'\"]+)['\"]\s*\)")
_PACKAGE_URI = re.compile(r"package://([^/\"'\s]+)/")

_XACRO_LOCK = threading.Lock()


def is_xacro(path: str | Path) -> bool:
    """Whether ``path`` names a xacro file (its name ends in ``.xacro``)."""
    return str(path).lower().endswith(".xacro")


def parse_xacro_arg(text: str) -> tuple[str, str]:
    """``"name:=value"`` → ``("name", "value")`` (the value may be empty; spaces around the name are
    dropped).

    Raises:
        XacroError: no ``:=``, or a name that is not a xacro argument name (letters, digits, ``_``,
            ``-``, ``.``, not starting with a digit).
    """
    name, separator, value = text.partition(":=")
    name = name.strip()
    if not separator:
        raise XacroError(f"xacro argument {text!r} is not NAME:=VALUE (e.g. prefix:=left_)")
    if not _ARG_NAME.match(name):
        raise XacroError(
            f"xacro argument {text!r}: {name!r} is not an argument name (letters, digits, _ - .; "
            "give NAME:=VALUE)"
        )
    return name, value


def xacro_arg_value(name: str, value: Any) -> str:
    """A robot file's ``[xacro.args]`` value as xacro reads it: a string as it is, true/false for a
    boolean, the shortest round-trip text of a number.

    Raises:
        XacroError: any other type (the message names the argument).
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return repr(value)
    raise XacroError(f"xacro argument {name!r}: expected a string, number or boolean; got {value!r}")


@dataclass
class PackageSearch:
    """Where ROS packages are looked up (the order of the module docstring), with a cache.

    Args:
        package_paths: folders searched first, in order: each a package or a folder holding
            packages; ``~`` expanded, relative to the working directory.
        environ: the environment read for ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``
            (default: ``os.environ``).

    Attributes:
        found: every package :meth:`find` resolved, by name (the folder holding its
            ``package.xml``).
    """

    package_paths: Sequence[str | Path] = ()
    environ: Mapping[str, str] | None = None
    found: dict[str, Path] = field(default_factory=dict)

    def __post_init__(self) -> None:
        environ = os.environ if self.environ is None else self.environ
        self._search = [Path(p).expanduser().resolve() for p in self.package_paths]
        self._ros = [Path(p) for p in environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        self._ament = [Path(p) for p in environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
        self._index: dict[str, Path] | None = None

    def places(self) -> list[str]:
        """Every place looked at, in order, as the error message names them."""
        places = [f"{p} (package path)" for p in self._search]
        places += [f"{p} (ROS_PACKAGE_PATH)" for p in self._ros]
        places += [f"{p}/share/<pkg> (AMENT_PREFIX_PATH)" for p in self._ament]
        return places

    def find(self, name: str) -> Path:
        """The folder of package ``name`` (the share folder of an installed one).

        Raises:
            XacroPackageNotFoundError: found nowhere; the message names every place looked at.
        """
        if name in self.found:
            return self.found[name]
        folder = self._crawled().get(name)
        if folder is None:
            for prefix in self._ament:
                share = prefix / "share" / name
                if (share / "package.xml").is_file() or share.is_dir():
                    folder = share
                    break
        if folder is None:
            looked = "; ".join(self.places()) or "nowhere: no package path given, ROS_PACKAGE_PATH and "
            if not self.places():
                looked += "AMENT_PREFIX_PATH are unset"
            raise XacroPackageNotFoundError(
                f"ROS package {name!r} not found; looked in: {looked}. Give the folder that holds it "
                "(--package-path DIR, package_paths = [...] in the robot file's [xacro] table, "
                "package_dirs=[...] in load_robot) or set ROS_PACKAGE_PATH"
            )
        self.found[name] = folder
        return folder

    def _crawled(self) -> dict[str, Path]:
        """Packages under the package paths, then ROS_PACKAGE_PATH (the first of a name wins)."""
        if self._index is None:
            self._index = {}
            for root in [*self._search, *self._ros]:
                for name, folder in _packages_below(root):
                    self._index.setdefault(name, folder)
        return self._index


def _packages_below(root: Path, depth: int = 0) -> Iterator[tuple[str, Path]]:
    """(name, folder) of the packages at or below ``root`` (see the module docstring)."""
    if not root.is_dir() or any((root / marker).exists() for marker in IGNORE_MARKERS):
        return
    manifest = root / "package.xml"
    if manifest.is_file():
        yield _package_name(manifest), root
        return
    if depth >= MAX_SEARCH_DEPTH:
        return
    try:
        children = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    except OSError:
        return
    for child in children:
        yield from _packages_below(child, depth + 1)


def _package_name(manifest: Path) -> str:
    """The ``<name>`` of a package.xml, else its folder's name (an unreadable manifest)."""
    try:
        element = ET.parse(manifest).getroot().find("name")
    except (ET.ParseError, OSError):
        element = None
    text = (element.text or "").strip() if element is not None else ""
    return text or manifest.parent.name


@dataclass(frozen=True)
class XacroExpansion:
    """A xacro file expanded to URDF.

    Attributes:
        path: the xacro file (absolute).
        text: the URDF (xacro's pretty-printed output, with its "autogenerated" banner).
        args: the arguments given, by name.
        packages: every package resolved while expanding (``$(find)``) or named by a
            ``package://`` URI of the URDF and found, by name: its folder.
        files: the xacro file and every file it included, in the order read.
    """

    path: Path
    text: str
    args: Mapping[str, str]
    packages: Mapping[str, Path]
    files: tuple[Path, ...]

    @property
    def sha256(self) -> str:
        """Hex digest of :attr:`text` (UTF-8)."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    def record(self) -> dict[str, Any]:
        """JSON-ready: ``file``, ``args``, ``packages`` (name → folder), ``files``."""
        return {
            "file": str(self.path),
            "args": dict(self.args),
            "packages": {name: str(folder) for name, folder in self.packages.items()},
            "files": [str(f) for f in self.files],
        }


def expand_xacro(
    path: str | Path,
    args: Mapping[str, str] | None = None,
    package_paths: Sequence[str | Path] = (),
    *,
    environ: Mapping[str, str] | None = None,
) -> XacroExpansion:
    """Expand the xacro file ``path`` to URDF.

    Args:
        path: the ``.xacro`` file.
        args: xacro arguments by name (``name:=value`` on xacro's command line), string values.
        package_paths: folders searched first for ROS packages (:class:`PackageSearch`).
        environ: the environment read for ``ROS_PACKAGE_PATH``/``AMENT_PREFIX_PATH``
            (default: ``os.environ``).

    Returns:
        The URDF text and what it was built from. The ``package://`` packages of the URDF that are
        found are in :attr:`XacroExpansion.packages` too (missing ones are left for the mesh check,
        which names the mesh).

    Raises:
        XacroPackageNotFoundError: a ``$(find pkg)`` package found nowhere.
        XacroError: the file is missing or not well-formed XML, xacro refused it (undefined
            property, macro, block or argument, a bad expression, ...: xacro's message, with the
            file it was processing), or an argument the description does not know.
        MissingDependencyError: the ``xacro`` package is not installed.
    """
    path = Path(path).expanduser().resolve()
    if not path.is_file():
        raise XacroError(f"xacro file not found: {path}")
    given = {}
    for name, value in (args or {}).items():
        if not isinstance(name, str) or not _ARG_NAME.match(name):
            raise XacroError(f"{path}: {name!r} is not a xacro argument name")
        if not isinstance(value, str):
            raise XacroError(f"{path}: xacro argument {name!r} must be a string; got {value!r}")
        given[name] = value
    try:
        import xacro
    except ImportError as exc:  # pragma: no cover - a dependency of dualmm
        raise MissingDependencyError("xacro files need the 'xacro' package: pip install xacro") from exc
    search = PackageSearch(package_paths, environ)
    mappings = dict(given)  # xacro adds the declared arguments' defaults to this dict
    messages = io.StringIO()
    with _XACRO_LOCK, _ament_index(search), _bounded(xacro), contextlib.redirect_stderr(messages):
        try:
            document = xacro.process_file(str(path), mappings=mappings)
            includes = [Path(f).resolve() for f in xacro.all_includes]
        except (XacroPackageNotFoundError, _Unbounded):
            raise
        except Exception as exc:  # xacro evaluates the file's Python expressions: anything may fail
            missing = _missing_package(exc)
            if missing is not None:
                raise missing from None
            said = " ".join(messages.getvalue().split())
            raise XacroError(
                f"{path}: xacro cannot expand it: {_xacro_message(exc)}"
                + (f" (xacro said: {said})" if said else "")
            ) from None
        text = document.toprettyxml(indent="  ")
    said = " ".join(messages.getvalue().split())
    if said:
        warnings.warn(f"{path}: xacro said: {said}", stacklevel=2)
    files = tuple(dict.fromkeys([path, *includes]))
    _check_args_known(path, given, files)
    for package in dict.fromkeys(_PACKAGE_URI.findall(text)):
        with contextlib.suppress(XacroPackageNotFoundError):
            search.find(package)
    return XacroExpansion(path=path, text=text, args=given, packages=dict(search.found), files=files)


def _xacro_message(exc: BaseException) -> str:
    """One line of what xacro raised (an XML syntax error says where)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    if type(exc).__name__ == "ExpatError":
        return f"not well-formed XML: {text}"
    return text


def _missing_package(exc: BaseException) -> XacroPackageNotFoundError | None:
    """The package error behind a xacro exception (xacro wraps what the lookup raised)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, XacroPackageNotFoundError):
            return current
        seen.add(id(current))
        wrapped = getattr(current, "exc", None)
        current = wrapped if isinstance(wrapped, BaseException) else current.__cause__ or current.__context__
    return None


def _check_args_known(path: Path, given: Mapping[str, str], files: Sequence[Path]) -> None:
    """Refuse an argument that no file of the description declares or reads."""
    if not given:
        return
    known: set[str] = set()
    for file in files:
        try:
            text = file.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        known.update(re.findall(r"<\s*xacro:arg\s[^>]*name\s*=\s*[\"']([^\"']+)[\"']", text))
        known.update(a or b for a, b in _ARG_USE.findall(text))
    unknown = sorted(set(given) - known)
    if unknown:
        declared = ", ".join(sorted(known)) or "none"
        raise XacroError(
            f"{path}: unknown xacro argument(s) {', '.join(unknown)}; the description's arguments are: "
            f"{declared}"
        )


class _Unbounded(XacroError):
    """xacro was stopped: an expression too long, or an include that is not a regular file."""


@contextlib.contextmanager
def _bounded(xacro: Any) -> Iterator[None]:
    """xacro's ``eval_text`` and ``parse`` bounded for the duration of the block: an expression longer
    than a URDF may be (:data:`dualmm.model.urdf.MAX_URDF_BYTES`: a property that repeats another,
    ``a1 = ${a0}${a0}…``, ten levels in under a kilobyte, would otherwise grow without bound in memory
    before the expanded URDF's size is checked), or an include of anything but a regular file of at most
    :data:`MAX_URDF_BYTES` (:func:`~dualmm.core.user_files.check_regular_file`: a FIFO would block the
    read forever, a device never end), raises
    :class:`_Unbounded` (a :class:`~dualmm.errors.XacroError`). The module's functions are restored
    afterwards; :data:`_XACRO_LOCK` keeps other threads out."""
    from .urdf import MAX_URDF_BYTES  # here: the command line's parser imports this module, not numpy

    evaluate, parse = xacro.eval_text, xacro.parse

    def bounded_eval_text(text: Any, symbols: Any) -> Any:
        value = evaluate(text, symbols)
        if isinstance(value, str) and len(value) > MAX_URDF_BYTES:
            raise _Unbounded(
                f"an expression expands to {len(value)} characters, over {MAX_URDF_BYTES} (a property "
                "that repeats another, level after level?)"
            )
        return value

    def bounded_parse(inp: Any, filename: Any = None) -> Any:
        if inp is None and filename is not None:
            target = Path(os.path.join(getattr(xacro, "root_dir", ""), filename))
            if target.exists():  # a missing one xacro reports itself, naming the including file
                check_regular_file(target, what="xacro include", max_bytes=MAX_URDF_BYTES, error=_Unbounded)
        return parse(inp, filename)

    xacro.eval_text, xacro.parse = bounded_eval_text, bounded_parse
    try:
        yield
    finally:
        xacro.eval_text, xacro.parse = evaluate, parse


@contextlib.contextmanager
def _ament_index(search: PackageSearch) -> Iterator[None]:
    """``ament_index_python.packages.get_package_share_directory`` answered by ``search`` for the
    duration of the block (see the module docstring); ``sys.modules`` restored afterwards."""
    names = ("ament_index_python", "ament_index_python.packages")
    saved = {name: sys.modules.get(name) for name in names}
    package = types.ModuleType("ament_index_python")
    packages = types.ModuleType("ament_index_python.packages")

    def get_package_share_directory(package_name: str, print_warning: bool = True) -> str:
        return str(search.find(package_name))

    packages.get_package_share_directory = get_package_share_directory  # type: ignore[attr-defined]
    packages.PackageNotFoundError = XacroPackageNotFoundError  # type: ignore[attr-defined]
    package.packages = packages  # type: ignore[attr-defined]
    package.get_package_share_directory = get_package_share_directory  # type: ignore[attr-defined]
    sys.modules.update({names[0]: package, names[1]: packages})
    try:
        yield
    finally:
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module
