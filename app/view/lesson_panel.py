"""The "Lessons" folder: pick a lesson, read its step, set the step's scene up, Next / Back.

The step shown is session state (every browser of a lecture sees the same step); the texts are the
teacher's file (``app/lessons/lessons.toml``). *Set up* applies the step's scene through the session's
commands (robot, preset, target or case, method, ghosts, task, gains, obstacle, plots and the filter view).
It reads nothing but frames.
"""

from __future__ import annotations

from typing import Any

import viser

from app.session.frame import Frame
from app.view import teach_handlers as th
from app.view.bindings import Bindings


def step_text(frame: Frame) -> str:
    """The step's markdown: "Step k / n: title", then its text."""
    lesson = frame.lesson
    if lesson is None:
        return ""
    return f"**Step {lesson.step + 1} / {lesson.steps}: {lesson.title}**\n\n{lesson.text}"


class LessonPanel:
    """The Lessons folder: the lesson menu, the step's text, and Set up / Back / Next.

    Args:
        gui: ``server.gui``.
        bindings: The panel's bindings.
        frame: The first frame (its ``lesson`` is the step shown first).
    """

    def __init__(self, gui: viser.GuiApi, bindings: Bindings, frame: Frame) -> None:
        self._bindings = bindings
        self._last = frame
        lesson = frame.lesson
        choices = dict(lesson.choices) if lesson is not None else {"": ""}
        self._ids = {title: lesson_id for lesson_id, title in choices.items()}
        with gui.add_folder("Lessons", expand_by_default=False):
            self.gui_lesson = bindings.bind(
                gui.add_dropdown("Lesson", tuple(self._ids), initial_value=_title(frame)),
                lambda title: th.select_lesson(self._ids.get(title, title)),
                _title,
            )
            self.gui_text = gui.add_markdown(step_text(frame))
            self.gui_set_up = bindings.bind_button(
                gui.add_button("Set up this step", icon=viser.Icon.PLAYER_PLAY, hint="robot, pose, target, gains..."),
                th.set_up_lesson,
            )
            self.gui_back = gui.add_button("Back", icon=viser.Icon.ARROW_LEFT)
            self.gui_back.on_click(lambda _: self.on_step(-1))
            self.gui_next = gui.add_button("Next", icon=viser.Icon.ARROW_RIGHT)
            self.gui_next.on_click(lambda _: self.on_step(+1))
        self._text = step_text(frame)

    def on_step(self, delta: int) -> Any:
        """Back (-1) / Next (+1): the neighbouring step of the one the latest frame shows (nothing at the ends)."""
        command = th.step_lesson(self._last.lesson, delta)
        return None if command is None else self._bindings.submit(command)

    def refresh(self, frame: Frame) -> None:
        self._last = frame
        text = step_text(frame)
        if text != self._text:
            self.gui_text.content = text
            self._text = text
        busy = frame.loading is not None  # a step's robot or case is loading: the button says so
        label = "Setting up… (loading)" if busy else "Set up this step"
        if self.gui_set_up.label != label:
            self.gui_set_up.label = label
            self.gui_set_up.disabled = busy
        lesson = frame.lesson
        if lesson is not None:
            for handle, disabled in (
                (self.gui_back, lesson.step == 0),
                (self.gui_next, lesson.step + 1 >= lesson.steps),
            ):
                if handle.disabled != disabled:  # only changes go to the browsers
                    handle.disabled = disabled


def _title(frame: Frame) -> str | None:
    lesson = frame.lesson
    if lesson is None:
        return None
    return dict(lesson.choices).get(lesson.lesson)
