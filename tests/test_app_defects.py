"""Regression tests of defects the demo once had, on a headless server.

Each test names the defect it covers and failed on the code that had it.
"""

from __future__ import annotations

import ast
import dataclasses
import logging
import time
from pathlib import Path

import numpy as np
import pytest
import viser

import robots
from app.demo import Demo
from app.paper import cases
from app.session import case_player
from app.session import commands as cmd
from app.session.export import run_csv
from app.session.runner import Runner
from app.view import camera, plots, uplot_chart
from app.view.robot_view import GHOST_OPACITY
from app.view.scene import Scene

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


@pytest.fixture
def demo(server, ur5):
    d = Demo(server, Runner(ur5))
    yield d
    d.stop()


def show(demo, steps=0):
    """Apply what was queued (and the loads it started), step, draw the frame in the scene and the panel."""
    demo.runner.settle()
    demo.runner.advance(steps)
    demo.render_once()
    return demo.runner.frame


def fields(params):
    return {f.name: getattr(params, f.name) for f in dataclasses.fields(params) if f.name != "obstacle"}


# ------------------------------------------------------------------ defect 1: tinted robot at rest
def test_defect1_ghosts_are_hidden_at_rest_and_fade_in_when_they_part(demo):
    frame = show(demo, 50)
    assert frame.ghosts == ("dls", "pinv")
    for ghost in ("dls", "pinv"):  # at rest the view looks like --ghosts none: the robot in its own colours
        assert frame.arms[ghost].separation < 0.01
        assert demo.scene.robots[ghost].meshes and not any(m.visible for m in demo.scene.robots[ghost].meshes)
    demo.runner.submit(cmd.SetTarget((4.0, -3.0, 2.5), (0.0, 0.0, 1.0, 0.0)))  # far out: the methods part
    frame = show(demo, 1500)
    parted = [g for g in ("dls", "pinv") if frame.arms[g].separation > 0.05]
    assert parted
    for ghost in parted:
        meshes = demo.scene.robots[ghost].meshes
        assert all(m.visible for m in meshes) and meshes[0].opacity == pytest.approx(GHOST_OPACITY)
    demo.runner.submit(cmd.Reset())  # together again: hidden again
    show(demo, 1)
    assert not any(m.visible for g in ("dls", "pinv") for m in demo.scene.robots[g].meshes)


def test_a_hidden_ghost_is_not_posed_and_a_shown_one_is_posed_where_its_arm_is(demo):
    # A hidden ghost's poses were sent with every frame: 2 messages per joint and ghost, to every browser,
    # for nothing that shows (issue 22, item 11: they slowed a drag's frame). It is posed once it shows.
    frame = show(demo, 50)
    chain = frame.robot.chain

    def poses(name):
        return np.array([f.position for f in demo.scene.robots[name].frames[1:]])

    def expected(name, q):
        return chain.forward(q).T_world_joint[:, :3, 3]

    np.testing.assert_allclose(poses("main"), expected("main", frame.arms["main"].q), atol=1e-9)
    for ghost in frame.ghosts:
        assert demo.scene.robots[ghost].opacity == 0.0 and not np.any(poses(ghost)), ghost
    demo.runner.submit(cmd.SetTarget((4.0, -3.0, 2.5), (0.0, 0.0, 1.0, 0.0)))  # far out: the methods part
    frame = show(demo, 1500)
    parted = [g for g in frame.ghosts if demo.scene.robots[g].opacity > 0.0]
    assert parted
    for ghost in parted:
        np.testing.assert_allclose(poses(ghost), expected(ghost, frame.arms[ghost].q), atol=1e-6)


# ------------------------------------------------------------------ defect 2: the panel's echo
@pytest.mark.parametrize("name", list(cases.CASES))
def test_defect2_choosing_a_case_keeps_its_parameters_exactly(demo, name):
    label = next(k for k, v in demo.runner.frame.target_sources if v == name)
    demo.gui.gui_source.value = label
    show(demo, 5)
    demo.render_once()  # the panel shows the case's values...
    demo.runner.process_pending()  # ...and nothing it set came back as a command
    setup = case_player.build(name)
    got, want = fields(demo.runner.session.params), fields(setup.params)
    want["joint_speed_limit"] = got["joint_speed_limit"]  # the demo's speed limit (not part of the case)
    assert got == want
    assert demo.gui.gui_dls_w0.value[0] == pytest.approx(np.log10(demo.runner.frame.params.dls_w0))
    assert float(demo.gui.gui_dls_w0_box.value) == pytest.approx(demo.runner.frame.params.dls_w0, rel=1e-3)


