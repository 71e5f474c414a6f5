"""``fi-demo --classroom`` in a real browser: two students, two sessions; a reload finds its own again.

Two browser contexts are two students' devices (each its own storage). A value typed into one page changes
that student's session only: the other page's box and session keep theirs. The first page reloads and comes
back to its session, its box showing the value it typed. Every condition is polled with a deadline.
"""

from __future__ import annotations

import pytest
from browser_flags import ACTION_TIMEOUT_MS
from conftest import wait_for
from test_browser import labelled_input

from app import server

pytestmark = pytest.mark.browser


@pytest.fixture
def classroom():
    args = server.build_parser().parse_args(["--classroom", "--port", "0", "--scenario", "drag", "--ghosts", "none"])
    srv, room = server.start(args)
    yield f"http://127.0.0.1:{srv.get_port()}", room
    room.stop()
    srv.stop()


def _open(browser, url: str):
    page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
    page.set_default_timeout(ACTION_TIMEOUT_MS)
    page.goto(url, timeout=ACTION_TIMEOUT_MS)
    page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=ACTION_TIMEOUT_MS)
    return page


def _gamma(room, number: int) -> float | None:
    seat = next((s for s in room.seats.seats() if s.number == number), None)
    return None if seat is None else seat.holds["runner"].frame.params.gamma


def test_two_students_keep_their_own_sessions_and_a_reload_finds_its_own(classroom, chromium):
    url, room = classroom
    first = _open(chromium, url)
    assert wait_for(lambda: len(room.views()) == 1, 120, every=0.1)
    second = _open(chromium, url)
    assert wait_for(lambda: len(room.views()) == 2, 120, every=0.1)
    assert len(room.seats) == 2
    box1, box2 = labelled_input(first, "Γ ="), labelled_input(second, "Γ =")
    assert box1.input_value(timeout=ACTION_TIMEOUT_MS) == "1e4" == box2.input_value(timeout=ACTION_TIMEOUT_MS)

    box1.fill("", timeout=ACTION_TIMEOUT_MS)
    box1.press_sequentially("1e5", timeout=ACTION_TIMEOUT_MS)
    box1.press("Tab", timeout=ACTION_TIMEOUT_MS)
    assert wait_for(lambda: _gamma(room, 1) == pytest.approx(1e5), 120, every=0.1), _gamma(room, 1)
    # the other student's session and page keep theirs (a barrier: a value typed there after it arrives)
    box2.fill("", timeout=ACTION_TIMEOUT_MS)
    box2.press_sequentially("2e4", timeout=ACTION_TIMEOUT_MS)
    box2.press("Tab", timeout=ACTION_TIMEOUT_MS)
    assert wait_for(lambda: _gamma(room, 2) == pytest.approx(2e4), 120, every=0.1), _gamma(room, 2)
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
