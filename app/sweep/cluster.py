"""Tiles on a Dask cluster: a local one of N worker processes (``--workers N``) or an existing one
(``--scheduler tcp://HOST:8786``).

Dask (``distributed``) is the optional extra ``[cluster]``; it is imported only when a cluster is asked for
(:func:`open_executor`), never by ``import app``. Each tile is one task (``app.sweep.tiles.run_tile`` on the
worker), submitted with ``retries=1``: a tile that raises is run once more, then its error is reported.
Cancel (Ctrl-C, the browser's Cancel) sets a cluster-wide ``distributed.Event`` that running tiles check
about once a second, and cancels the tasks not started; a local cluster is then closed with its processes.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import re
import time
import uuid
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import fi_core as fc
from app.sweep.executor import RunningCallback, TileJob, TileOutcome, describe
from app.sweep.tiles import SweepCancelledError, run_tile

MAX_WORKERS = 256
"""Most local worker processes (``--workers``)."""
CANCEL_CHECK_PERIOD = 1.0
"""Seconds between two checks of the cancel flag inside a running tile (each asks the scheduler)."""
WAIT_PERIOD = 0.2
"""Seconds between two checks of the local cancel while waiting for tiles."""
CONNECT_TIMEOUT = 10.0
"""Seconds to reach a ``--scheduler`` before giving up."""
MISSING = "Dask is not installed: pip install 'fi-demo[cluster]' (or: pip install distributed)"
_ADDRESS = re.compile(r"(tcp|tls|ws|wss|inproc)://[A-Za-z0-9._\-\[\]:]{1,255}")


class ClusterError(fc.FiError, RuntimeError):
    """No cluster: Dask missing, a scheduler that does not answer, a local cluster that did not start."""


@dataclass(frozen=True)
class ClusterSpec:
    """Where tiles run: ``workers`` local processes, or the cluster at ``scheduler`` (exactly one is set)."""

    workers: int | None = None
    """Local Dask worker processes, 1 .. MAX_WORKERS."""
    scheduler: str | None = None
    """Address of a running Dask scheduler, e.g. ``tcp://10.0.0.5:8786``."""

    def __post_init__(self) -> None:
        if (self.workers is None) == (self.scheduler is None):
            raise fc.InvalidParameterError("cluster", (self.workers, self.scheduler), "workers or a scheduler")
        if self.workers is not None:
            check_workers(self.workers)
        else:
            check_scheduler(self.scheduler)

    def describe(self) -> str:
        return f"{self.workers} local Dask workers" if self.workers is not None else f"Dask at {self.scheduler}"


