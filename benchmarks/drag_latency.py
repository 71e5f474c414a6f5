"""Drag latency: from a gizmo message to the first frame in which the end effector has moved 1 mm.

    python benchmarks/drag_latency.py [--drags 60] [--clients 1,25] [--quick]

Starts ``python -m app.cli --port 0 --scenario drag`` (the UR5, a still target) in its own process. One raw
websocket client (``tests/ws_client.py``: what the page sends) moves the target gizmo by 5 cm, alternately
along +x and back, every 0.4 s, and times each drag from the send to the first ``/ee`` position message 1 mm
away from where the end effector was; the other ``clients - 1`` only watch (they read everything, as tabs
do). Prints a table per client count: median, p90 and max, ms. The floor is a few ms of motion (at Λp = 5/s
the arm covers 1 mm of a 5 cm step in about 4 ms) plus the time to draw and send a frame. Goal on a quiet
machine (issue 22, item 11): p90 <= 25 ms, with 1 and with 25 clients.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

from bench_support import BenchmarkError, Child, Watchers, run  # benchmarks/ is on sys.path when this script runs

STEP = 0.05
"""Target step, m."""
MOVED = 1e-3
"""End-effector displacement that counts as "moved", m."""
GAP = 0.4
"""Seconds between drags: the arm has reached the target (Λp = 5/s: 1/e in 0.2 s) before the next one."""


def connect(port: int) -> Any:
    from tests.ws_client import WsClient

    return WsClient(port, origin=f"http://127.0.0.1:{port}").handshake()


def ee_positions(client: Any, timeout: float) -> list[list[float]]:
    """Receive for ``timeout`` s; the new ``/ee`` positions in order (the messages are consumed)."""
    client.pump(timeout)
    new = [list(m["position"]) for m in client.messages if m["type"] == "SetPositionMessage" and m["name"] == "/ee"]
    client.messages.clear()
    return new


def measure(port: int, drags: int, watchers: int) -> list[float]:
    """Latencies (s) of ``drags`` drags by one client while ``watchers`` others watch (registered, reading)."""
    with Watchers(port, watchers) as crowd:
        crowd.wait(60)
        client = connect(port)
        try:
            return _drag(client, drags)
        finally:
            client.close()


def _drag(client: Any, drags: int) -> list[float]:
    position, deadline = None, time.monotonic() + 60
    while position is None and time.monotonic() < deadline:
        seen = ee_positions(client, 0.05)
        position = seen[-1] if seen else None
    if position is None:
        raise BenchmarkError("no end-effector position received within 60 s")
    start, latencies = position, []
    for i in range(drags):
        before = position
        target = [start[0] + (STEP if i % 2 == 0 else 0.0), start[1], start[2]]
        sent = time.perf_counter()
        client.send({"type": "TransformControlsUpdateMessage", "name": "/target", "wxyz": [1.0, 0.0, 0.0, 0.0],
                     "position": target})  # fmt: skip
        moved = None
        while moved is None and time.perf_counter() - sent < 5.0:
            for p in ee_positions(client, 0.001):
                position = p
                if sum((a - b) ** 2 for a, b in zip(p, before, strict=True)) ** 0.5 >= MOVED:
                    moved = time.perf_counter()
                    break
        if moved is not None:
            latencies.append(moved - sent)
        end = time.perf_counter() + GAP
        while time.perf_counter() < end:
            seen = ee_positions(client, 0.02)
            position = seen[-1] if seen else position
    return latencies


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drags", type=int, default=60)
    parser.add_argument("--clients", default="1,25", help="comma list of client counts (the dragging one included)")
    parser.add_argument("--quick", action="store_true", help="10 drags, 1 and 3 clients (a smoke run)")
    args = parser.parse_args()
    try:
        counts = [1, 3] if args.quick else [int(c) for c in args.clients.split(",")]
    except ValueError:
        raise BenchmarkError(f"--clients {args.clients!r}: expected a comma list of counts, e.g. 1,25") from None
    if not counts or min(counts) < 1:
        raise BenchmarkError(f"--clients {args.clients!r}: every count is at least 1 (the dragging client)")
    drags = 10 if args.quick else args.drags
    server = Child([sys.executable, "-m", "app.cli", "--port", "0", "--scenario", "drag"], "the demo server")
    rows = []
    try:
        port = int(server.wait_for(r"http://127\.0\.0\.1:(\d+)", 180).group(1))
        for count in counts:
            lat = sorted(1e3 * x for x in measure(port, drags, count - 1))
            server.check_alive()
            if not lat:
                rows.append(f"| {count} | 0 / {drags} | - | - | - |")
                continue
            p90 = lat[min(len(lat) - 1, round(0.9 * (len(lat) - 1)))]
            rows.append(
                f"| {count} | {len(lat)} / {drags} | {statistics.median(lat):.1f} | {p90:.1f} | {lat[-1]:.1f} |"
            )
    finally:
        server.stop()
    print("| clients | drags seen | median, ms | p90, ms | max, ms |\n|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
