"""The real GUI and scene on a headless viser server: controls set from Python change the simulation.

``handle.value = x`` runs the control's callbacks synchronously (buttons too), exactly the code a browser
triggers; the runner's queue is then drained synchronously, so no test sleeps (the threaded ones poll).
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest
import viser
from conftest import wait_for

import fi_core as fc
import robots
from app.demo import Demo
from app.session import commands as cmd
from app.session.arms import ARMS
from app.session.runner import Runner
from app.view import handlers
from app.view.status import status_text


def sim(demo, arm="main"):
    return demo.runner.session.arms.sims[arm]


def source_labels(demo):
    return dict(demo.runner.frame.target_sources)


@pytest.fixture
def demo(ur5):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    runner = Runner(ur5)
    d = Demo(server, runner, {name: (name, None) for name in robots.available()})
    yield d
    d.stop()
    server.stop()


def settle(demo, steps=1):
    """Apply what the controls queued (and the loads they started), step, show the result in scene and panel."""
    demo.runner.settle()
    demo.runner.advance(steps)
    demo.render_once()
    return demo.runner.frame


# ------------------------------------------------------------------ sliders
@pytest.mark.parametrize(
    ("control", "value", "field", "expected"),
    [
        ("gui_gamma", (6.0,), "gamma", 1e6),
        ("gui_gamma", (10.0,), "gamma", 1e10),
        ("gui_gamma_box", "5", "gamma", 5.0),
        ("gui_gamma_box", "2.5e5", "gamma", 2.5e5),
        ("gui_lambda_p", 50.0, "lambda_p", 50.0),
        ("gui_lambda_o", 2.0, "lambda_o", 2.0),
        ("gui_dls_delta", 0.2, "dls_delta", 0.2),
        ("gui_dls_w0", (-5.0,), "dls_w0", 1e-5),
        ("gui_dls_w0_box", "0.002", "dls_w0", 2e-3),
        ("gui_speed_limit", 20.0, "joint_speed_limit", 20.0),
    ],
)
def test_sliders_change_every_arm(demo, control, value, field, expected):
    getattr(demo.gui, control).value = value
    settle(demo)
    for arm in ARMS:
        assert getattr(sim(demo, arm).params, field) == pytest.approx(expected)


def test_log_sliders_show_their_value_in_the_box_beside_them(demo):
    demo.gui.gui_gamma.value = (7.0,)
    demo.gui.gui_dls_w0.value = (-2.0,)
    demo.gui.gui_alpha.value = (3.0,)
    settle(demo)
    assert demo.gui.gui_gamma_box.value == "1e7"
    assert demo.gui.gui_dls_w0_box.value == "0.01"
    assert demo.gui.gui_alpha_box.value == "1000"


def test_speed_and_time_scale_sliders(demo):
    demo.gui.gui_source.value = "circle"
    demo.gui.gui_speed.value = 2.5
    demo.gui.gui_time_scale.value = 0.5
    frame = settle(demo)
    assert frame.trajectory_speed == 2.5 and frame.time_scale == 0.5 and frame.target_source == "circle"


# ------------------------------------------------------------------ dropdowns
def test_method_dropdown(demo):
    for label, (method, law) in handlers.METHOD_CHOICES.items():
        demo.gui.gui_method.value = label
        frame = settle(demo)
        assert sim(demo).params.method == method
        if method == "fi":
            assert sim(demo).params.law == law
        assert frame.arms["main"].label == label  # the main arm is labelled as the dropdown names it


def test_task_dropdown_hides_the_rotation_rings_in_position_mode(demo):
    demo.gui.gui_task.value = "position only"
    settle(demo)
    assert demo.runner.session.params.task == "position" and demo.scene.target.disable_rotations
    demo.gui.gui_task.value = "full pose"
    settle(demo)
    assert demo.runner.session.params.task == "pose" and not demo.scene.target.disable_rotations


def test_target_dropdown_offers_drag_the_trajectories_and_the_cases(demo):
    labels = source_labels(demo)
    assert set(demo.gui.gui_source.options) == set(labels)
    assert {"drag", "circle", "line through singularity", "out of reach and back"} <= set(labels.values())
    assert {"case1", "case2", "case3", "case4"} <= set(labels.values())
    demo.gui.gui_source.value = "out of reach and back"
    frame = settle(demo, 500)
    assert frame.target_source == "out of reach and back"
    # The gizmo follows a trajectory.
    np.testing.assert_allclose(demo.scene.target.position, frame.target_position)


def test_choosing_a_case_study_switches_robot_and_sets_the_controls(demo):
    label = next(k for k, v in source_labels(demo).items() if v == "case4")
    demo.gui.gui_source.value = label
    frame = settle(demo, 10)
    assert frame.case == "case4" and frame.robot.name == "planar_3r"
    assert demo.gui.gui_obstacle.value is True  # the case's obstacle, shown in the panel
    assert demo.gui.gui_robot.value == "planar_3r" and len(demo.gui.gui_locks) == 3
    assert demo.gui.gui_gamma.value[0] == pytest.approx(np.log10(frame.params.gamma))
    assert demo.gui.gui_source.value == label


def test_robot_dropdown_rebuilds_scene_and_robot_controls(demo):
    demo.gui.gui_robot.value = "planar_3r"
    frame = settle(demo)
    assert frame.robot.name == "planar_3r" and demo.runner.session.chain.n_dof == 3
    assert len(demo.gui.gui_locks) == 3 and "folded singular" in demo.gui.gui_preset.options
    assert demo.scene.robots["main"].frames and demo.scene.last_frame.robot is frame.robot
    demo.gui.gui_locks[1].value = True
    settle(demo)
    assert demo.runner.session.params.joint_mask == (True, False, True)


def test_a_user_urdf_is_listed_first_and_can_be_left_and_reloaded():
    path = str(robots.load("planar_3r").urdf_path)
    model = robots.load(path)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    runner = Runner(model, model_source=(path, None))
    choices = {f"{model.name} (your URDF)": (path, None), "ur5": ("ur5", None)}
    demo = Demo(server, runner, choices)
    try:
        assert demo.gui.gui_robot.value == f"{model.name} (your URDF)"
        assert tuple(demo.gui.gui_robot.options) == tuple(choices)
        demo.gui.gui_robot.value = "ur5"
        frame = settle(demo)
        assert frame.robot.name == "ur5" and len(demo.gui.gui_locks) == 6
        demo.gui.gui_robot.value = f"{model.name} (your URDF)"
        frame = settle(demo)
        assert frame.robot.label == f"{model.name} (your URDF)" and len(frame.robot.joint_names) == 3
        assert tuple(demo.gui.gui_robot.options) == tuple(choices)  # no duplicate entry
    finally:
        demo.stop()
        server.stop()


def test_preset_and_reset_pose_buttons(demo, ur5):
    demo.gui.gui_preset.value = "wrist singular"
    demo.gui.gui_go_preset.value = True
    frame = settle(demo)
    np.testing.assert_allclose(frame.arms["main"].q, ur5.presets["wrist singular"], atol=1e-9)
    assert frame.warning is not None and "**Warning:**" in demo.gui.gui_status.content
    demo.gui.gui_reset_pose.value = True
    frame = settle(demo)
    np.testing.assert_allclose(frame.arms["main"].q, ur5.q_default, atol=1e-9)


def test_control_points_dropdown_and_obstacle_controls(demo):
    demo.gui.gui_obstacle.value = True
    demo.gui.gui_points.value = "joints"
    demo.gui.gui_radii.value = (0.05, 0.1, 0.2)
    demo.gui.gui_alpha.value = (2.0,)
    frame = settle(demo)
    obstacle = demo.runner.session.params.obstacle
    assert obstacle is not None and obstacle.alpha == pytest.approx(100.0)
    np.testing.assert_allclose(obstacle.radii, (0.05, 0.1, 0.2))
    assert frame.obstacle.control_point_mode == "joints" and len(frame.obstacle.points) == 7
    assert demo.scene.obstacle.visible and demo.scene.control_points.visible
    np.testing.assert_allclose(demo.scene.obstacle_shape.scale, (0.05, 0.1, 0.2))
    demo.gui.gui_obstacle.value = False
    settle(demo)
    assert demo.runner.session.params.obstacle is None and not demo.scene.obstacle.visible


# ------------------------------------------------------------------ checkboxes and buttons
def test_checkboxes(demo):
    demo.gui.gui_modified.value = False
    demo.gui.gui_ghost_dls.value = False
    demo.gui.gui_locks[0].value = True
    demo.gui.gui_ellipsoid.value = False
    demo.gui.gui_trails.value = False
    frame = settle(demo)
    assert demo.runner.session.params.modified is False
    assert frame.ghosts == ("pinv",) and not demo.scene.robots["dls"].root.visible
    assert demo.runner.session.params.joint_mask[0] is False
    assert not demo.scene.ellipsoid.visible and not demo.scene.show_trails
    demo.gui.gui_ghost_pinv.value = False
    frame = settle(demo)
    assert frame.ghosts == () and not demo.scene.robots["pinv"].root.visible


def test_play_step_reset_buttons(demo):
    settle(demo, 50)
    demo.gui.gui_play.value = True  # pause
    frame = settle(demo, 50)
    assert not frame.playing and demo.gui.gui_play.label == "Play"
    t = frame.t
    demo.gui.gui_step.value = True
    frame = settle(demo, 0)
    assert frame.t == pytest.approx(t + demo.runner.dt)
    demo.gui.gui_play.value = True  # play
    frame = settle(demo, 10)
    assert frame.playing and demo.gui.gui_play.label == "Pause"
    demo.gui.gui_reset.value = True
    frame = settle(demo, 0)
    assert frame.t == 0.0


def test_reset_theta_and_reset_target_buttons(demo):
    demo.runner.submit(cmd.SetTarget((0.3, 0.3, 0.5), (1.0, 0.0, 0.0, 0.0)))
    settle(demo, 100)
    demo.gui.gui_reset_theta.value = True
    demo.gui.gui_reset_target.value = True
    demo.runner.process_pending()
    assert not np.any(sim(demo).theta)
    frame = settle(demo, 0)
    np.testing.assert_allclose(frame.target_position, frame.ee_position, atol=1e-12)
    np.testing.assert_allclose(demo.scene.target.position, frame.target_position)


def test_export_button_downloads_the_csv_at_once(demo, monkeypatch):
    settle(demo, 100)
    sent = []
    monkeypatch.setattr(demo.server, "send_file_download", lambda name, data, **kw: sent.append((name, data, kw)))
    demo.gui.gui_export.value = True
    assert len(sent) == 1 and sent[0][0] == "fi-demo-ur5.csv"
    assert sent[0][2] == {"save_immediately": True}  # saved at once, no notification with a link to click
    assert sent[0][1].decode().splitlines()[0].startswith("arm,method,t_s,session_t_s,q1_rad")


def test_garbage_in_the_real_widgets_becomes_a_rejected_command_never_an_exception(demo):
    # What a browser can put into the panel's own widgets once viser has cast it to the widget's type (a
    # log slider's tuple of any length with any float, a slider's NaN or -1e300, a box's text, radii of the
    # wrong length, a gizmo's non-finite pose) goes the real way: widget -> binding -> handler -> command ->
    # session, which refuses it with a notice and changes nothing.
    session = demo.runner.session
    before, obstacle_before, ghosts = session.params, demo.runner.frame.obstacle, demo.runner.frame.ghosts
    notices = []
    for tuple_value, value, text in [
        ((1e9,), float("nan"), "abc"),  # 10 ** 1e9 overflows
        ((float("nan"),), float("inf"), "nan"),
        ((), float("-inf"), "1e999"),
        ((float("nan"), 2.0), -1e300, "-5"),
    ]:
        for control in ("gui_gamma", "gui_dls_w0", "gui_alpha"):
            getattr(demo.gui, control).value = tuple_value
            notices.append(settle(demo).notice)
        for control in ("gui_lambda_p", "gui_lambda_o", "gui_dls_delta", "gui_speed_limit", "gui_time_scale"):
            getattr(demo.gui, control).value = value
            notices.append(settle(demo).notice)
        for control in ("gui_gamma_box", "gui_dls_w0_box", "gui_alpha_box"):
            getattr(demo.gui, control).value = text  # not a positive number: the box sends nothing
    for radii in ((0.1, 0.2), (float("nan"), 0.1, 0.1)):
        demo.gui.gui_radii.value = radii
        notices.append(settle(demo).notice)
    for position in ((float("nan"), 0.0, 0.0), [0.3]):  # one element: refused before it is stored
        event = type("Event", (), {"target": type("Target", (), {"position": position, "wxyz": (1.0, 0.0, 0.0, 0.0)})})
        demo.scene.on_target_gizmo(event)
        notices.append(settle(demo).notice)
    assert all(n is not None and n.startswith("rejected") for n in notices), notices
    after, frame = session.params, demo.runner.frame
    for name in ("gamma", "lambda_p", "lambda_o", "dls_delta", "dls_w0", "joint_speed_limit", "method", "obstacle"):
        assert getattr(after, name) == getattr(before, name), name
    assert frame.obstacle.alpha == obstacle_before.alpha
    np.testing.assert_array_equal(frame.obstacle.radii, obstacle_before.radii)
    assert frame.ghosts == ghosts and frame.error is None and frame.playing and frame.time_scale == 1.0
    assert frame.target_position.shape == (3,) and np.all(np.isfinite(frame.target_position))


# ------------------------------------------------------------------ gizmos (only a browser fires them)
def test_gizmo_callbacks_queue_the_pose(demo):
    class Event:
        def __init__(self, position, wxyz):
            self.target = type("Target", (), {"position": np.array(position), "wxyz": np.array(wxyz)})()

    demo.scene.on_target_gizmo(Event((0.2, 0.4, 0.3), (1.0, 0.0, 0.0, 0.0)))
    demo.gui.gui_obstacle.value = True
    demo.scene.on_obstacle_gizmo(Event((0.1, 0.2, 0.3), (0.0, 1.0, 0.0, 0.0)))
    frame = settle(demo)
    np.testing.assert_allclose(frame.target_position, (0.2, 0.4, 0.3))
    np.testing.assert_allclose(demo.runner.session.params.obstacle.center, (0.1, 0.2, 0.3))
    np.testing.assert_allclose(demo.runner.session.params.obstacle.rotation, np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def _gizmo_message(gizmo, position, wxyz=(1.0, 0.0, 0.0, 0.0)):
    """What viser does with a gizmo message before its callback runs on the thread pool: store the pose
    (``SceneApi._handle_transform_controls_updates``); returns the event that callback then gets."""
    gizmo._impl.position, gizmo._impl.wxyz = np.array(position, dtype=float), np.array(wxyz, dtype=float)
    return type("Event", (), {"target": gizmo})()


def test_a_frame_drawn_between_a_gizmo_message_and_its_callback_does_not_lose_the_drag(demo):
    # The render thread used to put the gizmo back on the target in force as soon as the last command was
    # applied: a frame drawn in the moment between viser storing a drag's pose and the callback reading it
    # made the callback send the old pose (1 drag in 40 of benchmarks/drag_latency.py went nowhere).
    start = settle(demo).target_position.copy()
    first, second = start + np.array([0.05, 0.0, 0.0]), start
    demo.scene.on_target_gizmo(_gizmo_message(demo.scene.target, first))
    np.testing.assert_allclose(settle(demo).target_position, first, atol=1e-9)
    event = _gizmo_message(demo.scene.target, second)
    demo.runner.advance(5)
    demo.render_once()  # the render thread, before the callback
    np.testing.assert_allclose(demo.scene.target.position, second, atol=1e-9)
    demo.scene.on_target_gizmo(event)
    np.testing.assert_allclose(settle(demo).target_position, second, atol=1e-9)


def test_a_rejected_drag_puts_each_gizmo_back_on_the_pose_in_force(demo):
    demo.gui.gui_obstacle.value = True
    frame = settle(demo)
    target, center = frame.target_position.copy(), frame.obstacle.center.copy()
    for gizmo, handler in ((demo.scene.target, demo.scene.on_target_gizmo),
                           (demo.scene.obstacle, demo.scene.on_obstacle_gizmo)):  # fmt: skip
        handler(_gizmo_message(gizmo, target + 0.1, wxyz=(0.0, 0.0, 0.0, 0.0)))  # no orientation: refused
        assert settle(demo).notice.startswith("rejected")
    demo.render_once()
    np.testing.assert_allclose(demo.scene.target.position, target, atol=1e-9)
    np.testing.assert_allclose(demo.scene.obstacle.position, center, atol=1e-9)


# ------------------------------------------------------------------ scene and panel
def test_scene_follows_the_frame(demo):
    demo.gui.gui_source.value = "circle"
    frame = settle(demo, 300)
    np.testing.assert_allclose(demo.scene.ee_frame.position, frame.ee_position)
    view = demo.scene.robots["main"]
    T = demo.runner.session.model.chain.forward(frame.arms["main"].q).T_world_joint
    np.testing.assert_allclose(view.frames[-1].position, T[-1, :3, 3])
    shown = ("main", "target", *frame.ghosts)
    assert all(trail.visible == (name in shown) for name, trail in demo.scene.trails.items())
    assert not demo.scene.trails["fi"].visible  # the FI main arm has no FI ghost
    assert np.all(np.isfinite(demo.scene.ellipsoid.scale)) and min(demo.scene.ellipsoid.scale) > 0


def test_a_non_finite_frame_is_never_rendered(demo):
    frame = demo.runner.frame
    bad = dataclasses.replace(frame, seq=frame.seq + 1, ee_position=np.array([np.nan, 0.0, 0.0]))
    before = demo.scene.ee_frame.position.copy()
    assert demo.scene.render(bad) is False
    np.testing.assert_array_equal(demo.scene.ee_frame.position, before)


def test_status_line_shows_method_error_and_notice(demo, monkeypatch):
    frame = settle(demo, 20)
    assert demo.gui.gui_status.content.startswith("**FI composite (eq. 18)** on ur5")
    assert "steps/s" in demo.gui.gui_rate.content
    demo.gui.gui_lambda_p.value = 1e9  # typed far beyond the slider
    frame = settle(demo)
    assert "lambda_p" in demo.gui.gui_status.content
    monkeypatch.setattr(sim(demo, "dls"), "step", lambda dt: (_ for _ in ()).throw(fc.NumericalError("x")))
    frame = settle(demo, 5)
    assert frame.error is not None and "**Error:**" in demo.gui.gui_status.content
    assert "Reset" in status_text(frame)


def test_plots_have_one_series_per_running_arm(demo):
    settle(demo, 300)
    handle = demo.gui.plots.handles["error_position"]
    assert len(handle.data) == 4 and len(handle.data[0]) > 2  # t + FI, DLS, pinv
    assert all(np.all(np.isfinite(series)) for series in handle.data)
    assert len(demo.gui.plots.handles["residual"].data) == 2  # FI only
    demo.gui.gui_ghost_dls.value = False
    settle(demo, 50)
    assert len(demo.gui.plots.handles["error_position"].data) == 3


def test_demo_threads_run_and_stop_cleanly(ur5):
    before = set(threading.enumerate())
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    runner = Runner(ur5)
    demo = Demo(server, runner, {"ur5": ("ur5", None)}, pause_unwatched=False)
    demo.start()
    try:
        assert wait_for(lambda: runner.frame.t >= 0.2) and demo.running
        demo.gui.gui_gamma.value = (5.0,)  # from another thread while both run
        assert wait_for(lambda: runner.frame.params.gamma == pytest.approx(1e5))
    finally:
        demo.stop()
        server.stop()
    assert not demo.running
    wait_for(lambda: not (set(threading.enumerate()) - before), timeout=10)
    leftover = [t.name for t in set(threading.enumerate()) - before]
    assert leftover == []
