"""Every control does what a newcomer expects, headless.

Each test drives the real panel on a headless viser server (``handle.value = x`` runs the same callbacks a
browser triggers) or the runner synchronously, and checks the state change. The browser test
(``tests/test_browser.py``) checks items 1, 2 and 5 in a real page.
"""

from __future__ import annotations

import contextlib
import csv
import io
import threading
import time

import msgspec
import numpy as np
import pytest
import viser
import viser._messages as viser_messages  # the camera message a page sends first (protocol-level)
import websockets.sync.client
from conftest import wait_for

import robots
from app.demo import Demo
from app.session import case_player
from app.session import commands as cmd
from app.session.runner import Runner
from app.view import log_control, plots
from app.view.applicability import inapplicable
from app.view.bindings import PENDING_GRACE
from app.view.scene import COLORS


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def demo(ur5):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    d = Demo(server, Runner(ur5), {name: (name, None) for name in robots.available()})
    d.gui.bindings.clock = FakeClock()
    yield d
    d.stop()
    server.stop()


def settle(demo, steps=1):
    demo.runner.settle()
    demo.runner.advance(steps)
    demo.render_once()
    return demo.runner.frame


def type_into(demo, box, text):
    """Type as a browser does: one update per keystroke, then the grace after typing elapses."""
    for i in range(1, len(text) + 1):
        box.value = text[:i]
    demo.gui.bindings.clock.now += 10.0


def params(demo):
    return demo.runner.session.params


# ------------------------------------------------------------------ 1. value boxes beside log sliders
@pytest.mark.parametrize(
    ("text", "gamma"), [("5", 5.0), ("1e4", 1e4), ("100000", 1e5), ("0.5", 0.5), ("2.5e5", 2.5e5), ("3E6", 3e6)]
)
def test_gamma_box_takes_the_value_itself_and_the_slider_stays_logarithmic(demo, text, gamma):
    type_into(demo, demo.gui.gui_gamma_box, text)
    settle(demo)
    assert params(demo).gamma == pytest.approx(gamma)
    assert demo.gui.gui_gamma.value[0] == pytest.approx(np.clip(np.log10(gamma), 0.0, 10.0))
    assert demo.gui.gui_gamma_box.value == text  # the user's spelling stays while it is the value in force


def test_the_box_shows_the_value_not_the_exponent(demo):
    demo.gui.gui_alpha.value = (0.0,)  # the slider at 10^0
    demo.gui.gui_gamma.value = (5.0,)
    settle(demo)
    assert demo.runner.session.obstacle.alpha == pytest.approx(1.0)
    assert demo.gui.gui_alpha_box.value == "1" and demo.gui.gui_gamma_box.value == "1e5"


def test_partial_text_sends_nothing_and_snaps_back_after_typing(demo):
    applied = demo.runner.process_pending().applied
    for text in ("1e", "", "0", "0.", "1e-"):
        demo.gui.gui_gamma_box.value = text
    demo.runner.process_pending()
    assert demo.runner.frame.applied == applied and params(demo).gamma == 1e4  # no command at all
    demo.gui.bindings.clock.now += log_control.TYPING_GRACE + 1.0
    demo.render_once()
    assert demo.gui.gui_gamma_box.value == "1e-"  # being typed in (a longer grace): left alone
    demo.gui.bindings.clock.now += 10.0
    demo.render_once()
    assert demo.gui.gui_gamma_box.value == "1e4"  # then it shows the value in force


@pytest.mark.parametrize("text", ["abc", "-3", "-", "nan", "inf", "1..2", "1e4x"])
def test_text_that_can_never_be_a_value_is_refused_by_name_and_the_box_snaps_back(demo, text):
    demo.gui.gui_gamma_box.value = text
    frame = settle(demo)
    assert params(demo).gamma == 1e4
    assert frame.notice == f"rejected: invalid Γ={text!r}: expected {log_control.EXPECTED}"
    assert demo.gui.gui_gamma_box.value == text  # the typing grace first (a slip can still be corrected)
    demo.gui.bindings.clock.now += log_control.TYPING_GRACE + 0.1  # far less than a partial input's wait
    demo.render_once()
    assert demo.gui.gui_gamma_box.value == "1e4"  # what others and late joiners see is the value in force


