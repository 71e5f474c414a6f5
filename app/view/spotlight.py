"""The teacher's spotlight (``fi-demo --classroom``): one student's arm, drawn as a grey ghost on every page.

The classroom says whose arm is in the spotlight (``source``: that seat's latest frame and its student's
label, or None) and which pages there are (``pages``: browser id -> its :class:`app.view.client_view.ClientView`).
:class:`Spotlight` draws it on each page, ``RATE`` times a second on its own thread (the student's arm moves
whether or not the viewer's own arm does), with a label above it: "Spotlight: <name>". A page whose browser
left is forgotten; a page that joins during a spotlight gets it at the next tick. Nothing non-finite is sent.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from app.session.frame import Frame
from app.view.robot_view import RobotView

logger = logging.getLogger(__name__)

COLOR = (0x6C, 0x75, 0x7D)
"""The spotlight's grey: apart from the main arm's blue and the ghosts' teal, orange and red."""
RATE = 20.0
"""Draws a second, Hz (a pose only goes out when it moved)."""
ROOT = "/spotlight"

Source = Callable[[], "tuple[Frame, str] | None"]
Pages = Callable[[], "dict[int, Any]"]


class SpotlightView:
    """The spotlight on one page.

    Args:
        page: The page's server-like view (``scene`` of one browser).
    """

    def __init__(self, page: Any) -> None:
        self.page = page
        self.model: Any = None
        self.robot: RobotView | None = None
        self.label: Any = None
        self.text = ""

    def show(self, frame: Frame, label: str) -> None:
        """Pose the spotlit arm at the frame's main-arm q, with its label (its meshes sent once per robot)."""
        q = np.asarray(frame.arms["main"].q, dtype=float)
        if not np.all(np.isfinite(q)):
            return
        model, robot = frame.robot.model, self.robot
        if robot is None or model is not self.model:
            self.hide()
            robot = self.robot = RobotView(self.page, model, ROOT, COLOR)
            robot.fade(np.inf)  # a ghost starts hidden until it parts from its main arm: this one has none
            reach = frame.robot.geometry.reach
            self.label = self.page.scene.add_label(f"{ROOT}/label", "", position=(0.0, 0.0, 1.15 * reach))
            self.model, self.text = model, ""
        robot.update(q)
        text = f"Spotlight: {label}"
        if text != self.text:
            self.label.text = text
            self.text = text

    def hide(self) -> None:
        """Take the spotlight off this page."""
        if self.robot is not None:
            self.robot.remove()
        self.model = self.robot = self.label = None
        self.text = ""


class Spotlight:
    """Draws the spotlit arm on every page (module docstring).

    Args:
        source: The spotlit seat's latest frame and label, or None for no spotlight.
        pages: Browser id -> its page, now.
    """

    def __init__(self, source: Source, pages: Pages) -> None:
        self._source = source
        self._pages = pages
        self._views: dict[int, SpotlightView] = {}
        self._lock = threading.Lock()  # draw() runs on the thread, and from a test or a click
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def draw(self) -> int:
        """Show the spotlight as it is now on every page (or take it off); returns the pages it is on."""
        with self._lock:
            source = self._source()
            pages = self._pages()
            for cid in list(self._views):
                if cid not in pages:
                    del self._views[cid]  # the browser left: nothing to take off
                elif source is None:
                    self._views.pop(cid).hide()
            if source is None:
                return 0
            for cid, page in pages.items():
                self._views.setdefault(cid, SpotlightView(page)).show(*source)
            return len(pages)

    def _loop(self) -> None:
        while not self._stop.wait(1.0 / RATE):
            try:
                self.draw()
            except Exception:  # one page's failure must not end the spotlight for the class
                logger.exception("classroom: could not draw the spotlight")

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="fi-demo-spotlight", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
