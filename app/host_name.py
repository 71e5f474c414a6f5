"""What a browser can send as the host of a page's origin (``--allow-origin`` and the websocket guard check it)."""

from __future__ import annotations

import ipaddress


def is_host_name(host: str) -> bool:
    """True for what a browser can send as an origin's host: an IP address, or a DNS name of letters, digits
    and hyphens (labels of 1-63 characters, no leading or trailing hyphen; ``*``, spaces, NUL are not)."""
    try:
        ipaddress.ip_address(host)
    except ValueError:
        pass
    else:
        return True
    labels = host.rstrip(".").split(".")
    return len(host) <= 253 and all(
        0 < len(label) <= 63 and label[0] != "-" and label[-1] != "-" and all(c in _HOST_CHARACTERS for c in label)
        for label in labels
    )


_HOST_CHARACTERS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-")