def test_a_valid_entry_clears_the_notice_of_an_earlier_refusal(demo):
    demo.gui.gui_gamma_box.value = "abc"
    assert settle(demo).notice.startswith("rejected: invalid Γ")
    demo.runner.submit(cmd.SetIdle(False))  # the server's own commands leave it
    assert settle(demo).notice.startswith("rejected: invalid Γ")
    demo.gui.bindings.clock.now += 10.0
    type_into(demo, demo.gui.gui_gamma_box, "2e4")
    frame = settle(demo)
    assert params(demo).gamma == 2e4 and frame.notice is None


@pytest.mark.parametrize(
    ("text", "partial"),
    [("", True), ("1", True), ("1e", True), ("1e-", True), ("0.", True), (".5", True), ("2,5", True),
     ("abc", False), ("-", False), ("-1", False), ("nan", False), ("1e4x", False), ("1..2", False)],
)  # fmt: skip
def test_partial_input_is_what_more_typing_can_make_a_number(text, partial):
    assert log_control.is_partial(text) is partial


def test_a_cleared_box_is_not_rewritten_between_slow_keystrokes(demo):
    # A loaded browser may take seconds between keys: "" then "1", "1e", "1e5" must give 1e5, never "1e4e5".
    for text in ("", "1", "1e", "1e5"):
        demo.gui.gui_gamma_box.value = text
        demo.runner.process_pending()
        demo.gui.bindings.clock.now += 3.0
        demo.render_once()
        assert demo.gui.gui_gamma_box.value == text
    settle(demo)
    assert params(demo).gamma == 1e5


def test_a_value_the_session_refuses_is_shown_as_refused_and_the_box_snaps_back(demo):
    demo.gui.gui_gamma_box.value = "1e300"  # pasted (typed, "1e3" on the way would be applied first)
    demo.gui.bindings.clock.now += 10.0
    frame = settle(demo)
    assert params(demo).gamma == 1e4 and "gamma" in frame.notice
    assert demo.gui.gui_gamma_box.value == "1e4"


class WatchedLock:
    """A lock that sets ``contended`` when a thread has to wait for it (someone else holds it)."""

    def __init__(self, lock) -> None:
        self.lock, self.contended = lock, threading.Event()

    def __enter__(self):
        if not self.lock.acquire(blocking=False):
            self.contended.set()
            self.lock.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.lock.release()


def browser_moves(slider, exponent: float) -> None:
    """What viser's event loop does with a browser's slider message before any callback runs."""
    slider._impl.value = (exponent,)
    slider._impl.update_timestamp = time.time()


def test_a_fast_drag_whose_callbacks_finish_out_of_order_ends_at_the_last_value(demo):
    # viser runs browser callbacks concurrently on a thread pool: the callback of a mid-drag move (10^8) may
    # reach the session after the final one (10^10). The last command must still carry the final value.
    bindings, slider = demo.gui.bindings, demo.gui.gui_gamma
    binding = next(b for b in bindings.items if b.handle is slider)
    real_submit = bindings.submit
    held, release = threading.Event(), threading.Event()

    def submit(command):
        if not held.is_set():  # the first callback is held in submit while the drag goes on
            held.set()
            assert release.wait(60), "the test never released the first callback"
        return real_submit(command)

    bindings.submit = submit
    waiting = WatchedLock(bindings._lock)  # says when a second callback waits for the first to finish
    bindings._lock = waiting
    event = viser.GuiEvent(client=None, client_id=0, target=slider)  # what viser passes (no client needed)
    browser_moves(slider, 8.0)
    early = threading.Thread(target=bindings.on_update, args=(binding, event))
    early.start()
    assert held.wait(60)
    browser_moves(slider, 10.0)  # the drag's end arrives while the first callback is still running
    late = threading.Thread(target=bindings.on_update, args=(binding, event))
    late.start()
    # Release the first callback only once the late one has either run through (the bug: its command goes
    # first) or is waiting its turn: no timing decides which of the two the test sees.
    assert wait_for(lambda: not late.is_alive() or waiting.contended.is_set(), timeout=60)
    release.set()
    early.join(60)
    late.join(60)
    settle(demo)
    assert params(demo).gamma == pytest.approx(1e10)
    assert slider.value == (10.0,)


