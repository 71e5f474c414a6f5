"""``fi-demo --classroom``: every browser tab gets its own session, its own scene and its own panel.

Without the flag every browser views the one shared session (the projector mode, :class:`app.demo.Demo` on
the server). With it, :class:`Classroom` gives each browser that connects a seat (:mod:`app.session.seats`):
a runner of its own (its robot, target, gains, ghosts, case, lesson, plots) and a view of its own, a
:class:`app.demo.Demo` drawn on that browser's ``client.gui`` and ``client.scene`` only
(:class:`app.view.client_view.ClientView`), so nothing one student does reaches another's page.

The seat's token lives in the browser's storage (``client.local_storage``): a reload, or Wi-Fi that drops
for up to ``seats.GRACE_SECONDS``, finds the seat as it was (its runner idles meanwhile, its clock
standing still); a seat whose browser stays away longer is freed and its runner stopped. A second tab of the
same browser shares that storage: it gets a seat of its own, which a reload does not find again.

The teacher: the command line prints a link (:func:`teacher_url`) whose page connects its websocket to
``/teacher/<secret>``; only that page gets a teacher's seat, outside the student cap, with the Teacher folder
(:class:`app.view.teacher_panel.TeacherPanel`): the class table (:mod:`app.session.class_table`, refreshed
once a second), "Send my setup to everyone" (the teacher's scenario and lesson step, loaded by every
student's session) and "Spotlight" (one student's arm, drawn in grey on every page by
:class:`app.view.spotlight.Spotlight`). A student may type a name (:class:`app.view.student_panel.StudentPanel`,
kept on the seat): the class table and the spotlight show it instead of "student N".

Each seat runs its own simulation thread (a moving seat costs about half a core or more on the 2-core
development machine: docs/app.md, "Classroom mode"); stepping the seats of one robot in one batch is issue
19's next step.
"""

from __future__ import annotations

import hmac
import logging
import secrets
import threading
import time
import warnings
from collections.abc import Callable, Mapping

import viser

from app.demo import Demo
from app.guard import Guard, viser_hooks
from app.session import class_table, scenario_file
from app.session.commands import SetIdle
from app.session.frame import Frame
from app.session.runner import Runner
from app.session.seats import ClassFullError, Seat, Seats
from app.session.teach_commands import LoadScenario, SelectLesson
from app.view.client_view import ClientView
from app.view.spotlight import Spotlight
from app.view.student_panel import StudentPanel
from app.view.teacher_panel import TeacherPanel
from fi_core import InvalidParameterError

logger = logging.getLogger(__name__)

TOKEN_KEY = "fi-demo-seat"
"""The browser-storage key of a student seat's token."""
TEACHER_TOKEN_KEY = "fi-demo-teacher-seat"
"""The browser-storage key of a teacher seat's token (a teacher may open a student's page too)."""
TEACHER_PATH = "/teacher/"
"""The teacher's page connects its websocket to ``TEACHER_PATH + token`` (:func:`teacher_url`)."""
TOKEN_TIMEOUT = 10.0
"""Seconds to wait for a browser to report its stored token (a loaded machine's tab may be slow)."""
HANDOVER_WAIT = 5.0
"""Seconds a browser that brings the token of a seat still held waits for the old connection's end: a
reconnect (the old websocket dropped, its end not yet seen) gets its seat back; a second tab gets its own."""
REAP_PERIOD = 1.0
"""Seconds between two looks for seats whose browser stayed away too long (and refreshes of the class table)."""


def teacher_url(page_url: str, token: str) -> str:
    """The teacher's link: the demo's page, told (viser's ``?websocket=``) to connect to the teacher's path."""
    socket = page_url.replace("https://", "wss://", 1).replace("http://", "ws://", 1).rstrip("/")
    return f"{page_url.rstrip('/')}/?websocket={socket}{TEACHER_PATH}{token}"


