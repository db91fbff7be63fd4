"""Atomic outputs: a file is either its old complete version or its new complete version, and a
run folder never mixes the files of two runs.

**One file** (:func:`atomic_open`, :func:`write_text`, :func:`write_bytes`): the content goes to a
hidden temporary file in the same folder (``.NAME.dualmm-tmp-TOKEN.EXT``), is flushed and
``fsync``-ed, then ``os.replace``-d onto the final name (atomic on POSIX file systems) and the
folder is ``fsync``-ed so the rename survives a power cut. A failure at any point removes the
temporary file and leaves the old file untouched.

**A run folder** (:class:`OutputFolder`): every file of a run is first written, complete, into a
hidden staging folder inside the run folder (``DIR/.dualmm-stage-TOKEN/``); only when all of
them are written are they moved into place, one ``os.replace`` each (no data is copied, so the
move cannot run out of space), the outputs of an earlier run that this run did not write are
deleted (e.g. an old ``replay.html`` after a run with ``--no-html``), and ``DIR/manifest.json``
lists the run's files. The old manifest is deleted before the first file moves and the new one
moved in after the last, so a folder holding a ``manifest.json`` holds exactly the files it lists;
a folder without one was being written when its writer was killed mid-move by SIGKILL or a power
cut (a window of milliseconds): SIGINT (Ctrl-C), SIGTERM and SIGHUP are held off from the moment
the ``with`` block ends until the folder is swapped and cleaned, so no signal, however often
repeated, can split the swap. If writing fails (disk full, no permission) or is interrupted, the
staging folder is deleted and the run folder is exactly as before. An exclusive
lock on the run folder (``flock``) keeps two dualmm processes from writing it at once.

I/O failures are raised as :class:`~dualmm.errors.OutputError`, naming the file.
"""

from __future__ import annotations

import contextlib
import errno as errno_codes
import json
import os
import secrets
import shutil
import signal
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from ..errors import OutputError

__all__ = ["MANIFEST", "OutputFolder", "atomic_open", "output_errors", "write_bytes", "write_text"]

MANIFEST = "manifest.json"
"""The file of a run folder listing the files of the run that wrote it."""

_TEMP_MARK = ".dualmm-tmp-"
_STAGE_PREFIX = ".dualmm-stage-"
_MANIFEST_FORMAT = "dualmm.manifest/1"


