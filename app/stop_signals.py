"""Ctrl-C and SIGTERM for a command that serves until stopped (``fi-demo``, ``fi-demo replay``).

SIGTERM (what ``kill``, systemd and a container stop send) ends the wait like Ctrl-C, so the command shuts
down cleanly and prints that it stopped instead of dying mid-write; a second Ctrl-C while shutting down is
ignored, not a traceback.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable


class StopSignals:
    """``with StopSignals() as signals: ...; signals.wait(); signals.shut_down(stop)``.

    Installed on entry (before the command prints its URL, so that a SIGTERM sent as soon as it is read is
    handled); the previous handlers are back on exit. Off the main thread (a test calling ``main``), no
    handler is installed and only Ctrl-C ends the wait.
    """

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._main = threading.current_thread() is threading.main_thread()
        self._previous = None

    def __enter__(self) -> StopSignals:
        if self._main:
            self._previous = signal.signal(signal.SIGTERM, lambda *_: self._stop.set())
        return self

    def wait(self) -> None:
        """Block until Ctrl-C or SIGTERM."""
        try:
            while not self._stop.wait(0.5):
                pass
        except KeyboardInterrupt:
            pass

    def shut_down(self, stop: Callable[[], None]) -> None:
        """Run ``stop()`` with Ctrl-C ignored."""
        sigint = signal.signal(signal.SIGINT, signal.SIG_IGN) if self._main else None
        try:
            stop()
        finally:
            if sigint is not None:
                signal.signal(signal.SIGINT, sigint)

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)
