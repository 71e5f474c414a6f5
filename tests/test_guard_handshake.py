"""The guard's handshake decisions, from outside the process where it matters: raw TCP sockets, the real CLI.

A refused handshake is an HTTP error: no websocket opens, so nothing a client sends with it (or right after
it) is ever read.
"""

from __future__ import annotations

import base64
import logging
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.frames import OP_BINARY, Frame

from app.guard import GuardLimits, install_guard
from app.guard.admission import AdmissionLimits
from tests.polling import wait_for
from tests.ws_client import CAMERA, SUBPROTOCOL, WsClient, encode, wait_until

ROOT = Path(__file__).resolve().parent.parent


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def raw_handshake(port: int, headers: dict[str, str | list[str]], after: bytes = b"", host: str = "127.0.0.1") -> bytes:
    """Send an upgrade request (a header given as a list is sent once per value) and ``after`` in the same
    write, then return the response head (status line and headers)."""
    key = base64.b64encode(os.urandom(16)).decode()
    lines = ["GET / HTTP/1.1", "Upgrade: websocket", "Connection: Upgrade", f"Sec-WebSocket-Key: {key}"]
    lines += ["Sec-WebSocket-Version: 13", f"Sec-WebSocket-Protocol: {SUBPROTOCOL}"]
    for name, value in headers.items():
        lines += [f"{name}: {v}" for v in (value if isinstance(value, list) else [value])]
    with socket.create_connection((host, port), timeout=60) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode() + after)
        response = b""
        while b"\r\n\r\n" not in response:
            chunk = sock.recv(4096)
            if not chunk:
                break
            response += chunk
    return response.split(b"\r\n\r\n")[0]


def frames(*messages: dict) -> bytes:
    """Masked binary websocket frames, as a browser would send them."""
    return b"".join(Frame(OP_BINARY, encode(m)).serialize(mask=True) for m in messages)


@pytest.fixture
def hogs():
    """Busy processes beside the test (bounded in time; killed afterwards): a loaded CI machine."""
    busy = [
        subprocess.Popen([sys.executable, "-c", "import time\nend = time.time() + 600\nwhile time.time() < end: pass"])
        for _ in range(2 * (os.cpu_count() or 1))
    ]
    yield
    for process in busy:
        process.kill()
        process.wait()


def _value(messages: list[dict], uuid: str):
    """The value of widget ``uuid`` as a client that received ``messages`` shows it."""
    value = None
    for message in messages:
        if message.get("uuid") != uuid:
            continue
        if message["type"] == "GuiUpdateMessage" and "value" in message["updates"]:
            value = message["updates"]["value"]
        elif "value" in message.get("props", message):
            value = message.get("props", message)["value"]
    return value


def test_a_foreign_page_that_sends_at_once_never_has_a_message_read(hogs, tmp_path):
    # The real CLI in its own process, 2 busy processes per core beside it; 40 times a page on evil.example
    # opens a websocket and sends its camera message and Gamma = 1e9 (slider and text box) in the very same
    # write as the handshake. Each is refused with 403 before a websocket exists; Gamma never changes.
    log = tmp_path / "server.log"
    with open(log, "w") as out:
        server = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "--port", "0", "--ghosts", "none"],
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    try:
        found = {}

        def started() -> bool:
            match = re.search(r"open http://127\.0\.0\.1:(\d+)", log.read_text())
            if match:
                found["port"] = int(match.group(1))
            return bool(match) or server.poll() is not None

        assert wait_for(started, timeout=240.0), log.read_text()
        port = found["port"]
        own = WsClient(port, f"http://127.0.0.1:{port}").handshake()
        own.wait_for(lambda m: m["type"] == "ReplayDoneMessage", timeout=120.0)
        slider = next(m for m in own.messages if str(m.get("props", {}).get("label", "")).startswith("Γ ["))
        box = next(m for m in own.messages if m.get("props", {}).get("label") == "Γ =")
        before = (_value(own.messages, slider["uuid"]), _value(own.messages, box["uuid"]))
        attack = frames(
            CAMERA,
            {"type": "GuiUpdateMessage", "uuid": slider["uuid"], "updates": {"value": [9.0]}},
            {"type": "GuiUpdateMessage", "uuid": box["uuid"], "updates": {"value": "1e9"}},
        )
        for _ in range(40):
            head = raw_handshake(port, {"Host": f"127.0.0.1:{port}", "Origin": "http://evil.example"}, attack)
            assert head.startswith(b"HTTP/1.1 403"), head
        late = WsClient(port, f"http://127.0.0.1:{port}").handshake()  # a late joiner sees the state in force
        late.wait_for(lambda m: m["type"] == "ReplayDoneMessage", timeout=120.0)
        own.pump(1.0)
        for client in (own, late):
            assert (_value(client.messages, slider["uuid"]), _value(client.messages, box["uuid"])) == before
        text = log.read_text()
        assert text.count("refused a websocket from origin 'http://evil.example'") == 1, text
        assert "Traceback" not in text, text
    finally:
        server.terminate()
        server.wait(timeout=60)


