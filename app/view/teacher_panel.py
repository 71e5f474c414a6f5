"""The teacher's folder (``fi-demo --classroom``, the page opened with the teacher's link): the class table
and "Send my setup to everyone".

A thin view: :mod:`app.session.class_table` makes the table's text, ``app.classroom`` refreshes it once a
second and carries out the push; this folder only shows the text and reports the click.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import viser

INTRO = (
    "**Teacher.** Every student has a session of their own. *Send my setup to everyone* gives each of them "
    "your robot, case or trajectory, task, gains, ghosts, pose, target, obstacle and joint limits (what *Save "
    "scenario* saves); they keep working in their own session afterwards."
)

NOTHING_SENT = "_Nothing sent yet._"
TABLE_PENDING = "_The class table appears here._"


class TeacherPanel:
    """The Teacher folder on one browser's GUI.

    Args:
        gui: The teacher's ``client.gui``.
        on_push: Called (on viser's thread pool) when the teacher clicks "Send my setup to everyone".
    """

    def __init__(self, gui: Any, on_push: Callable[[], str]) -> None:
        self._on_push = on_push
        self._lock = threading.Lock()
        self._shown = ""
        with gui.add_folder("Teacher", expand_by_default=True):
            gui.add_markdown(INTRO)
            self.gui_push = gui.add_button("Send my setup to everyone", icon=viser.Icon.SEND)
            self.gui_push.on_click(self.on_push)
            self.gui_result = gui.add_markdown(NOTHING_SENT)
            self.gui_table = gui.add_markdown(TABLE_PENDING)

    def on_push(self, _: Any) -> None:
        """The click: the push, then what it did, under the button."""
        self.gui_result.content = self._on_push()

    def show(self, table: str) -> None:
        """Show the class table's text (only when it changed: a widget is written when its value did)."""
        with self._lock:
            if table != self._shown:
                self._shown = table
                self.gui_table.content = table
