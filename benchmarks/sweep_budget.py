"""The gain map's budget: ``fi-demo sweep`` end to end, a few times, and the median.

Runs the command of the budget (a 12 x 12 sweep of the 10 s "line through singularity" on the UR5, pose task,
printed progress included) as a separate process ``--repeat`` times, and prints one row per run (wall time,
the machine's 1-minute load average before and after) and the median. The machine is shared: read the load.

    python benchmarks/sweep_budget.py --repeat 5
    python benchmarks/sweep_budget.py --repeat 3 --grid 6x6 --duration 2
    python benchmarks/sweep_budget.py --quick      # one 3 x 3 sweep of 1 s (a smoke run)

Then, with ``--in-app``, the same sweep as the page's Gain map folder starts it: in this process, a runner on
the UR5 with both ghosts plays the line in real time on its simulation thread (as the demo does, no browser)
and the sweep runs in its worker process; timed from the command to the finished result, ``--repeat`` times,
and the ratio of the two medians (issue 22, item 10: goal <= 2x the CLI).

A sweep that fails or takes more than 10 minutes ends the run with one line (its exit code and last line).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from bench_support import REPO, BenchmarkError, run  # benchmarks/ is on sys.path when this script runs

BUDGET = 30.0
"""s: the limit set for the default 12 x 12 sweep of the 10 s line (docs/sweep.md)."""
TIMEOUT = 600.0
"""s: a sweep that takes longer is stopped and reported."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--grid", default="12x12")
    parser.add_argument("--duration", default="10")
    parser.add_argument("--quick", action="store_true", help="one 3 x 3 sweep of 1 s (a smoke run)")
    parser.add_argument("--in-app", action="store_true", help="also the sweep as the demo's Gain map runs it")
    args = parser.parse_args()
    if args.quick:
        args.repeat, args.grid, args.duration = 1, "3x3", "1"
    cmd = [sys.executable, "-m", "app.cli", "sweep", "--robot", "ur5", "--scenario", "line through singularity"]
    cmd += ["--task", "pose", "--grid", args.grid, "--duration", args.duration]
    print(f"{'run':>3}  {'wall s':>7}  {'load before':>11}  {'load after':>10}")
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(max(1, args.repeat)):
            load0 = os.getloadavg()[0]
            start = time.perf_counter()
            try:
                done = subprocess.run([*cmd, "--out", tmp], cwd=REPO, capture_output=True, text=True, timeout=TIMEOUT)
            except subprocess.TimeoutExpired:
                raise BenchmarkError(f"fi-demo sweep took more than {TIMEOUT:g} s (stopped)") from None
            if done.returncode != 0:
                last = (done.stderr.strip() or done.stdout.strip() or "no output").splitlines()[-1]
                raise BenchmarkError(f"fi-demo sweep exited with code {done.returncode}; its last line: {last}")
            walls.append(time.perf_counter() - start)
            print(f"{i + 1:>3}  {walls[-1]:7.1f}  {load0:11.2f}  {os.getloadavg()[0]:10.2f}", flush=True)
    median = statistics.median(walls)
    cores = os.cpu_count()
    print(f"median {median:.1f} s over {len(walls)} runs (budget {BUDGET:g} s for 12x12 x 10 s), {cores} cores")
    if args.in_app:
        nx, ny = (int(n) for n in args.grid.split("x"))
        apps = []
        for _ in range(max(1, args.repeat)):
            load0 = os.getloadavg()[0]
            apps.append(in_app(nx, ny, float(args.duration)))
            print(f"{'app':>3}  {apps[-1]:7.1f}  {load0:11.2f}  {os.getloadavg()[0]:10.2f}", flush=True)
        app_median = statistics.median(apps)
        print(f"in the app: median {app_median:.1f} s, {app_median / median:.2f} x the CLI's (goal <= 2 x)")
    return 0


def in_app(nx: int, ny: int, duration: float) -> float:
    """Seconds from the Gain map's command to its result, with the live simulation running (no browser)."""
    import robots
    from app.session import commands as cmd
    from app.session import teach_commands as tc
    from app.session.runner import Runner

    runner = Runner(robots.shared("ur5"), ghosts=("dls", "pinv"))
    try:
        runner.submit(cmd.SetTargetSource("line through singularity"))
        runner.start()
        start = time.perf_counter()
        runner.submit(tc.StartSweep(nx=nx, ny=ny, duration=duration))
        while True:
            sweep = runner.frame.sweep
            if sweep is not None and sweep.state in ("done", "failed", "cancelled") and sweep.result is not None:
                break
            if sweep is not None and sweep.state in ("failed", "cancelled"):
                raise BenchmarkError(f"the in-app sweep ended {sweep.state}: {sweep.message}")
            if time.perf_counter() - start > TIMEOUT:
                raise BenchmarkError(f"the in-app sweep took more than {TIMEOUT:g} s")
            time.sleep(0.05)
        return time.perf_counter() - start
    finally:
        runner.stop()


if __name__ == "__main__":
    raise SystemExit(run(main))
