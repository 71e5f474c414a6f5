"""Cost of the demo's simulation step and of its render loop, per robot, headless (the docs/app.md table).

Run: ``python benchmarks/app_step_cost.py`` (about a minute on the shared 2-core machine; ``--quick`` for a
smoke run on the UR5; ``--robots ur5 panda`` for some robots only). Prints one markdown table, the one
of docs/app.md's *Performance* section; progress goes to stderr.

Everything runs in this process, on the app's own code, with no browser connected: for each robot a
``viser.ViserServer`` (127.0.0.1, port 0, stopped at the end) with an ``app.demo.Demo`` on a ``Runner`` whose
target follows the "line through singularity" trajectory, driven synchronously (neither the demo's threads
nor a browser run), and a second ``Runner`` on the same robot and target with its ghosts switched off by
``SetGhost`` commands. Columns:

* **main arm only**, **with both ghosts**: CPU time per 1 ms step of ``Runner.advance(4)`` (four steps, then
  one published frame: what the simulation thread does per 4 ms batch), without ghosts, and with the two
  ghosts that run beside the default FI main arm (DLS and pinv).
* **render a moving frame (60 Hz max)**: ``Demo.render_once(panel=False)`` right after 17 steps (one 60 Hz
  frame of simulated time), both ghosts on: the scene only (robots posed, gizmos, trails, ellipsoid), which
  is all the render loop does in a frame that is not a panel refresh.
* **panel refresh (4 Hz)**: ``Demo.render_once(panel=True)`` on the frame the scene has just shown, so the
  scene part is skipped and only ``Panel.refresh`` runs (widgets re-synced, texts, the charts' last 10 s),
  after 15 such frames (0.25 s, one 4 Hz period).

Before measuring, the demo's runner simulates one chart window (10 s) so that trails and charts are full and
the ghosts have parted from the main arm. Then rounds interleave the four measurements (a block of steps of
each runner, 15 rendered frames, one panel refresh) and the median of each is reported, so a busy machine
shifts every column alike. CPU time (``time.process_time``, every thread of the process; viser's own thread
has nothing to send with no browser connected) is measured, not wall time, since the machine is shared. BLAS
runs with one thread (set below, before NumPy loads), as in ``benchmarks/core_benchmark.py``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported (see the module docstring)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # after the thread settings on purpose (ruff does not flag E402 here)
import contextlib
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # runnable without PYTHONPATH too

import viser

import fi_core as fc
import robots
from app.demo import PANEL_HZ, RENDER_HZ, Demo
from app.session import commands as cmd
from app.session.arms import GHOST_METHODS
from app.session.runner import Runner
from app.view.plots import WINDOW_SECONDS

TARGET = "line through singularity"
TABLE_ROBOTS = ("zebra_zero", "planar_3r", "ur5", "panda", "puma560")
"""The robots of the docs' table, in its order (the default of ``--robots``, those of them still bundled)."""
STEPS_PER_CALL = 4
"""Steps per ``Runner.advance`` call: the simulation thread's batch (4 ms of 1 ms steps per published frame)."""
FRAMES_PER_PANEL = round(RENDER_HZ / PANEL_HZ)  # 15 scene frames per panel refresh
HEADER = (
    "| robot | main arm only | with both ghosts | render a moving frame (60 Hz max) | panel refresh (4 Hz) |\n"
    "|---|---|---|---|---|"
)


class BenchmarkError(fc.FiError, RuntimeError):
    """The measured run did not do what it measures (it paused on an error, a frame failed to show...)."""


