"""The Meshcat server process of dualmm: meshcat's ZMQ ↔ WebSocket bridge bound to loopback only.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``) calls tornado's ``listen(port)`` with
no address, i.e. on every interface. This bridge reuses meshcat's classes (its request handlers,
scene tree and static export) but binds both of its sockets to 127.0.0.1 on ports the kernel
chooses, so it never collides with another server and is never reachable from the network.

Binding to loopback does not stop a web page from reaching it: a page on another site whose
name is re-pointed at 127.0.0.1 (DNS rebinding) talks to the server as to its own origin. So
every HTTP request must name a loopback host in its ``Host`` header (``127.0.0.1``,
``localhost`` or ``[::1]``, any port so that an SSH tunnel works; anything else gets 403), and a
WebSocket upgrade that carries an ``Origin`` must come from a page of the very host and port it
addresses (same origin).

Run as a script by :class:`dualmm.viewer.server.LoopbackServer` (it imports nothing of dualmm).
It prints ``zmq_url=...`` and ``web_url=...`` on two lines of stdout, then serves until its
standard input closes — which happens when the parent process ends, however it ends — or until
SIGTERM/SIGINT.
"""

from __future__ import annotations

import os
import signal
import threading
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import zmq
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import (
    VIEWER_HTML,
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)

if TYPE_CHECKING:
    import tornado.websocket
    from zmq.eventloop.zmqstream import ZMQStream

LOOPBACK = "127.0.0.1"
LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})
"""Host names a request may use to reach the server (``urlsplit`` drops IPv6 brackets)."""


def is_loopback_host(host: str) -> bool:
    """Whether a ``Host`` header value names a loopback host (``127.0.0.1``, ``localhost``, ``[::1]``)."""
    try:
        parts = urlsplit(f"//{host}")
        parts.port  # noqa: B018 - raises ValueError on a malformed port
    except ValueError:
        return False
    return parts.hostname in LOOPBACK_NAMES


def is_same_origin(origin: str, host: str) -> bool:
    """Whether an ``Origin`` header value is a page served from ``host`` (the request's ``Host``),
    a loopback host, over http: exactly ``http://HOST[:PORT]`` as a browser serialises it (lower-case
    scheme, no path), so ``https://``, ``ws://`` or ``HTTP://`` origins, or another port, are not."""
    scheme = "http://"
    if not origin.startswith(scheme):
        return False
    netloc = origin[len(scheme) :]
    return is_loopback_host(netloc) and netloc.lower() == host.lower()


class _LoopbackHostOnly(tornado.web.RequestHandler):
    """Refuses (403) every request whose ``Host`` is not this loopback server."""

    def prepare(self) -> None:
        if not is_loopback_host(self.request.host):
            raise tornado.web.HTTPError(403, "Host %r is not this loopback server", self.request.host)


class LoopbackStaticHandler(_LoopbackHostOnly, StaticFileHandlerNoCache):
    """meshcat's static files (the viewer page), to loopback ``Host`` headers only."""


class LoopbackWebSocketHandler(_LoopbackHostOnly, WebSocketHandler):
    """meshcat's scene WebSocket, to loopback ``Host`` headers and same-origin pages only
    (a client that sends no ``Origin``, i.e. not a browser, is not subject to rebinding)."""

    async def get(self, *args: Any, **kwargs: Any) -> None:
        """The upgrade, after dualmm's own Origin check: tornado's (which runs first otherwise)
        compares the netloc only and takes ``Sec-Fetch-Site: same-origin`` as proof, a header
        any non-browser client can send."""
        origin = self.request.headers.get("Origin")
        if origin is not None and not is_same_origin(origin, self.request.host):
            self.set_status(403)
            self.finish("Cross origin websockets not allowed")
            return
        upgrade = super().get(*args, **kwargs)
        if upgrade is not None:
            await upgrade

    def check_origin(self, origin: str) -> bool:
        return is_same_origin(origin, self.request.host)


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its ZMQ (REP) and HTTP/WebSocket sockets on 127.0.0.1, free ports.

    ``ZMQWebSocketBridge.__init__`` is replaced, not called: it is the part that listens on all
    interfaces. Everything else (the handlers, ``handle_zmq``, ``send_scene``, ``get_scene``)
    is meshcat's.
    """

    def __init__(self) -> None:
        self.host = LOOPBACK
        self.websocket_pool: set[tornado.websocket.WebSocketHandler] = set()
        self.ioloop = tornado.ioloop.IOLoop.current()
        self.zmq_socket, self.zmq_stream, self.zmq_url = self.setup_zmq(f"tcp://{LOOPBACK}:*")
        sockets = tornado.netutil.bind_sockets(0, address=LOOPBACK)
        self.fileserver_port = sockets[0].getsockname()[1]
        self.app = self.make_app()
        self.http_server = tornado.httpserver.HTTPServer(self.app)
        self.http_server.add_sockets(sockets)
        self.web_url = f"http://{LOOPBACK}:{self.fileserver_port}/static/"
        self.tree = SceneTree()

    def make_app(self) -> tornado.web.Application:
        """meshcat's two routes, with the Host and Origin checks of the module docstring."""
        static: dict[str, Any] = {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}
        return tornado.web.Application(
            [
                (r"/static/(.*)", LoopbackStaticHandler, static),
                (r"/", LoopbackWebSocketHandler, {"bridge": self}),
            ]
        )

    def setup_zmq(self, url: str) -> tuple[zmq.Socket, ZMQStream, str]:
        """Bind the REP socket; the URL returned is the endpoint really bound (the free port)."""
        zmq_socket, zmq_stream, _ = super().setup_zmq(url)
        return zmq_socket, zmq_stream, zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)


def _stop_when_stdin_closes(loop: tornado.ioloop.IOLoop) -> None:
    """Stop the loop once the parent's end of our stdin is closed (the parent has ended).

    Reads the descriptor itself, not ``sys.stdin``: a thread blocked inside the buffered reader
    holds its lock, and the interpreter's shutdown then waits on that lock forever (a SIGTERM
    stopped the loop but never ended the process, so every close waited its 5 s timeout)."""
    while os.read(0, 4096):
        pass
    loop.add_callback(loop.stop)


def main() -> None:
    """Start the bridge, print its URLs, serve until stdin closes or a stop signal."""
    bridge = LoopbackBridge()
    loop = bridge.ioloop

    # through asyncio, which wakes its select on a signal: a plain handler runs only when the main
    # thread next wakes, and ZMQ's threads, not the main one, may take the signal (close then
    # waited its whole timeout)
    for signum in (signal.SIGTERM, signal.SIGINT):
        loop.asyncio_loop.add_signal_handler(signum, loop.stop)  # type: ignore[attr-defined]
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
