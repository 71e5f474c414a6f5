"""The running demo: a viser server, the simulation thread, the scene, the panel, and the render loop.

``Demo`` wires the session layer (:mod:`app.session`: the runner thread, 1 kHz, the only writer of
simulation state) to the view (:mod:`app.view`: scene, panel, plots, which read nothing but frames and
send nothing but commands), and runs a render thread that shows the latest frame in the scene at up to
``RENDER_HZ`` (fewer with many browsers or while the simulation is behind: :func:`render_hz`) and refreshes
the panel and plots at ``PANEL_HZ``. Browsers can connect and leave at any
time: they all see the one shared scene.

While no browser is connected the demo idles: the runner steps nothing and the render thread draws nothing
(each wakes up twice a second, and at once on a connection), whatever plays; the session clock stands still,
so a browser that connects sees the run resume where it stopped (time never jumps). ``pause_unwatched=False``
keeps it running (tests of the threads).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Mapping

import viser

from app.guard import Guard
from app.session.commands import SetIdle
from app.session.runner import Runner
from app.view.panel import Panel
from app.view.scene import Scene

logger = logging.getLogger(__name__)

RENDER_HZ = 60.0
SLOW_RENDER_HZ = 20.0
"""Render rate while the simulation falls behind real time: the view gives way to the simulation."""
CLIENT_FRAMES_PER_S = 1500.0
"""Frames per second sent over all browsers together: with many browsers each gets fewer (benchmarks/load.py:
the sends share the interpreter with the 1 kHz simulation, so past ~25 browsers they are slowed, not it)."""
BEHIND_CLIENT_FRAMES_PER_S = 500.0
"""The same budget while the simulation is behind real time (50 browsers: 10 Hz each)."""
MIN_RENDER_HZ = 10.0
"""The render rate never drops below this, whatever the load."""
PANEL_HZ = 4.0
CHASE_SECONDS = 0.012
"""After a command that follows a pause, every frame of the next 12 ms of simulated time (three of the runner's
4 ms batches) is shown at once, not at the next 1/60 s: a drag's first millimetre reaches the page sooner."""
IDLE_PERIOD = 0.5
"""Seconds between two looks of the render thread while nobody is connected."""
ROBOT_SWITCHES_PER_S = 0.5
"""Sustained robot switches per browser and second (after a burst of 3): each one loads a model."""
EXPORTS_PER_S = 0.2
"""Sustained CSV exports per browser and second (after a burst of 2): each one serialises the whole run."""


def render_hz(clients: int, behind: bool) -> float:
    """Scene updates per second for ``clients`` browsers, while the simulation is ``behind`` real time or not.

    ``RENDER_HZ`` for up to ``CLIENT_FRAMES_PER_S / RENDER_HZ`` browsers (25), then fewer so that the frames
    sent over all browsers stay within ``CLIENT_FRAMES_PER_S`` (50 browsers: 30 Hz), never below
    ``MIN_RENDER_HZ``; while behind, at most ``SLOW_RENDER_HZ`` and within ``BEHIND_CLIENT_FRAMES_PER_S``.
    """
    cap, budget = (SLOW_RENDER_HZ, BEHIND_CLIENT_FRAMES_PER_S) if behind else (RENDER_HZ, CLIENT_FRAMES_PER_S)
    return max(MIN_RENDER_HZ, min(cap, budget / max(1, clients)))