@contextlib.contextmanager
def atomic_open(
    path: str | Path, mode: str = "wb", encoding: str | None = None, newline: str | None = None
) -> Iterator[IO[Any]]:
    """A file object whose content replaces ``path`` atomically when the ``with`` block ends.

    SIGINT, SIGTERM and SIGHUP received during the block are held off until the file is in place
    (each then delivered once, as :func:`_signals_held` says): one file's write is never interrupted
    halfway, and the interruption lands between two files.

    ``mode`` is ``"wb"`` or ``"w"`` (text, with ``encoding`` and ``newline`` as for :func:`open`).
    An exception in the block (or while writing) deletes the temporary file; ``path`` keeps its
    old content.

    Raises:
        OutputError: the file cannot be written (the message names ``path``).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_open writes with mode 'wb' or 'w'; got {mode!r}")
    path = Path(path)
    temporary = path.with_name(f".{path.stem}{_TEMP_MARK}{secrets.token_hex(4)}{path.suffix}")
    with output_errors(path):
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        # a Ctrl-C (or SIGTERM) while the file is written is delivered once it is whole: raised in
        # the writer's code (numpy's zip writer, matplotlib), it would leave that code's own
        # cleanup half-done and raise its error in place of the KeyboardInterrupt
        with _signals_held():
            with output_errors(path):
                stream = os.fdopen(descriptor, mode, encoding=encoding, newline=newline)
            with output_errors(path), stream:
                yield stream
                stream.flush()
                os.fsync(stream.fileno())
            with output_errors(path):
                os.replace(temporary, path)
                _fsync_folder(path.parent)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns ``path``.

    Raises:
        OutputError: the file cannot be written.
    """
    with atomic_open(path, "w", encoding=encoding, newline="") as stream:
        stream.write(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``.

    Raises:
        OutputError: the file cannot be written.
    """
    with atomic_open(path, "wb") as stream:
        stream.write(data)
    return Path(path)


class OutputFolder:
    """The run folder ``folder``, written all at once (see the module docstring).

    Use as a context manager; the value of the ``with`` is the staging folder, into which every
    file of the run is written under its final name::

        with OutputFolder(out, outputs=("result.npz", "summary.json", "replay.html")) as stage:
            result.save(stage / "result.npz")
            result.save_summary(stage / "summary.json")
        print(OutputFolder.written)  # the final paths

    Args:
        folder: the run folder (created if needed).
        outputs: every name this kind of run may write: those the run does not write this time
            are deleted from the folder (with those the previous ``manifest.json`` lists), so the
            folder holds one run only. Other files in the folder are never touched.
        command: what wrote the folder, recorded in the manifest (e.g. ``"simulate"``); a folder whose
            manifest names another subcommand (its first word) is refused: its files are another
            kind of output (a rosbag2 written into a run's folder would delete the run's files).
        keep_on_interrupt: on Ctrl-C (KeyboardInterrupt) inside the ``with``, commit the files
            completed by then (the folder then holds them only, as one run) before the
            interruption goes on; without it, an interrupted folder is left as it was.

    Attributes:
        written: the final paths of the run's files, in the order written, after the commit
            (the manifest last).

    Raises:
        OutputError: the folder cannot be created or locked, holds another command's files, or a
            file cannot be written or moved; the folder then holds what it held before.
    """

    def __init__(
        self, folder: str | Path, outputs: Iterable[str], command: str, keep_on_interrupt: bool = False
    ) -> None:
        self.folder = Path(folder)
        self.outputs = frozenset(outputs)
        self.command = command
        self.keep_on_interrupt = keep_on_interrupt
        self.written: list[Path] = []
        self._stage: Path | None = None
        self._lock: int | None = None

    def __enter__(self) -> Path:
        with output_errors(self.folder):
            self.folder.mkdir(parents=True, exist_ok=True)
            self._lock = _lock(self.folder)
        try:
            other = self._previous_command()
            if other is not None and other.split()[:1] != self.command.split()[:1]:  # e.g. a bag in a run's
                raise OutputError(
                    f"cannot write {self.folder}: it holds the files of 'dualmm {other}' (its {MANIFEST}), "
                    f"which '{self.command}' would replace; give another folder (nothing was changed)",
                    errno_codes.EEXIST,
                    "holds another command's files",
                    str(self.folder),
                )
            for leftover in self.folder.glob(f"{_STAGE_PREFIX}*"):  # of a writer that was killed
                shutil.rmtree(leftover, ignore_errors=True)
            self._stage = self.folder / f"{_STAGE_PREFIX}{secrets.token_hex(4)}"
            with output_errors(self._stage):
                self._stage.mkdir()
        except BaseException:
            self._unlock()
            raise
        return self._stage

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        with _signals_held():  # a Ctrl-C (or several) now waits until the folder is whole
            self._exit(kind, error)

    def _exit(self, kind: type[BaseException] | None, error: BaseException | None) -> None:
        stage = self._stage
        if stage is None:  # __enter__ failed
            return
        try:
            if kind is None:
                self._commit(stage)
            elif self.keep_on_interrupt and isinstance(error, KeyboardInterrupt):
                if any(path.is_file() for path in stage.iterdir()):
                    self._commit(stage)
            elif isinstance(error, OSError):  # an OutputError, or a writer's own OSError
                raise self._in_place_of_staged(error) from error
        finally:
            shutil.rmtree(stage, ignore_errors=True)
            self._stage = None
            self._unlock()

    def _commit(self, stage: Path) -> None:
        """Move the staged files into the folder, delete stale outputs, write the manifest."""
        names = sorted(p.name for p in stage.iterdir() if p.is_file() and not p.name.startswith("."))
        files = {name: (stage / name).stat().st_size for name in names}
        manifest = {"format": _MANIFEST_FORMAT, "command": self.command, "files": files}
        # a file being written when Ctrl-C came is still a hidden temporary: not listed, deleted
        try:
            write_text(stage / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        except OutputError as exc:
            raise self._in_place_of_staged(exc) from exc
        stale = (self.outputs | self._previous_files()) - set(names) - {MANIFEST}
        with _signals_held(), output_errors(self.folder):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.folder / MANIFEST)
            _fsync_folder(self.folder)
            for name in names:
                _test_pause()
                os.replace(stage / name, self.folder / name)
            for name in sorted(stale):
                target = self.folder / name
                if target.is_file() and not target.is_symlink():
                    os.unlink(target)
            os.replace(stage / MANIFEST, self.folder / MANIFEST)
            _fsync_folder(self.folder)
        self.written = [self.folder / name for name in names] + [self.folder / MANIFEST]

    def _previous_command(self) -> str | None:
        """The command the folder's current manifest names (None without a readable one)."""
        try:
            command = json.loads((self.folder / MANIFEST).read_text(encoding="utf-8"))["command"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        return command if isinstance(command, str) else None

    def _previous_files(self) -> set[str]:
        """Plain file names the folder's current manifest lists (none if it has no readable one)."""
        try:
            listed = json.loads((self.folder / MANIFEST).read_text(encoding="utf-8"))["files"]
        except (OSError, ValueError, KeyError, TypeError):
            return set()
        if not isinstance(listed, dict):
            return set()
        return {
            name
            for name in listed
            if isinstance(name, str) and name == Path(name).name and not name.startswith(".")
        }

    def _in_place_of_staged(self, error: OSError) -> OutputError:
        """The error of a staged file, naming the file it was to become."""
        staged = Path(error.filename) if error.filename else None
        name = staged.name if staged is not None else "a file"
        target = self.folder / name
        return OutputError(
            f"cannot write {target}: {error.strerror or error}; nothing was changed in {self.folder}/ "
            "(it still holds the previous run's files)",
            error.errno,
            error.strerror,
            str(target),
        )

    def _unlock(self) -> None:
        if self._lock is not None:
            os.close(self._lock)  # closing the descriptor releases the lock
            self._lock = None


@contextlib.contextmanager
def output_errors(path: Path) -> Iterator[None]:
    """Turn an OSError raised while writing ``path`` (a file or a folder) into an OutputError
    naming it."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        reason = exc.strerror or str(exc)
        filename = exc.filename or path
        raise OutputError(
            f"cannot write {path}: {reason}" + (f" ({filename})" if Path(filename) != path else ""),
            exc.errno,
            reason,
            str(path),
        ) from exc


def _fsync_folder(folder: Path) -> None:
    """fsync a folder so the renames in it are on disk (a no-op where folders cannot be opened)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # e.g. Windows
        return
    try:
        os.fsync(descriptor)
    except OSError as exc:
        if exc.errno not in (errno_codes.EINVAL, errno_codes.ENOTSUP, errno_codes.EBADF):
            raise
    finally:
        os.close(descriptor)


def _lock(folder: Path) -> int | None:
    """An exclusive ``flock`` on the folder itself (its descriptor; None without fcntl).

    Raises:
        OutputError: another process holds the lock.
    """
    try:
        import fcntl
    except ImportError:  # Windows: no lock
        return None
    descriptor = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(descriptor)
        raise OutputError(
            f"cannot write into {folder}: another dualmm process is writing there (it holds a lock "
            "on the folder); wait for it or choose another folder",
            errno_codes.EWOULDBLOCK,
            "locked by another dualmm process",
            str(folder),
        ) from None
    return descriptor


_HELD_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)

_TEST_PAUSE = "DUALMM_TEST_COMMIT_PAUSE"
"""Test hook: seconds to sleep before each file moves into the run folder (the window signals are
held off), so a test can signal a real process while it swaps the folder."""


def _test_pause() -> None:
    pause = os.environ.get(_TEST_PAUSE)
    if pause:
        import time

        time.sleep(float(pause))


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT (Ctrl-C), SIGTERM and SIGHUP off until the block ends; each received is
    delivered right after, once, to the handler that was in place (a nested hold passes them to
    the outer one).

    Python-level, not a signal mask: a mask holds a signal off for the calling thread only, and a
    process-directed signal then goes to another thread (numba's, BLAS's, a viewer's), whose
    Python handler still runs in the main thread at its next instruction.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        received.append(signum)

    previous = {}
    for signum in _HELD_SIGNALS:
        try:
            previous[signum] = signal.signal(signum, hold)
        except (OSError, ValueError):  # pragma: no cover - a signal this platform cannot catch
            continue
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        for signum in dict.fromkeys(received):
            signal.raise_signal(signum)