@pytest.mark.parametrize("preset", ["shoulder singular", "elbow singular", "wrist singular"])
def test_defect2_presets_change_no_parameter(demo, preset):
    demo.gui.gui_lambda_p.value = 33.0
    show(demo)
    before = fields(demo.runner.session.params)
    demo.gui.gui_preset.value = preset
    demo.gui.gui_go_preset.value = True
    show(demo, 5)
    demo.render_once()
    demo.runner.process_pending()
    assert fields(demo.runner.session.params) == before


# ------------------------------------------------------------------ defect 3: time when leaving a case
def times(frame, arm="main"):
    return frame.history.buffers[arm].last()[:, 0]


def test_defect3_time_keeps_running_when_a_drag_leaves_a_case_and_the_locks_are_released(runner):
    runner.submit(cmd.LoadCase("case1"))
    runner.settle()
    frame = runner.advance(300)
    assert frame.params.joint_mask == (True, True, True, False, False, False)
    t_case = frame.t
    runner.submit(cmd.SetTarget(tuple(frame.target_position), tuple(frame.target_wxyz)))
    frame = runner.advance(300)
    assert frame.case is None and frame.t == pytest.approx(t_case + 0.3)
    assert "left case1" in frame.notice and "joint locks are released" in frame.notice
    assert frame.params.joint_mask is None
    for arm in frame.arms:
        t = times(frame, arm)
        assert len(t) > 50 and np.all(np.diff(t) > 0), arm
    rows = [line.split(",") for line in run_csv(frame.history, 6, {}).decode().splitlines()[1:]]
    for column in (2, 3):  # t_s (from the file's first row) and session_t_s
        csv_t = np.array([float(r[column]) for r in rows if r[0] == "main"])
        assert np.all(np.diff(csv_t) > 0)


def test_defect3_a_looping_case_keeps_time_increasing(runner):
    runner.submit(cmd.LoadCase("case2"))
    runner.settle()
    s = runner.session
    s.case.setup = dataclasses.replace(s.case.setup, duration=0.2)  # loop every 0.2 s
    frame = runner.advance(500)
    assert frame.case == "case2" and frame.t == pytest.approx(0.5)
    assert np.all(np.diff(times(frame)) > 0)


def test_reset_during_a_case_restarts_the_case(runner):
    runner.submit(cmd.LoadCase("case4"))
    runner.settle()
    runner.advance(300)
    runner.submit(cmd.Reset())
    frame = runner.advance(0)
    assert frame.case == "case4" and frame.t == 0.0 and len(times(frame)) == 0
    np.testing.assert_allclose(frame.arms["main"].q, case_player.build("case4").q0)


# ------------------------------------------------------------------ defect 4: the view reads only frames
def test_defect4_the_scene_draws_frames_of_any_robot_in_any_order_without_a_runner(server, ur5, planar):
    old = Runner(ur5).advance(10)
    new = Runner(planar).advance(10)
    scene = Scene(server, submit=lambda command: 0)
    for frame in (old, new, old):  # an old frame after a switch: it carries its own robot
        assert scene.render(frame)
        view = scene.robots["main"]
        T = frame.robot.chain.forward(frame.arms["main"].q).T_world_joint
        assert len(view.frames) == len(frame.robot.joint_names) + 1
        np.testing.assert_allclose(view.frames[-1].position, T[-1, :3, 3])


def test_defect4_no_view_module_reaches_into_the_runner_or_the_session():
    for path in sorted((REPO / "app" / "view").glob("*.py")):
        tree = ast.parse(path.read_text())
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not imported & {"app.session.runner", "app.session.session"}, path.name
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        assert not names & {"runner", "session"}, path.name


# ------------------------------------------------------------------ defect 5: w0 in the unit of the task
def test_defect5_w0_is_labelled_with_the_unit_of_the_task(demo):
    show(demo)
    assert demo.gui.gui_dls_w0.label.endswith("[m³]") and demo.runner.frame.w_unit == "m³"
    demo.gui.gui_robot.value = "planar_3r"
    show(demo)
    assert demo.gui.gui_dls_w0.label.endswith("[m²]") and "m²" in demo.gui.gui_dls_w0.hint


