"""Generated loop modules: written once under numba's cache folder, imported, compiled under a lock.

A composed loop (:mod:`dualmm.loop.compose`) is Python source of one ``@numba.njit(cache=True)``
function ``run`` that imports its kernels statically. numba caches such a function across processes
only when it lives in a real file that does not change: it keys its cache on the file's path and
the hash of its content, and it does not notice edits to an inlined callee in another file. So the
source is written, once and atomically (:func:`dualmm.core.atomic.write_text`), to

    <numba cache folder>/dualmm_loops/dualmm_loop_<h>.py

where h is the SHA-256 of the loop's source and of the source files of every dualmm module whose
kernels it reaches (the modules it imports, and, transitively, those of the kernels they call), and
of those kernels' bytecode as imported: a kernel edited anywhere below gives a new file, hence a
fresh compilation, never a stale loop (nor one compiled from code imported before an edit).
The module is imported with importlib and kept in ``sys.modules`` (numba's cache needs it there).

numba's index of a cached function is ``<cache folder>/<d>_<sha1 of the file's folder>/<file
stem>.<function>-<line>.py<major><minor><abiflags>.nbi`` (``numba.core.caching``), d the folder's
name: :func:`index_path`. When it is absent, the first call compiles; :func:`first_call` then prints
one line on stderr (:data:`COMPILING_NOTICE`; not in a process that called :func:`quiet_compiling`,
e.g. a sweep's worker, whose stderr is the sweep's). The first call of a loop in a process holds an
exclusive ``fcntl.flock`` on ``dualmm_loop_<h>.lock`` beside the module, so concurrent first runs
(two terminals, a sweep's workers) compile one at a time and the later ones load what the first
saved. Without ``fcntl`` (Windows) there is no lock: concurrent first runs may each compile, and
numba's own atomic writes keep the cache whole.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from types import CodeType, ModuleType
from typing import Any

from ..core import numba_cache
from ..core.atomic import write_text
from ..core.compile import kernel_modules, update_with_source
from ..core.file_lock import locked

__all__ = [
    "COMPILING_NOTICE",
    "GeneratedLoop",
    "first_call",
    "index_path",
    "load",
    "quiet_compiling",
]

COMPILING_NOTICE = "dualmm: compiling the control loop for this combination (once per install)…"
"""The line on stderr when a generated loop has no cache entry yet."""

_ANNOUNCE = {"compiling": True}


def quiet_compiling() -> None:
    """No :data:`COMPILING_NOTICE` from this process (a worker of a sweep, which reports its own
    progress: the notice would be one more line per worker on the sweep's stderr)."""
    _ANNOUNCE["compiling"] = False


FUNCTION = "run"
"""The name of the generated loop's compiled function."""


class GeneratedLoop:
    """A generated loop module, imported: its compiled ``run`` and where numba caches it.

    Attributes:
        module: the imported module (kept in ``sys.modules`` under its name).
        path: its source file.
        run: the compiled loop function (a numba dispatcher).
        compiled: whether this process has made its first call (:func:`first_call`).
    """

    def __init__(self, module: ModuleType, path: Path) -> None:
        self.module, self.path = module, path
        self.run: Callable[..., Any] = getattr(module, FUNCTION)
        self.compiled = False

    @property
    def cached(self) -> bool:
        """Whether numba's cache holds an index for ``run`` (the next first call loads it)."""
        return index_path(self.path, self.run).is_file()


_LOADED: dict[str, GeneratedLoop] = {}


def _key(source: str, modules: Iterable[str]) -> str:
    """SHA-256 of the loop's source, of the source files of the modules it depends on (their
    constants included) and of the code of their kernels as this process imported it (a file
    edited after its import must not name a cache entry compiled from the old code)."""
    digest = hashlib.sha256(source.encode())
    for name in kernel_modules(modules):
        module = sys.modules[name]
        update_with_source(digest, name)
        for attribute, value in sorted(vars(module).items()):
            function = getattr(value, "py_func", None)
            if function is not None and getattr(function, "__module__", None) == name:
                digest.update(attribute.encode())
                _code_digest(function.__code__, digest)
    return digest.hexdigest()


def _code_digest(code: CodeType, digest: Any) -> None:
    """The bytecode, names and constants of ``code`` (nested code objects included) into ``digest``:
    deterministic across processes, unlike ``marshal``."""
    digest.update(code.co_code)
    digest.update(repr(code.co_names).encode())
    for constant in code.co_consts:
        if isinstance(constant, CodeType):
            _code_digest(constant, digest)
        else:
            digest.update(repr(constant).encode())


def folder() -> Path:
    """Where the generated modules go: ``dualmm_loops`` in numba's cache folder
    (:mod:`dualmm.core.numba_cache`), or a per-process temporary folder when that is not writable."""
    base = Path(numba_cache.configure()) / "dualmm_loops"
    try:
        base.mkdir(parents=True, exist_ok=True)
    except OSError:
        base = Path(tempfile.mkdtemp(prefix="dualmm-loops-"))
    return base


def load(source: str, modules: Iterable[str]) -> GeneratedLoop:
    """The loop of ``source`` (which imports ``modules``), written under :func:`folder` if it is not
    there yet and imported (once per process)."""
    loop = _LOADED.get(source)  # the kernels' files are those imported: hashed once a process
    if loop is not None:
        return loop
    name = f"dualmm_loop_{_key(source, modules)[:24]}"
    path = folder() / f"{name}.py"
    with locked(path.with_suffix(".lock")):
        if not path.is_file() or path.read_text(encoding="utf-8") != source:
            write_text(path, source)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # pragma: no cover - a .py file always has a loader
        raise ImportError(f"cannot import the generated loop {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache locates the function through its module
    spec.loader.exec_module(module)
    loop = _LOADED[source] = GeneratedLoop(module, path)
    return loop


def first_call(loop: GeneratedLoop, arguments: tuple[Any, ...]) -> Any:
    """``loop.run(*arguments)`` under the loop's file lock, with :data:`COMPILING_NOTICE` on stderr
    when numba has no cache entry for it yet; later calls in the process need no lock."""
    with locked(loop.path.with_suffix(".lock")):
        if not loop.cached and _ANNOUNCE["compiling"]:
            print(COMPILING_NOTICE, file=sys.stderr, flush=True)
        result = loop.run(*arguments)
    loop.compiled = True
    return result


def index_path(path: Path, dispatcher: Any) -> Path:
    """numba's index file of the compiled function ``dispatcher`` defined in the file ``path``
    (``numba.core.caching``: ``_UserProvidedCacheLocator`` and ``_CacheImpl``'s file name)."""
    source_folder = os.path.dirname(os.path.abspath(path))
    cache = Path(numba_cache.configure()) / "_".join(
        [os.path.basename(source_folder), hashlib.sha1(source_folder.encode()).hexdigest()]
    )
    line = dispatcher.py_func.__code__.co_firstlineno
    version = f"{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
    return cache / f"{path.stem}.{dispatcher.py_func.__qualname__}-{line}.py{version}.nbi"