def test_a_frame_never_overwrites_a_move_whose_callback_has_not_run_yet(demo):
    settle(demo)
    slider = demo.gui.gui_gamma
    binding = next(b for b in demo.gui.bindings.items if b.handle is slider)
    browser_moves(slider, 7.0)
    demo.render_once()  # a frame of Gamma = 1e4 comes before the move's callback has run
    assert slider.value == (7.0,)
    demo.gui.bindings.on_update(binding, viser.GuiEvent(client=None, client_id=0, target=slider))  # late
    settle(demo)
    assert params(demo).gamma == pytest.approx(1e7) and slider.value == (7.0,)
    demo.gui.gui_gamma.value = (6.0,)  # a change from Python (its callback runs at once) is not pending
    settle(demo)
    assert params(demo).gamma == pytest.approx(1e6)


def test_a_move_whose_callback_never_comes_is_shown_as_not_applied_after_the_grace(demo):
    # viser drops a move's callback when its client left in between: the widget must not keep showing a
    # value nobody applied (the other browsers see it too).
    settle(demo)
    slider = demo.gui.gui_gamma
    browser_moves(slider, 7.0)
    settle(demo)
    assert slider.value == (7.0,)  # within the grace: perhaps the callback is only late
    demo.gui.bindings.clock.now += PENDING_GRACE + 1.0
    settle(demo)
    assert params(demo).gamma == pytest.approx(1e4) and slider.value == (4.0,)


def test_values_the_panel_sets_in_the_boxes_never_become_commands(demo):
    demo.runner.submit(cmd.UpdateParams.of(gamma=3e5, dls_w0=2e-4))
    settle(demo)
    applied = demo.runner.process_pending().applied
    demo.render_once()
    demo.runner.process_pending()
    assert demo.gui.gui_gamma_box.value == "3e5" and demo.gui.gui_dls_w0_box.value == "2e-4"
    assert demo.runner.frame.applied == applied  # nothing came back


@pytest.mark.parametrize(
    ("value", "text"), [(1e4, "1e4"), (2.5e5, "2.5e5"), (0.5, "0.5"), (100.0, "100"), (1e-3, "1e-3"), (0.05, "0.05")]
)
def test_format_value(value, text):
    assert log_control.format_value(value) == text
    assert log_control.parse_value(text) == pytest.approx(value)


# ------------------------------------------------------------------ 2. the comparison never disappears
@pytest.mark.parametrize(
    ("method", "ghosts"),
    [("fi", ("dls", "pinv")), ("pinv", ("fi", "dls")), ("dls", ("fi", "pinv")), ("transpose", ("fi", "dls", "pinv"))],
)
def test_the_ghosts_are_the_other_methods(runner, method, ghosts):
    runner.submit(cmd.SetTarget((0.3, 0.3, 0.4), (1.0, 0.0, 0.0, 0.0)))
    runner.advance(200)
    runner.submit(cmd.UpdateParams.of(method=method, law="composite"))
    frame = runner.advance(200)
    assert frame.ghosts == ghosts and set(frame.arms) == {"main", *ghosts}
    sims = runner.session.arms.sims
    assert sims["main"].params.method == method
    assert [sims[g].params.method for g in ghosts] == list(ghosts)  # each ghost its own method, no duplicate
    if "fi" in ghosts:
        assert frame.arms["fi"].label.startswith("FI composite")
        assert sims["fi"].t == pytest.approx(0.2)  # started when it appeared (its own clock)


def test_a_ghost_that_appears_starts_from_the_main_arm_and_its_old_rows_are_dropped(runner):
    runner.advance(100)
    with runner.lock:
        q_main = runner.session.arms.main.q.copy()
    runner.submit(cmd.UpdateParams.of(method="pinv"))
    runner.process_pending()
    with runner.lock:
        np.testing.assert_allclose(runner.session.arms.sims["fi"].q, q_main)
    frame = runner.advance(50)
    t_fi = frame.history.buffers["fi"].last()[:, 0]
    assert len(t_fi) == 5 and t_fi[0] >= 0.1  # only rows since it appeared


def test_the_ghost_checkbox_of_the_main_method_is_greyed(demo):
    demo.gui.gui_method.value = "pinv"
    frame = settle(demo, 20)
    assert demo.gui.gui_ghost_pinv.disabled and "duplicate" in demo.gui.gui_ghost_pinv.hint
    assert not demo.gui.gui_ghost_fi.disabled and frame.ghosts == ("fi", "dls")
    assert demo.scene.robots["fi"].root.visible and not demo.scene.robots["pinv"].root.visible
    assert COLORS["fi"] not in (COLORS["main"], COLORS["dls"], COLORS["pinv"])


