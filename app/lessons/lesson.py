"""Lessons: short guided tours through the demo, read from one data file a teacher can edit.

The texts and scenes live in ``lessons.toml`` beside this module (its header documents every key). This
module only reads and checks that file into frozen dataclasses; applying a step's :class:`Scene` to the
running demo is the session's job. Like the session layer, it imports no viser.

A malformed file raises :class:`LessonError` naming the lesson, the step and the offending key, with the
valid choices, so a teacher's typo is found when the demo starts, not in front of the class.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fi_core import FiError

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

LESSONS_FILE = Path(__file__).with_name("lessons.toml")
"""The bundled lessons."""

METHODS = ("fi", "dls", "pinv", "transpose")
GHOSTS = ("fi", "dls", "pinv")
"""The comparison arms the demo has (``app.session.arms.GHOST_METHODS``)."""
TASKS = ("position", "pose")
PLOTS = ("error", "orientation", "speed", "manipulability", "sigma")
GAINS = {
    # name: (lower, upper) accepted in a lesson, in the units of fi_core.SimulationParams
    "gamma": (1e-6, 1e12),
    "lambda_p": (1e-6, 1e4),
    "lambda_o": (1e-6, 1e4),
    "dls_delta": (0.0, 1e6),
    "dls_w0": (0.0, 1e6),
    "alpha_f": (0.0, 1e3),
    "speed": (0.05, 10.0),
}
_TEXT_KEYS = ("robot", "preset", "target", "case", "method", "task")
_SCENE_KEYS = (*_TEXT_KEYS, "ghosts", "obstacle", "filter_view", "ellipsoids", "plots", *GAINS)


class LessonError(FiError, ValueError):
    """The lessons file is malformed; the message names the lesson, step and key."""


@dataclass(frozen=True)
class Scene:
    """What a step's "Set up" button sets; None (or empty) means "the robot's default"."""

    robot: str | None = None
    """Bundled robot name, e.g. "ur5"."""
    preset: str | None = None
    """Start configuration of that robot ("default", "shoulder singular", ...)."""
    target: str | None = None
    """Target source: "drag" or a trajectory name."""
    case: str | None = None
    """A paper case study ("case1".."case4"); excludes robot, preset and target."""
    method: str | None = None
    """Main arm's method, one of ``METHODS``."""
    task: str | None = None
    """"position" or "pose"."""
    ghosts: tuple[str, ...] | None = None
    """Comparison arms (methods other than the main one); None keeps the default ghosts."""
    obstacle: bool | None = None
    """Obstacle on/off."""
    filter_view: bool = False
    """Open the filter view."""
    ellipsoids: bool = False
    """Draw the per-method ellipsoids."""
    plots: tuple[str, ...] = ()
    """Plots to show (``PLOTS``); empty: all that apply."""
    gains: Mapping[str, float] = field(default_factory=dict)
    """Gains and the trajectory speed by name (keys of ``GAINS``), SI units."""


@dataclass(frozen=True)
class LessonStep:
    """One page of a lesson."""

    title: str
    text: str
    """A few sentences: what the paper says, what to do, what to watch."""
    scene: Scene


@dataclass(frozen=True)
class Lesson:
    """A guided sequence of steps."""

    id: str
    title: str
    steps: tuple[LessonStep, ...]


