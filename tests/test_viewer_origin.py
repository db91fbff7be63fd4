"""The loopback Meshcat server refuses foreign Host headers and cross-origin WebSocket upgrades
(DNS rebinding), and serves loopback ones; checked with a real client on a real server."""

from __future__ import annotations

import base64
import http.client
import os
import socket
from urllib.parse import urlsplit

import pytest

from dualmm.viewer.server import LoopbackServer


@pytest.fixture(scope="module")
def port():
    with LoopbackServer() as server:
        yield urlsplit(server.web_url).port


def _get(port: int, host: str) -> int:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    connection.putrequest("GET", "/static/", skip_host=True)
    connection.putheader("Host", host)
    connection.endheaders()
    status = connection.getresponse().status
    connection.close()
    return status


def _upgrade(port: int, host: str, origin: str | None, *extra: str) -> bytes:
    """The status line the server answers a WebSocket upgrade with."""
    key = base64.b64encode(os.urandom(16)).decode()
    headers = (
        [
            "GET / HTTP/1.1",
            f"Host: {host}",
            "Upgrade: websocket",
            "Connection: Upgrade",
            f"Sec-WebSocket-Key: {key}",
            "Sec-WebSocket-Version: 13",
        ]
        + ([f"Origin: {origin}"] if origin else [])
        + list(extra)
    )
    with socket.create_connection(("127.0.0.1", port), timeout=10) as client:
        client.sendall(("\r\n".join(headers) + "\r\n\r\n").encode())
        return client.recv(4096).split(b"\r\n", 1)[0]


def test_page_is_served_to_loopback_host_headers_only(port):
    assert _get(port, f"127.0.0.1:{port}") == 200
    assert _get(port, f"localhost:{port}") == 200
    assert _get(port, "localhost:8000") == 200  # an SSH tunnel's local port
    assert _get(port, f"attacker.example:{port}") == 403  # a rebinding page
    assert _get(port, f"127.0.0.1.attacker.example:{port}") == 403
    assert _get(port, "127.0.0.1:notaport") == 403


def test_websocket_upgrade_is_accepted_from_the_same_origin_only(port):
    here = f"127.0.0.1:{port}"
    assert _upgrade(port, here, f"http://{here}") == b"HTTP/1.1 101 Switching Protocols"
    assert _upgrade(port, here, None) == b"HTTP/1.1 101 Switching Protocols"  # not a browser
    assert _upgrade(port, here, "http://attacker.example").startswith(b"HTTP/1.1 403")
    assert _upgrade(port, here, f"http://localhost:{port + 1}").startswith(b"HTTP/1.1 403")
    rebinding = f"attacker.example:{port}"
    assert _upgrade(port, rebinding, f"http://{rebinding}").startswith(b"HTTP/1.1 403")


@pytest.mark.parametrize(
    "scheme",
    ["https://", "ws://", "wss://", "HTTP://", "Http://", "file://", "//", ""],
)
def test_websocket_origin_of_another_scheme_is_refused(port, scheme):
    here = f"127.0.0.1:{port}"
    assert _upgrade(port, here, f"{scheme}{here}").startswith(b"HTTP/1.1 403")


@pytest.mark.parametrize("site", ["same-origin", "none", "same-site"])
def test_sec_fetch_site_is_not_taken_as_proof_of_origin(port, site):
    here = f"127.0.0.1:{port}"
    fetch = f"Sec-Fetch-Site: {site}"
    assert _upgrade(port, here, "http://attacker.example", fetch).startswith(b"HTTP/1.1 403")
    assert _upgrade(port, here, f"https://{here}", fetch).startswith(b"HTTP/1.1 403")
    assert _upgrade(port, here, f"http://{here}", fetch) == b"HTTP/1.1 101 Switching Protocols"


def test_websocket_origin_with_a_path_or_credentials_is_refused(port):
    here = f"127.0.0.1:{port}"
    for origin in (f"http://{here}/", f"http://user@{here}", f"http://{here}.attacker.example"):
        assert _upgrade(port, here, origin).startswith(b"HTTP/1.1 403"), origin