# ------------------------------------------------------------------ 3. controls that do not apply
def test_fi_controls_are_greyed_without_an_fi_arm(demo):
    demo.gui.gui_method.value = "pinv"
    settle(demo)
    assert not demo.gui.gui_gamma.disabled  # the FI ghost is shown: Γ drives it
    demo.gui.gui_ghost_fi.value = False
    settle(demo)
    for handle in (demo.gui.gui_gamma, demo.gui.gui_gamma_box, demo.gui.gui_modified, demo.gui.gui_reset_theta):
        assert handle.disabled and "FI only" in handle.hint
    demo.gui.gui_method.value = "FI composite (eq. 18)"
    settle(demo)
    assert not demo.gui.gui_gamma.disabled and not demo.gui.gui_modified.disabled
    assert "FI only" not in demo.gui.gui_gamma.hint


def test_dls_delta_is_greyed_without_a_dls_arm_and_w0_stays_live(demo):
    assert not demo.gui.gui_dls_delta.disabled  # the DLS ghost is on by default
    demo.gui.gui_ghost_dls.value = False
    settle(demo)
    assert demo.gui.gui_dls_delta.disabled and "DLS only" in demo.gui.gui_dls_delta.hint
    assert not demo.gui.gui_dls_w0.disabled and "warning" in demo.gui.gui_dls_w0.hint
    demo.gui.gui_method.value = "DLS"
    settle(demo)
    assert not demo.gui.gui_dls_delta.disabled


def test_lambda_o_is_greyed_in_a_position_only_task(demo):
    demo.gui.gui_task.value = "position only"
    settle(demo)
    assert demo.gui.gui_lambda_o.disabled and "position-only" in demo.gui.gui_lambda_o.hint
    assert not demo.gui.plots.visible("error_orientation")
    demo.gui.gui_task.value = "full pose"
    settle(demo)
    assert not demo.gui.gui_lambda_o.disabled


def test_inapplicable_lists_nothing_by_default(runner):
    assert inapplicable(runner.frame) == {}


# ------------------------------------------------------------------ 4. settings and defaults
def test_a_case_does_not_carry_its_settings_to_the_next_robot(runner):
    defaults = runner.session.defaults
    runner.submit(cmd.LoadCase("case4"))
    runner.settle()
    assert runner.frame.params.dls_w0 == pytest.approx(0.5) and runner.frame.robot.name == "planar_3r"
    runner.submit(cmd.SwitchRobot("panda"))
    runner.settle()
    frame = runner.advance(300)
    assert frame.robot.name == "panda"
    for field in ("gamma", "lambda_p", "lambda_o", "dls_delta", "dls_w0", "task", "modified"):
        assert getattr(frame.params, field) == getattr(defaults, field), field
    assert frame.warning is None  # no false "near singular" at the Panda's default pose


def test_a_robot_switch_keeps_the_method_and_the_speed_limit(runner):
    runner.submit(cmd.UpdateParams.of(method="dls", gamma=3e6, lambda_p=40.0))
    runner.submit(cmd.SetSpeedLimit(10.0))
    runner.submit(cmd.SwitchRobot("zebra_zero"))
    frame = runner.settle()
    assert frame.robot.name == "zebra_zero"
    assert frame.params.method == "dls" and frame.params.joint_speed_limit == 10.0
    assert frame.params.gamma == 1e4 and frame.params.lambda_p == runner.session.defaults.lambda_p


def test_reset_keeps_the_settings_and_restore_defaults_restores_them(demo):
    demo.gui.gui_gamma.value = (7.0,)
    demo.gui.gui_dls_delta.value = 0.2
    demo.gui.gui_dls_w0.value = (-2.0,)
    demo.gui.gui_ghost_pinv.value = False
    demo.gui.gui_time_scale.value = 0.5
    settle(demo, 100)
    demo.gui.gui_reset.value = True
    frame = settle(demo, 0)
    assert frame.t == 0.0 and params(demo).gamma == pytest.approx(1e7)  # Reset restarts the run only
    demo.gui.gui_restore.value = True
    frame = settle(demo, 0)
    defaults = demo.runner.session.defaults
    for field in ("gamma", "dls_delta", "dls_w0", "lambda_p", "task", "method", "joint_speed_limit"):
        assert getattr(params(demo), field) == getattr(defaults, field), field
    assert frame.ghosts == ("dls", "pinv") and frame.time_scale == 1.0 and frame.t == 0.0
    assert "restored" in frame.notice
    demo.render_once()
    assert demo.gui.gui_gamma_box.value == "1e4" and demo.gui.gui_dls_delta.value == pytest.approx(0.03)


