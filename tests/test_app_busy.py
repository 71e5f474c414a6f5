"""Slow actions show a busy sign at once, and the same robot is never loaded or sent to the browser twice.

Headless: a Demo on a local viser server, driven synchronously. The slow parts are made slow on purpose (a
load that waits on an event), so nothing here depends on the machine's speed.
"""

from __future__ import annotations

import threading

import pytest
import viser
from conftest import wait_for

import robots
from app.demo import Demo
from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.status import BUSY


# ------------------------------------------------------------------ robots.shared
def test_a_bundled_robot_is_shared_and_a_file_is_not():
    assert robots.shared("ur5") is robots.shared("ur5")
    assert robots.shared("ur5") is not robots.shared("ur5", ee_link="wrist_3_link")
    assert robots.shared("ur5", ee_link="wrist_3_link").ee_link == "wrist_3_link"
    model = robots.shared("puma560")
    with pytest.raises(ValueError, match="read-only"):
        model.chain.lower[0] = 0.0  # shared, so nobody can change it for the others
    with pytest.raises(robots.UnknownRobotError, match="ur5"):  # names the bundled robots
        robots.shared("ur6")
    with pytest.raises(robots.UnknownRobotError):
        robots.shared(str(robots.BUNDLED["ur5"].locate()))  # a file may change: never shared


# ------------------------------------------------------------------ no second load
@pytest.fixture
def counted_urdfs(monkeypatch):
    """How many times each robot's display URDF (its meshes) is read."""
    reads: dict[str, int] = {}
    original = robots.RobotModel.new_urdf

    def new_urdf(self):
        reads[self.name] = reads.get(self.name, 0) + 1
        return original(self)

    monkeypatch.setattr(robots.RobotModel, "new_urdf", new_urdf)
    return reads


def test_restore_defaults_and_a_step_on_the_robot_shown_keep_its_meshes(make_demo):
    demo = make_demo(robots.shared("ur5"))
    demo.runner.advance(10)
    demo.render_once()
    views = dict(demo.scene.robots)
    meshes = [m for v in views.values() for m in v.meshes]
    for commands in ([cmd.RestoreDefaults()], [tc.SelectLesson("singularity", 1), tc.SetUpLessonStep()]):
        for c in commands:
            demo.runner.submit(c)
        demo.runner.settle()
        demo.runner.advance(10)
        demo.render_once()
        assert demo.scene.robots == views and [m for v in views.values() for m in v.meshes] == meshes
        assert demo.scene.last_frame.robot.model is robots.shared("ur5")


def test_a_robot_shown_before_is_not_read_again(make_demo, counted_urdfs):
    demo = make_demo(robots.shared("ur5"), robots=["ur5", "puma560"])
    for name in ("puma560", "ur5", "puma560", "ur5"):
        demo.runner.submit(cmd.SwitchRobot(name))
        demo.runner.settle()
        demo.render_once()
        assert demo.scene.last_frame.robot.name == name
    # Each robot's meshes were read at most once (the UR5's perhaps before this test, by another one).
    assert counted_urdfs.get("puma560") == 1 and counted_urdfs.get("ur5", 0) <= 1


# ------------------------------------------------------------------ busy signs
def test_a_load_shows_a_busy_line_and_the_lesson_button_says_so_until_it_is_installed(ur5):
    release = threading.Event()

    def slow_load(source, ee):
        assert release.wait(60)
        return robots.shared(source, ee)

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    choices = {name: (name, None) for name in ("ur5", "puma560")}
    demo = Demo(server, Runner(ur5, load_model=slow_load, robot_choices=choices), choices)
    try:
        demo.runner.submit(cmd.SwitchRobot("puma560"))
        demo.runner.process_pending()
        demo.render_once()
        status = demo.gui.gui_status.content
        assert status.startswith(f"{BUSY} **Loading the robot 'puma560'…**"), status
        lessons = demo.gui.teach.lessons
        assert lessons.gui_set_up.disabled and "loading" in lessons.gui_set_up.label
        release.set()
        demo.runner.settle()
        demo.render_once()
        assert BUSY not in demo.gui.gui_status.content and demo.runner.frame.robot.name == "puma560"
        assert not lessons.gui_set_up.disabled and lessons.gui_set_up.label == "Set up this step"
    finally:
        release.set()
        demo.stop()
        server.stop()


def test_the_busy_line_is_on_the_page_before_the_new_robots_meshes_are_sent(make_demo, monkeypatch):
    demo = make_demo(robots.shared("ur5"), robots=["ur5", "planar_3r"])
    seen = []
    build = demo.scene.build
    monkeypatch.setattr(demo.scene, "build", lambda frame: (seen.append(demo.gui.gui_status.content), build(frame)))
    demo.runner.submit(cmd.SwitchRobot("planar_3r"))
    demo.runner.settle()
    demo.render_once()
    assert seen and seen[0].startswith(f"{BUSY} **Showing the planar_3r…**"), seen


def test_the_export_button_says_it_is_preparing_the_csv_while_it_is_built(make_demo):
    demo = make_demo(robots.shared("ur5"))
    demo.runner.advance(20)
    demo.render_once()
    exporter, button = demo.gui.exporter, demo.gui.gui_export
    started, release = threading.Event(), threading.Event()
    latest = exporter.latest

    def slow_latest():
        started.set()
        assert release.wait(60)
        return latest()

    exporter.latest = slow_latest
    click = threading.Thread(target=exporter.on_click, args=(None,))
    click.start()
    try:
        assert started.wait(60)
        assert button.disabled and button.label == "Preparing the CSV…"
    finally:
        release.set()
        click.join(60)
    assert wait_for(lambda: not button.disabled and button.label == "Download CSV", 60) and exporter.sent == 1
