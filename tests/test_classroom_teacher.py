"""``fi-demo --classroom``, the teacher's side (issue 19): students' names, the spotlight, the lesson in the push.

Names on the seats alone; then the real server driven by raw websocket pages (``tests.classroom_pages``).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.session.seats import NAME_LENGTH, Seats, student_name
from app.session.teach_commands import SelectLesson
from app.view.spotlight import ROOT
from app.view.teacher_panel import NOBODY, NOTHING_SENT, TABLE_PENDING, choice
from fi_core import InvalidParameterError
from tests.classroom_pages import Student, gizmo, seated, teacher_page, update
from tests.ws_client import wait_until

SEEN_AS = "The teacher's table shows you as **student {}**."


# ---------------------------------------------------------------------- names (no server)
@pytest.mark.parametrize(
    ("typed", "kept"),
    [("Alice", "Alice"), ("  Ann   Marie ", "Ann Marie"), ("O'Neil", "O'Neil"), ("J.-P. Dupont", "J.-P. Dupont"),
     ("Zoë", "Zoë"), ("李雷", "李雷"), ("", ""), ("   ", ""), ("a" * NAME_LENGTH, "a" * NAME_LENGTH)],
)  # fmt: skip
def test_a_name_is_letters_digits_spaces_and_a_few_marks(typed, kept):
    assert student_name(typed) == kept


@pytest.mark.parametrize(
    "typed",
    ["a|b", "**x**", "<img src=x>", "a_b", "-x", "[l](http://x)", "x\n| y", "a" * (NAME_LENGTH + 1), 5, None],
)
def test_anything_else_is_refused_naming_the_text_and_what_a_name_may_hold(typed):
    with pytest.raises(InvalidParameterError) as caught:
        student_name(typed)
    assert repr(typed) in str(caught.value) and "letters, digits, spaces" in str(caught.value)


def test_a_seat_is_called_by_its_name_else_student_n_and_a_refused_name_changes_nothing():
    seats = Seats(3)
    seat, _ = seats.claim(None, client_id=1)
    assert seat.label == "student 1"
    assert seats.rename(seat, " Alice ") == "Alice" and seat.label == "Alice"
    with pytest.raises(InvalidParameterError):
        seats.rename(seat, "**Bob**")
    assert seat.label == "Alice"
    seats.rename(seat, "")
    assert seat.label == "student 1"


# ---------------------------------------------------------------------- the real server, raw pages
def _said(page: Student, number: int) -> str:
    return page.latest_markdown(SEEN_AS.format(number))


def test_a_student_names_themselves_a_refused_name_says_why_and_a_reload_keeps_the_name(classroom):
    server, room = classroom
    alice = Student(server.get_port())
    seated(room, 1)
    (seat,) = room.seats.seats()
    token = alice.stored_token()
    alice.set_value("Your name", "Alice")
    wait_until(lambda: seat.name == "Alice", what="the name kept on the seat")
    wait_until(lambda: _said(alice, 1) == "The teacher's table shows you as **Alice**.", what="what the teacher sees")
    teacher = teacher_page(server, room)
    seated(room, 2)
    wait_until(lambda: "| 1 | Alice | ur5 |" in teacher.latest_markdown(TABLE_PENDING), what="the table's name")

    box, sent = alice.uuid_of("Your name"), len(alice.ws.messages)
    alice.set_value("Your name", "**Bob** | x")  # markdown in the teacher's table: refused, the box put back
    wait_until(lambda: _said(alice, 1).startswith("rejected: invalid name='**Bob** | x'"), what="the refusal")
    wait_until(
        lambda: any(
            m["type"] == "GuiUpdateMessage" and m["uuid"] == box and m["updates"].get("value") == "Alice"
            for m in alice.ws.messages[sent:]
        ),
        what="the name in force put back in the box",
    )
    assert seat.name == "Alice"
    assert "Bob" not in teacher.latest_markdown(TABLE_PENDING)

    alice.ws.close()
    wait_until(lambda: len(room.views()) == 1, what="alice's view stopped")
    back = Student(server.get_port(), stored=token)
    seated(room, 2)
    assert back.latest_prop("Your name", "value") == "Alice"  # the rebuilt box shows the name


def _label(page: Student) -> str | None:
    """The spotlight label's text as the page was last told it (None: no label)."""
    added = page.scene_messages("LabelMessage", f"{ROOT}/label")
    if not added:
        return None
    texts = [added[-1]["props"]["text"]] + [
        m["updates"]["text"]
        for m in page.scene_messages("SceneNodeUpdateMessage", f"{ROOT}/label")
        if "text" in m.get("updates", {})
    ]
    return texts[-1]


