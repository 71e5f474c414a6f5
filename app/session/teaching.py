"""The session's teaching and tuning state, in one place: the filter view, the plots shown, the
gain map and the lesson shown.

:class:`Teaching` is held by the :class:`app.session.session.Session` (``session.teaching``), changed only by
the commands of :mod:`app.session.teach_commands` (applied by :mod:`app.session.teach_dispatch`), updated by
the runner after each batch of steps (:meth:`Teaching.update`, against the runner's clock) and read into
every :class:`app.session.frame.Frame`.
"""

from __future__ import annotations

from app.session.atlas_watch import AtlasWatch
from app.session.ellipsoid_watch import EllipsoidWatch
from app.session.filter_watch import FilterWatch
from app.session.lesson_player import LessonCursor
from app.session.sweep_runner import SweepRunner


class Teaching:
    """The filter view, the plots shown, the gain map and the lesson cursor of one session."""

    def __init__(self, sweep_cluster=None) -> None:
        self.filter = FilterWatch()
        self.sweeps = SweepRunner(cluster=sweep_cluster)
        """The gain map; ``sweep_cluster`` (an ``app.sweep.cluster.ClusterSpec`` or None) is where it runs."""
        self.plots: tuple[str, ...] = ()
        """Names of ``app.lessons.lesson.PLOTS`` the plots panel shows; empty: all."""
        self.lessons = LessonCursor()
        self.ellipsoids = EllipsoidWatch()
        """The per-method ellipsoids."""
        self.atlas = AtlasWatch()
        """The singularity atlas."""
        self.intro = False
        """True from start-up until the user's first command: the first screen plays the line through the
        singularity under a caption that says what to watch (issue 22, item 4)."""

    def begin_intro(self) -> None:
        """The first screen's caption is shown (the caller has started the line through the singularity)."""
        self.intro = True

    def end_intro(self) -> None:
        """The user took over: the caption goes (what plays keeps playing until the user changes it)."""
        self.intro = False

    def choose_plots(self, names: tuple[str, ...]) -> None:
        """Show only these charts (names of ``app.lessons.lesson.PLOTS``, checked by the caller); () shows all.

        A lesson step's choice lasts while its scene does: the session shows every chart again when a robot is
        installed, a case starts or is left, and on Restore defaults (the step's own set-up chooses again after).
        """
        self.plots = tuple(dict.fromkeys(names))

    def update(self, session, now: float) -> None:
        """After a batch of steps: the filter view's analysis and the sweep's progress, each at most 10 Hz."""
        self.filter.update(session, now)
        self.ellipsoids.update(session, now)
        self.atlas.forget_other_robots(session.model_version)
        self.sweeps.poll(now)

    def close(self) -> None:
        """Stop the sweep's worker, if any."""
        self.sweeps.close()
