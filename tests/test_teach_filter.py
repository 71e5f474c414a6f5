"""The filter view: computed in the session at <= 10 Hz while open, carried in the frame,
shown in the panel and as an arrow in the 3D view, never NaN, nothing computed while closed."""

from __future__ import annotations

import numpy as np
import pytest

import fi_core as fc
import robots
from app.session import commands as cmd
from app.session import filter_watch
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.filter_panel import CLOSED_TEXT, FilterArrow, table


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clocked(ur5):
    clock = FakeClock()
    r = Runner(ur5, ghosts=(), clock=clock)
    yield r, clock
    r.stop()


def test_a_closed_view_computes_nothing_and_the_frame_carries_none(clocked):
    runner, clock = clocked
    for _ in range(5):
        clock.now += 0.2
        frame = runner.advance(10)
    assert frame.filter is None and not frame.filter_open
    assert runner.session.teaching.filter.computed == 0


def test_rho_converges_to_one_on_a_regular_pose_in_the_running_session(clocked):
    runner, clock = clocked
    runner.submit(tc.SetFilterView(True))
    runner.submit(cmd.UpdateParams.of(gamma=100.0))  # slow enough to see Theta(0) = 0 fill in
    runner.submit(cmd.ResetTheta())
    clock.now += 1.0
    first = runner.advance(1)
    assert first.filter_open and first.filter is not None
    # After 1 ms the weakest direction (tau = 1/(2 gamma sigma^2) ~ 0.1 s) is not inverted yet.
    assert first.filter.fi_fraction[5] < 0.01 and first.filter.tau[5] > 0.05
    clock.now += 1.0
    frame = runner.advance(2000)  # 2 s: about 20 times the largest tau
    f = frame.filter
    assert f.t == runner.session.last_main_snapshot.t and abs(f.t - runner.session.arms.main.t) <= 1e-3 + 1e-9
    assert f.sigma.shape == (6,) and np.all(np.diff(f.sigma) <= 1e-12) and f.sigma[-1] > 0.05
    np.testing.assert_allclose(f.fi_fraction, 1.0, atol=1e-3)
    np.testing.assert_allclose(f.tau, 1.0 / (2 * 100.0 * f.sigma**2), rtol=1e-9)  # composite law
    np.testing.assert_allclose(f.pinv_gain, 1.0 / f.sigma, rtol=1e-12)
    assert f.weakest == 5 and "inverted like pinv" in f.text
    assert "above 1 while σ grows" in table(f)  # the legend says what ρ > 1 means (over-inverting)
    # The arrow starts at the controlled point, along a unit direction, longer by sigma_min x 1 rad.
    np.testing.assert_allclose(f.arrow_start, frame.ee_position, atol=1e-12)
    reach = frame.robot.geometry.reach
    expected = filter_watch.ARROW_BASE * reach + filter_watch.ARROW_SCALE * f.sigma[5]
    assert np.linalg.norm(f.arrow_vector) == pytest.approx(expected)  # the UR5's weakest direction has a linear part


def test_the_analysis_runs_at_most_ten_times_per_second_of_the_runners_clock(clocked):
    runner, clock = clocked
    runner.submit(tc.SetFilterView(True))
    runner.advance(1)
    watch = runner.session.teaching.filter
    assert watch.computed == 1
    for _ in range(20):  # 20 publishes within 0.095 s: no new analysis
        clock.now += 0.095 / 20
        runner.advance(1)
    assert watch.computed == 1
    clock.now += 0.01
    runner.advance(1)
    assert watch.computed == 2


def test_closing_the_view_stops_the_computation(clocked):
    runner, clock = clocked
    runner.submit(tc.SetFilterView(True))
    clock.now += 1.0
    runner.advance(5)
    watch = runner.session.teaching.filter
    done = watch.computed
    runner.submit(tc.SetFilterView(False))
    for _ in range(10):
        clock.now += 0.5
        frame = runner.advance(5)
    assert watch.computed == done and frame.filter is None and not frame.filter_open


