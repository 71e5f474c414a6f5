"""Argument types shared by the ``fi-demo`` command lines: one-line errors, ports, hosts, origins.

Every bad value ends the command with one line on stderr (``fi-demo: error: ...``) and exit status 2,
never a usage dump or a traceback.
"""

from __future__ import annotations

import argparse
import ipaddress
from urllib.parse import urlsplit

from app.arg_parser import EXIT_USAGE, OneLineArgumentParser
from app.host_name import is_host_name

__all__ = ["EXIT_USAGE", "MAX_HOST_LENGTH", "OneLineArgumentParser", "host", "origin", "port"]

MAX_HOST_LENGTH = 253
"""Longest DNS name (RFC 1035); longer ones make the resolver raise instead of answering."""


def port(text: str) -> int:
    """``--port``: an integer 0..65535 (0 lets the system pick a free port)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535 or not text.strip().lstrip("+").isdigit():
        raise argparse.ArgumentTypeError(
            f"invalid port {text!r}: expected an integer from 0 to 65535 (0 picks a free one)"
        )
    return value


def host(text: str) -> str:
    """``--host``: a non-empty name or address; ``[::1]`` (the URL spelling) is taken as ``::1``.

    Whether it resolves and is an address of this machine is checked later, with the port
    (``app.server.check_listen``).
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"invalid host {text!r}: use 127.0.0.1 (this machine only) or 0.0.0.0 to share on every interface"
        )
    if text.startswith("[") and text.endswith("]"):
        text = text[1:-1]
    if len(text) > MAX_HOST_LENGTH:
        raise argparse.ArgumentTypeError(
            f"invalid host {text[:20] + '...'!r}: {len(text)} characters, a host name has at most {MAX_HOST_LENGTH}"
        )
    if any(c.isspace() for c in text) or "/" in text:
        raise argparse.ArgumentTypeError(f"invalid host {text!r}: expected a host name or an IP address")
    return text


def origin(text: str) -> str:
    """``--allow-origin``: ``scheme://host[:port]`` with scheme http or https and no path; returned normalised.

    Normalised as a browser sends it in its ``Origin`` header: scheme and host in lower case, no trailing
    slash, an IPv6 host in brackets (``http://[::1]:8080``).
    """
    expected = "expected an origin such as http://192.168.1.5:8080 (http or https, a host, an optional port, no path)"
    if not text.isprintable() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"invalid origin {text!r}: spaces or control characters; {expected}")
    try:
        parts = urlsplit(text)
        port_number = parts.port  # raises ValueError when out of range or not a number
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid origin {text!r}: {expected}") from None
    problem = None
    if parts.scheme not in ("http", "https"):
        problem = f"scheme {parts.scheme!r} is not http or https" if parts.scheme else "no scheme"
    elif not parts.hostname:
        problem = "no host"
    elif not is_host_name(parts.hostname):
        problem = f"host {parts.hostname!r} is not a host name or an IP address (no browser sends it)"
    elif parts.username is not None or parts.password is not None:
        problem = "it has a user name"
    elif parts.path not in ("", "/") or parts.query or parts.fragment or text.strip().endswith(("?", "#")):
        problem = "it has a path, query or fragment"
    elif port_number == 0:
        problem = "port 0"
    if problem is not None:
        raise argparse.ArgumentTypeError(f"invalid origin {text!r}: {problem}; {expected}")
    name = parts.hostname.lower()
    try:
        if ipaddress.ip_address(name).version == 6:
            name = f"[{name}]"
    except ValueError:
        pass
    return f"{parts.scheme}://{name}" + (f":{port_number}" if port_number is not None else "")


def workers(text: str) -> int:
    """``--workers``: local Dask worker processes for the gain map, 1..``app.sweep.cluster.MAX_WORKERS``."""
    from app.sweep import cluster

    if not text.strip().isdigit() or len(text.strip()) > 4 or not 1 <= int(text) <= cluster.MAX_WORKERS:
        raise argparse.ArgumentTypeError(
            f"invalid workers {text[:20]!r}: expected an integer from 1 to {cluster.MAX_WORKERS}"
        )
    return int(text)


def scheduler(text: str) -> str:
    """``--scheduler``: a Dask scheduler address such as ``tcp://10.0.0.5:8786``."""
    from app.sweep import cluster
    from fi_core import FiError

    try:
        return cluster.check_scheduler(text.strip())
    except FiError:
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise argparse.ArgumentTypeError(
            f"invalid scheduler {shown!r}: expected an address such as tcp://HOST:8786 (tcp, tls, ws or wss)"
        ) from None


MAX_STUDENTS = 60
"""Largest ``--students``: the guard serves 64 websockets at once (``app.guard.admission``)."""


def students(text: str) -> int:
    """``--students``: classroom seats at most, 1..``MAX_STUDENTS``."""
    if not text.strip().isdigit() or len(text.strip()) > 4 or not 1 <= int(text) <= MAX_STUDENTS:
        raise argparse.ArgumentTypeError(
            f"invalid students {text[:20]!r}: expected an integer from 1 to {MAX_STUDENTS}"
        )
    return int(text)
