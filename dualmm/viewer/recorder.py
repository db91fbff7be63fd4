"""A Meshcat scene built in this process, for a self-contained HTML replay without a server.

``meshcat.Visualizer`` sends each command (``set_object``, ``set_transform``, ``set_property``,
``set_animation``, ``delete``) through a *window*; its own window sends them over ZMQ to a server
process, which keeps the scene tree and, asked for it, returns the static page. A
:class:`RecordingWindow` hands the same frames to meshcat's own handler (``handle_zmq`` of
``meshcat.servers.zmqserver.ZMQWebSocketBridge``) in this process: the scene tree, the commands
kept and the page are meshcat's, byte for byte the page the server would send — without starting a
process, binding a port or a round trip per command (a replay: a few hundred commands, ≈ 0.25 s of
a child's CPU saved).
"""

from __future__ import annotations

import contextlib
import io
from typing import TYPE_CHECKING, Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import ZMQWebSocketBridge

from ..errors import ViewerServerError

if TYPE_CHECKING:
    from .server import LoopbackServer

__all__ = ["RecordingWindow", "meshcat_viewer"]


def meshcat_viewer(server: LoopbackServer | None) -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` drawing into ``server``'s scene, or into a :class:`RecordingWindow`
    in this process when None."""
    if server is None:
        return meshcat.Visualizer(window=RecordingWindow())
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; dualmm says it itself
        return meshcat.Visualizer(zmq_url=server.zmq_url)


class _Replies:
    """Stands for the bridge's ZMQ socket: keeps its last reply."""

    def __init__(self) -> None:
        self.last = b""

    def send(self, data: bytes) -> None:
        self.last = data


class _SceneBridge(ZMQWebSocketBridge):  # type: ignore[misc]  # meshcat has no type hints
    """meshcat's bridge without its sockets: ``ZMQWebSocketBridge.__init__`` (which binds the ZMQ
    and HTTP ports) is replaced, not called (as :class:`dualmm.viewer._bridge.LoopbackBridge`
    does); ``handle_zmq`` — the scene tree and the static page — is meshcat's."""

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.websocket_pool: set[Any] = set()  # no browser: nothing is forwarded
        self.zmq_socket = _Replies()


class RecordingWindow:
    """A ``meshcat.Visualizer`` window that keeps the scene in this process
    (``meshcat.Visualizer(window=RecordingWindow())``); :meth:`get_scene` is the static page."""

    web_url = None
    """No page is served (``meshcat.Visualizer.url()`` reads it)."""

    def __init__(self) -> None:
        self._bridge = _SceneBridge()

    def send(self, command: Any) -> None:
        """Apply one meshcat command to the scene, as the server would."""
        data = command.lower()
        self._bridge.handle_zmq([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])
        if self._bridge.zmq_socket.last != b"ok":
            raise ViewerServerError(
                f"meshcat refused a {data['type']} command: {self._bridge.zmq_socket.last!r}"
            )

    def get_scene(self) -> str:
        """The scene (and its animation) as one self-contained HTML page."""
        self._bridge.handle_zmq([b"get_scene"])
        return str(self._bridge.zmq_socket.last.decode("utf-8"))

    def close(self) -> None:
        """Nothing to close (``meshcat.Visualizer.close`` calls it)."""