def test_restore_defaults_during_a_case_restores_the_case(runner):
    runner.submit(cmd.LoadCase("case2"))
    runner.settle()
    runner.advance(100)
    runner.submit(cmd.UpdateParams.of(gamma=1e8, lambda_p=99.0))
    runner.submit(cmd.RestoreDefaults())
    frame = runner.advance(10)
    setup = case_player.build("case2")
    assert frame.case == "case2" and frame.params.gamma == pytest.approx(float(setup.params.gamma))
    assert frame.params.lambda_p == pytest.approx(float(setup.params.lambda_p))


# ------------------------------------------------------------------ 5. export
def test_a_burst_of_clicks_from_one_client_is_one_export(demo, monkeypatch):
    settle(demo, 100)
    sent = []

    def send(name, data, **kwargs):
        demo.gui.exporter.on_click(click)  # a second click while the first is still in flight
        sent.append(name)

    click = type("Click", (), {"client": None})()
    monkeypatch.setattr(demo.server, "send_file_download", send)
    demo.gui.exporter.on_click(click)
    assert sent == ["fi-demo-ur5.csv"] and demo.gui.exporter.dropped == 1
    demo.gui.exporter.on_click(click)  # once done, the next click exports again
    assert len(sent) == 2


def test_exported_csv_reads_with_the_plain_csv_reader(demo, monkeypatch):
    settle(demo, 300)
    got = {}
    monkeypatch.setattr(demo.server, "send_file_download", lambda name, data, **kw: got.update(data=data))
    demo.gui.gui_export.value = True
    rows = list(csv.DictReader(io.StringIO(got["data"].decode())))
    assert {r["arm"] for r in rows} == {"main", "dls", "pinv"}
    assert float(rows[0]["t_s"]) == 0.0 and all(len(r) == len(rows[0]) for r in rows)


# ------------------------------------------------------------------ 6 and 7. plots, status, intro, case I
def test_sigma_min_and_w_plots_carry_the_dls_threshold_and_the_speed_plot_the_limit(demo, ur5):
    demo.runner.submit(cmd.SetTargetSource("line through singularity"))
    frame = settle(demo, 6000)
    handles = demo.gui.plots.handles
    assert "sigma_min" in handles and handles["sigma_min"].series[-1]["label"] == "w0 mapped to σ_min"
    w0_line = handles["manipulability"].data[-1]
    np.testing.assert_allclose(w0_line, frame.params.dls_w0)
    np.testing.assert_allclose(handles["speed_commanded"].data[-1], frame.params.joint_speed_limit)
    # The mapped line: sigma_min is below it exactly where w is below w0 (main arm's series).
    w, w_line = handles["manipulability"].data[1], w0_line
    sigma, sigma_line = handles["sigma_min"].data[1], handles["sigma_min"].data[-1]
    positive = w > 0
    np.testing.assert_array_equal((sigma < sigma_line)[positive], (w < w_line)[positive])
    assert np.any(w < w_line) and np.any(w > w_line)  # the line crosses the singular neighbourhood


def test_the_mapped_threshold_is_filled_where_w_is_zero(runner):
    frame = runner.advance(20)
    chart = next(c for c in plots.charts(frame) if c.column == "sigma_min")
    column = frame.history.column
    rows = np.zeros((3, len(frame.history.columns)))
    np.testing.assert_array_equal(plots.threshold(chart, frame, rows, column), 0.0)  # nothing to map
    rows[:, column("manipulability")] = (2e-3, 0.0, 4e-3)
    rows[:, column("sigma_min")] = (0.1, 1e-17, 0.1)
    w0 = frame.params.dls_w0
    np.testing.assert_allclose(plots.threshold(chart, frame, rows, column), (0.1 * w0 / 2e-3, 0.0375, 0.1 * w0 / 4e-3))


def test_status_line_lives_outside_the_scrolling_controls_and_the_intro_names_the_target(demo):
    assert demo.gui.gui_status.content.startswith("**FI composite")
    assert "yellow ball" in demo.gui.gui_title.content
    assert COLORS["target"] not in ((0xFF, 0, 0), (0, 0xFF, 0), (0, 0, 0xFF))
    green = COLORS["target"][1] > 1.5 * max(COLORS["target"][0], COLORS["target"][2])
    assert not green  # the gizmo's arrows and rings are red, green, blue