class Demo:
    """Wire a runner to a viser server.

    Args:
        server: The viser server (its scene and GUI are taken over).
        runner: The simulation (not started yet).
        robot_choices: Robot dropdown label -> (name or URDF path, ee_link or None), the robots known at
            start-up (default: the runner's).
        pause_unwatched: Idle (no stepping, no drawing) while no browser is connected.
        guard: The server's websocket guard (:func:`app.guard.install_guard`), if any: it rate-limits, per
            browser, the controls that start heavy work (robot switches, CSV exports).
        owns_runner: :meth:`start` and :meth:`stop` start and stop the runner too; False for a classroom
            seat's view (``app.classroom``), which comes and goes with its browser while the seat's runner
            waits for it.
        budget: The name under which the guard keeps those rate limits' budgets (a classroom seat's token: a
            reload's new widgets find what the old ones spent); None: each widget's own.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        runner: Runner,
        robot_choices: Mapping[str, tuple[str, str | None]] | None = None,
        pause_unwatched: bool = True,
        guard: Guard | None = None,
        owns_runner: bool = True,
        budget: str | None = None,
    ) -> None:
        self.server = server
        self.owns_runner = bool(owns_runner)
        self.guard = guard
        self.runner = runner
        self.pause_unwatched = bool(pause_unwatched)
        self._clients_lock = threading.Lock()
        self._clients: set[int] = set(server.get_clients())
        if robot_choices is not None:
            runner.set_robot_choices(robot_choices)
        frame = runner.frame
        self.scene = Scene(server, runner.submit)
        self.scene.render(frame)
        self.gui = Panel(server, runner.submit, self.scene, frame)
        self._limited: list[object] = []
        if guard is not None:
            # A robot switch loads a URDF and its meshes; an export writes the whole run: a client flooding
            # either would slow everyone. A person never clicks these faster.
            robot, export = (None, None) if budget is None else (f"{budget}/robot", f"{budget}/export")
            guard.rate_limit(self.gui.gui_robot, per_second=ROBOT_SWITCHES_PER_S, burst=3, budget=robot)
            guard.rate_limit(self.gui.gui_export, per_second=EXPORTS_PER_S, burst=2, budget=export)
            self._limited = [self.gui.gui_robot, self.gui.gui_export]
            self._limited += self.gui.teach.rate_limit(guard, budget)  # the atlas, recordings and scenarios
        self._stop = threading.Event()
        self._connected = threading.Event()
        """Set when a browser connects: the idle render thread starts drawing at once, not at its next look."""
        self._thread: threading.Thread | None = None
        self._last_seq = frame.seq
        self._last_panel = 0.0
        self._chased: tuple[int, float] = (0, -1.0)
        """(ticket, simulated time) of the last command shown: every frame up to that time is shown at once."""
        self._last_command = 0.0
        self._failure: str | None = None
        self.failures = 0
        """Frames the view failed to show (each distinct failure is logged once)."""
        server.on_client_connect(self.on_client_connect)
        server.on_client_disconnect(self.on_client_disconnect)
        self._watched_changed()

    # ------------------------------------------------------------------ who is watching
    @property
    def watched(self) -> bool:
        """True while at least one browser is connected (or the demo never idles)."""
        return self._watchers() > 0 or not self.pause_unwatched

    def _watchers(self) -> int:
        with self._clients_lock:
            return len(self._clients)

    def on_client_connect(self, client: viser.ClientHandle) -> None:
        with self._clients_lock:
            self._clients.add(client.client_id)
        self._watched_changed()
        self._connected.set()

    def on_client_disconnect(self, client: viser.ClientHandle) -> None:
        with self._clients_lock:
            self._clients.discard(client.client_id)
        self._watched_changed()

    def _watched_changed(self) -> None:
        """The runner idles while nobody watches (its clock stands still), and resumes on a connection."""
        self.runner.submit(SetIdle(not self.watched))

    def render_once(self, panel: bool = True) -> None:
        """Show the runner's latest frame now (the render loop's body; tests call it directly).

        A frame the view fails to show is skipped and the failure logged once (not at every frame); the
        scene is rebuilt from the next frame, so one bad frame cannot freeze the view.
        """
        frame = self.runner.frame
        try:
            if frame.seq != self._last_seq:
                self._last_seq = frame.seq  # a frame that fails is not tried again
                if self.scene.rebuilds_for(frame):  # seconds on a busy machine: say so first
                    self.gui.show_busy(f"Showing the {frame.robot.name}")
                self.scene.render(frame)
                self.server.flush()  # send the frame now: viser would hold it up to 1/60 s for more messages
                self.gui.teach.after_render(frame)  # a recording's clock
            if panel:
                self.gui.refresh(frame)
        except Exception as exc:  # the view must keep going whatever one frame did
            self.failures += 1
            message = f"{type(exc).__name__}: {exc}"
            if message != self._failure:
                logger.exception("the view could not show frame %d (logged once)", frame.seq)
                self._failure = message
            self.scene.invalidate()
            return
        self._failure = None

    def _render_loop(self) -> None:
        while not self._stop.is_set():
            clients = self._watchers()
            if not clients and self.pause_unwatched:  # nobody to draw for: a connection resumes drawing
                self._connected.wait(IDLE_PERIOD)
                self._connected.clear()
                continue
            start = time.perf_counter()
            frame = self.runner.frame
            # Both threads share one interpreter (and its lock): when the machine cannot keep up, drawing less
            # often leaves the CPU to the 1 kHz simulation, so the arm moves in real time, only less smoothly.
            behind = frame.playing and 0.0 < frame.rtf < 0.95 * frame.time_scale
            period = 1.0 / render_hz(clients, behind)
            panel = start - self._last_panel >= 1.0 / PANEL_HZ
            if panel:
                self._last_panel = start
            self.render_once(panel)
            self._wait_for_frame(start, period, frame.seq, frame.applied)

    def _wait_for_frame(self, start: float, period: float, seq: int, applied: int) -> None:
        """Sleep until the next render: the end of the period, or at once for a new frame that shows a command's
        effect (a drag: issue 22, item 11): the frame that applied it, then, after a pause, every frame of the
        next ``CHASE_SECONDS`` of simulated time; while no new frame comes (nothing moves), until the panel is due.

        The runner sets ``published`` with each frame, so nothing polls: an idle page costs no drawing.
        """
        event = self.runner.published
        shown = self.runner.frame
        if shown.applied != self._chased[0]:  # a command's frame is shown: chase its first steps
            fresh = start - self._last_command >= period  # a new drag, not one of a stream of them
            self._last_command = start
            self._chased = (shown.applied, shown.t + CHASE_SECONDS if fresh else -1.0)
        while not self._stop.is_set():
            now = time.perf_counter()
            frame = self.runner.frame
            moved = frame.seq != seq
            chasing = frame.applied == self._chased[0] and frame.t <= self._chased[1]
            if moved and (frame.applied != applied or chasing or now - start >= period):
                return
            panel_due = self._last_panel + 1.0 / PANEL_HZ
            if not moved and now >= panel_due:
                return
            event.clear()
            if self.runner.frame.seq != frame.seq:
                continue  # published between the look and the clear
            wait = (start + period - now) if moved else (panel_due - now)
            event.wait(max(0.0005, min(wait, 1.0 / PANEL_HZ)))

    def start(self) -> None:
        """Start the simulation (if owned) and render threads."""
        if self.owns_runner:
            self.runner.start()
        self._stop.clear()
        self._thread = threading.Thread(target=self._render_loop, name="fi-demo-render", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the render thread and the simulation (if owned); the server is the caller's."""
        self._stop.set()
        self._connected.set()  # an idle render thread wakes up to stop
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        if self.owns_runner:
            self.runner.stop(timeout)
        if self.guard is not None:
            for handle in self._limited:  # its widgets are gone with it (a classroom view)
                self.guard.unlimit(handle)

    @property
    def robot_name(self) -> str:
        """The robot shown now."""
        return self.runner.model.name

    @property
    def running(self) -> bool:
        """True while either of the demo's threads is alive (the runner's only if owned)."""
        return (self._thread is not None and self._thread.is_alive()) or (self.owns_runner and self.runner.running)
