"""Lessons in the running demo: every step of every bundled lesson, set up headless through
the runner's synchronous API, sets the scene its data file asks for; Next / Back and the panel follow."""

from __future__ import annotations

import re

import numpy as np
import pytest
import viser

import fi_core as fc
import robots
from app.demo import Demo
from app.lessons import Lesson, LessonStep, Scene, load_lessons
from app.session import commands as cmd
from app.session import lesson_player
from app.session import teach_commands as tc
from app.session.arms import GHOST_METHODS
from app.session.runner import Runner
from app.view import teach_handlers as th
from app.view.plots import CHOSEN, charts, shown

LESSONS = load_lessons()
STEPS = [(lesson.id, i) for lesson in LESSONS for i in range(len(lesson.steps))]
DEFAULTS = fc.SimulationParams()


@pytest.fixture(scope="module")
def runner():
    """One runner for the walk (on the Panda, so that the first step already switches robot)."""
    r = Runner(robots.load("panda"), robot_choices={name: (name, None) for name in robots.available()})
    yield r
    r.stop()


def _set_up(runner: Runner, lesson_id: str, step: int):
    runner.submit(tc.SelectLesson(lesson_id, step))
    runner.submit(tc.SetUpLessonStep())
    return runner.settle()


@pytest.mark.parametrize(("lesson_id", "step"), STEPS, ids=[f"{a}-{b + 1}" for a, b in STEPS])
def test_every_step_sets_up_its_scene(runner, lesson_id, step):
    # Disturb the scene first: a set-up starts from the robot's defaults, whatever was running.
    runner.submit(cmd.UpdateParams.of(gamma=12345.0, lambda_o=3.0))
    runner.submit(cmd.SetJointLock(0, True))
    runner.advance(5)
    frame = _set_up(runner, lesson_id, step)
    scene = next(x for x in LESSONS if x.id == lesson_id).steps[step].scene
    s = runner.session
    assert frame.error is None and frame.loading is None
    assert frame.lesson.lesson == lesson_id and frame.lesson.step == step
    assert not (frame.notice or "").startswith(("rejected", "command failed")), frame.notice
    p = frame.params
    if scene.case is not None:
        assert frame.case == scene.case and s.case.setup is not None
        assert frame.robot.name == s.case.setup.robot
        np.testing.assert_allclose(frame.arms["main"].q, s.case.setup.q0)
    else:
        assert frame.case is None and frame.robot.name == scene.robot
        preset = "default" if scene.preset in (None, "default") else scene.preset
        np.testing.assert_array_equal(frame.arms["main"].q, s.model.presets[preset])
        assert frame.target_source == (scene.target or "drag")
        assert p.joint_mask is None and not frame.obstacle.enabled
        assert p.task == (scene.task or "pose")
        for name in ("gamma", "lambda_p", "lambda_o", "dls_delta", "dls_w0"):
            assert getattr(p, name) == pytest.approx(scene.gains.get(name, getattr(DEFAULTS, name))), name
        assert frame.trajectory_speed == pytest.approx(scene.gains.get("speed", 1.0))
    assert p.method == (scene.method or ("fi" if scene.case is None else p.method))
    ghosts = lesson_player.DEFAULT_GHOSTS if scene.ghosts is None else scene.ghosts
    assert frame.ghosts == tuple(g for g in GHOST_METHODS if g in ghosts)
    assert frame.filter_open == scene.filter_view
    assert frame.ellipsoid_view[0] == scene.ellipsoids
    assert frame.plots == scene.plots
    if scene.obstacle is not None:
        assert frame.obstacle.enabled == scene.obstacle
    # The scene runs: a few steps later the analysis is there when the view is open, and nothing failed.
    frame = runner.advance(20)
    assert frame.error is None
    assert (frame.filter is not None) == scene.filter_view


def test_next_and_back_walk_the_steps_and_stop_at_the_ends(runner):
    runner.submit(tc.SelectLesson("singularity", 0))
    frame = runner.process_pending()
    assert th.step_lesson(frame.lesson, -1) is None
    runner.submit(th.step_lesson(frame.lesson, +1))
    frame = runner.process_pending()
    assert frame.lesson.step == 1 and frame.lesson.title == LESSONS[0].steps[1].title
    last = frame.lesson.steps - 1
    runner.submit(tc.SelectLesson("singularity", last))
    assert th.step_lesson(runner.process_pending().lesson, +1) is None