def _spotlight_pose(page: Student, n_dof: int) -> np.ndarray | None:
    """Where the page was last told the spotlight's last joint frame is (None: never)."""
    moves = page.scene_messages("SetPositionMessage", f"{ROOT}/g{n_dof}")
    return None if not moves else np.asarray(moves[-1]["position"], dtype=float)


def test_the_spotlight_shows_one_students_arm_on_every_page_and_stops(classroom):
    server, room = classroom
    port = server.get_port()
    alice, bob = Student(port), Student(port)
    view_a, _ = seated(room, 2)
    alice.set_value("Your name", "Alice")
    teacher = teacher_page(server, room)
    seated(room, 3)
    wanted = choice(1, "Alice")
    wait_until(lambda: wanted in teacher.latest_prop("Spotlight", "options"), what="alice among the choices")
    assert "Spotlight" not in bob.labels()  # a student's page has no spotlight to choose

    teacher.set_value("Spotlight", wanted)
    for page in (alice, bob, teacher):
        wait_until(lambda p=page: _label(p) == "Spotlight: Alice", what="the spotlight's label on every page")
    wait_until(lambda: teacher.latest_markdown(NOTHING_SENT) == "Spotlight on Alice: shown on 3 pages.", what="done")

    # it follows alice's arm: her target moves, and bob's page shows her last joint where her arm is
    runner = view_a.runner
    chain = runner.frame.robot.model.chain

    def follows() -> bool:
        shown = _spotlight_pose(bob, chain.n_dof)
        at = chain.forward(runner.frame.arms["main"].q).T_world_joint[-1, :3, 3]
        return shown is not None and np.linalg.norm(shown - at) < 1e-4 and np.linalg.norm(at) > 0

    wait_until(lambda: _spotlight_pose(bob, chain.n_dof) is not None, what="the spotlight posed on bob's page")
    start = _spotlight_pose(bob, chain.n_dof)
    alice.ws.send(gizmo(alice, (runner.frame.target_position + np.array([0.0, 0.08, -0.06])).tolist()))
    wait_until(lambda: follows() and np.linalg.norm(_spotlight_pose(bob, chain.n_dof) - start) > 0.01, timeout=120,
               what="the spotlight on bob's page follows alice's arm")  # fmt: skip

    teacher.set_value("Spotlight", choice(9, "Mallory"))  # no such student: the guard refuses it
    teacher.set_value("Spotlight", NOBODY)
    for page in (alice, bob, teacher):
        wait_until(lambda p=page: p.scene_messages("RemoveSceneNodeMessage", ROOT), what="the spotlight taken off")
    assert teacher.latest_markdown(NOTHING_SENT) == "Spotlight off."


