"""Commands of the teaching and tuning tools: the filter view, the plots shown, the gain map, lessons.

Like :mod:`app.session.commands`, each is a frozen value (plain numbers, strings, tuples; SI units) that the
runner applies between two steps (:mod:`app.session.teach_dispatch` says what each does), and applying one
twice is applying it once.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SetFilterView:
    """Open or close the filter view (its numbers are computed only while it is open)."""

    open: bool


@dataclass(frozen=True)
class StartIntro:
    """The first screen: the target plays the line through the singularity under a caption, until the user's
    first command (sent by the server at start-up, never by a browser)."""


@dataclass(frozen=True)
class SetPlots:
    """Which charts the plots panel shows: names of ``app.lessons.lesson.PLOTS``; empty: all of them."""

    names: tuple[str, ...] = ()


@dataclass(frozen=True)
class StartSweep:
    """Run the gain map of the current scenario in a worker process (one sweep at a time)."""

    x: str = "gamma"
    """Gain along the x axis (``app.sweep.grid.GAINS``)."""
    y: str = "lambda_p"
    nx: int = 12
    """Values along x, 1 to 64."""
    ny: int = 12
    duration: float | None = None
    """Simulated seconds (None: one period of the trajectory, 5 s towards a static target, at most 20 s)."""


@dataclass(frozen=True)
class CancelSweep:
    """Stop the running sweep (nothing happens when none runs)."""


@dataclass(frozen=True)
class ApplySweepCell:
    """Set the gains of a cell of the last gain map: ``(iy, ix)``, or the best cell by its score when None."""

    cell: tuple[int, int] | None = None


@dataclass(frozen=True)
class SelectLesson:
    """Show a lesson's step (0-based) in the Lesson panel; nothing in the scene changes."""

    lesson: str
    """The lesson's id (``app.lessons``)."""
    step: int = 0


@dataclass(frozen=True)
class SetUpLessonStep:
    """Apply the scene of the step shown (robot, preset, target or case, method, ghosts, task, gains, obstacle,
    plots, filter view), starting from the robot's defaults."""


@dataclass(frozen=True)
class SetEllipsoids:
    """Per-method ellipsoids: on/off, "velocity"/"force", "linear"/"angular" rows (None: unchanged)."""

    open: bool | None = None
    kind: str | None = None
    part: str | None = None


@dataclass(frozen=True)
class ComputeAtlas:
    """The singularity atlas of the main arm now over two joints (0-based), ``nx`` x ``ny`` cells."""

    joints: tuple[int, int] = (1, 2)
    nx: int = 64
    ny: int = 64


@dataclass(frozen=True)
class MoveToAtlasCell:
    """Every arm (and the target) to the configuration of cell ``(iy, ix)`` of the atlas in force."""

    cell: tuple[int, int]


@dataclass(frozen=True)
class SetArmConfiguration:
    """Every arm to joint positions ``q`` (rad; m for a prismatic joint), Θ = 0, the target on the end-effector."""

    q: tuple[float, ...]


@dataclass(frozen=True)
class LoadScenario:
    """Set up a scenario file's content (``app.session.scenario_file``): its robot, task, gains, pose, target..."""

    content: bytes
