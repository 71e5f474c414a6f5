"""A thread pool whose idle threads end: viser's callback threads come back after a burst of clients.

viser 1.1.1 runs every connect/disconnect callback and every widget callback on a
``ThreadPoolExecutor(max_workers=32)``; the standard pool never ends a thread, so 50 browsers joining at once
left the server with 22 more threads for good (benchmarks/load.py: 6 -> 28). :class:`ElasticExecutor` starts
threads the same way (one per task while none is idle, up to ``max_workers``) and ends a thread that found
no task for ``idle_timeout`` seconds.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

from app.guard.errors import GuardConfigError


class ElasticExecutor(Executor):
    """Up to ``max_workers`` threads, each ending after ``idle_timeout`` s without work.

    Args:
        max_workers: Most threads at once (>= 1).
        idle_timeout: Seconds a thread waits for a task before it ends (> 0).
        name: Prefix of the threads' names.

    Raises:
        GuardConfigError: ``max_workers`` < 1 or ``idle_timeout`` not a positive number.
    """

    def __init__(self, max_workers: int = 16, idle_timeout: float = 2.0, name: str = "viser-callback") -> None:
        if not (isinstance(max_workers, int) and max_workers >= 1):
            raise GuardConfigError(f"invalid max_workers={max_workers!r}: expected an integer >= 1")
        if not (idle_timeout > 0.0 and idle_timeout < float("inf")):
            raise GuardConfigError(f"invalid idle_timeout={idle_timeout!r}: expected a finite number of seconds > 0")
        self.max_workers = max_workers
        self.idle_timeout = float(idle_timeout)
        self._name = name
        self._tasks: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._threads: set[threading.Thread] = set()
        self._idle = 0  # threads waiting for a task
        self._queued = 0  # tasks no thread has taken yet
        self._shutdown = False
        self._started = 0

    @property
    def thread_count(self) -> int:
        """Threads alive now."""
        with self._lock:
            return len(self._threads)

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> Future:
        """Run ``fn(*args, **kwargs)`` on a pool thread; returns its future.

        Raises:
            RuntimeError: after :meth:`shutdown` (as ``ThreadPoolExecutor`` does).
        """
        future: Future = Future()
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot schedule new futures after shutdown")
            self._tasks.put((future, fn, args, kwargs))
            self._queued += 1
            if self._queued > self._idle and len(self._threads) < self.max_workers:
                self._started += 1
                thread = threading.Thread(target=self._work, name=f"{self._name}-{self._started}", daemon=True)
                self._threads.add(thread)
                self._idle += 1
                thread.start()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop taking tasks; threads end once the queued tasks are done (or cancelled)."""
        with self._lock:
            self._shutdown = True
            threads = list(self._threads)
        if cancel_futures:
            while True:
                try:
                    item = self._tasks.get_nowait()
                except queue.Empty:
                    break
                if item is not None:
                    item[0].cancel()
                    with self._lock:
                        self._queued -= 1
        for _ in threads:
            self._tasks.put(None)
        if wait:
            for thread in threads:
                thread.join()

    def _work(self) -> None:
        me = threading.current_thread()
        while True:
            try:
                item = self._tasks.get(timeout=self.idle_timeout)
            except queue.Empty:
                with self._lock:
                    if self._queued == 0:  # nothing arrived meanwhile: end this thread
                        self._idle -= 1
                        self._threads.discard(me)
                        return
                continue
            if item is None:  # shutdown
                with self._lock:
                    self._idle -= 1
                    self._threads.discard(me)
                return
            with self._lock:
                self._queued -= 1
                self._idle -= 1
            future, fn, args, kwargs = item
            if future.set_running_or_notify_cancel():
                try:
                    future.set_result(fn(*args, **kwargs))
                except BaseException as exc:  # delivered through the future, as ThreadPoolExecutor does
                    future.set_exception(exc)
            del item, future, fn, args, kwargs
            with self._lock:
                self._idle += 1
