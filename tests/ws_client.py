"""A raw websocket client speaking viser 1.1.1's protocol, for protocol-level tests and the load benchmark.

A client message is a msgpack map with a ``"type"`` key (viser's message class name) and the message's
fields, exactly what viser's browser client sends (``ws.send(msgpack.encode(message))``). A server frame is
``[u64 inner size][u64 compressed size][zstd(msgpack {"messages": [...], ...})][binary buffers]``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import msgspec
import viser
import websockets.sync.client
import zstandard
from websockets.exceptions import ConnectionClosed
from websockets.typing import Origin, Subprotocol

try:
    from polling import wait_for  # inside tests/ (pytest puts the folder on the path)
except ImportError:  # from the repository root (benchmarks/load.py)
    from tests.polling import wait_for

SUBPROTOCOL = Subprotocol(f"viser-v{viser.__version__}")

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": [1.0, 0.0, 0.0, 0.0],
    "position": [1.0, 1.0, 1.0],
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 600,
    "image_width": 800,
    "look_at": [0.0, 0.0, 0.0],
    "up_direction": [0.0, 0.0, 1.0],
}
"""What the browser sends first, the handshake after which its GUI and gizmo messages count."""


def encode(message: dict[str, Any]) -> bytes:
    """A client message as the browser encodes it."""
    return msgspec.msgpack.encode(message)


def decode_frame(frame: bytes) -> list[dict[str, Any]]:
    """The messages of one server frame (binary buffers left as placeholders)."""
    inner_size = int.from_bytes(frame[0:8], "little")
    compressed_size = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed_size], max_output_size=inner_size)
    return list(msgspec.msgpack.decode(inner)["messages"])


class WsClient:
    """One raw client; collects every message the server sends it.

    Args:
        port: The viser server's port (on 127.0.0.1).
        origin: The ``Origin`` header, or None to send none (a script).
        source: The local address to connect from (e.g. ``127.0.0.2``: another peer address on loopback).
        host: The server's address to connect to.
        path: The websocket's path (the teacher's page in classroom mode connects to ``/teacher/<secret>``).
    """

    def __init__(
        self, port: int, origin: str | None = None, source: str | None = None, host: str = "127.0.0.1", path: str = ""
    ):
        self.messages: list[dict[str, Any]] = []
        self.closed = False
        self.ws = websockets.sync.client.connect(
            f"ws://{host}:{port}{path}",
            origin=None if origin is None else Origin(origin),
            subprotocols=[SUBPROTOCOL],
            max_size=None,
            # A page the test does not read for a while (it waits on another) must not drop: frames queue
            # unbounded (a full queue stops the reader, and with it the pongs), and the test sends no pings.
            max_queue=None,
            ping_interval=None,
            open_timeout=10,
            **({} if source is None else {"source_address": (source, 0)}),
        )

    def send(self, message: dict[str, Any] | bytes | str) -> None:
        """Send a message dict (encoded as the browser does) or raw bytes/text as they are (no-op once closed)."""
        try:
            self.ws.send(encode(message) if isinstance(message, dict) else message)
        except ConnectionClosed:
            self.closed = True

    def handshake(self) -> WsClient:
        """Send the camera message the browser sends on connect."""
        self.send(CAMERA)
        return self

    def pump(self, timeout: float = 0.05) -> None:
        """Receive whatever arrives within ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not self.closed:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            except ConnectionClosed:
                self.closed = True
                return
            if isinstance(frame, bytes):
                self.messages.extend(decode_frame(frame))

    def wait_for(self, predicate: Callable[[dict[str, Any]], bool], timeout: float = 30.0) -> dict[str, Any]:
        """The first message (already received or arriving within ``timeout``) matching ``predicate``."""
        deadline = time.monotonic() + timeout
        seen = 0
        while True:
            for message in self.messages[seen:]:
                if predicate(message):
                    return message
            seen = len(self.messages)
            if self.closed or time.monotonic() > deadline:
                raise AssertionError(f"no matching message within {timeout} s (closed={self.closed})")
            self.pump(0.05)

    def wait_closed(self, timeout: float = 30.0) -> int | None:
        """Wait until the server closes the connection; returns its close code."""
        deadline = time.monotonic() + timeout
        while not self.closed and time.monotonic() < deadline:
            self.pump(0.05)
        if not self.closed:
            raise AssertionError(f"connection still open after {timeout} s")
        return self.ws.close_code

    def close(self) -> None:
        self.ws.close()


def gui_value_update(uuid: str) -> Callable[[dict[str, Any]], bool]:
    """Predicate: a GuiUpdateMessage setting ``uuid``'s value."""
    return lambda m: m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid and "value" in m["updates"]


def wait_until(condition: Callable[[], bool], timeout: float = 60.0, what: str = "condition") -> None:
    """Poll ``condition`` until it holds (raises AssertionError after ``timeout`` seconds)."""
    if not wait_for(condition, timeout=timeout, every=0.01):
        raise AssertionError(f"{what} not met within {timeout} s")


class StalledClient:
    """A client that completes the websocket handshake, sends its camera message and then never reads.

    (``WsClient`` reads in a background thread, so it cannot stall.) The receive buffer is kept small so
    the server's unsent data piles up on the server side, as with a frozen browser tab.
    """

    def __init__(self, port: int, origin: str | None = None):
        import base64
        import os
        import socket

        from websockets.frames import OP_BINARY, Frame

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.connect(("127.0.0.1", port))
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {SUBPROTOCOL}\r\n"
            + (f"Origin: {origin}\r\n" if origin else "")
            + "\r\n"
        )
        self.sock.sendall(request.encode())
        response = b""
        while b"\r\n\r\n" not in response:
            chunk = self.sock.recv(1)  # byte by byte: read nothing past the handshake
            if not chunk:
                raise ConnectionError("server closed during the handshake")
            response += chunk
        if not response.startswith(b"HTTP/1.1 101"):
            raise ConnectionError(response.decode(errors="replace"))
        self.sock.sendall(Frame(OP_BINARY, encode(CAMERA)).serialize(mask=True))

    def close(self) -> None:
        self.sock.close()