@dataclass(frozen=True)
class Settings:
    """How much to measure (see ``main``'s options)."""

    rounds: int
    """Interleaved rounds (medians taken over them)."""
    block: int
    """Steps per timed block of a runner (a multiple of ``STEPS_PER_CALL``)."""
    warmup_steps: int
    """Steps the demo's runner simulates before measuring."""

    def __post_init__(self) -> None:
        for name in ("rounds", "block", "warmup_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise fc.InvalidParameterError(name, value, "an integer >= 1")


@dataclass(frozen=True)
class Row:
    """One robot's medians."""

    robot: str
    main_us: float
    """CPU time per step, main arm only, µs."""
    ghosts_us: float
    """CPU time per step, main arm and both ghosts, µs."""
    render_ms: float
    """CPU time of one scene render of a moving frame, ms."""
    panel_ms: float
    """CPU time of one panel refresh, ms."""

    def markdown(self) -> str:
        return (
            f"| {self.robot} | {self.main_us:.0f} µs | {self.ghosts_us:.0f} µs | {self.render_ms:.1f} ms "
            f"| {self.panel_ms:.1f} ms |"
        )


def check_robots(names: list[str]) -> list[str]:
    """The robot names, each checked against the bundled robots.

    Raises:
        InvalidParameterError: A name that is not a bundled robot (names it and the valid choices).
    """
    valid = robots.available()
    for name in names:
        if name not in valid:
            raise fc.InvalidParameterError("robot", name, "one of the bundled robots " + ", ".join(valid))
    return list(names)


def per_step_us(runner: Runner, steps: int) -> float:
    """CPU time per step (µs) of ``steps`` steps run as ``Runner.advance(STEPS_PER_CALL)`` calls."""
    calls = max(1, steps // STEPS_PER_CALL)
    t0 = time.process_time()
    for _ in range(calls):
        runner.advance(STEPS_PER_CALL)
    return (time.process_time() - t0) / (calls * STEPS_PER_CALL) * 1e6


def cpu_ms(fn) -> float:
    t0 = time.process_time()
    fn()
    return (time.process_time() - t0) * 1e3


def check_running(runner: Runner, arms: int, what: str) -> None:
    """The runner plays the target trajectory with ``arms`` arms and no error, else BenchmarkError."""
    frame = runner.frame
    if not frame.playing or frame.error or frame.target_source != TARGET or len(frame.arms) != arms:
        raise BenchmarkError(
            f"{what}: expected {arms} arm(s) playing {TARGET!r}, got playing={frame.playing}, error={frame.error!r},"
            f" target {frame.target_source!r}, arms {sorted(frame.arms)}"
        )


def measure(demo: Demo, main_only: Runner, settings: Settings) -> tuple[float, float, float, float]:
    """Medians (main µs/step, ghosts µs/step, render ms, panel ms) over interleaved rounds."""
    runner = demo.runner
    steps_per_frame = math.ceil(1.0 / (RENDER_HZ * runner.dt))  # 17 steps of 1 ms per 60 Hz frame
    main, ghosts, renders, panels = [], [], [], []
    for _ in range(settings.rounds):
        main.append(per_step_us(main_only, settings.block))
        ghosts.append(per_step_us(runner, settings.block))
        for _ in range(FRAMES_PER_PANEL):
            runner.advance(steps_per_frame)
            renders.append(cpu_ms(lambda: demo.render_once(panel=False)))
        panels.append(cpu_ms(lambda: demo.render_once(panel=True)))  # same frame: the panel only
        check_running(main_only, 1, "main arm only")
        check_running(runner, 3, "with both ghosts")
        if demo.failures:
            raise BenchmarkError(f"the view failed to show {demo.failures} frame(s) (see the log)")
    return statistics.median(main), statistics.median(ghosts), statistics.median(renders), statistics.median(panels)


def measure_robot(name: str, settings: Settings) -> Row:
    """Build the demo and the ghost-less runner for one robot, warm them up, measure, stop everything."""
    model = robots.load(name)
    main_only = Runner(model)
    for method in GHOST_METHODS:
        main_only.submit(cmd.SetGhost(method, False))
    with contextlib.redirect_stdout(sys.stderr):  # viser prints its banner on stdout: keep that for the table
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    demo = None
    try:
        demo = Demo(server, Runner(model), {n: (n, None) for n in robots.available()}, pause_unwatched=False)
        for runner in (main_only, demo.runner):
            runner.submit(cmd.SetTargetSource(TARGET))
            runner.settle()
        main_only.advance(min(settings.warmup_steps, 1000))
        demo.runner.advance(settings.warmup_steps)  # full trails and charts, ghosts parted from the main arm
        demo.render_once()
        check_running(main_only, 1, "main arm only")
        check_running(demo.runner, 3, "with both ghosts")
        return Row(name, *measure(demo, main_only, settings))
    finally:
        main_only.stop()
        if demo is not None:
            demo.stop()
        with contextlib.redirect_stdout(sys.stderr):
            server.stop()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default = [name for name in TABLE_ROBOTS if name in robots.available()]
    parser.add_argument("--robots", nargs="+", help=f"bundled robots (default: {' '.join(default)}; ur5 with --quick)")
    parser.add_argument("--rounds", type=int, default=25, help="interleaved rounds per robot (medians taken)")
    parser.add_argument("--quick", action="store_true", help="a few short rounds (a smoke run)")
    args = parser.parse_args(argv)
    names = check_robots(args.robots or (["ur5"] if args.quick else default))
    warmup = round(WINDOW_SECONDS / 1e-3)  # one chart window of 1 ms steps
    settings = Settings(2, 8, 100) if args.quick else Settings(args.rounds, 200, warmup)
    start = time.perf_counter()
    print(f"load average {' '.join(Path('/proc/loadavg').read_text().split()[:3])}", file=sys.stderr)
    rows = []
    for i, name in enumerate(names, 1):
        print(f"[{i}/{len(names)}] {name}: {settings.rounds} rounds ...", file=sys.stderr, flush=True)
        rows.append(measure_robot(name, settings))
        print(f"    {rows[-1].markdown()}  ({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    print(f"done in {time.perf_counter() - start:.0f} s; load average {load} on {os.cpu_count()} CPUs", file=sys.stderr)
    print(HEADER)
    for row in rows:
        print(row.markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
