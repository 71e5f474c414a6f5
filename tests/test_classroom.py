"""``fi-demo --classroom``: a private session per browser, kept across a reload (issue 19, first part).

The seats on an injected clock; then the real server, as ``fi-demo --classroom`` starts it, driven by raw
websocket students the way a browser speaks (each answers the server's request for its stored seat token).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from app import server as app_server
from app.guard.viser_hooks import gui_uuid
from app.session.seats import GRACE_SECONDS, ClassFullError, Seats
from app.view.teacher_panel import NOTHING_SENT, TABLE_PENDING
from fi_core import InvalidParameterError
from tests.classroom_pages import Student, gizmo, seated, teacher_page, update
from tests.fake_clock import FakeClock
from tests.ws_client import wait_until


# ---------------------------------------------------------------------- seats (no server)
def test_each_browser_gets_its_own_seat_and_a_reload_finds_it_again():
    clock = FakeClock()
    seats = Seats(3, clock=clock)
    a, how_a = seats.claim(None, 1)
    b, how_b = seats.claim("not a token", 2)
    assert (how_a, how_b) == ("new", "new") and a is not b and a.token != b.token
    assert (a.number, b.number) == (1, 2)
    assert seats.leave(1) is a and a.client_id is None
    clock.now += GRACE_SECONDS - 1.0
    again, how = seats.claim(a.token, 7)
    assert again is a and how == "returning" and a.client_id == 7


def test_a_second_tab_with_the_same_token_gets_a_seat_of_its_own():
    seats = Seats(3, clock=FakeClock())
    a, _ = seats.claim(None, 1)
    other, how = seats.claim(a.token, 2)
    assert how == "second tab" and other is not a and a.client_id == 1


def test_a_reload_reported_before_the_old_connection_ended_still_finds_its_seat():
    seats = Seats(3, clock=FakeClock())
    a, _ = seats.claim(None, 1)
    again, how = seats.claim(a.token, 2, alive=lambda cid: cid != 1)  # browser 1 is gone, its end not yet seen
    assert again is a and how == "returning" and seats.leave(1) is None


def test_a_seat_away_longer_than_the_grace_period_is_freed():
    clock = FakeClock()
    seats = Seats(1, clock=clock)
    a, _ = seats.claim(None, 1)
    seats.leave(1)
    clock.now += GRACE_SECONDS + 1.0
    assert seats.expire() == [a] and len(seats) == 0
    fresh, how = seats.claim(a.token, 2)
    assert how == "new" and fresh is not a


def test_a_full_class_names_its_size_and_the_option():
    seats = Seats(2, clock=FakeClock())
    seats.claim(None, 1)
    seats.claim(None, 2)
    with pytest.raises(ClassFullError, match=r"all 2 seats are taken.*--students"):
        seats.claim(None, 3)


@pytest.mark.parametrize("capacity", [0, -1, 2.5, True, "3"])
def test_a_bad_capacity_is_refused_by_name(capacity):
    with pytest.raises(InvalidParameterError, match="capacity"):
        Seats(capacity)


# ---------------------------------------------------------------------- the real server, raw students
def test_what_one_student_changes_stays_on_that_students_page(classroom):
    server, room = classroom
    port = server.get_port()
    alice, bob = Student(port), Student(port)
    view_a, view_b = seated(room, 2)
    assert view_a.runner is not view_b.runner
    start_b = view_b.runner.frame
    new_target = (start_b.target_position + np.array([0.0, 0.05, -0.05])).tolist()
    alice.ws.send(update(view_a.gui.gui_lambda_p, 7.0))
    alice.ws.send(gizmo(alice, new_target))
    wait_until(lambda: view_a.runner.frame.params.lambda_p == 7.0, what="alice's lambda_p applied")
    wait_until(
        lambda: np.allclose(view_a.runner.frame.target_position, new_target, atol=1e-9), what="alice's target moved"
    )
    # a barrier on bob's own session: his command after alice's is applied, and nothing of hers reached him
    bob.ws.send(update(view_b.gui.gui_lambda_p, 3.0))
    wait_until(lambda: view_b.runner.frame.params.lambda_p == 3.0, what="bob's lambda_p applied")
    assert np.allclose(view_b.runner.frame.target_position, start_b.target_position, atol=1e-12)
    mine = {gui_uuid(view_a.gui.gui_lambda_p)}
    assert not [m for m in bob.ws.messages if m.get("uuid") in mine], "bob was sent alice's widget"


def test_a_student_cannot_drive_another_students_widgets(classroom):
    server, room = classroom
    port = server.get_port()
    alice, bob = Student(port), Student(port)
    view_a, view_b = seated(room, 2)
    bob.ws.send(update(view_a.gui.gui_lambda_p, 9.0))  # alice's widget, from bob's socket: never applied
    bob.ws.send(update(view_b.gui.gui_lambda_p, 4.0))  # a barrier on bob's own
    wait_until(lambda: view_b.runner.frame.params.lambda_p == 4.0, what="bob's barrier applied")
    alice.ws.send(update(view_a.gui.gui_lambda_p, 2.0))  # and a barrier on alice's
    wait_until(lambda: view_a.runner.frame.params.lambda_p == 2.0, what="alice's barrier applied")
    assert 9.0 not in {view_a.runner.frame.params.lambda_p, view_b.runner.frame.params.lambda_p}
    assert room.guard.dropped.get("widget", 0) >= 1, room.guard.dropped


def test_a_reload_comes_back_to_the_same_session(classroom):
    server, room = classroom
    port = server.get_port()
    alice = Student(port)
    (view,) = seated(room, 1)
    token = alice.stored_token()
    runner = view.runner
    alice.ws.send(update(view.gui.gui_lambda_p, 6.0))
    wait_until(lambda: runner.frame.params.lambda_p == 6.0, what="lambda_p applied")
    alice.ws.close()
    wait_until(lambda: not room.views(), what="the view stopped with its browser")
    back = Student(port, stored=token)
    (again,) = seated(room, 1)
    assert again is not view and again.runner is runner and runner.frame.params.lambda_p == 6.0
    assert len(room.seats) == 1
    # the rebuilt panel shows the value in force
    wait_until(lambda: again.gui.gui_lambda_p.value == 6.0, what="the widget shows 6.0")
    back.ws.close()


def test_only_the_teachers_link_opens_the_teacher_page_and_the_teacher_always_gets_in():
    args = app_server.build_parser().parse_args(["--classroom", "--port", "0", "--scenario", "drag", "--students", "1"])
    server, room = app_server.start(args)
    try:
        Student(server.get_port())
        seated(room, 1)  # the class is full now
        for path in ("/teacher/" + "A" * 22, "/teacher/", "/teacher/" + room.teacher_token + "x", "/Teacher"):
            guess = Student(server.get_port(), path=path)  # a guessed or missing token is a student's page
            wait_until(lambda g=guess: any("the class is full" in t for t in g.markdown()), what=f"{path}: full")
            assert "Teacher" not in guess.labels()
        teacher = teacher_page(server, room)
        wait_until(lambda: "Send my setup to everyone" in teacher.labels(), what="the teacher's folder")
        assert {"Teacher", "fi-demo: teacher"} <= teacher.labels()
        seated(room, 2)
        assert sorted(s.teacher for s in room.seats.seats()) == [False, True]
    finally:
        room.stop()
        server.stop()


def test_the_teacher_sends_their_setup_to_everyone_and_reads_the_class_table(classroom):
    server, room = classroom
    alice, bob = Student(server.get_port()), Student(server.get_port())
    seated(room, 2)
    teacher = teacher_page(server, room)
    views = seated(room, 3)
    mine = next(v for v in views if v.runner is next(s for s in room.seats.seats() if s.teacher).runner)
    teacher.ws.send({"type": "GuiUpdateMessage", "uuid": teacher.uuid_of("Γ ="), "updates": {"value": "3e5"}})
    wait_until(lambda: mine.runner.frame.params.gamma == 3e5, what="the teacher's own Γ")
    teacher.ws.send(
        {"type": "GuiUpdateMessage", "uuid": teacher.uuid_of("Send my setup to everyone"), "updates": {"value": True}}
    )
    students = [s.runner for s in room.seats.seats() if not s.teacher]
    wait_until(lambda: all(r.frame.params.gamma == 3e5 for r in students), timeout=120, what="every student's Γ")
    wait_until(lambda: teacher.latest_markdown(NOTHING_SENT).startswith("Sent to 2 students: ur5"), what="the result")
    for runner in students:  # each keeps working in its own session afterwards
        assert runner is not mine.runner
    alice.ws.pump(0.05)
    bob.ws.pump(0.05)

    def table_matches() -> bool:
        text = teacher.latest_markdown(TABLE_PENDING)
        lines = [line for line in text.splitlines() if line.startswith("| 1") or line.startswith("| 2")]
        if len(lines) != 2:
            return False
        for line, runner in zip(lines, students, strict=True):
            cells = [c.strip() for c in line.strip("|").split("|")]
            d = runner.frame.arms["main"].diagnostics
            if d is None or cells[2] != "ur5" or float(cells[4]) != pytest.approx(3e5):
                return False
            if float(cells[6]) != pytest.approx(d.sigma_min, rel=2e-3):  # the arm rests: σ_min is steady
                return False
        return True

    wait_until(table_matches, timeout=120, what="the class table shows the students' sessions")


def test_a_full_class_says_so_and_leaves_the_others_alone():
    args = app_server.build_parser().parse_args(["--classroom", "--port", "0", "--scenario", "drag", "--students", "1"])
    server, room = app_server.start(args)
    try:
        Student(server.get_port())
        seated(room, 1)
        late = Student(server.get_port())
        wait_until(lambda: any("the class is full" in text for text in late.markdown()), what="the full notice")
        assert len(room.views()) == 1 and len(room.seats) == 1
    finally:
        room.stop()
        server.stop()


def test_a_seat_that_cannot_be_set_up_says_why_and_is_given_back():
    from app.classroom import Classroom

    server, _ = app_server.open_server("127.0.0.1", 0, ())

    def broken():
        raise MemoryError("no room for another robot")

    room = Classroom(server, broken, {}, Seats(2))
    try:
        student = Student(server.get_port())
        wait_until(
            lambda: any("could not set up your session (MemoryError: no room" in t for t in student.markdown()),
            what="the reason on the page",
        )
        assert len(room.seats) == 0 and not room.views()
    finally:
        room.stop()
        server.stop()


def test_a_seat_whose_browser_stays_away_is_freed_and_its_thread_stopped(classroom):
    server, room = classroom
    Student(server.get_port()).ws.close()
    wait_until(lambda: len(room.seats) == 1 and not room.views(), what="the browser gone, its seat kept")
    (seat,) = room.seats.seats()
    runner = seat.runner
    room.seats.grace = 0.0  # as if the grace period were over
    wait_until(lambda: room.reap() or len(room.seats) == 0, what="the seat freed")
    assert not runner.running


@pytest.mark.parametrize("value", ["0", "61", "x", "-3"])
def test_the_cli_refuses_a_bad_student_count_in_one_line(value):
    result = subprocess.run(
        [sys.executable, "-m", "app.cli", "--classroom", "--students", value, "--port", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "students" in lines[0] and "1 to 60" in lines[0], result.stderr


def test_the_real_cli_prints_a_teacher_link_that_opens_the_teacher_page():
    import re

    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "--classroom", "--port", "0", "--scenario", "drag", "--ghosts", "none"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = []
        while not any("teacher's page" in line for line in lines):
            line = proc.stdout.readline()
            assert line, f"the CLI ended before printing the teacher's link: {lines}"
            lines.append(line)
        assert any("classroom mode (8 seats" in line for line in lines), lines
        link = re.search(
            r"(http://127\.0\.0\.1:(\d+))/\?websocket=ws://127\.0\.0\.1:\2(/teacher/[\w-]{22})$", lines[-1]
        )
        assert link is not None, lines[-1]
        port, path = int(link.group(2)), link.group(3)
        teacher = Student(port, path=path)
        wait_until(lambda: "Send my setup to everyone" in teacher.labels(), what="the teacher's folder")
        student = Student(port)  # the address without the link: a student's page
        wait_until(lambda: any(label.startswith("fi-demo: student") for label in student.labels()), what="a seat")
        assert "Teacher" not in student.labels()
    finally:
        proc.terminate()
        proc.wait(30)
