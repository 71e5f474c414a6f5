"""A student's folder (``fi-demo --classroom``): the name the teacher's class table and spotlight show.

A thin view: ``app.classroom`` validates and keeps the name on the seat (:func:`app.session.seats.student_name`);
this folder reports what was typed and says what the teacher sees. A refused name is taken out of the box
(the name in force comes back) with the reason under it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from fi_core import FiError

HINT = "What the teacher's class table shows instead of “student N”."


class StudentPanel:
    """The "You" folder on one student's GUI, first in the panel.

    Args:
        gui: The student's ``client.gui``.
        name: The seat's name now ("" for none: a reload shows the name typed before).
        on_name: Called (on viser's thread pool) with the box's text; returns the label the teacher sees, or
            raises ``fi_core.FiError`` naming what is wrong.
    """

    def __init__(self, gui: Any, name: str, label: str, on_name: Callable[[str], str]) -> None:
        self._on_name = on_name
        self._lock = threading.RLock()  # keystrokes' callbacks may run concurrently; putting a name back re-enters
        self._accepted = name
        with gui.add_folder("You", order=-1.0):
            self.gui_name = gui.add_text("Your name", name, hint=HINT)
            self.gui_said = gui.add_markdown(_seen_as(label))
        self.gui_name.on_update(self.on_name)

    def on_name(self, _: Any) -> None:
        """The box changed: keep the name, or put the name in force back and say why."""
        with self._lock:
            text = self.gui_name.value  # as it is now: a later keystroke's callback may have run first
            if text == self._accepted:
                return
            try:
                label = self._on_name(text)
            except FiError as exc:
                self.gui_said.content = f"rejected: {exc}"
                self.gui_name.value = self._accepted  # runs this callback again: the text is the accepted one
                return
            self._accepted = text
            self.gui_said.content = _seen_as(label)


def _seen_as(label: str) -> str:
    return f"The teacher's table shows you as **{label}**."