def check_workers(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_WORKERS:
        raise fc.InvalidParameterError("workers", value, f"an integer in [1, {MAX_WORKERS}]")
    return value


def check_scheduler(text) -> str:
    """A scheduler address ``PROTOCOL://HOST:PORT`` (tcp, tls, ws, wss; inproc for tests)."""
    if not isinstance(text, str) or not _ADDRESS.fullmatch(text):
        shown = text if not isinstance(text, str) or len(text) <= 60 else text[:57] + "..."
        raise fc.InvalidParameterError("scheduler", shown, "an address such as tcp://HOST:8786 (tcp, tls, ws, wss)")
    if not text.startswith("inproc://"):
        port = text.rsplit(":", 1)[-1]
        if not port.isdigit() or not 0 < int(port) <= 65535:
            raise fc.InvalidParameterError(
                "scheduler", text, "an address with a port in 1..65535, e.g. tcp://HOST:8786"
            )
    return text


def require_dask() -> None:
    """Raise :class:`ClusterError` (one line: how to install it) unless ``distributed`` is importable."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ClusterError(MISSING) from None


class _ClusterCancel:
    """The cancel flag as a running tile sees it: a ``distributed.Event``, read at most once a second."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._last = 0.0

    def check(self, _steps: int) -> None:
        now = time.monotonic()
        if now - self._last < CANCEL_CHECK_PERIOD:
            return
        self._last = now
        from distributed import Event

        if Event(self.name).is_set():
            raise SweepCancelledError("sweep cancelled")


def _remote_tile(scenario, grid, cells, cancel_name: str):
    """The task: one tile on a worker (module-level, so workers import it rather than unpickle code)."""
    return run_tile(scenario, grid, cells, _ClusterCancel(cancel_name).check)


class DaskExecutor:
    """Runs tiles as Dask tasks on ``client``'s cluster (see the module docstring).

    Args:
        client: A ``distributed.Client``.
        owned: The cluster is closed with this executor (see :attr:`owned`).
    """

    def __init__(self, client, owned: bool = False) -> None:
        self.client = client
        self.owned = owned
        """The cluster closes with the executor (:func:`open_executor`): it restores the logs after."""
        self.quiet = _Quiet()
        """Silenced once a run is cancelled: the cluster's logs about the stopped work are noise."""

    def run(self, jobs: Sequence[TileJob], cancel, running: RunningCallback) -> Iterator[TileOutcome]:
        from distributed import Event

        client = self.client
        name = f"fi-sweep-cancel-{uuid.uuid4().hex}"
        flag = Event(name, client=client)
        shared: dict[int, tuple] = {}
        futures = {}
        for index, job in enumerate(jobs):
            key = id(job.scenario), id(job.grid)
            if key not in shared:  # one copy of each family's scenario and grid on the cluster
                shared[key] = tuple(client.scatter([job.scenario, job.grid], hash=False))
            sc, g = shared[key]
            future = client.submit(
                _remote_tile, sc, g, job.cells, name, retries=1, pure=False, key=f"fi-sweep-tile-{name[16:]}-{index}"
            )
            futures[future] = index
        done: queue.Queue = queue.Queue()  # filled by the futures' callbacks, read here with a timeout
        for future in futures:
            future.add_done_callback(done.put)
        remaining = len(futures)
        finished = False
        try:
            while remaining:
                if cancel is not None and cancel.is_set():
                    raise SweepCancelledError("sweep cancelled")
                try:  # a short wait, so that a cancel is seen within WAIT_PERIOD
                    future = done.get(timeout=WAIT_PERIOD)
                except queue.Empty:
                    continue
                remaining -= 1
                index = futures[future]
                if future.status == "finished":
                    result = future.result()
                    future.release()
                    yield index, result, None
                    continue
                exc = future.exception() if future.status == "error" else SweepCancelledError("cancelled")
                future.release()
                if isinstance(exc, SweepCancelledError):
                    raise SweepCancelledError("sweep cancelled")
                yield index, None, describe(exc)
            if cancel is not None and cancel.is_set():
                raise SweepCancelledError("sweep cancelled")
            finished = True
        finally:
            if not finished:  # cancel, Ctrl-C, or the caller stopped reading: stop the cluster's work
                self.quiet.start()  # the owner (open_executor) restores the logs once the cluster is closed
                with contextlib.suppress(Exception):
                    flag.set()
                with contextlib.suppress(Exception):
                    client.cancel(list(futures), force=True)
                if not self.owned:
                    self.quiet.stop()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the block starts processes (an ignored signal stays ignored across exec, and Python
    then installs no KeyboardInterrupt handler): a terminal's Ctrl-C reaches the whole process group, and
    workers that died of it mid-task would print their tracebacks over our one line. We stop them ourselves."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _glibc_default_malloc() -> Iterator[None]:
    """Nannies started in the block do not set ``MALLOC_TRIM_THRESHOLD_`` in their workers (see the caller)."""
    import dask

    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        yield


@contextlib.contextmanager
def open_executor(spec: ClusterSpec) -> Iterator[DaskExecutor]:
    """A :class:`DaskExecutor` on the cluster of ``spec``; a local cluster is closed (its processes ended)
    when the block exits, however it exits.

    Raises:
        ClusterError: Dask is not installed, the scheduler does not answer, the local cluster did not start.
    """
    require_dask()
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if spec.workers is not None:
            # One thread per process: a tile is NumPy on small matrices, the GIL would serialise threads.
            # SIGINT ignored: the workers inherit it, Ctrl-C is this process's to handle. Without a dashboard the
            # scheduler still serves its health page on 8787, and warns when another cluster holds that port.
            # Dask's nannies set MALLOC_TRIM_THRESHOLD_ in their workers, which also fixes glibc's mmap threshold at
            # 128 KiB: every temporary of a large tile (576 cells x 6 x 6 doubles is 166 KB) is then mmap'd and
            # page-faulted afresh, and a worker ran 1.6x the in-process CPU per cell. Our workers keep glibc's default.
            with _sigint_ignored(), warnings.catch_warnings(), _glibc_default_malloc():
                warnings.filterwarnings("ignore", message="Port .* is already in use")
                # silence_logs: the worker processes' own loggers (a stopping worker logs the scheduler it lost,
                # with a traceback); a tile's failure still comes back through its future.
                cluster = LocalCluster(
                    n_workers=spec.workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.CRITICAL,
                )
            client = Client(cluster)
        else:
            client = Client(spec.scheduler, timeout=CONNECT_TIMEOUT)
    except Exception as exc:  # OSError, TimeoutError, "Nanny failed to start": one line, never a traceback
        if cluster is not None:
            cluster.close()
        raise ClusterError(f"cannot reach the Dask cluster ({spec.describe()}): {describe(exc)}") from None
    executor = DaskExecutor(client, owned=True)
    try:
        yield executor
    finally:
        # Closing while tiles run (a cancel, Ctrl-C) makes the scheduler log lost workers and tasks, with
        # tracebacks: noise about the shutdown the user asked for. Only the outcome is reported.
        executor.quiet.start()
        try:
            with contextlib.suppress(Exception):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()
        finally:
            executor.quiet.stop()


class _Quiet:
    """Silence Dask's loggers (its shutdown chatter) from :meth:`start` until :meth:`stop` restores them."""

    NAMES = ("distributed", "tornado", "asyncio")

    def __init__(self) -> None:
        self.levels: dict[str, int] | None = None

    def start(self) -> None:
        import logging

        if self.levels is None:
            self.levels = {name: logging.getLogger(name).level for name in self.NAMES}
            for name in self.NAMES:
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)

    def stop(self) -> None:
        import logging

        for name, level in (self.levels or {}).items():
            logging.getLogger(name).setLevel(level)
        self.levels = None
