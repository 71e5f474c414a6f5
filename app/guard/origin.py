"""Which web pages may open a websocket to the demo: its own, and the ones the command line allows.

A browser sends an ``Origin`` header with every websocket handshake; a page on ``http://evil.example`` that
opens ``ws://127.0.0.1:8080`` is sent ``Origin: http://evil.example``, and refusing it is what stops a page
the user merely visits from driving the demo (cross-site websocket hijacking).
"""

from __future__ import annotations

import dataclasses
import ipaddress
import socket
from collections.abc import Iterable
from urllib.parse import urlsplit

from app.guard.errors import GuardConfigError
from app.host_name import is_host_name

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
"""The spellings of "this machine" a browser may use for a server bound to loopback."""
_WILDCARD_HOSTS = ("0.0.0.0", "::", "")
_DEFAULT_PORTS = {"http": 80, "https": 443}


@dataclasses.dataclass(frozen=True)
class Origin:
    """A parsed web origin.

    Attributes:
        scheme: ``http`` or ``https``.
        host: Lower-case host name or address, IPv6 without brackets.
        port: TCP port (the scheme's default when the origin omits it).
    """

    scheme: str
    host: str
    port: int

    @classmethod
    def from_text(cls, text: str) -> Origin:
        """Parse ``scheme://host[:port]``.

        Raises:
            GuardConfigError: not an http(s) origin (a path, a query, ``null``, a bad port).
        """
        expected = "expected scheme://host[:port], e.g. http://192.168.1.20:8080"
        if not text.isprintable() or any(c.isspace() for c in text):
            raise GuardConfigError(f"invalid origin {text!r}: {expected} (no spaces or control characters)")
        try:
            parts = urlsplit(text)
            port = parts.port
        except ValueError:
            raise GuardConfigError(f"invalid origin {text!r}: {expected}") from None
        if parts.scheme not in _DEFAULT_PORTS or not parts.hostname or not is_host_name(parts.hostname):
            raise GuardConfigError(f"invalid origin {text!r}: {expected}")
        if parts.path not in ("", "/"):
            raise GuardConfigError(f"invalid origin {text!r}: {expected}")
        if parts.query or parts.fragment or parts.username or parts.password:
            raise GuardConfigError(f"invalid origin {text!r}: {expected}")
        return cls(parts.scheme, parts.hostname.lower(), port if port is not None else _DEFAULT_PORTS[parts.scheme])

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.scheme}://{host}:{self.port}"


def _is_ip_literal(host: str) -> bool:
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


def _host_of(host_header: str | None) -> str | None:
    """The host of a ``Host`` header (``name:port`` or ``[v6]:port``), lower case, brackets removed."""
    if not host_header:
        return None
    try:
        return urlsplit(f"//{host_header.strip()}").hostname
    except ValueError:
        return None


class OriginPolicy:
    """Decide whether a websocket handshake's ``Origin`` is the demo's own page or explicitly allowed.

    Accepted: an origin whose port is the server's and whose host is (a) a loopback spelling
    (``localhost``, ``127.0.0.1``, ``[::1]``), (b) the address the server is bound to, (c) for a server bound
    to every interface (``0.0.0.0``), this machine's host name or an IP address literal equal to the
    handshake's ``Host`` header (the page came from this very server at that address; an IP literal cannot be
    DNS-rebound); or any origin in ``allowed``. A handshake with no ``Origin`` comes from a program, not a
    browser page, and is accepted (a local script is not a cross-site risk).

    Args:
        bound_host: The host the server listens on (``127.0.0.1``, ``0.0.0.0``, an address).
        port: The port it serves.
        allowed: Extra origins, e.g. ``("http://classroom.local:8080",)``.

    Raises:
        GuardConfigError: an allowed origin is not ``scheme://host[:port]``.
    """

    def __init__(self, bound_host: str, port: int, allowed: Iterable[str] = ()):
        self.port = int(port)
        bound = bound_host.strip().strip("[]").lower()
        self._wildcard = bound in _WILDCARD_HOSTS
        own = set(LOOPBACK_NAMES)
        if not self._wildcard:
            own.add(bound)
        else:
            own.add(socket.gethostname().lower())
        self._own_hosts = frozenset(own)
        self.allowed = frozenset(Origin.from_text(text) for text in allowed)

    def accepts(self, origin_header: str | None, host_header: str | None = None) -> bool:
        """True when a handshake with these ``Origin`` and ``Host`` headers may connect."""
        if origin_header is None:
            return True
        try:
            origin = Origin.from_text(origin_header)
        except GuardConfigError:  # "null" (a sandboxed page or file://), garbage
            return False
        if origin in self.allowed:
            return True
        if origin.port != self.port:
            return False
        if origin.host in self._own_hosts:
            return True
        return self._wildcard and _is_ip_literal(origin.host) and origin.host == _host_of(host_header)
