"""A bounded poll, the one way the tests (and the load benchmark's client) wait for a condition.

Importable without pytest: ``from polling import wait_for`` inside ``tests/`` (pytest puts it on the path),
``from tests.polling import wait_for`` from the repository root.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable


def wait_for(predicate: Callable[[], object], timeout: float = 20.0, every: float = 0.02) -> object:
    """Poll ``predicate`` until true or ``timeout`` s; returns its last value (never a fixed sleep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(every)  # pacing the poll, not waiting for a result
    return predicate()


def ctrl_c_reaches_the_child() -> None:
    """``preexec_fn`` for a child that a test stops with SIGINT: a shell's background job (``cmd &``) runs with
    SIGINT ignored, the child would inherit that across exec, and Python would then install no
    KeyboardInterrupt handler; the child gets the default, as from a terminal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