def load_lessons(path: str | Path | None = None) -> tuple[Lesson, ...]:
    """Read and check a lessons file (default: the bundled ``lessons.toml``).

    Raises:
        LessonError: unreadable file, bad TOML, missing or unknown keys, wrong types, values out of range.
    """
    path = LESSONS_FILE if path is None else Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise LessonError(f"lessons file {str(path)!r}: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise LessonError(f"lessons file {str(path)!r} is not valid TOML: {exc}") from None
    return parse_lessons(data)


def parse_lessons(data: Mapping[str, Any]) -> tuple[Lesson, ...]:
    """Check the parsed TOML of a lessons file (``{"lesson": [...]}``) and build the lessons."""
    raw = data.get("lesson")
    if not isinstance(raw, list) or not raw:
        raise LessonError("lessons file: expected at least one [[lesson]] table")
    lessons = tuple(_lesson(i, entry) for i, entry in enumerate(raw))
    ids = [lesson.id for lesson in lessons]
    for lesson_id in ids:
        if ids.count(lesson_id) > 1:
            raise LessonError(f"lesson id {lesson_id!r} is used twice; ids must be unique")
    return lessons


def check_choices(
    lessons: Iterable[Lesson],
    *,
    robots: Mapping[str, Iterable[str]],
    targets: Iterable[str],
    cases: Iterable[str],
) -> None:
    """Check the names a scene refers to against what the demo offers.

    Args:
        lessons: From :func:`load_lessons`.
        robots: Robot name -> its preset names.
        targets: Target source names ("drag" and the trajectories).
        cases: Case study names.

    Raises:
        LessonError: naming the step, the key, the value and the valid choices.
    """
    targets, cases = tuple(targets), tuple(cases)
    for lesson in lessons:
        for n, step in enumerate(lesson.steps, start=1):
            where = f"lesson {lesson.id!r} step {n}"
            scene = step.scene
            _choice(where, "robot", scene.robot, tuple(robots))
            if scene.robot is not None:
                _choice(where, "preset", scene.preset, tuple(robots[scene.robot]))
            _choice(where, "target", scene.target, targets)
            _choice(where, "case", scene.case, cases)


def _choice(where: str, key: str, value: str | None, valid: tuple[str, ...]) -> None:
    if value is not None and value not in valid:
        raise LessonError(f"{where}: {key} = {value!r} is not one of {', '.join(map(repr, valid))}")


def _lesson(index: int, entry: Any) -> Lesson:
    where = f"lesson {index + 1}"
    if not isinstance(entry, dict):
        raise LessonError(f"{where}: expected a table")
    _keys(where, entry, ("id", "title", "step"))
    lesson_id = _text(where, entry, "id")
    where = f"lesson {lesson_id!r}"
    title = _text(where, entry, "title")
    steps = entry.get("step")
    if not isinstance(steps, list) or not steps:
        raise LessonError(f"{where}: expected at least one [[lesson.step]]")
    return Lesson(lesson_id, title, tuple(_step(f"{where} step {n}", s) for n, s in enumerate(steps, start=1)))


def _step(where: str, entry: Any) -> LessonStep:
    if not isinstance(entry, dict):
        raise LessonError(f"{where}: expected a table")
    _keys(where, entry, ("title", "text", "scene"))
    scene = entry.get("scene", {})
    if not isinstance(scene, dict):
        raise LessonError(f"{where}: scene must be a table")
    text = " ".join(_text(where, entry, "text").split())  # the file wraps lines; the panel reflows them
    return LessonStep(_text(where, entry, "title"), text, _scene(where, scene))


def _scene(where: str, raw: dict[str, Any]) -> Scene:
    _keys(where + " scene", raw, _SCENE_KEYS)
    texts = {key: _text(where, raw, key) if key in raw else None for key in _TEXT_KEYS}
    if texts["case"] is not None and any(texts[k] is not None for k in ("robot", "preset", "target")):
        raise LessonError(f"{where}: a scene with case = {texts['case']!r} takes no robot, preset or target")
    if texts["preset"] is not None and texts["robot"] is None:
        raise LessonError(f"{where}: preset = {texts['preset']!r} needs a robot")
    if texts["method"] is not None and texts["method"] not in METHODS:
        raise LessonError(f"{where}: method = {texts['method']!r} is not one of {', '.join(METHODS)}")
    if texts["task"] is not None and texts["task"] not in TASKS:
        raise LessonError(f"{where}: task = {texts['task']!r} is not one of {', '.join(TASKS)}")
    ghosts = _names(where, raw, "ghosts", GHOSTS) if "ghosts" in raw else None
    if ghosts is not None and (texts["method"] or "fi") in ghosts:
        raise LessonError(f"{where}: ghosts {list(ghosts)} include the main method {texts['method'] or 'fi'!r}")
    gains = {key: _number(where, raw, key, *GAINS[key]) for key in GAINS if key in raw}
    return Scene(
        **texts,
        ghosts=ghosts,
        obstacle=_flag(where, raw, "obstacle") if "obstacle" in raw else None,
        filter_view=_flag(where, raw, "filter_view") if "filter_view" in raw else False,
        ellipsoids=_flag(where, raw, "ellipsoids") if "ellipsoids" in raw else False,
        plots=_names(where, raw, "plots", PLOTS) if "plots" in raw else (),
        gains=gains,
    )


def _keys(where: str, entry: dict[str, Any], valid: tuple[str, ...]) -> None:
    for key in entry:
        if key not in valid:
            raise LessonError(f"{where}: unknown key {key!r}; valid keys: {', '.join(valid)}")


def _text(where: str, entry: dict[str, Any], key: str) -> str:
    value = entry.get(key)
    if not isinstance(value, str) or not value.strip():
        raise LessonError(f"{where}: {key} must be a non-empty string, not {value!r}")
    return value.strip()


def _flag(where: str, entry: dict[str, Any], key: str) -> bool:
    value = entry[key]
    if not isinstance(value, bool):
        raise LessonError(f"{where}: {key} must be true or false, not {value!r}")
    return value


def _number(where: str, entry: dict[str, Any], key: str, low: float, high: float) -> float:
    value = entry[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise LessonError(f"{where}: {key} must be a finite number, not {value!r}")
    if not low <= value <= high:
        raise LessonError(f"{where}: {key} = {value!r} is outside [{low:g}, {high:g}]")
    return float(value)


def _names(where: str, entry: dict[str, Any], key: str, valid: tuple[str, ...]) -> tuple[str, ...]:
    value = entry[key]
    if not isinstance(value, list) or any(item not in valid for item in value):
        raise LessonError(f"{where}: {key} = {value!r} must be a list of {', '.join(map(repr, valid))}")
    if len(set(value)) != len(value):
        raise LessonError(f"{where}: {key} = {value!r} lists a name twice")
    return tuple(value)
