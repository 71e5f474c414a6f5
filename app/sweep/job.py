"""A sweep in a worker process, so that the live simulation keeps real time: progress, cancel and the result.

The browser's side (any one thread) starts a :class:`SweepJob`, calls :meth:`SweepJob.poll` a few times a
second to read the latest :class:`Progress`, may :meth:`SweepJob.cancel`, and takes the
:class:`~app.sweep.engine.SweepResult` (plain arrays, axis values, units and the best cell) once
:attr:`SweepJob.state` is "done". The worker is a separate process started with the "spawn" context by
default: the app runs threads, and forking a threaded process is unsafe. It streams messages over a queue:
``("progress", fraction, message)``, then one of ``("result", SweepResult)``, ``("cancelled",)``,
``("error", text)``.

The worker never outlives the process that started it, however that one died (``kill -9`` included): a
watchdog thread in the worker checks its parent's pid every ``WATCH_PERIOD`` and exits at once when the
worker has been orphaned (the resource tracker that multiprocessing started for the queue then sees its
last user gone and exits too). With a :class:`app.sweep.cluster.ClusterSpec` the worker runs the tiles on
Dask; a local cluster's processes are the worker's children and end with it.
"""

from __future__ import annotations

import atexit
import multiprocessing as mp
import queue as queue_mod
import threading
import time
import weakref
from dataclasses import dataclass

import fi_core as fc
from app.sweep.engine import SweepCancelledError, SweepResult
from app.sweep.grid import Grid
from app.sweep.scenario import Scenario
from fi_core.validation import check_choice

CONTEXTS = ("spawn", "forkserver")
"""Start methods allowed for the worker (never "fork": the app has threads)."""
STATES = ("running", "done", "cancelled", "failed")
PROGRESS_PERIOD = 0.05
"""Seconds between two progress messages of the worker (the engine reports more often)."""
NICENESS = 5
"""The worker's ``os.nice`` level. Below normal, so that on a busy machine the live simulation wins: CFS gives a
nice-5 process about a third of a normal one's share. Not the lowest (19, a 70th): beside four busy processes
that let the worker no more than 0.4 % of a core, and a gain map the user asked for never finished."""
WATCH_PERIOD = 0.5
"""Seconds between two checks, in the worker, that its parent is still alive."""
EXIT_ORPHANED = 3
"""The worker's exit code when it found its parent gone."""


class SweepJobError(fc.FiError, RuntimeError):
    """The worker failed (an exception in the sweep, or the process died); the message says why."""


@dataclass(frozen=True)
class Progress:
    """The latest progress of a job."""

    fraction: float
    """Done, in [0, 1]."""
    message: str
    """E.g. "36/144 cells, t = 4.20 s"."""


def _lower_priority(pid: int) -> None:
    """Background work: the live simulation (and the browser) come first when the machine is busy (NICENESS)."""
    import os

    try:
        os.setpriority(os.PRIO_PROCESS, pid, max(NICENESS, os.getpriority(os.PRIO_PROCESS, pid)))
    except (OSError, AttributeError):  # not permitted, or not a POSIX system: run at the normal priority
        pass


def watch_parent(parent: int, period: float = WATCH_PERIOD) -> threading.Thread:
    """Start a daemon thread that ends this process (``os._exit``) once its parent is no longer ``parent``.

    An orphan is re-parented (to init or a subreaper), so ``getppid()`` changes the moment the parent dies:
    no signal needs to arrive, and it works whatever killed the parent.
    """
    import os

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)  # pacing the check; nothing waits on it
        os._exit(EXIT_ORPHANED)

    thread = threading.Thread(target=watch, name="fi-demo-sweep-watchdog", daemon=True)
    thread.start()
    return thread


CLUSTER_TILES = 16
"""On a cluster, the browser's map is cut into about this many tiles: every worker gets some, and the progress
bar moves as they finish (a tile reports only when done there)."""


