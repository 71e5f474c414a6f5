"""Real-time factor of the live simulation with and without a gain map running, no browser.

Runs the demo's simulation thread (UR5, both ghosts, "line through singularity") in this process and
alternates windows without a sweep and windows with a 12 x 12 sweep's worker running (a new one starts as
soon as one is done), measuring in each window the simulated seconds per wall second. Prints one row per
window and the median of each kind, with the load average (the machine is shared: compare the two kinds,
measured in the same run).

    python benchmarks/sweep_rtf.py [--windows 6] [--seconds 10]    # --quick: one window of each, 3 s
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from bench_support import run  # benchmarks/ is on sys.path when this script runs (and puts the repository there)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--windows", type=int, default=6, help="windows of each kind, alternating")
    parser.add_argument("--seconds", type=float, default=10.0, help="wall seconds per window")
    parser.add_argument("--quick", action="store_true", help="one window of each kind, 3 s each (a smoke run)")
    args = parser.parse_args()
    if args.quick:
        args.windows, args.seconds = 1, 3.0

    import robots
    from app.session import commands as cmd
    from app.session import teach_commands as tc
    from app.session.runner import Runner

    runner = Runner(robots.load("ur5"))
    runner.submit(cmd.SetTargetSource("line through singularity"))
    runner.start()
    started = 0
    rows: dict[bool, list[float]] = {False: [], True: []}
    print(f"{'window':>6} {'sweep':>6} {'RTF':>6} {'load 1 min':>10}")
    try:
        time.sleep(2.0)  # warm up
        for k in range(2 * args.windows):
            sweeping = k % 2 == 1
            if not sweeping:
                runner.submit(tc.CancelSweep())
                deadline = time.monotonic() + 30
                while runner.frame.sweep.state == "running" and time.monotonic() < deadline:
                    time.sleep(0.1)
            t0, w0 = runner.frame.t, time.monotonic()
            while time.monotonic() - w0 < args.seconds:
                if sweeping and runner.frame.sweep.state != "running":
                    runner.submit(tc.StartSweep("gamma", "lambda_p", 12, 12))
                    started += 1
                time.sleep(0.2)
            frame = runner.frame
            rtf = (frame.t - t0) / (time.monotonic() - w0)
            rows[sweeping].append(rtf)
            load = Path("/proc/loadavg").read_text().split()[0]
            print(f"{k + 1:6d} {'yes' if sweeping else 'no':>6} {rtf:6.2f} {load:>10}", flush=True)
    finally:
        runner.stop()
    base, during = statistics.median(rows[False]), statistics.median(rows[True])
    load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    print(f"median RTF without a sweep {base:.2f}, during a sweep {during:.2f} (ratio {during / base:.2f}); ")
    print(f"{started} sweeps started; load average {load} on 2 CPUs")
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
