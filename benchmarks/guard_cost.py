"""What one program can make the guarded demo spend: CPU per hostile message, memory per malformed handshake,
and the simulation's real-time factor under a flood of big messages from a client that never registered.

Run from the repository root: ``python benchmarks/guard_cost.py`` (about 2 minutes; ``--quick`` for a smoke
run). Tables:

1. CPU time per message of ``InboundFilter.check`` (median of interleaved blocks): a ~1 MB list sent as a
   slider value by a client that never registered and by one that did, a normal slider update, and, for
   scale, the full decode + field walk that the old order ran on the 1 MB list before any other check.
2. ``--handshakes`` (default 4,000) websocket handshakes with ``Host`` twice against the started demo: the
   HTTP status they get, the server's RSS before and after, the guard's log lines and counters.
3. The runner's real-time factor (median, min of 0.25 s samples) for 10 s quiet, then 10 s while a child
   process sends 1 MB messages as fast as the server takes them from a websocket that never sends a camera
   message.

Before the guard checked size and registration first (measured on the same machine): 0.7-2 s per 1 MB list;
4,000 such handshakes took the RSS from 214 to 273 MB, each with a traceback; the flood took the RTF from 0.61
to 0.095.
"""

from __future__ import annotations

import argparse
import base64
import logging
import multiprocessing
import os
import socket
import statistics
import sys
import time
import types
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from the root without PYTHONPATH (the tests' raw client lives there)


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise KeyError("VmRSS")


def cpu_per_call(candidates: dict[str, Any], rounds: int) -> dict[str, float]:
    """Median CPU seconds per call of each candidate, interleaved (a busy machine shifts all together)."""
    samples: dict[str, list[float]] = {name: [] for name in candidates}
    for _ in range(rounds):
        for name, fn in candidates.items():
            start = time.process_time()
            fn()
            samples[name].append(time.process_time() - start)
    return {name: statistics.median(values) for name, values in samples.items()}


def message_table(rounds: int) -> dict[str, float]:
    import msgspec
    import viser

    from app.guard import install_guard
    from app.guard.inbound import ClientState, DroppedMessageError
    from app.guard.schema import check_message
    from app.guard.viser_hooks import gui_uuid, message_class

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        guard = install_guard(server)
        slider = server.gui.add_slider("x", 0.0, 10.0, 0.1, 1.0)
        huge = msgspec.msgpack.encode(
            {"type": "GuiUpdateMessage", "uuid": gui_uuid(slider), "updates": {"value": [0.5] * 110_000}}
        )
        small = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": gui_uuid(slider), "updates": {"value": 2}})
        sink = types.SimpleNamespace(queue_message=lambda message: None)  # the echo of a dropped value goes nowhere
        stranger, viewer = ClientState(900, sink), ClientState(901, sink)
        viewer.registered = True

        def check(state, raw):
            def run() -> None:
                try:
                    guard.inbound.check(state, raw)
                except DroppedMessageError:
                    pass

            return run

        def old_order() -> None:  # what ran on every message before the registration check
            mapping = msgspec.msgpack.decode(huge)
            mapping.pop("type")
            check_message(mapping, message_class("GuiUpdateMessage"))

        candidates = {
            f"1 MB list ({len(huge) / 2**20:.2f} MiB), unregistered sender": check(stranger, huge),
            "1 MB list, registered sender": check(viewer, huge),
            "a normal slider update": check(viewer, small),
            "for scale: full decode + field walk of the 1 MB list": old_order,
        }
        return cpu_per_call(candidates, rounds)
    finally:
        server.stop()


def start_demo() -> tuple[Any, Any]:
    from app import server as app_server

    args = app_server.build_parser().parse_args(["--port", "0", "--scenario", "circle", "--ghosts", "none"])
    return app_server.start(args)


def malformed_handshake(port: int) -> bytes:
    key = base64.b64encode(os.urandom(16)).decode()
    request = (
        f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nHost: evil.example\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
        f"Sec-WebSocket-Protocol: viser-v1.1.1\r\nOrigin: http://127.0.0.1:{port}\r\n\r\n"
    )
    with socket.create_connection(("127.0.0.1", port), timeout=60) as sock:
        sock.sendall(request.encode())
        return sock.recv(64).split(b"\r\n")[0]


class Counter(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.lines = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.lines += 1


def client(port: int, seconds: float, flood: bool) -> None:
    """A viewer (camera message, then reads every frame), or a client that never registers and sends 1 MB
    messages as fast as the server takes them (``flood``)."""
    import msgspec
    import websockets.sync.client

    from tests.ws_client import CAMERA

    message = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": "x", "updates": {"value": [0.5] * 110_000}})
    end = time.monotonic() + seconds
    with websockets.sync.client.connect(
        f"ws://127.0.0.1:{port}",
        origin=f"http://127.0.0.1:{port}",
        subprotocols=["viser-v1.1.1"],
        max_size=None,
        open_timeout=30,
    ) as ws:
        if not flood:
            ws.send(msgspec.msgpack.encode(CAMERA))
        while time.monotonic() < end:
            if flood:
                ws.send(message)
            else:
                try:
                    ws.recv(timeout=0.5)
                except TimeoutError:
                    pass


def wait(condition: Any, what: str, child: Any, timeout: float = 180.0) -> None:
    """Poll ``condition``; a ``child`` process that died (or a timeout) ends the benchmark with one line."""
    end = time.monotonic() + timeout
    while not condition():
        if not child.is_alive():
            raise SystemExit(f"guard_cost: error: its client process died (exit {child.exitcode}) before {what}")
        if time.monotonic() > end:
            raise SystemExit(f"guard_cost: error: {what} not within {timeout:.0f} s")
        time.sleep(0.1)


def rtf_samples(demo: Any, seconds: float) -> list[float]:
    samples, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.25)
        if demo.runner.frame.rtf > 0:
            samples.append(demo.runner.frame.rtf)
    return samples


def fmt(samples: list[float]) -> str:
    return f"{statistics.median(samples):.2f} (min {min(samples):.2f})" if samples else "-"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    parser.add_argument("--handshakes", type=int, default=4000, help="malformed handshakes in table 2")
    args = parser.parse_args(argv)
    rounds, handshakes, seconds = (3, 50, 3.0) if args.quick else (15, args.handshakes, 10.0)

    print("1. CPU time per message through the guard's inbound check (median of interleaved calls)")
    for label, cost in message_table(rounds).items():
        print(f"   {label:<58} {cost * 1e3:>9.2f} ms")

    server, demo = start_demo()
    counter = Counter()
    logging.getLogger("app.guard").addHandler(counter)
    try:
        time.sleep(2.0)  # the runner settles
        rss0, start, statuses = rss_mb(), time.monotonic(), {}
        for _ in range(handshakes):
            status = malformed_handshake(server.get_port()).decode(errors="replace")
            statuses[status] = statuses.get(status, 0) + 1
        elapsed = time.monotonic() - start
        print(f"\n2. {handshakes} handshakes with Host twice, in {elapsed:.1f} s")
        print(f"   responses: {statuses}")
        print(f"   server RSS before / after: {rss0:.0f} / {rss_mb():.0f} MB")
        guard = demo.guard
        print(f"   guard log lines: {counter.lines}; refused: {guard.refused}; clients: {guard.client_count}")

        ctx = multiprocessing.get_context("spawn")
        viewer = ctx.Process(target=client, args=(server.get_port(), 2 * seconds + 400.0, False), daemon=True)
        viewer.start()  # the runner steps while someone watches
        wait(lambda: guard.client_count >= 1 and demo.runner.frame.rtf > 0, "the viewer was served", viewer)
        quiet = rtf_samples(demo, seconds)
        flooder = ctx.Process(target=client, args=(server.get_port(), seconds + 120.0, True), daemon=True)
        flooder.start()
        wait(lambda: guard.dropped.get("unregistered", 0) > 0, "the flood started", flooder)
        loud = rtf_samples(demo, seconds)
        flooder.kill()
        viewer.kill()
        for process in (flooder, viewer):
            process.join(timeout=60.0)
        print("\n3. real-time factor, median (min) of 0.25 s samples")
        print(f"   quiet {seconds:.0f} s: {fmt(quiet)}; under a 1 MB flood from an unregistered client: {fmt(loud)}")
        print(f"   guard dropped: {guard.dropped}; load average (1 min): {os.getloadavg()[0]:.1f}")
    finally:
        demo.stop()
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