# ------------------------------------------------------------------ defect 6: Case III shows the trade-off
def test_defect6_case3_in_the_demo_shows_the_papers_trade_off(ur5):
    r = Runner(ur5, ghosts=())
    means = {}
    for lp, lo in ((100.0, 10.0), (10.0, 100.0)):
        r.submit(cmd.LoadCase("case3"))
        r.settle()
        r.submit(cmd.UpdateParams.of(lambda_p=lp, lambda_o=lo))
        r.submit(cmd.Reset())
        frame = r.advance(7900)
        assert frame.units == "cm" and frame.case == "case3"
        rows = frame.history.buffers["main"].last()
        keep = rows[:, 0] > cases.TRANSIENT
        means[lp, lo] = [
            float(rows[keep, frame.history.column(c)].mean()) for c in ("error_position", "error_orientation")
        ]
    # The larger gain wins: the position with (100, 10), the orientation with (10, 100) (in metres the
    # orientation would always win and the position errors would all be alike).
    assert means[100.0, 10.0][0] < 0.2 * means[10.0, 100.0][0]
    assert means[10.0, 100.0][1] < means[100.0, 10.0][1]
    # Shown in metres: the target is where the centimetre reference is, divided by 100.
    setup = case_player.build("case3")
    np.testing.assert_allclose(
        r.advance(0).target_position, setup.reference.sample(r.session.arms.main.t).position / 100
    )


@pytest.mark.parametrize("name", list(cases.CASES))
def test_defect6_the_panel_shows_each_cases_claim_and_what_to_watch(demo, name):
    demo.runner.submit(cmd.LoadCase(name))
    show(demo)
    text = demo.gui.gui_case_text.content
    assert demo.gui.gui_case_text.visible and cases.CASES[name].claim in text and case_player.WATCH[name] in text
    demo.runner.submit(cmd.SetTargetSource("drag"))
    show(demo)
    assert not demo.gui.gui_case_text.visible


# ------------------------------------------------------------------ defect 7: plot ticks
def test_defect7_tick_steps_are_ones_a_three_decimal_label_shows():
    # uPlot labels ticks with at most 3 decimals: a step of 2.5e-4 printed "0" at every tick.
    assert min(uplot_chart.INCRS) == 1e-3
    assert all(f"{step:.3f}" != "0.000" and float(f"{step:.3f}") == pytest.approx(step) for step in uplot_chart.INCRS)
    assert plots.tick_label(0.002) == "0.002" and plots.tick_label(2.5e5) == "2.5e5"
    assert plots.tick_label(1e-3) == "0.001"


def test_defect7_idle_charts_span_a_small_range_and_the_log_chart_a_fixed_labelled_one(demo):
    show(demo, 400)  # at rest: every error is 0
    handles = demo.gui.plots.handles
    assert handles["error_position"].scales["y"]["range"]["max"]["soft"] == 0.01  # 0 .. 1 cm, not 0 .. 100
    assert handles["error_position"].axes[1]["incrs"] == uplot_chart.INCRS
    log = handles["speed_commanded"]
    assert log.scales["y"]["range"] == list(plots.LOG_RANGE) and log.axes[1]["values"][0] == "0.001"
    assert min(map(min, log.data[1:])) >= plots.LOG_RANGE[0]  # a converged arm's 0 at the floor, not log(0)


# ------------------------------------------------------------------ defect 8: the camera frames the scene
def in_view(position, look_at, points):
    axis = (look_at - position) / np.linalg.norm(look_at - position)
    rays = points - position
    angles = np.arccos(np.clip(rays @ axis / np.linalg.norm(rays, axis=1), -1, 1))
    return np.all(angles < camera.FOV / 2)


@pytest.mark.parametrize("command", [cmd.SwitchRobot("puma560"), cmd.LoadCase("case4")])
def test_defect8_a_robot_switch_or_a_case_frames_robot_target_and_obstacle(demo, command):
    demo.runner.submit(command)
    frame = show(demo)
    position = np.array(demo.server.initial_camera.position)
    look_at = np.array(demo.server.initial_camera.look_at)
    points = frame.bounds()
    assert in_view(position, look_at, points)
    radius = 0.5 * np.linalg.norm(points.max(axis=0) - points.min(axis=0))
    assert np.linalg.norm(position - look_at) < 3 * radius / np.sin(camera.FOV / 2)  # not a speck
    if command == cmd.LoadCase("case4"):
        assert frame.obstacle.enabled and in_view(position, look_at, frame.obstacle.center[None])


