"""CPU of an idle demo server: no browser connected, nothing but the default (dragged, static) target.

    python benchmarks/idle_cpu.py [--seconds 10] [--repeats 3]    # --quick: one window of 2 s

Starts ``python -m app.cli --port 0`` in its own process, waits until it prints its URL, then reads the
process's user + system CPU time from /proc over ``--seconds`` of wall time, ``--repeats`` times, and
prints a table (% of one core per window, and the median). Bounded: the server is stopped at the end; a
server that exits or prints no URL within 180 s ends the run with one line.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from bench_support import Child, run  # benchmarks/ is on sys.path when this script runs


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (and its threads), s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--robot", default="ur5")
    parser.add_argument("--quick", action="store_true", help="one window of 2 s (a smoke run)")
    args = parser.parse_args()
    if args.quick:
        args.seconds, args.repeats = 2.0, 1
    server = Child([sys.executable, "-m", "app.cli", "--port", "0", "--robot", args.robot], "the demo server")
    try:
        server.wait_for(r"open http://", timeout=180)
        time.sleep(3.0)  # start-up work (meshes, first frames) is not idle cost
        shares = []
        for _ in range(args.repeats):
            c0, w0 = cpu_seconds(server.proc.pid), time.monotonic()
            time.sleep(args.seconds)
            server.check_alive()
            shares.append(100.0 * (cpu_seconds(server.proc.pid) - c0) / (time.monotonic() - w0))
        print("| robot | window | CPU per window, % of one core | median |\n|---|---|---|---|")
        print(f"| {args.robot} | {args.seconds:g} s | {', '.join(f'{s:.1f}' for s in shares)} | "
              f"{statistics.median(shares):.1f} % |")  # fmt: skip
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