class Classroom:
    """The seats of a classroom server and their views (module docstring).

    Args:
        server: The viser server (its shared GUI and scene stay empty: each browser gets its own).
        make_runner: Returns a new seat's runner, set up as the command line asks (not started).
        robot_choices: Robot dropdown label -> (name or URDF path, ee_link or None).
        seats: The seats (their capacity, grace period and clock).
        guard: The server's websocket guard, if any (rate limits of each view's heavy controls).
        teacher_token: The secret in the teacher's link (default: 128 random bits); a page that connects
            without it, or with a wrong one, is a student's.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        make_runner: Callable[[], Runner],
        robot_choices: Mapping[str, tuple[str, str | None]],
        seats: Seats,
        guard: Guard | None = None,
        teacher_token: str | None = None,
    ) -> None:
        self.server = server
        self.make_runner = make_runner
        self.robot_choices = dict(robot_choices)
        self.seats = seats
        self.guard = guard
        self.teacher_token = teacher_token or secrets.token_urlsafe(16)
        self._teachers: dict[int, TeacherPanel] = {}
        self.robot_name = ""
        """The robot a seat starts with (for the start-up line)."""
        self._lock = threading.Lock()  # connects and disconnects run concurrently on viser's pool
        self._views: dict[int, tuple[Seat, Demo]] = {}
        self._stop = threading.Event()
        self._closed = False
        """Set by :meth:`stop`: a connection still being seated then gets nothing."""
        self._reaper: threading.Thread | None = None
        self._spotlit: int | None = None
        """The seat number of the student in the spotlight, None for nobody."""
        self.spotlight = Spotlight(self.spotlight_source, self.pages)
        # A view may draw one more frame while its browser leaves: viser warns of each such message.
        warnings.filterwarnings("ignore", message="Queued a .* on a closed connection", category=UserWarning)
        server.on_client_connect(self.on_client_connect)
        server.on_client_disconnect(self.on_client_disconnect)

    # ------------------------------------------------------------------ browsers (viser's thread pool)
    def on_client_connect(self, client: viser.ClientHandle) -> None:
        """Seat the browser (its own seat back after a reload) and build its view."""
        if self._closed:
            return
        teacher = self.is_teacher(client)
        key = TEACHER_TOKEN_KEY if teacher else TOKEN_KEY
        token = _stored_token(client, key)
        holder = self.seats.holder(token)
        deadline = time.monotonic() + HANDOVER_WAIT
        while holder is not None and holder in self.server.get_clients() and time.monotonic() < deadline:
            time.sleep(0.05)  # viser's thread pool: a short wait here holds up nothing else
        connected = self.server.get_clients()
        try:
            seat, how = self.seats.claim(token, client.client_id, alive=lambda cid: cid in connected, teacher=teacher)
        except ClassFullError as exc:
            _say(client, f"{exc}. Reload this page to try again.")
            return
        runner = self._runner_of(seat, client)
        if runner is None:
            return
        if how != "second tab":  # keep the first tab's token: its reload finds its seat
            client.local_storage.set_item(key, seat.token)
        client.gui.set_panel_label("fi-demo: teacher" if teacher else f"fi-demo: student {seat.number}")
        demo = Demo(
            ClientView(client), runner, self.robot_choices, guard=self.guard, owns_runner=False, budget=seat.token
        )
        panel = TeacherPanel(client.gui, lambda: self.push_setup(seat), self.set_spotlight) if teacher else None
        if not teacher:
            StudentPanel(client.gui, seat.name, seat.label, lambda text: self.rename(seat, text))
        with self._lock:
            # Still wanted: not stopped, the browser still here, the seat not freed while the view was built.
            here = not self._closed and client.client_id in self.server.get_clients()
            if here and seat.runner is runner:
                self._views[client.client_id] = (seat, demo)
                if panel is not None:
                    self._teachers[client.client_id] = panel
                demo.start()  # under the lock: a disconnect from now on finds the view and stops it
                return
        self.seats.leave(client.client_id)
        runner.submit(SetIdle(True))

    def _runner_of(self, seat: Seat, client: viser.ClientHandle) -> Runner | None:
        """The seat's runner (made and started for a new seat), with the view of its previous browser stopped;
        None when it cannot be set up (the browser is told why, the seat given back) or the class has ended."""
        with self._lock:
            if self._closed:
                return None
            runner = seat.runner
            if runner is None:
                try:
                    runner = seat.runner = self.make_runner()
                except Exception as exc:  # the browser is told; the seat is given back at once
                    logger.exception("classroom: could not set up a seat")
                    self.seats.leave(client.client_id)
                    self.seats.release(seat)
                    _say(client, f"could not set up your session ({type(exc).__name__}: {exc}). Reload to try again.")
                    return None
                runner.start()
            stale = [self._views.pop(cid)[1] for cid, (held, _) in list(self._views.items()) if held is seat]
        for demo in stale:  # the browser this seat had before a reload
            demo.stop()
        return runner

    def on_client_disconnect(self, client: viser.ClientHandle) -> None:
        """Stop the browser's view; its seat waits for it (its runner idles)."""
        with self._lock:
            entry = self._views.pop(client.client_id, None)
            self._teachers.pop(client.client_id, None)
        if entry is not None:
            entry[1].stop()
        seat = self.seats.leave(client.client_id)
        if seat is not None and seat.runner is not None:
            seat.runner.submit(SetIdle(True))

    def is_teacher(self, client: viser.ClientHandle) -> bool:
        """Whether the browser's websocket came to the teacher's path with the right token."""
        raw = viser_hooks.raw_connection(self.server, client.client_id)
        path = str(getattr(getattr(raw, "request", None), "path", "") or "")
        expected = TEACHER_PATH + self.teacher_token
        return hmac.compare_digest(path.encode("utf-8", "replace"), expected.encode("utf-8"))

    # ------------------------------------------------------------------ the teacher
    def push_setup(self, teacher: Seat) -> str:
        """Every student's session set up as the teacher's is now (its scenario); returns what was done."""
        runner = teacher.runner
        if runner is None:
            return "Your session is not set up yet."
        frame = runner.frame
        content = scenario_file.dumps(frame)
        students = [s for s in self.seats.seats() if not s.teacher and s.runner is not None]
        for seat in students:
            seat.runner.submit(LoadScenario(content))
            if frame.lesson is not None:  # the Lessons panel shows the teacher's step
                seat.runner.submit(SelectLesson(frame.lesson.lesson, frame.lesson.step))
        sent = f"Sent to {len(students)} student{'s' if len(students) != 1 else ''}: {frame.robot.name}, " + (
            f"case {frame.case}" if frame.case else frame.target_source
        )
        return sent + (f"; lesson step “{frame.lesson.title}”" if frame.lesson is not None else "")

    def rename(self, seat: Seat, text: str) -> str:
        """A student typed their name: keep it (``Seats.rename`` validates it); returns how the teacher sees them."""
        self.seats.rename(seat, text)
        return seat.label

    def set_spotlight(self, number: int | None) -> str:
        """Put the student of seat ``number`` in the spotlight on every page (None: nobody); returns what was done.

        Raises:
            InvalidParameterError: no student has that seat now (names the seats there are).
        """
        if number is None:
            self._spotlit = None
        else:
            seat = self._student(number)
            if seat is None:
                numbers = ", ".join(str(s.number) for s in self.seats.seats() if not s.teacher) or "none"
                raise InvalidParameterError("spotlight", number, f"a student's seat number ({numbers})")
            self._spotlit = number
        pages = self.spotlight.draw()
        if number is None:
            return "Spotlight off."
        return f"Spotlight on {seat.label}: shown on {pages} page{'s' if pages != 1 else ''}."

    def _student(self, number: int) -> Seat | None:
        return next((s for s in self.seats.seats() if s.number == number and not s.teacher), None)

    def spotlight_source(self) -> tuple[Frame, str] | None:
        """The spotlit student's latest frame and label; None for nobody (and once their seat is freed)."""
        number = self._spotlit
        seat = None if number is None else self._student(number)
        runner = None if seat is None else seat.runner
        if runner is None:
            return None
        return runner.frame, seat.label

    def pages(self) -> dict[int, ClientView]:
        """Browser id -> the page its view draws on, now."""
        with self._lock:
            return {cid: demo.server for cid, (_, demo) in self._views.items()}

    def refresh_teachers(self) -> None:
        """Show the class table on every teacher's page."""
        with self._lock:
            panels = list(self._teachers.values())
        if panels:
            seats = self.seats.seats()
            table = class_table.markdown(class_table.rows(seats))
            students = [(s.number, s.label) for s in seats if not s.teacher]
            spotlit = self._spotlit if self.spotlight_source() is not None else None
            for panel in panels:
                panel.show(table, students, spotlit)

    # ------------------------------------------------------------------ seats that stayed away
    def reap(self) -> list[Seat]:
        """Free the seats whose browser stayed away longer than the grace period; returns them."""
        gone = self.seats.expire()
        for seat in gone:
            runner, seat.runner = seat.runner, None
            if runner is not None:
                runner.stop()
            if self.guard is not None:
                self.guard.forget_budgets(seat.token)
        return gone

    def _reap_loop(self) -> None:
        while not self._stop.wait(REAP_PERIOD):
            try:
                self.reap()
                self.refresh_teachers()
            except Exception:  # the reaper must outlive one bad seat
                logger.exception("classroom: could not free a seat or refresh the class table")

    def views(self) -> dict[int, Demo]:
        """Browser id -> its view, now."""
        with self._lock:
            return {cid: demo for cid, (_, demo) in self._views.items()}

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start the reaper (the seats' threads start with each browser)."""
        self._stop.clear()
        self._reaper = threading.Thread(target=self._reap_loop, name="fi-demo-classroom", daemon=True)
        self._reaper.start()
        self.spotlight.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop every view, every seat's runner and the reaper."""
        with self._lock:
            self._closed = True
        self._stop.set()
        if self._reaper is not None:
            self._reaper.join(timeout)
        self.spotlight.stop(timeout)
        with self._lock:
            views, self._views = list(self._views.values()), {}
        for _, demo in views:
            demo.stop(timeout)
        for seat in self.seats.seats():
            runner = seat.runner
            if runner is not None:
                runner.stop(timeout)


def _say(client: viser.ClientHandle, text: str) -> None:
    """A browser that gets no seat: one line on its otherwise empty panel."""
    client.gui.set_panel_label("fi-demo")
    client.gui.add_markdown(f"**fi-demo:** {text}")


def _stored_token(client: viser.ClientHandle, key: str) -> str | None:
    """The seat token the browser stored under ``key``, None if none (or the browser could not say in time)."""
    try:
        return client.local_storage.get_item(key, timeout=TOKEN_TIMEOUT)
    except (RuntimeError, TimeoutError):  # blocked storage, a browser that left or never answered: a new seat
        return None
