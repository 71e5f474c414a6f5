"""The teaching and tuning panels, built and refreshed together: the filter view (in the plots panel,
above the charts), the Lessons, Gain map, Ellipsoids, Singularity atlas and Record and scenarios folders (in
the controls)."""

from __future__ import annotations

from typing import Any

import viser

from app.session.frame import Frame
from app.view.atlas_panel import AtlasPanel
from app.view.bindings import Bindings
from app.view.ellipsoid_panel import EllipsoidPanel
from app.view.filter_panel import FilterPanel
from app.view.lesson_panel import LessonPanel
from app.view.record_panel import RecordPanel
from app.view.scene import COLORS
from app.view.sweep_panel import SweepPanel

ATLAS_PER_S = 0.5
"""Sustained atlas computations per browser and second (after a burst of 2)."""
FILES_PER_S = 0.2
"""Sustained recording and scenario downloads or loads per browser and second (after a burst of 2)."""


class TeachPanels:
    """The filter view now (in ``plots_container``); the folders when :meth:`add_folders` is called.

    Args:
        server: The viser server.
        bindings: The panel's bindings.
        plots_container: The plots panel's tab.
        frame: The first frame.
    """

    def __init__(self, server: viser.ViserServer, bindings: Bindings, plots_container: Any, frame: Frame) -> None:
        self._gui = server.gui
        self._server = server
        self._bindings = bindings
        self.filter = FilterPanel(server.gui, plots_container, bindings, frame)
        self.lessons: LessonPanel | None = None
        self.sweep: SweepPanel | None = None
        self.ellipsoids: EllipsoidPanel | None = None
        self.atlas: AtlasPanel | None = None
        self.record: RecordPanel | None = None
        self._frame = frame

    def add_folders(self, frame: Frame) -> None:
        """The Lessons and Gain map folders, where the controls are being built."""
        self.lessons = LessonPanel(self._gui, self._bindings, frame)
        self.sweep = SweepPanel(self._gui, self._bindings, frame)
        self.ellipsoids = EllipsoidPanel(self._gui, self._bindings, frame)
        self.atlas = AtlasPanel(self._server, self._bindings, frame, COLORS)
        self.record = RecordPanel(self._server, self._bindings.submit, lambda: self._frame, COLORS)

    def rate_limit(self, guard: Any, budget: str | None = None) -> list[Any]:
        """Per browser, the controls that start heavy work: an atlas (it holds the simulation thread ~0.1 s per
        64 x 64 cells), a recording's download, a scenario's download or load (a robot switch). Returns the
        handles limited; ``budget`` prefixes their budgets' names (``Guard.rate_limit``)."""
        limited = []
        if self.atlas is not None:
            guard.rate_limit(self.atlas.gui_compute, per_second=ATLAS_PER_S, burst=2, budget=_named(budget, "atlas"))
            limited.append(self.atlas.gui_compute)
        if self.record is not None:
            for handle, name in ((self.record.gui_stop, "stop"), (self.record.gui_save, "save"),
                                 (self.record.gui_load, "load")):  # fmt: skip
                guard.rate_limit(handle, per_second=FILES_PER_S, burst=2, budget=_named(budget, name))
                limited.append(handle)
        return limited

    def after_render(self, frame: Frame) -> None:
        """After each frame shown in the scene (the render thread): the recording's clock and plot board."""
        self._frame = frame
        if self.record is not None:
            self.record.after_render(frame)

    def refresh(self, frame: Frame) -> None:
        self.filter.refresh(frame)
        for part in (self.lessons, self.sweep, self.ellipsoids, self.atlas, self.record):
            if part is not None:
                part.refresh(frame)


def _named(budget: str | None, name: str) -> str | None:
    return None if budget is None else f"{budget}/{name}"