def test_defect8_frame_view_button(demo):
    demo.server.initial_camera.position = (50.0, 0.0, 0.0)
    demo.gui.gui_frame_view.value = True
    position, look_at = camera.framing(demo.runner.frame.bounds(), planar=False)
    np.testing.assert_allclose(demo.server.initial_camera.position, position)
    np.testing.assert_allclose(demo.server.initial_camera.look_at, look_at)


# ------------------------------------------------------------------ defect 9: plots that do not apply
def test_defect9_position_only_hides_the_orientation_plot_and_units_follow_the_task(demo):
    show(demo, 20)
    assert demo.gui.plots.visible("error_orientation")
    assert "[m³]" in demo.gui.plots.handles["manipulability"].title
    demo.runner.submit(cmd.LoadCase("case4"))
    show(demo, 20)
    assert not demo.gui.plots.visible("error_orientation")
    assert "[m²]" in demo.gui.plots.handles["manipulability"].title


# ------------------------------------------------------------------ the Robot dropdown
@pytest.mark.parametrize("value", ["/etc/passwd", "../robots/models/ur5.urdf", "UR5", ""])
def test_robot_values_that_are_not_options_are_refused_and_nothing_is_read(ur5, value):
    loads = []
    r = Runner(ur5, load_model=lambda source, ee: loads.append(source))
    r.submit(cmd.SwitchRobot(value))
    frame = r.settle()
    assert loads == [] and frame.robot.name == "ur5"
    assert frame.notice.startswith("rejected") and "'panda'" in frame.notice


# ------------------------------------------------------------------ loading
def test_loading_runs_beside_stepping_and_switches_are_coalesced(ur5, planar):
    import threading

    release = threading.Event()
    loads = []

    def slow_load(source, ee):
        loads.append(source)
        release.wait(30)
        return robots.load(source)

    r = Runner(ur5, load_model=slow_load)
    r.submit(cmd.SwitchRobot("panda"))
    r.advance(5)
    deadline = time.monotonic() + 30  # the loader thread starts on its own schedule (a loaded CI machine)
    while not loads and time.monotonic() < deadline:
        r.advance(1)
    assert loads == ["panda"]
    steps = r.frame.t / r.dt
    for label in ["puma560", "zebra_zero", "panda"] * 6 + ["planar_3r"]:  # 19 switches while one loads
        r.submit(cmd.SwitchRobot(label))
        r.advance(5)  # stepping never waits for the load
    assert r.frame.robot.name == "ur5" and r.frame.t == pytest.approx((steps + 19 * 5) * r.dt)
    release.set()
    frame = r.settle()
    assert loads == ["panda", "planar_3r"]  # the one running, then only the latest
    assert frame.robot.name == "planar_3r" and frame.error is None


def test_a_failing_load_gives_one_notice_and_keeps_the_running_robot(ur5):
    def bad(source, ee):
        raise KeyError("main")

    r = Runner(ur5, load_model=bad)
    r.advance(10)
    r.submit(cmd.SwitchRobot("panda"))
    frame = r.settle()
    frame = r.advance(10)
    assert frame.robot.name == "ur5" and frame.error is None and frame.playing and frame.t == pytest.approx(0.02)
    assert "could not load robot 'panda'" in frame.notice and "KeyError" in frame.notice


# ------------------------------------------------------------------ widgets show what is in force
@pytest.mark.parametrize("value", [float("nan"), -1.0, 1e300])
def test_a_rejected_typed_value_snaps_back_to_the_value_in_force_without_a_command(demo, value):
    demo.gui.gui_lambda_p.value = value
    show(demo)
    assert demo.runner.session.params.lambda_p == 5.0 and demo.gui.gui_lambda_p.value == 5.0
    submitted = []
    demo.gui.bindings.submit = lambda command: submitted.append(command) or 0
    demo.render_once()
    assert submitted == []


# ------------------------------------------------------------------ a render error is reported once
def test_a_failing_frame_is_reported_once_and_the_view_recovers(demo, monkeypatch, caplog):
    calls = []

    def broken(frame):
        calls.append(frame.seq)
        raise ValueError("shape (1,) does not match (3,)")

    real = demo.scene.render
    monkeypatch.setattr(demo.scene, "render", broken)
    with caplog.at_level(logging.ERROR, logger="app.demo"):
        for _ in range(5):
            show(demo, 1)
    assert len(calls) == 5 and demo.failures == 5
    assert sum("could not show frame" in r.message for r in caplog.records) == 1
    monkeypatch.setattr(demo.scene, "render", real)
    frame = show(demo, 1)
    assert demo.scene.last_frame is frame
