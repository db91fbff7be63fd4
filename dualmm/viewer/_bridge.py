"""The Meshcat server process of dualmm: meshcat's ZMQ ↔ WebSocket bridge bound to loopback only.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``) calls tornado's ``listen(port)`` with
no address, i.e. on every interface. This bridge reuses meshcat's classes (its request handlers,
scene tree and static export) but binds both of its sockets to 127.0.0.1 on ports the kernel
chooses, so it never collides with another server and is never reachable from the network.

Run as a script by :class:`dualmm.viewer.server.LoopbackServer` (it imports nothing of dualmm).
It prints ``zmq_url=...`` and ``web_url=...`` on two lines of stdout, then serves until its
standard input closes — which happens when the parent process ends, however it ends — or until
SIGTERM/SIGINT.
"""

from __future__ import annotations

import signal
import sys
import threading
from typing import TYPE_CHECKING

import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import zmq
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import ZMQWebSocketBridge

if TYPE_CHECKING:
    import tornado.websocket
    from zmq.eventloop.zmqstream import ZMQStream

LOOPBACK = "127.0.0.1"


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its ZMQ (REP) and HTTP/WebSocket sockets on 127.0.0.1, free ports.

    ``ZMQWebSocketBridge.__init__`` is replaced, not called: it is the part that listens on all
    interfaces. Everything else (the handlers, ``handle_zmq``, ``send_scene``, ``get_scene``)
    is meshcat's.
    """

    def __init__(self) -> None:
        self.host = LOOPBACK
        self.websocket_pool: set[tornado.websocket.WebSocketHandler] = set()
        self.app = self.make_app()
        self.ioloop = tornado.ioloop.IOLoop.current()
        self.zmq_socket, self.zmq_stream, self.zmq_url = self.setup_zmq(f"tcp://{LOOPBACK}:*")
        sockets = tornado.netutil.bind_sockets(0, address=LOOPBACK)
        self.http_server = tornado.httpserver.HTTPServer(self.app)
        self.http_server.add_sockets(sockets)
        self.fileserver_port = sockets[0].getsockname()[1]
        self.web_url = f"http://{LOOPBACK}:{self.fileserver_port}/static/"
        self.tree = SceneTree()

    def setup_zmq(self, url: str) -> tuple[zmq.Socket, ZMQStream, str]:
        """Bind the REP socket; the URL returned is the endpoint really bound (the free port)."""
        zmq_socket, zmq_stream, _ = super().setup_zmq(url)
        return zmq_socket, zmq_stream, zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)


def _stop_when_stdin_closes(loop: tornado.ioloop.IOLoop) -> None:
    """Stop the loop once the parent's end of our stdin is closed (the parent has ended)."""
    sys.stdin.buffer.read()
    loop.add_callback(loop.stop)


def main() -> None:
    """Start the bridge, print its URLs, serve until stdin closes or a stop signal."""
    bridge = LoopbackBridge()
    loop = bridge.ioloop

    def stop(signum: int, frame: object) -> None:
        loop.add_callback(loop.stop)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    threading.Thread(target=_stop_when_stdin_closes, args=(loop,), daemon=True).start()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        loop.start()
    finally:
        bridge.http_server.stop()
        bridge.zmq_stream.close()
        bridge.zmq_socket.close(linger=0)


if __name__ == "__main__":
    main()
