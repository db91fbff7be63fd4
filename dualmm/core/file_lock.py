"""An exclusive lock between processes on a lock file (``fcntl.flock``): around the first compilation
of a kernel (:mod:`dualmm.core.compile`) and of a generated loop (:mod:`dualmm.loop.generated`), so
that processes starting at once on an empty cache compile each once and load it thereafter."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

__all__ = ["locked"]


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold an exclusive ``fcntl.flock`` on the file ``path`` (created if missing) for the block:
    another process, or another thread of this one, entering it on the same path waits. Not
    reentrant. No lock where the platform has no ``fcntl`` (Windows) or the folder is not writable."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    try:
        lock = open(path, "a")
    except OSError:  # a read-only cache folder: numba compiles once per process there anyway
        yield
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
