"""The teacher's folder (``fi-demo --classroom``, the page opened with the teacher's link): the class table,
"Send my setup to everyone" and the spotlight.

A thin view: :mod:`app.session.class_table` makes the table's text, ``app.classroom`` refreshes it (and the
spotlight's choices) once a second and carries out the push and the spotlight
(:mod:`app.view.spotlight` draws it); this folder only shows the text and reports the clicks.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import viser

from fi_core import FiError

INTRO = (
    "**Teacher.** Every student has a session of their own. *Send my setup to everyone* gives each of them "
    "your robot, case or trajectory, task, gains, ghosts, pose, target, obstacle and joint limits (what *Save "
    "scenario* saves) and your lesson step; they keep working in their own session afterwards. *Spotlight* shows "
    "one student's arm, in grey, on every page."
)

NOTHING_SENT = "_Nothing sent yet._"
NOBODY = "nobody"
"""The spotlight's first choice: no student's arm shown."""
TABLE_PENDING = "_The class table appears here._"


class TeacherPanel:
    """The Teacher folder on one browser's GUI.

    Args:
        gui: The teacher's ``client.gui``.
        on_push: Called (on viser's thread pool) when the teacher clicks "Send my setup to everyone"; returns
            what was done.
        on_spotlight: Called with the seat number chosen under "Spotlight" (None: nobody); returns what was
            done.
    """

    def __init__(self, gui: Any, on_push: Callable[[], str], on_spotlight: Callable[[int | None], str]) -> None:
        self._on_push = on_push
        self._on_spotlight = on_spotlight
        self._lock = threading.RLock()  # writing the dropdown runs its callback on this thread
        self._shown = ""
        self._choices: dict[str, int | None] = {NOBODY: None}
        self._spotlit = NOBODY
        """The spotlight's choice as this panel last knew it (written by the teacher or by :meth:`show`)."""
        self._writing = False
        with gui.add_folder("Teacher", order=-1.0, expand_by_default=True):
            gui.add_markdown(INTRO)
            self.gui_push = gui.add_button("Send my setup to everyone", icon=viser.Icon.SEND)
            self.gui_push.on_click(self.on_push)
            self.gui_spotlight = gui.add_dropdown(
                "Spotlight", (NOBODY,), hint="Show this student's arm, in grey, on every page of the class."
            )
            self.gui_spotlight.on_update(self.on_spotlight)
            self.gui_result = gui.add_markdown(NOTHING_SENT)
            self.gui_table = gui.add_markdown(TABLE_PENDING)

    def on_push(self, _: Any) -> None:
        """The click: the push, then what it did, under the button."""
        self.gui_result.content = self._on_push()

    def on_spotlight(self, _: Any) -> None:
        """A student chosen under "Spotlight" (or nobody): the spotlight, then what it did."""
        with self._lock:
            if self._writing:
                return
            choice = self.gui_spotlight.value
            if choice == self._spotlit or choice not in self._choices:
                return
            self._spotlit = choice
            try:
                self.gui_result.content = self._on_spotlight(self._choices[choice])
            except FiError as exc:  # the student left between the table's refresh and the choice
                self.gui_result.content = f"rejected: {exc}"

    def show(self, table: str, students: list[tuple[int, str]], spotlit: int | None) -> None:
        """Show the class table's text and the spotlight's choices (``(seat number, label)`` per student) and
        state; each widget is written only when its value changed."""
        with self._lock:
            if table != self._shown:
                self._shown = table
                self.gui_table.content = table
            choices: dict[str, int | None] = {NOBODY: None} | {choice(n, label): n for n, label in students}
            wanted = next((c for c, n in choices.items() if n == spotlit), NOBODY)
            self._writing = True  # the classroom changed these, not the teacher: no callback
            try:
                if list(choices) != list(self._choices):
                    self._choices = choices
                    self.gui_spotlight.options = tuple(choices)
                if wanted != self._spotlit:  # not the widget's value: a browser's choice may not be handled yet
                    self._spotlit = wanted
                    self.gui_spotlight.value = wanted
            finally:
                self._writing = False


def choice(number: int, label: str) -> str:
    """A student as the spotlight's dropdown lists them: "3. Alice", "4. student 4"."""
    return f"{number}. {label}"
