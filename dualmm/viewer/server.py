"""A Meshcat server in a child process, on loopback only, that never outlives its parent.

The child runs :mod:`dualmm.viewer._bridge` (meshcat's bridge bound to 127.0.0.1 on free ports).
Three things end it: :meth:`LoopbackServer.close` (also called by ``with`` and at interpreter
exit), and — if the parent dies without running either — the end of the child's standard input,
which is a pipe held by the parent only.
"""

from __future__ import annotations

import atexit
import queue
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from types import TracebackType

from ..core.checks import positive_finite
from ..errors import ViewerServerError

__all__ = ["LoopbackServer", "ViewerServerError"]

_BRIDGE = Path(__file__).with_name("_bridge.py")


class LoopbackServer:
    """Start meshcat's server in a child process listening on 127.0.0.1 (web and ZMQ ports).

    Args:
        startup_timeout: seconds to wait for the child to report its URLs.

    Attributes:
        zmq_url: ``tcp://127.0.0.1:PORT`` for ``meshcat.Visualizer(zmq_url=...)``.
        web_url: ``http://127.0.0.1:PORT/static/``, the page to open in a browser.
        pid: the child's process id.

    Raises:
        ViewerServerError: the child exited or said nothing within ``startup_timeout``.
    """

    def __init__(self, startup_timeout: float = 30.0) -> None:
        timeout = positive_finite("startup_timeout", startup_timeout)
        self._stderr = tempfile.TemporaryFile()
        self._process = subprocess.Popen(
            [sys.executable, "-u", str(_BRIDGE)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            start_new_session=True,  # Ctrl-C goes to the parent, which then ends the child
        )
        atexit.register(self.close)
        try:
            lines = _read_lines(self._process.stdout, count=2, timeout=timeout)
            values = dict(line.split("=", 1) for line in lines)
            self.zmq_url: str = values["zmq_url"]
            self.web_url: str = values["web_url"]
        except (queue.Empty, ValueError, KeyError) as exc:
            message = self._failure()
            self.close()
            raise ViewerServerError(f"the Meshcat server process did not start: {message}") from exc
        self.pid: int = self._process.pid

    @property
    def running(self) -> bool:
        """True while the child process is alive."""
        return self._process.poll() is None

    def close(self, timeout: float = 5.0) -> None:
        """End the child (SIGTERM, then SIGKILL after ``timeout`` s) and wait for it. Idempotent."""
        atexit.unregister(self.close)
        process = self._process
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for stream in (process.stdin, process.stdout):
            if stream is not None and not stream.closed:
                stream.close()
        self._stderr.close()

    def __enter__(self) -> LoopbackServer:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "closed"
        return f"LoopbackServer({self.web_url!r}, pid={self._process.pid}, {state})"

    def _failure(self) -> str:
        if self._process.poll() is None:
            return "no URLs reported in time"
        self._stderr.seek(0)
        stderr = self._stderr.read().decode(errors="replace").strip()
        return f"exit code {self._process.returncode}; stderr: {stderr or '(empty)'}"


def _read_lines(stream: object, count: int, timeout: float) -> list[str]:
    """``count`` lines of a pipe ("" past its end), or ``queue.Empty`` after ``timeout`` s (a thread
    does the reading, so the call cannot block on a child that hangs)."""
    lines: queue.Queue[str] = queue.Queue()

    def read() -> None:
        for _ in range(count):
            lines.put(stream.readline().decode().strip())  # type: ignore[attr-defined]  # "" at EOF

    threading.Thread(target=read, daemon=True).start()
    return [lines.get(timeout=timeout) for _ in range(count)]
