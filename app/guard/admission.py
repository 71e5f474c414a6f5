"""Which websocket handshakes are answered with a websocket: decided from the HTTP request alone.

A refusal here is an HTTP response (400, 403, 503) to the upgrade request: no websocket is opened, so viser
never creates per-connection state and never reads a single message from it (a close code sent after the
socket opened left a window in which viser's receive loop read what the client had already sent). It
decides:

* malformed requests (a header the decision needs, sent twice or more; anything the checks cannot read):
  400;
* foreign pages (:class:`app.guard.origin.OriginPolicy`): 403;
* capacity: at most ``max_clients`` websockets at once, of which ``loopback_reserve`` only for this machine
  (the teacher's own browser is never locked out by remote clients), and at most ``max_per_address`` from
  one remote address (one program cannot hold every slot): 503.

A websocket admitted here holds its slot until its TCP connection closes, however that happens.
"""

from __future__ import annotations

import asyncio
import dataclasses
import http
import ipaddress
from typing import Any

from app.guard.origin import OriginPolicy

DECISIVE_HEADERS = ("Host", "Origin", "Upgrade", "Sec-WebSocket-Key", "Sec-WebSocket-Version")
"""Headers that must appear at most once: with two ``Host`` or ``Origin`` values the request is ambiguous."""


@dataclasses.dataclass(frozen=True)
class Refusal:
    """Why a handshake is refused: ``kind`` (the counter key), the HTTP ``status`` and the log line."""

    kind: str
    status: http.HTTPStatus
    line: str


@dataclasses.dataclass(frozen=True)
class AdmissionLimits:
    """Websocket slots.

    Attributes:
        max_clients: Websockets served at once (the simulation's share of the CPU).
        loopback_reserve: Of those, slots only a client on this machine (loopback) may take.
        max_per_address: Websockets at once from one remote address (loopback: no per-address cap).
    """

    max_clients: int = 64
    loopback_reserve: int = 4
    max_per_address: int = 16


def peer_host(connection: Any) -> str:
    """The peer's IP address of a ``websockets`` connection, as text ("" when unknown)."""
    address = getattr(connection, "remote_address", None)
    return str(address[0]) if address else ""


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8 and ::1 (and IPv4-mapped loopback)."""
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        return False
    mapped = getattr(address, "ipv4_mapped", None)
    return (mapped or address).is_loopback


class Admission:
    """The handshake decision of one server; runs on viser's event loop only.

    Args:
        origins: Which pages may connect.
        limits: The slots.
    """

    def __init__(self, origins: OriginPolicy, limits: AdmissionLimits) -> None:
        self.origins = origins
        self.limits = limits
        self._open: dict[Any, str] = {}  # admitted connection -> peer host, until its TCP connection closes

    @property
    def open_count(self) -> int:
        """Websockets admitted and not closed yet."""
        return len(self._open)

    def decide(self, connection: Any, request: Any) -> Refusal | None:
        """None to admit the upgrade ``request`` of ``connection`` (and hold a slot for it), else the refusal."""
        headers = request.headers
        for name in DECISIVE_HEADERS:
            if len(headers.get_all(name)) > 1:
                return Refusal("malformed", http.HTTPStatus.BAD_REQUEST, f"refused a handshake with {name} twice")
        origin, host = headers.get("Origin"), headers.get("Host")
        if not self.origins.accepts(origin, host):
            return Refusal(
                "origin",
                http.HTTPStatus.FORBIDDEN,
                f"refused a websocket from origin {origin[:200]!r} (not this demo's page)",
            )
        peer = peer_host(connection)
        local = is_loopback(peer)
        limit = self.limits.max_clients if local else self.limits.max_clients - self.limits.loopback_reserve
        if len(self._open) >= limit:
            return Refusal(
                "capacity", http.HTTPStatus.SERVICE_UNAVAILABLE, f"refused a websocket: already serving {limit}"
            )
        if not local and sum(1 for p in self._open.values() if p == peer) >= self.limits.max_per_address:
            return Refusal(
                "address",
                http.HTTPStatus.SERVICE_UNAVAILABLE,
                f"refused a websocket from {peer}: it holds {self.limits.max_per_address} already",
            )
        self._open[connection] = peer
        asyncio.get_running_loop().create_task(self._release_when_closed(connection))
        return None

    async def _release_when_closed(self, connection: Any) -> None:
        try:
            await connection.wait_closed()
        finally:
            self._open.pop(connection, None)