def test_case_one_says_why_pinv_has_the_largest_error_here(runner):
    runner.submit(cmd.LoadCase("case1"))
    frame = runner.settle()
    assert "speed limit" in frame.case_text and "Fig. 4" in frame.case_text and "50 rad/s" in frame.case_text


# ------------------------------------------------------------------ 8. idle without a browser
def test_nobody_watching_pauses_stepping_without_a_time_jump(ur5):
    clock = FakeClock()
    r = Runner(ur5, clock=clock)
    clock.now += 0.05
    assert r.tick() == 50
    t = r.frame.t
    r.submit(cmd.SetIdle(True))
    clock.now += 30.0  # half a minute nobody connected
    assert r.tick() == 0 and r.frame.t == t
    r.submit(cmd.SetIdle(False))
    clock.now += 0.004
    assert r.tick() == 4  # resumes where it stopped: nothing owed for the idle time
    assert r.frame.t == pytest.approx(t + 0.004)


def test_set_idle_is_validated(runner):
    runner.submit(cmd.SetIdle("yes"))
    runner.process_pending()
    assert "idle" in runner.session.notice and not runner.session.idle


@contextlib.contextmanager
def page_connection(demo):
    """A websocket as viser's page opens it (the subprotocol names viser's version), open for the block; viser
    counts a client as connected once it has sent its camera."""
    url = f"ws://127.0.0.1:{demo.server.get_port()}"
    protocol = [f"viser-v{viser.__version__}"]
    with websockets.sync.client.connect(url, open_timeout=20, subprotocols=protocol, max_size=None) as ws:  # type: ignore[list-item]
        camera = viser_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(1.0, 1.0, 1.0), fov=1.0, near=0.01, far=100.0,
            image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0),
        )  # fmt: skip
        ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        yield ws


def test_the_demo_idles_until_a_browser_connects_and_after_it_leaves(demo):
    demo.runner.process_pending()
    assert not demo.watched and demo.runner.session.idle
    with page_connection(demo):
        assert wait_for(lambda: demo.watched)
        assert wait_for(lambda: not demo.runner.process_pending() or not demo.runner.session.idle)
    assert wait_for(lambda: not demo.watched)
    demo.runner.process_pending()
    assert demo.runner.session.idle


class _WaitRecorder(threading.Event):
    """An event that says when a thread has started waiting on it."""

    def __init__(self) -> None:
        super().__init__()
        self.waiting = threading.Event()

    def wait(self, timeout: float | None = None) -> bool:
        self.waiting.set()
        return super().wait(timeout)


def test_a_browser_that_connects_wakes_the_idle_render_thread_at_once(demo, monkeypatch):
    # The idle render thread looked again only every IDLE_PERIOD: a page opened just after its look waited up to
    # 0.5 s for its first frame (the first drag of benchmarks/drag_latency.py took 280 ms). With a look every
    # 10 minutes, only the connection can wake it within the deadline.
    monkeypatch.setattr("app.demo.IDLE_PERIOD", 600.0)
    demo._connected = _WaitRecorder()
    demo.start()
    assert demo._connected.waiting.wait(60), "the render thread never went idle"
    renders = demo.scene._renders
    with page_connection(demo):
        assert wait_for(lambda: demo.scene._renders > renders, timeout=60), "no frame drawn after the connection"


def test_the_status_line_keeps_every_ghost_on_one_line_and_the_speed_limit_box_shows_two_decimals(make_demo, ur5):
    # At 1280 x 800 the floating status panel has room for about 7 lines: one line per ghost pushed the
    # notice out of view. And 2 pi read "6.28318" in a box cut at 5 digits.
    demo = make_demo(ur5)
    demo.runner.submit(cmd.ApplyPreset("shoulder singular"))
    demo.runner.advance(50)
    demo.render_once()
    text = demo.gui.gui_status.content
    ghost_lines = [line for line in text.split("  \n") if "ghost" in line]
    assert len(ghost_lines) == 1 and "DLS " in ghost_lines[0] and "pinv " in ghost_lines[0], text
    assert demo.gui.gui_speed_limit.value == round(2 * np.pi, 2)