def test_the_spotlight_goes_off_when_its_students_seat_is_freed(classroom):
    server, room = classroom
    alice = Student(server.get_port())
    seated(room, 1)
    teacher = teacher_page(server, room)
    seated(room, 2)
    wait_until(lambda: choice(1, "student 1") in teacher.latest_prop("Spotlight", "options"), what="the choice")
    teacher.set_value("Spotlight", choice(1, "student 1"))
    wait_until(lambda: teacher.scene_messages("LabelMessage", ROOT), what="the spotlight on the teacher's page")
    room.seats.grace = 0.0  # alice's seat is freed at the reaper's next look
    alice.ws.close()
    wait_until(lambda: teacher.scene_messages("RemoveSceneNodeMessage", ROOT), what="the spotlight taken off")
    wait_until(lambda: teacher.latest_prop("Spotlight", "value") == NOBODY, what="the choice back to nobody")
    assert list(teacher.latest_prop("Spotlight", "options")) == [NOBODY]


def test_the_push_carries_the_teachers_lesson_step(classroom):
    server, room = classroom
    Student(server.get_port())
    seated(room, 1)
    teacher = teacher_page(server, room)
    views = seated(room, 2)
    (mine,) = [v for v in views if v.runner is next(s for s in room.seats.seats() if s.teacher).runner]
    lesson = mine.runner.frame.lesson
    last = lesson.choices[-1][0]
    mine.runner.submit(SelectLesson(last, 1))
    wait_until(lambda: (mine.runner.frame.lesson.lesson, mine.runner.frame.lesson.step) == (last, 1), what="step")
    title = mine.runner.frame.lesson.title
    teacher.set_value("Send my setup to everyone", True)
    (student,) = [s.runner for s in room.seats.seats() if not s.teacher]
    wait_until(lambda: (student.frame.lesson.lesson, student.frame.lesson.step) == (last, 1), what="the student's step")
    wait_until(lambda: teacher.latest_markdown(NOTHING_SENT).endswith(f"; lesson step “{title}”"), what="the result")


# ---------------------------------------------------------------------- a seat's own rate limits
def _click_export(page: Student, view, barrier: float) -> None:
    """Click "Download CSV" once the button is enabled (it is disabled while an export is built), then wait
    for a later Λp to apply: the guard has judged the click by then."""
    wait_until(lambda: not view.gui.gui_export.disabled, what="the export button enabled")
    page.set_value("Download CSV", True)
    page.ws.send(update(view.gui.gui_lambda_p, barrier))
    wait_until(lambda: view.runner.frame.params.lambda_p == barrier, what=f"the barrier Λp = {barrier}")


def test_a_reload_gets_no_fresh_export_budget_the_seat_keeps_it():
    """Issue 19: the export rate limit belongs to the seat; a reload (new widgets) once gave a fresh one."""
    from app import server as app_server
    from app.demo import EXPORTS_PER_S
    from tests.fake_clock import FakeClock

    clock = FakeClock(1000.0)  # the guard's: the budget refills only when the test says
    args = app_server.build_parser().parse_args(["--classroom", "--port", "0", "--scenario", "drag", "--students", "2"])
    server, room = app_server.start(args, clock=clock)
    refused = lambda: room.guard.dropped.get("rate", 0)  # noqa: E731
    try:
        alice = Student(server.get_port())
        (view,) = seated(room, 1)
        token = alice.stored_token()
        _click_export(alice, view, 2.0)
        _click_export(alice, view, 3.0)  # the burst is 2: both pass
        assert refused() == 0
        _click_export(alice, view, 4.0)
        assert refused() == 1
        alice.ws.close()
        wait_until(lambda: not room.views(), what="the view stopped with its browser")
        back = Student(server.get_port(), stored=token)
        (again,) = seated(room, 1)
        _click_export(back, again, 5.0)  # new widgets, the same seat: its budget is spent
        assert refused() == 2
        clock.now += 1.0 / EXPORTS_PER_S  # one export's worth of time: the seat's budget has one again
        _click_export(back, again, 6.0)
        assert refused() == 2
        bob = Student(server.get_port())  # another seat has a budget of its own (from the same address)
        views = seated(room, 2)
        _click_export(bob, views[1], 7.0)
        assert refused() == 2
    finally:
        room.stop()
        server.stop()
