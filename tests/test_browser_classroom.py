"""``fi-demo --classroom`` in a real browser: two students, two sessions; a reload finds its own again; the
teacher's link opens the teacher's page, whose push reaches both students.

Browser contexts are devices (each its own storage). A value typed into one student's page changes that
student's session only: the other page's box and session keep theirs. The first page reloads and comes back
to its session, its box showing the value it typed. The second student leaves; the teacher types a Γ and
sends the setup: both students' sessions take it, and the open page's box shows it. Every condition is polled
with a deadline.
"""

from __future__ import annotations

import pytest
from browser_flags import ACTION_TIMEOUT_MS
from conftest import wait_for
from test_browser import labelled_input

from app import server
from app.classroom import teacher_url

pytestmark = pytest.mark.browser


@pytest.fixture
def classroom():
    args = server.build_parser().parse_args(["--classroom", "--port", "0", "--scenario", "drag", "--ghosts", "none"])
    srv, room = server.start(args)
    room.seats.grace = 3600.0  # a student who leaves keeps the seat for the test, however slow the machine
    yield f"http://127.0.0.1:{srv.get_port()}", room
    room.stop()
    srv.stop()


def _open(browser, url: str):
    page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
    page.set_default_timeout(ACTION_TIMEOUT_MS)
    page.goto(url, timeout=ACTION_TIMEOUT_MS)
    page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=ACTION_TIMEOUT_MS)
    return page


def _type(box, text: str) -> None:
    """Replace the box's text at once, as a paste does (keystroke by keystroke is ``test_browser.py``'s: here
    a seat's page sometimes showed the old value again between clearing and the first key)."""
    box.fill(text, timeout=ACTION_TIMEOUT_MS)
    box.press("Tab", timeout=ACTION_TIMEOUT_MS)


def _seats(room) -> str:
    """Every seat's number, browser and Γ, and the guard's refusals (a failed poll says what it found)."""
    seats = [(s.number, s.client_id, _gamma(room, s.number)) for s in room.seats.seats()]
    boxes = {cid: (demo.gui.gui_gamma_box.value, demo.runner.frame.notice) for cid, demo in room.views().items()}
    return f"seats {seats}, boxes and notices {boxes}, refused {room.guard.refused}, dropped {room.guard.dropped}"


def _gamma(room, number: int) -> float | None:
    """Γ in force in seat ``number`` (0: the teacher's)."""
    seat = next((s for s in room.seats.seats() if s.number == number), None)
    return None if seat is None else seat.runner.frame.params.gamma


def test_two_students_keep_their_own_sessions_and_a_reload_finds_its_own(classroom, chromium):
    url, room = classroom
    first = _open(chromium, url)
    assert wait_for(lambda: len(room.views()) == 1, 120, every=0.1)
    second = _open(chromium, url)
    assert wait_for(lambda: len(room.views()) == 2, 120, every=0.1)
    assert len(room.seats) == 2
    box1, box2 = labelled_input(first, "Γ ="), labelled_input(second, "Γ =")
    assert box1.input_value(timeout=ACTION_TIMEOUT_MS) == "1e4" == box2.input_value(timeout=ACTION_TIMEOUT_MS)

    _type(box1, "1e5")
    assert wait_for(lambda: _gamma(room, 1) == pytest.approx(1e5), 120, every=0.1), _seats(room)
    # the other student's session and page keep theirs (a barrier: a value typed there after it arrives)
    _type(box2, "2e4")
    assert wait_for(lambda: _gamma(room, 2) == pytest.approx(2e4), 120, every=0.1), _seats(room)
    assert _gamma(room, 1) == pytest.approx(1e5)
    assert box1.input_value(timeout=ACTION_TIMEOUT_MS) == "1e5"

    first.reload(timeout=ACTION_TIMEOUT_MS)  # the same tab, the same storage: its seat again
    first.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=ACTION_TIMEOUT_MS)
    assert wait_for(lambda: len(room.views()) == 2, 120, every=0.1)
    box1 = labelled_input(first, "Γ =")
    assert wait_for(lambda: box1.input_value(timeout=ACTION_TIMEOUT_MS) == "1e5", 120, every=0.2), box1.input_value(
        timeout=ACTION_TIMEOUT_MS
    )
    assert len(room.seats) == 2 and _gamma(room, 1) == pytest.approx(1e5)
    assert first.get_by_text("student 1").count() >= 1  # the panel's label names the seat

    # The teacher's link: the teacher's own seat and folder; "Send my setup to everyone" reaches both students:
    # the one whose page is open, and the one who left a moment ago (a seat waits for its browser). Two pages
    # drawing at once are enough for software WebGL on a loaded 2-core machine.
    second.context.close()
    assert wait_for(lambda: len(room.views()) == 1, 120, every=0.1), _seats(room)
    teacher = _open(chromium, teacher_url(url, room.teacher_token))
    teacher.get_by_role("button", name="Send my setup to everyone").wait_for(timeout=ACTION_TIMEOUT_MS)
    assert sum(s.teacher for s in room.seats.seats()) == 1 and len(room.seats) == 3
    box = labelled_input(teacher, "Γ =")
    _type(box, "3e5")
    assert wait_for(lambda: _gamma(room, 0) == pytest.approx(3e5), 120, every=0.1), _seats(room)
    teacher.get_by_role("button", name="Send my setup to everyone").click(timeout=ACTION_TIMEOUT_MS)
    assert wait_for(lambda: _gamma(room, 1) == _gamma(room, 2) == pytest.approx(3e5), 120, every=0.1), _seats(room)
    box1 = labelled_input(first, "Γ =")
    shows = lambda: box1.input_value(timeout=ACTION_TIMEOUT_MS) == "3e5"  # noqa: E731
    assert wait_for(shows, 120, every=0.2), (box1.input_value(timeout=ACTION_TIMEOUT_MS), _seats(room))
    teacher.get_by_text("Sent to 2 students").first.wait_for(timeout=ACTION_TIMEOUT_MS)