@pytest.mark.parametrize(
    ("command", "match"),
    [
        (tc.SelectLesson("calculus", 0), r"lesson='calculus': expected one of 'singularity'"),
        (tc.SelectLesson("pinv", 9), r"lesson step=9: expected an integer in \[0, 1\]"),
        (tc.SelectLesson("pinv", True), r"lesson step=True"),
        (tc.SetPlots(("error", "fun")), r"plot='fun': expected one of 'error'"),
    ],
)
def test_bad_lesson_commands_are_refused(runner, command, match):
    runner.submit(command)
    frame = runner.process_pending()
    assert frame.notice.startswith("rejected")
    assert re.search(match, frame.notice), frame.notice


def test_a_step_whose_scene_the_session_refuses_says_why(ur5):
    bad = Lesson("bad", "Bad", (LessonStep("one", "text " * 20, Scene(robot="ur5", preset="upside down")),))
    r = Runner(ur5, ghosts=())
    try:
        r.session.teaching.lessons = lesson_player.LessonCursor((bad,))
        r.submit(tc.SetUpLessonStep())
        frame = r.settle()
        assert "rejected" in frame.notice and "preset='upside down'" in frame.notice
    finally:
        r.stop()


def test_the_plots_shown_follow_the_frame(ur5):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    demo = Demo(server, Runner(ur5, ghosts=()), {"ur5": ("ur5", None)})
    try:
        demo.runner.submit(tc.SetPlots(("error", "sigma")))
        demo.runner.advance(30)
        demo.render_once()
        frame = demo.runner.frame
        visible = {c.column for c in charts(frame) if demo.gui.plots.visible(c.column)}
        assert visible == {CHOSEN["error"], CHOSEN["sigma"]}
        assert all(shown(c, frame) == demo.gui.plots.visible(c.column) for c in charts(frame))
        # The Lessons folder shows the step, and its Set up button sets it up.
        panel = demo.gui.teach.lessons
        demo.runner.submit(tc.SelectLesson("filtering", 1))
        demo.runner.process_pending()
        demo.render_once()
        assert LESSONS[3].steps[1].title in panel.gui_text.content and not panel.gui_back.disabled
        panel.gui_set_up.value = True
        demo.runner.settle()
        demo.render_once()
        assert demo.runner.frame.params.gamma == pytest.approx(100.0)
        assert demo.gui.teach.filter.gui_open.value is True
    finally:
        demo.stop()
        server.stop()


def _lesson_with_plots() -> tuple[str, int]:
    return next((lesson.id, k) for lesson in LESSONS for k, step in enumerate(lesson.steps) if step.scene.plots)


@pytest.mark.parametrize(
    "leave",
    [
        ("robot switch", [cmd.SwitchRobot("planar_3r")]),
        ("Restore defaults", [cmd.RestoreDefaults()]),
        ("a case started and left", [cmd.LoadCase("case1"), cmd.SetTargetSource("drag")]),
        ("Show all charts", [th.show_all_plots()]),
    ],
    ids=lambda leave: leave[0],
)
def test_a_lesson_steps_chart_choice_ends_with_its_scene_and_every_chart_comes_back(make_demo, leave):
    demo = make_demo(robots.load("ur5"), robots=["ur5", "planar_3r"])
    lesson_id, step = _lesson_with_plots()
    _set_up(demo.runner, lesson_id, step)
    demo.runner.advance(30)
    demo.render_once()
    frame = demo.runner.frame
    assert frame.plots and demo.gui.gui_all_plots.visible
    assert {c.column for c in charts(frame) if demo.gui.plots.visible(c.column)} == {CHOSEN[n] for n in frame.plots}
    for command in leave[1]:
        demo.runner.submit(command)
        demo.runner.settle()
    demo.runner.advance(30)
    demo.render_once()
    frame = demo.runner.frame
    assert frame.plots == () and not demo.gui.gui_all_plots.visible
    applicable = {c.column for c in charts(frame) if not (c.column == "error_orientation" and frame.position_only)}
    assert {c.column for c in charts(frame) if demo.gui.plots.visible(c.column)} == applicable


def test_the_step_set_up_again_after_its_robot_loads_chooses_its_charts_again(runner):
    lesson_id, step = _lesson_with_plots()
    runner.submit(cmd.SwitchRobot("panda"))
    runner.settle()
    frame = _set_up(runner, lesson_id, step)  # the step's robot is installed first, then its charts chosen
    assert frame.robot.name == LESSONS[[x.id for x in LESSONS].index(lesson_id)].steps[step].scene.robot
    assert frame.plots == LESSONS[[x.id for x in LESSONS].index(lesson_id)].steps[step].scene.plots