def cluster_tiles(grid: Grid, cluster) -> int:
    """Cells per tile for the browser's sweep: the default in the worker, ~CLUSTER_TILES tiles on a cluster."""
    from app.sweep.tiles import DEFAULT_TILE_CELLS

    if cluster is None:
        return DEFAULT_TILE_CELLS
    return max(1, min(DEFAULT_TILE_CELLS, -(-grid.size // CLUSTER_TILES)))


def _terminate_at_exit(process_ref) -> None:
    # Registered after multiprocessing's own exit handler, so it runs first (atexit is last-in, first-out).
    process = process_ref()
    if process is not None and process.is_alive():
        process.terminate()


def _work(scenario: Scenario, grid: Grid, out, cancel, figure: bool = False, cluster=None, parent=None) -> None:
    """The worker process's body: run the sweep, stream progress, send the outcome (and its heat maps as an
    RGB image when ``figure``: matplotlib runs here, never in the app's process)."""
    import contextlib
    import os

    from app.sweep.engine import run_sweep

    if parent is not None:
        watch_parent(parent)
    _lower_priority(os.getpid())  # the parent did already, unless it could not
    last = [0.0]

    def progress(fraction: float, message: str) -> None:
        now = time.monotonic()
        if now - last[0] >= PROGRESS_PERIOD or fraction >= 1.0:
            last[0] = now
            out.put(("progress", fraction, message))

    try:
        with contextlib.ExitStack() as stack:
            executor = None
            if cluster is not None:
                from app.sweep.cluster import open_executor

                executor = stack.enter_context(open_executor(cluster))
            result = run_sweep(
                scenario, grid, progress, cancel, executor=executor, tile_cells=cluster_tiles(grid, cluster)
            )
    except SweepCancelledError:
        out.put(("cancelled",))
    except Exception as exc:  # the parent reports it; the worker must not die silently
        out.put(("error", f"{type(exc).__name__}: {exc}"))
    else:
        image = None
        if figure:
            from app.sweep.figures import render_sweep

            image = render_sweep(result)
        out.put(("result", result, image))


class SweepJob:
    """One sweep running in a worker process.

    Args:
        scenario: What to run (must pickle: a chain, parameters and a reference).
        grid: The gains and their values.
        context: Start method, one of :data:`CONTEXTS`.
        figure: Also draw the heat maps in the worker (:attr:`image`, (H, W, 3) uint8) once the sweep is done.
        cluster: Run the tiles on this Dask cluster (``app.sweep.cluster.ClusterSpec``), or None: in the worker.

    Raises:
        fi_core.InvalidParameterError: unknown context.
    """

    def __init__(
        self, scenario: Scenario, grid: Grid, context: str = "spawn", figure: bool = False, cluster=None
    ) -> None:
        import os

        check_choice("start method", context, CONTEXTS)
        ctx = mp.get_context(context)
        self._queue = ctx.Queue()
        self._cancel = ctx.Event()
        self._process = ctx.Process(
            target=_work,
            args=(scenario, grid, self._queue, self._cancel, bool(figure), cluster, os.getpid()),
            name="fi-demo-sweep",
            # A daemonic process may not start children, and a local Dask cluster is the worker's children:
            # then it is not daemonic, and is terminated at exit by _terminate_at_exit instead (before
            # multiprocessing joins its non-daemonic children, which would wait for the sweep to end).
            daemon=cluster is None,
        )
        self._lock = threading.Lock()
        self._state = "running"
        self._progress = Progress(0.0, "starting the worker")
        self._result: SweepResult | None = None
        self.image = None
        """The heat maps, (H, W, 3) uint8, once done (only with ``figure``)."""
        self._error: str | None = None
        self._process.start()
        if cluster is not None:
            atexit.register(_terminate_at_exit, weakref.ref(self._process))
        _lower_priority(self._process.pid)  # at once, before the worker's imports (a second or so of CPU)

    # ------------------------------------------------------------------ reading
    @property
    def state(self) -> str:
        """One of :data:`STATES` (as of the last :meth:`poll` or :meth:`wait`)."""
        return self._state

    @property
    def progress(self) -> Progress:
        """The latest progress received (as of the last :meth:`poll` or :meth:`wait`)."""
        return self._progress

    @property
    def pid(self) -> int | None:
        """The worker process's id."""
        return self._process.pid

    @property
    def worker_alive(self) -> bool:
        """Whether the worker process is still running."""
        return self._process.is_alive()

    def poll(self) -> Progress:
        """Read every message the worker sent so far (never blocks); returns the latest progress."""
        self._drain(0.0)
        return self._progress

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the job has finished (done, cancelled or failed) or ``timeout`` s passed.

        Returns:
            True when it has finished.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._state == "running":
            remaining = 0.1 if deadline is None else min(0.1, deadline - time.monotonic())
            if remaining <= 0:
                return False
            self._drain(remaining)
        self._process.join(timeout=5.0)
        return True

    def result(self, timeout: float | None = None) -> SweepResult:
        """The sweep's result, waiting up to ``timeout`` s for it.

        Raises:
            SweepCancelledError: the job was cancelled.
            SweepJobError: the worker failed, or the result is not there within the timeout.
        """
        if not self.wait(timeout):
            raise SweepJobError(f"sweep still running after {timeout} s ({self._progress.message})")
        if self._state == "cancelled":
            raise SweepCancelledError("sweep cancelled")
        if self._state == "failed":
            raise SweepJobError(f"sweep failed: {self._error}")
        if self._result is None:  # not reachable: "done" is set together with the result
            raise SweepJobError("sweep finished without a result")
        return self._result

    # ------------------------------------------------------------------ control
    def cancel(self) -> None:
        """Ask the worker to stop; it does within a few hundred simulated steps (see :meth:`wait`)."""
        self._cancel.set()

    def close(self, timeout: float = 2.0) -> None:
        """Cancel if still running, wait up to ``timeout`` s, then terminate the worker if it is still alive."""
        if self._state == "running":
            self.cancel()
            self.wait(timeout)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout=timeout)
            if self._state == "running":
                self._state, self._error = "failed", "worker terminated"

    # ------------------------------------------------------------------ internals
    def _drain(self, timeout: float) -> None:
        with self._lock:
            block = timeout > 0
            while self._state == "running":
                try:
                    message = self._queue.get(block, timeout) if block else self._queue.get_nowait()
                except queue_mod.Empty:
                    if not self._process.is_alive() and self._queue.empty():
                        self._state = "failed"
                        self._error = f"the worker exited (code {self._process.exitcode}) without a result"
                    return
                block = False  # after the first message, take only what is already there
                self._handle(message)

    def _handle(self, message: tuple) -> None:
        kind = message[0]
        if kind == "progress":
            self._progress = Progress(float(message[1]), str(message[2]))
        elif kind == "result":
            self._result = message[1]
            self.image = message[2] if len(message) > 2 else None
            self._progress = Progress(1.0, self._progress.message)
            self._state = "done"
        elif kind == "cancelled":
            self._state = "cancelled"
        else:
            self._state, self._error = "failed", str(message[1])
