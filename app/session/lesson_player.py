"""Lessons in the running demo: which step is shown, and setting up its scene through the session's commands.

The lessons come from ``app.lessons`` (the teacher's data file). A step's :class:`app.lessons.Scene` is set up
by :func:`set_up` on the runner's thread, as the same commands the panel sends (so every value is validated
the same way), starting from the robot's defaults: the steps of a lesson do not depend on each other. A
scene that needs another robot or a case study loads it in the background first (as the Robot and Target
dropdowns do) and sets up the rest once it is installed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import fi_core as fc
from app.lessons import Lesson, Scene, load_lessons
from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.arms import GHOST_METHODS
from app.session.target_source import DRAG

DEFAULT_GHOSTS = GHOST_METHODS
"""Ghosts of a scene that does not name any (the demo's start-up default)."""
_FI_DEFAULTS = ("method", "law", "modified", "gamma", "lambda_p", "lambda_o", "dls_delta", "dls_w0")
"""SimulationParams fields a scene starts from at their defaults."""


@dataclass(frozen=True)
class LessonFrame:
    """The Lesson panel's content."""

    choices: tuple[tuple[str, str], ...]
    """(id, title) of every lesson."""
    lesson: str
    """Id of the lesson shown."""
    step: int
    """0-based index of the step shown."""
    steps: int
    """Number of steps of that lesson."""
    title: str
    """The step's title."""
    text: str
    """The step's text (markdown)."""


class LessonCursor:
    """The lessons and the step shown (the first step of the first lesson at start).

    Args:
        lessons: The lessons (default :func:`app.lessons.load_lessons`, read when first needed).
    """

    def __init__(self, lessons: tuple[Lesson, ...] | None = None) -> None:
        self._lessons = lessons
        self.lesson = 0
        self.step = 0
        self._frame: LessonFrame | None = None

    @property
    def lessons(self) -> tuple[Lesson, ...]:
        if self._lessons is None:
            self._lessons = load_lessons()
        return self._lessons

    def select(self, lesson_id: Any, step: Any) -> None:
        """Show a step.

        Raises:
            InvalidParameterError: unknown lesson id, or a step index outside the lesson.
        """
        ids = [lesson.id for lesson in self.lessons]
        if lesson_id not in ids:
            raise fc.InvalidParameterError("lesson", lesson_id, "one of " + ", ".join(map(repr, ids)))
        index = ids.index(lesson_id)
        n = len(self.lessons[index].steps)
        if isinstance(step, bool) or not isinstance(step, int) or not 0 <= step < n:
            raise fc.InvalidParameterError("lesson step", step, f"an integer in [0, {n - 1}] ({lesson_id!r})")
        self.lesson, self.step, self._frame = index, step, None

    @property
    def scene(self) -> Scene:
        return self.lessons[self.lesson].steps[self.step].scene

    @property
    def frame(self) -> LessonFrame:
        if self._frame is None:
            lesson = self.lessons[self.lesson]
            step = lesson.steps[self.step]
            choices = tuple((x.id, x.title) for x in self.lessons)
            self._frame = LessonFrame(choices, lesson.id, self.step, len(lesson.steps), step.title, step.text)
        return self._frame


Apply = Callable[[Any, Any], None]
"""``apply(session, command)``: :func:`app.session.command_table.apply`'s handler call, raising on a bad value."""


def set_up(s: Any, scene: Scene, apply: Apply) -> None:
    """Set a scene up on the session: load its robot or case first if needed, then everything else.

    Args:
        s: The :class:`app.session.session.Session`.
        scene: The step's scene.
        apply: Applies one command to the session (raises ``FiError`` on a bad value).
    """
    if scene.case is not None:
        apply(s, cmd.LoadCase(scene.case))
        after_load(s, lambda: _rest(s, scene, apply, case=True))
        return
    label = _robot_label(s, scene.robot)
    if label != s.robot_label or s.case.setup is not None:
        apply(s, cmd.SwitchRobot(label))
        if s.pending:
            after_load(s, lambda: _rest(s, scene, apply, case=False))
            return
    _rest(s, scene, apply, case=False)


def _robot_label(s: Any, robot: str | None) -> str:
    if robot is None:
        return s.robot_label
    return next((label for label, source in s.robot_choices.items() if tuple(source) == (robot, None)), robot)


def after_load(s: Any, after: Callable[[], None]) -> None:
    """Run ``after`` once the background load just requested is installed (if it is)."""
    for number, install in list(s.pending.items()):

        def chained(result: Any, install=install) -> None:
            install(result)
            after()

        s.pending[number] = chained


def _rest(s: Any, scene: Scene, apply: Apply, case: bool) -> None:
    """Everything but the robot and the case: defaults first, then the scene's values."""
    gains = dict(scene.gains)
    if not case:
        defaults = fc.SimulationParams()
        planar = bool(getattr(s.model, "planar_axes", None))
        task = scene.task or ("position" if planar else "pose")
        changes = {name: getattr(defaults, name) for name in _FI_DEFAULTS}
        apply(s, cmd.UpdateParams(tuple({**changes, "task": task}.items())))
        for i in range(s.chain.n_dof):
            apply(s, cmd.SetJointLock(i, False))
        apply(s, cmd.UpdateObstacle(enabled=False, alpha=1.0))
        apply(s, cmd.ApplyPreset(_preset(scene.preset)))
        apply(s, cmd.SetTargetSource(scene.target or DRAG))
        apply(s, cmd.SetTrajectorySpeed(gains.pop("speed", 1.0)))
    elif "speed" in gains:
        apply(s, cmd.SetTrajectorySpeed(gains.pop("speed")))
    if scene.task is not None and case:
        apply(s, cmd.UpdateParams.of(task=scene.task))
    if scene.method is not None:
        apply(s, cmd.UpdateParams.of(method=scene.method, law="composite"))
    if scene.obstacle is not None:
        apply(s, cmd.UpdateObstacle(enabled=scene.obstacle))
    if "alpha_f" in gains:
        apply(s, cmd.UpdateObstacle(alpha=gains.pop("alpha_f")))
    if gains:
        apply(s, cmd.UpdateParams(tuple(gains.items())))
    ghosts = DEFAULT_GHOSTS if scene.ghosts is None else scene.ghosts
    for ghost in GHOST_METHODS:
        apply(s, cmd.SetGhost(ghost, ghost in ghosts))
    apply(s, tc.SetPlots(tuple(scene.plots)))
    apply(s, tc.SetFilterView(scene.filter_view))
    apply(s, tc.SetEllipsoids(open=scene.ellipsoids))


def _preset(name: str | None) -> str:
    # The lessons say "default" (the Preset dropdown's name); the session also calls it "home".
    return "home" if name in (None, "default") else name
