"""The Export folder's button: one click, one CSV download, for the browser that clicked.

The file is sent with ``save_immediately=True`` (the browser saves it at once; viser's default shows a
notification with a link to click first). A burst of clicks costs one file: at most one export per client
is in flight (built and queued), a click meanwhile is dropped, and at most ``MAX_CONCURRENT_EXPORTS`` are
in flight over all clients (40 connections must not build 40 files at once). Besides, the websocket guard
rate-limits the button per peer address (``app.demo.Demo`` wires ``guard.rate_limit(panel.gui_export, ...)``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from app.session.export import run_csv
from app.session.frame import Frame

MAX_CONCURRENT_EXPORTS = 2
"""Exports built or queued at once, over all clients."""


def file_name(frame: Frame) -> str:
    """``fi-demo-<robot>.csv`` (letters, digits, ``-`` and ``_`` only)."""
    robot = "".join(c if c.isalnum() or c in "-_" else "_" for c in frame.robot.name)
    return f"fi-demo-{robot}.csv"


def frame_csv(frame: Frame) -> bytes:
    """The CSV of a frame's history (every arm, labels of the arms shown)."""
    labels = {name: arm.label for name, arm in frame.arms.items()}
    return run_csv(frame.history, len(frame.robot.joint_names), labels, frame.w_unit)


class Exporter:
    """Sends the latest frame's run as a CSV to the client that clicked.

    Args:
        server: The viser server (the target when a click has no client, e.g. from Python).
        latest: Returns the frame to export (the panel's latest).
    """

    def __init__(self, server: Any, latest: Callable[[], Frame]) -> None:
        self.server = server
        self.latest = latest
        self.button: Any = None
        """The Download CSV button: it says "Preparing the CSV…" while an export is built (set by the panel)."""
        self.sent = 0
        self.dropped = 0
        """Clicks dropped because that client's previous export, or ``MAX_CONCURRENT_EXPORTS`` of any, were in
        flight."""
        self._busy: set[int | None] = set()
        self._lock = threading.Lock()

    def on_click(self, event: Any) -> None:
        client = getattr(event, "client", None)
        key = None if client is None else client.client_id
        with self._lock:
            if key in self._busy or len(self._busy) >= MAX_CONCURRENT_EXPORTS:
                self.dropped += 1
                return
            self._busy.add(key)
            self._show_busy(True)
        try:
            frame = self.latest()
            target = client if client is not None else self.server
            target.send_file_download(file_name(frame), frame_csv(frame), save_immediately=True)
            self.sent += 1
        finally:
            with self._lock:
                self._busy.discard(key)
                self._show_busy(bool(self._busy))

    def _show_busy(self, busy: bool) -> None:
        """The button's label and state (under the lock: the last export to finish restores them)."""
        if self.button is not None:
            self.button.label = "Preparing the CSV…" if busy else "Download CSV"
            self.button.disabled = busy