def test_a_baseline_main_arm_has_no_fi_numbers(clocked):
    runner, clock = clocked
    runner.submit(tc.SetFilterView(True))
    runner.submit(cmd.UpdateParams.of(method="dls"))
    clock.now += 1.0
    f = runner.advance(5).filter
    assert f.fi_fraction is None and f.method == "dls"
    assert "DLS inverts" in f.text
    assert "FI ρ" not in table(f) and "DLS" in table(f)


def test_the_filter_view_command_is_validated(clocked):
    runner, _ = clocked
    runner.submit(tc.SetFilterView("yes"))
    frame = runner.process_pending()
    assert frame.notice is not None and "filter view='yes'" in frame.notice
    assert not frame.filter_open


def test_a_centimetre_case_is_analysed_in_si(ur5):
    """Case III runs in centimetres: the filter view shows the same sigma as the metre Jacobian."""
    runner = Runner(ur5, ghosts=())
    try:
        runner.submit(cmd.LoadCase("case3"))
        runner.settle()
        runner.submit(tc.SetFilterView(True))
        frame = runner.advance(3)
        assert frame.units == "cm"
        s = runner.session
        main = s.arms.main
        q = main.q
        J = frame.robot.chain.jacobian(q, frame.ee_link, frame.ee_point)  # metres
        sigma_si = fc.singular_values(J)
        snap_q = s.last_main_snapshot.q
        J_snap = frame.robot.chain.jacobian(snap_q, frame.ee_link, frame.ee_point)
        np.testing.assert_allclose(np.sort(frame.filter.sigma), np.sort(fc.singular_values(J_snap)), rtol=1e-6)
        assert sigma_si.shape == frame.filter.sigma.shape
    finally:
        runner.stop()


def test_to_frame_never_lets_a_nan_reach_the_arrow():
    K = np.array([[1.0, 0.0], [0.0, 1e-3]])
    analysis = fc.filter_analysis.compute_filter_analysis(K, np.zeros((2, 2)), gamma=1.0, task_rows=2)
    f = filter_watch.to_frame(analysis, 0.0, "fi", np.array([np.nan, 0.0, 0.0]), reach=1.0)
    assert np.all(f.arrow_vector == 0.0) and np.all(np.isfinite(f.arrow_start))


@pytest.fixture
def demo(ur5, make_demo):
    return make_demo(ur5, ghosts=())


def test_the_panel_shows_the_numbers_and_the_arrow_follows_the_frame(demo):
    demo.render_once()
    panel = demo.gui.teach.filter
    assert panel.gui_table.content == CLOSED_TEXT and not demo.scene.filter_arrow.handle.visible
    panel.gui_open.value = True  # as a browser would: the binding sends SetFilterView(True)
    demo.runner.advance(200)
    demo.render_once()
    f = demo.runner.frame.filter
    assert f is not None
    text = panel.gui_table.content
    assert f"{f.sigma[0]:.3g}" in text and "FI τ" in text and f.text in text
    arrow = demo.scene.filter_arrow
    assert arrow.handle.visible
    np.testing.assert_allclose(arrow.handle.points[0], np.stack([f.arrow_start, f.arrow_start + f.arrow_vector]),
                               atol=1e-6)  # fmt: skip
    panel.gui_open.value = False
    demo.runner.advance(1)
    demo.render_once()
    assert not arrow.handle.visible and panel.gui_table.content == CLOSED_TEXT


def test_an_arrow_without_a_linear_part_is_hidden(demo):
    arrow = FilterArrow(demo.server, 0.1)
    K = np.eye(6)[:, :6]
    K[3:, :] *= 1e-3  # the weakest directions are rotations: no linear part
    analysis = fc.filter_analysis.compute_filter_analysis(K, None, task_rows=6)
    arrow.render(filter_watch.to_frame(analysis, 0.0, "pinv", np.zeros(3), 1.0))
    assert not arrow.handle.visible and arrow.shown is None


def test_every_bundled_robot_gets_a_finite_analysis():
    for name in ("planar_3r", "panda"):
        runner = Runner(robots.load(name), ghosts=())
        try:
            runner.submit(tc.SetFilterView(True))
            f = runner.advance(3).filter
            assert np.all(np.isfinite(f.sigma)) and np.all(np.isfinite(f.arrow_vector))
        finally:
            runner.stop()
