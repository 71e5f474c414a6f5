"""Loading robots and case studies off the simulation thread, coalesced to the latest request.

Parsing a URDF and its meshes takes from tens of milliseconds to seconds; done on the simulation thread it
would freeze every arm. A :class:`BackgroundLoader` runs one job at a time on its own short-lived thread:
while a job runs, a new request replaces the pending one (of 20 switches in 2 s at most the latest runs
after the current one), and each finished job is handed back with :class:`Loaded`, which the runner
applies between two steps like a command. The session installs a result only if it answers the latest
request, so a slow stale load never replaces a newer choice.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fi_core import FiError

logger = logging.getLogger(__name__)


def load_robot(source: str, ee_link: str | None) -> Any:
    """The session's default robot loader (run on the loader's thread): a bundled robot once per process.

    Switching back to a bundled robot (a lesson step after a case, Restore defaults) then gives the same
    model (``robots.shared``: read-only), whose meshes the view keeps or has cached; a URDF file is read again.
    """
    import robots

    if source in robots.available():
        return robots.shared(source, ee_link=ee_link)
    return robots.load(source, ee_link=ee_link)


@dataclass(frozen=True)
class Loaded:
    """A finished job, delivered to the session (not a command a view can send)."""

    request: int
    """Number of the request it answers (increasing)."""
    what: str
    """What was loaded, for messages ("robot 'puma560'", "case3")."""
    result: Any
    """The job's return value (None if it failed)."""
    error: str | None
    """Why it failed, one line, or None."""


class BackgroundLoader:
    """Runs jobs one at a time on a worker thread and delivers each result.

    Args:
        deliver: Called on the worker thread with each :class:`Loaded` (the runner queues it).
    """

    def __init__(self, deliver: Callable[[Loaded], None]) -> None:
        self._deliver = deliver
        self._lock = threading.Lock()
        self._idle = threading.Event()
        self._idle.set()
        self._pending: tuple[int, str, Callable[[], Any]] | None = None
        self._requests = 0
        self._thread: threading.Thread | None = None

    @property
    def latest(self) -> int:
        """Number of the latest request (0 before any)."""
        return self._requests

    def request(self, what: str, job: Callable[[], Any]) -> int:
        """Queue a job (replacing a pending one that has not started); returns its request number."""
        with self._lock:
            self._requests += 1
            self._pending = (self._requests, what, job)
            self._idle.clear()
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name="fi-demo-loader", daemon=True)
                self._thread.start()
            return self._requests

    def wait_idle(self, timeout: float) -> bool:
        """Wait until no job is pending or running (at most ``timeout`` s); True if idle."""
        return self._idle.wait(timeout)

    def _work(self) -> None:
        while True:
            with self._lock:
                if self._pending is None:
                    self._thread = None
                    self._idle.set()
                    return
                number, what, job = self._pending
                self._pending = None
            try:
                result, error = job(), None
            except Exception as exc:  # a bad model or case: one line for the notice
                result = None
                error = str(exc) if isinstance(exc, FiError) else f"{type(exc).__name__}: {exc}"
                logger.warning("loading %s failed: %s", what, error)
            self._deliver(Loaded(number, what, result, error))
