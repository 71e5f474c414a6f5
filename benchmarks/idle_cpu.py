"""CPU of an idle demo server: no browser connected, nothing but the default (dragged, static) target.

    PYTHONPATH=. python3 benchmarks/idle_cpu.py [--seconds 10] [--repeats 3]

Starts ``python -m app.cli --port 0`` in its own process, waits until it prints its URL, then reads the
process's user + system CPU time from /proc over ``--seconds`` of wall time, ``--repeats`` times, and
prints a table (% of one core per window, and the median). Bounded: the server is stopped at the end.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (and its threads), s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--robot", default="ur5")
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "--port", "0", "--robot", args.robot],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        assert proc.stdout is not None
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "http://" in line or not line:
                break
        time.sleep(3.0)  # start-up work (meshes, first frames) is not idle cost
        shares = []
        for _ in range(args.repeats):
            c0, w0 = cpu_seconds(proc.pid), time.monotonic()
            time.sleep(args.seconds)
            shares.append(100.0 * (cpu_seconds(proc.pid) - c0) / (time.monotonic() - w0))
        print("| robot | window | CPU per window, % of one core | median |\n|---|---|---|---|")
        print(f"| {args.robot} | {args.seconds:g} s | {', '.join(f'{s:.1f}' for s in shares)} | "
              f"{statistics.median(shares):.1f} % |")  # fmt: skip
    finally:
        proc.terminate()
        proc.wait(10)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