@pytest.fixture
def served():
    clock = FakeClock()
    server = viser.ViserServer(host="0.0.0.0", port=0, verbose=False)
    limits = GuardLimits(admission=AdmissionLimits(max_clients=5, loopback_reserve=2, max_per_address=2))
    guard = install_guard(server, limits=limits, clock=clock)
    yield server, guard, clock
    server.stop()


def test_a_malformed_handshake_is_refused_counted_and_logged_once_and_leaves_nothing(served, caplog, capfd):
    server, guard, _ = served
    port = server.get_port()
    for i in range(200):
        twice = {"Host": [f"127.0.0.1:{port}", "evil.example"]} if i % 2 else {"Origin": ["http://a", "http://b"]}
        head = raw_handshake(port, {"Host": f"127.0.0.1:{port}", **twice})
        assert head.startswith(b"HTTP/1.1 400"), head
    assert guard.refused == {"malformed": 200} and guard.client_count == 0
    assert guard.admission.open_count == 0
    lines = [r.getMessage() for r in caplog.records if r.name == "app.guard"]
    assert len(lines) == 1 and "twice" in lines[0], lines
    assert "Traceback" not in capfd.readouterr().err
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


def _remote_address() -> str:
    """This machine's address on its network (not loopback): where a remote peer would come from."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.connect(("192.0.2.1", 9))  # UDP: no packet is sent, the kernel only picks the route's source
        address = probe.getsockname()[0]
    assert not address.startswith("127."), "the machine needs a non-loopback address for this test"
    return address


def test_one_remote_address_cannot_take_every_slot_and_loopback_keeps_its_reserve(served):
    server, guard, _ = served
    port = server.get_port()
    remote = _remote_address()

    def from_remote() -> WsClient:
        return WsClient(port, f"http://{remote}:{port}", source=remote, host=remote)

    held = [from_remote().handshake() for _ in range(2)]  # max_per_address = 2
    with pytest.raises(InvalidStatus, match="503"):
        from_remote()
    assert guard.refused == {"address": 1}
    local = [WsClient(port, f"http://127.0.0.1:{port}").handshake() for _ in range(3)]  # 5 slots in all
    with pytest.raises(InvalidStatus, match="503"):
        WsClient(port, f"http://127.0.0.1:{port}")
    held[0].close()
    local[0].close()
    wait_until(lambda: guard.admission.open_count == 3, what="two slots freed")
    with pytest.raises(InvalidStatus, match="503"):  # 3 + 1 would leave less than the loopback reserve of 2
        from_remote()
    WsClient(port, f"http://127.0.0.1:{port}").handshake()  # loopback still gets in
    assert guard.refused == {"address": 1, "capacity": 2}


def test_a_client_that_never_sends_its_camera_message_is_closed_after_the_grace(served):
    server, guard, clock = served
    port = server.get_port()
    silent = WsClient(port, f"http://127.0.0.1:{port}")
    viewer = WsClient(port, f"http://127.0.0.1:{port}").handshake()
    wait_until(lambda: guard.client_count == 2, what="both served")
    clock.now += guard.limits.register_grace + 1.0
    assert silent.wait_closed(timeout=60.0) == 1008
    wait_until(lambda: guard.client_count == 1, what="its slot freed")
    viewer.pump(0.5)
    assert not viewer.closed and guard.refused == {"unregistered": 1}


def test_a_client_that_connected_before_the_guard_is_closed_and_its_reconnect_is_guarded_and_served():
    # viser listens from its constructor on: a page can connect before install_guard runs (fi-demo once printed
    # viser's URL banner at that instant). That connection skipped the origin check, so it is closed; the
    # browser reconnects through the guard and receives what is added later.
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        port = server.get_port()
        early = WsClient(port, "http://evil.example").handshake()  # a foreign page: no guard yet to refuse it
        early.pump(0.5)
        assert not early.closed
        guard = install_guard(server)
        assert early.wait_closed(timeout=60.0) is not None
        with pytest.raises(InvalidStatus, match="403"):
            WsClient(port, "http://evil.example")
        viewer = WsClient(port, f"http://127.0.0.1:{port}").handshake()
        wait_until(lambda: guard.client_count == 1, what="the reconnect served")
        server.gui.add_button("Added after the guard")
        viewer.wait_for(lambda m: m.get("props", {}).get("label") == "Added after the guard", timeout=60.0)
    finally:
        server.stop()
