"""GUI handlers of the teaching and tuning panels: a control's raw value -> a command (no viser, no state).

As in :mod:`app.view.handlers`, nothing is checked here: the session validates every command (a grid of
0 cells, an unknown gain or lesson, a NaN duration) and reports a rejected one on the status line.
"""

from __future__ import annotations

from typing import Any

from app.session import teach_commands as tc
from app.session.lesson_player import LessonFrame
from app.sweep.grid import GAINS

GAIN_CHOICES: dict[str, str] = {f"{spec.label} ({name})": name for name, spec in GAINS.items()}
"""Gain dropdown label -> gain name (``app.sweep.grid.GAINS``)."""


def _number(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def filter_view(open_: bool) -> tc.SetFilterView:
    return tc.SetFilterView(open_)


def show_all_plots() -> tc.SetPlots:
    """ "Show all charts": the end of a lesson step's chart choice."""
    return tc.SetPlots(())


def start_sweep(x_label: str, y_label: str, nx: Any, ny: Any, duration: Any) -> tc.StartSweep:
    """ "Sweep" button: the gains chosen (dropdown labels), the cells per axis, the duration (0: the default)."""
    seconds = _number(duration)
    return tc.StartSweep(
        GAIN_CHOICES.get(x_label, str(x_label)),
        GAIN_CHOICES.get(y_label, str(y_label)),
        nx,
        ny,
        None if seconds == 0.0 else seconds,
    )


def cancel_sweep() -> tc.CancelSweep:
    return tc.CancelSweep()


def apply_best() -> tc.ApplySweepCell:
    return tc.ApplySweepCell(None)


def apply_cell(ix: Any, iy: Any) -> tc.ApplySweepCell:
    """ "Apply cell": the cell's column ix (x gain) and row iy (y gain), 0-based."""
    return tc.ApplySweepCell((iy, ix))


def select_lesson(lesson_id: str) -> tc.SelectLesson:
    return tc.SelectLesson(str(lesson_id), 0)


def step_lesson(frame: LessonFrame | None, delta: int) -> tc.SelectLesson | None:
    """Next (+1) / Back (-1) from the step shown; None at either end (nothing to send)."""
    if frame is None or not 0 <= frame.step + delta < frame.steps:
        return None
    return tc.SelectLesson(frame.lesson, frame.step + delta)


def set_up_lesson() -> tc.SetUpLessonStep:
    return tc.SetUpLessonStep()
