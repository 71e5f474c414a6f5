"""CPU of an idle demo server: the default (dragged, still) target, with 0 and with 1 client watching.

    python benchmarks/idle_cpu.py [--seconds 10] [--repeats 3] [--clients 0,1]   # --quick: one 2 s window each

Starts ``python -m app.cli --port 0`` in its own process, waits until it prints its URL; for each count of
``--clients``, connects that many raw websocket clients (in this process) that register as a tab does
(the camera message, through the guard's Origin check) and read everything the server sends, waits 5 s
(start-up work, and the second of stillness after which the simulation rests), then reads the server's
user + system CPU time from /proc over ``--seconds`` of wall time, ``--repeats`` times. Prints a table (%
of one core per window, and the median). Bounded: the server is stopped at the end; a server that exits or
prints no URL within 180 s, or a client the server never serves, ends the run with one line.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from bench_support import BenchmarkError, Child, Watchers, cpu_seconds, run  # benchmarks/ is on sys.path

SETTLE = 5.0
"""Wall seconds after the clients joined before measuring (start-up work; the simulation's rest)."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--robot", default="ur5")
    parser.add_argument("--clients", default="0,1", help="comma list of client counts, measured in turn")
    parser.add_argument("--quick", action="store_true", help="one window of 2 s (a smoke run)")
    args = parser.parse_args()
    if args.quick:
        args.seconds, args.repeats = 2.0, 1
    try:
        counts = [int(c) for c in args.clients.split(",")]
    except ValueError:
        raise BenchmarkError(f"--clients {args.clients!r}: expected a comma list of counts, e.g. 0,1") from None
    server = Child(
        [sys.executable, "-m", "app.cli", "--port", "0", "--robot", args.robot, "--scenario", "drag"], "the demo server"
    )
    rows = []
    try:
        port = int(server.wait_for(r"open http://127\.0\.0\.1:(\d+)", timeout=180).group(1))
        for count in counts:
            with Watchers(port, count) as watchers:
                watchers.wait(180)
                time.sleep(SETTLE)  # pacing the measurement: start-up work and the rest are not idle cost
                shares = []
                for _ in range(args.repeats):
                    c0, w0 = cpu_seconds(server.proc.pid), time.monotonic()
                    time.sleep(args.seconds)  # the measured window
                    server.check_alive()
                    shares.append(100.0 * (cpu_seconds(server.proc.pid) - c0) / (time.monotonic() - w0))
            rows.append((count, shares))
    finally:
        server.stop()
    print("| robot | clients | window | CPU per window, % of one core | median |\n|---|---|---|---|---|")
    for count, shares in rows:
        print(f"| {args.robot} | {count} | {args.seconds:g} s | {', '.join(f'{s:.1f}' for s in shares)} | "
              f"{statistics.median(shares):.1f} % |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
