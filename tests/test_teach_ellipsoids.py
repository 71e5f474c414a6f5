"""Per-method ellipsoids in the demo: computed per arm at <= 10 Hz while on, in SI, drawn in
each arm's colour beside the kinematic one; the lesson's claim (out of reach, pinv stays a sphere at a joint
gain ~840 rad/s per m/s while the FI's flattens) checked with its numbers."""

from __future__ import annotations

import re

import numpy as np
import pytest
from fake_clock import FakeClock

import fi_core as fc
from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.ellipsoid_panel import CLOSED_TEXT, KINEMATIC_SCALE, METHOD_SCALE, MIN_SEMI


@pytest.fixture
def clocked(ur5):
    clock = FakeClock()
    r = Runner(ur5, clock=clock)
    yield r, clock
    r.stop()


def _run(runner, clock, seconds: float):
    """Run ``seconds`` of simulation in 0.1 s slices, the clock moving on so the watch computes each slice."""
    frame = runner.frame
    for _ in range(round(seconds / 0.1)):
        clock.now += 0.1
        frame = runner.advance(100)
    return frame


def test_off_computes_nothing(clocked):
    runner, clock = clocked
    frame = _run(runner, clock, 0.5)
    assert frame.ellipsoids is None and frame.ellipsoid_view == (False, "velocity", "linear")
    assert runner.session.teaching.ellipsoids.computed == 0


def test_at_a_regular_pose_every_method_produces_the_unit_sphere(clocked):
    runner, clock = clocked
    runner.submit(tc.SetEllipsoids(open=True))
    frame = _run(runner, clock, 1.0)
    f = frame.ellipsoids
    assert set(f.arms) == {"main", "dls", "pinv"} and f.kind == "velocity" and f.part == "linear"
    for e in f.arms.values():
        np.testing.assert_allclose(e.method_semi, 1.0, atol=1e-3)  # exact tracking in every direction
        assert np.linalg.det(e.method_axes) == pytest.approx(1.0)
    # The kinematic ellipsoid is the position Jacobian's: the same σ as its SVD (m/rad).
    main = f.arms["main"]
    J = frame.robot.chain.jacobian(runner.session.last_snapshots["main"].q, frame.ee_link, frame.ee_point)
    np.testing.assert_allclose(np.sort(main.kinematic_semi), np.sort(fc.singular_values(J[:3])), rtol=1e-9)
    # The readout is of the whole task Jacobian (the UR5 runs the pose task: 6 x 6).
    assert main.sigma_min == pytest.approx(fc.singular_values(J)[-1], rel=1e-9)
    assert main.w == pytest.approx(fc.manipulability(J), rel=1e-9)


def test_the_lesson_claim_out_of_reach_pinv_stays_a_sphere_and_pays_in_joint_speed(clocked):
    """Lesson "ellipsoids", step 2: at t = 3 s the stretched arm sits at the elbow singularity."""
    runner, clock = clocked
    runner.submit(tc.SelectLesson("ellipsoids", 1))
    runner.submit(tc.SetUpLessonStep())
    runner.settle()
    frame = _run(runner, clock, 3.0)
    assert frame.error is None and frame.target_source == "out of reach and back"
    arms = frame.ellipsoids.arms
    fi, dls, pinv = arms["main"], arms["dls"], arms["pinv"]
    assert max(fi.sigma_min, dls.sigma_min, pinv.sigma_min) < 1e-2  # every arm at (or right next to) the singularity
    assert pinv.produced[0] > 0.99  # a sphere: pinv still produces every commanded velocity...
    assert pinv.joint_gain > 500.0  # ...for ~840 rad/s per m/s (1/σ_min)
    for e in (fi, dls):
        assert e.produced[0] < 0.1  # flattened along the direction the arm cannot move in
        assert e.joint_gain < 2.0  # ~1.3 rad/s per m/s
        assert np.min(e.method_semi) < 0.1 * np.min(pinv.method_semi)


def test_force_is_the_dual_and_stays_finite_at_a_singularity(planar):
    clock = FakeClock()
    runner = Runner(planar, clock=clock)
    try:
        runner.submit(cmd.ApplyPreset("stretched singular"))  # all three links in line: σ_min = 0 exactly
        runner.submit(tc.SetEllipsoids(open=True, kind="force"))
        f = _run(runner, clock, 0.3).ellipsoids
        assert f.kind == "force"
        main = f.arms["main"]
        # In the plane: the regular axis 1/σ, the singular one capped (infinite); off the plane: no task row, 0.
        # Stretched, the tool moves only across the arm, σ = sqrt(4² + 2² + 1²) m/rad (joint-to-tool distances).
        sigma = np.sqrt(21.0)
        np.testing.assert_allclose(main.kinematic_semi, [1.0 / sigma, 1e3, 0.0], rtol=1e-9)
        assert abs(main.kinematic_axes[2, 2]) == pytest.approx(1.0)  # the zero axis is the plane's normal
        np.testing.assert_allclose(main.method_semi, [1.0, 1e3, 0.0], rtol=1e-2)  # FI: 1 / what it produces
        runner.submit(tc.SetEllipsoids(kind="velocity"))
        g = _run(runner, clock, 0.2).ellipsoids.arms["main"]
        np.testing.assert_allclose(g.kinematic_semi, [sigma, 0.0, 0.0], atol=1e-9)
    finally:
        runner.stop()


def test_the_angular_part_needs_the_pose_task(clocked):
    runner, clock = clocked
    runner.submit(tc.SetEllipsoids(open=True, part="angular"))
    f = _run(runner, clock, 0.2).ellipsoids
    assert f.part == "angular" and f.note is None  # the UR5 runs the pose task by default
    J = runner.frame.robot.chain.jacobian(runner.session.last_snapshots["main"].q, runner.frame.ee_link)[3:]
    np.testing.assert_allclose(np.sort(f.arms["main"].kinematic_semi), np.sort(fc.singular_values(J)), rtol=1e-9)
    runner.submit(cmd.UpdateParams.of(task="position"))
    f = _run(runner, clock, 0.2).ellipsoids
    assert f.part == "linear" and "no angular rows" in f.note


@pytest.mark.parametrize(
    ("command", "match"),
    [
        (tc.SetEllipsoids(open="yes"), r"ellipsoids='yes'.*True or False"),
        (tc.SetEllipsoids(kind="torque"), r"ellipsoid kind='torque'.*'velocity', 'force'"),
        (tc.SetEllipsoids(part="both"), r"ellipsoid part='both'.*'linear', 'angular'"),
    ],
)
def test_bad_ellipsoid_commands_are_refused(clocked, command, match):
    runner, _ = clocked
    runner.submit(command)
    frame = runner.process_pending()
    assert frame.notice is not None
    assert re.search(match, frame.notice), frame.notice
    assert frame.ellipsoid_view == (False, "velocity", "linear")


def test_a_centimetre_case_is_shown_in_si(ur5):
    clock = FakeClock()
    runner = Runner(ur5, clock=clock)
    try:
        runner.submit(cmd.LoadCase("case3"))
        runner.settle()
        runner.submit(tc.SetEllipsoids(open=True))
        frame = _run(runner, clock, 0.2)
        assert frame.units == "cm"
        snap = runner.session.last_snapshots["main"]
        J = frame.robot.chain.jacobian(snap.q, frame.ee_link, frame.ee_point)  # metres
        J = J if frame.params.task == "pose" else J[list(frame.params.position_axes)]
        active = np.array(frame.params.joint_mask if frame.params.joint_mask is not None else [True] * 6)
        e = frame.ellipsoids.arms["main"]
        assert e.sigma_min == pytest.approx(fc.singular_values(J[:, active])[-1], rel=1e-6)
        np.testing.assert_allclose(e.center, frame.ee_position, atol=0.05)  # m, not cm
    finally:
        runner.stop()


@pytest.fixture
def demo(ur5, make_demo):
    return make_demo(ur5, ghosts=("dls", "pinv"))


def test_the_panel_and_the_scene_follow_the_frame(demo):
    demo.render_once()
    panel = demo.gui.teach.ellipsoids
    drawn = demo.scene.method_ellipsoids
    assert panel.gui_readout.content == CLOSED_TEXT and not drawn.method["pinv"].visible
    assert demo.scene.ellipsoid.visible  # the kinematic one of the Simulation folder
    panel.gui_open.value = True  # as a browser would: the binding sends SetEllipsoids(open=True)
    demo.runner.advance(200)
    demo.render_once()
    f = demo.runner.frame.ellipsoids
    assert f is not None
    reach = demo.runner.frame.robot.geometry.reach
    for name in ("main", "dls", "pinv"):
        e = f.arms[name]
        assert drawn.method[name].visible and drawn.kinematic[name].visible
        np.testing.assert_allclose(drawn.method[name].position, e.center, atol=1e-6)
        expected = np.clip(e.method_semi * METHOD_SCALE * reach, MIN_SEMI * reach, reach)
        np.testing.assert_allclose(drawn.method[name].scale, expected, rtol=1e-6)
        expected = np.clip(e.kinematic_semi * KINEMATIC_SCALE["velocity"], MIN_SEMI * reach, reach)
        np.testing.assert_allclose(drawn.kinematic[name].scale, expected, rtol=1e-6)
    assert not drawn.method["fi"].visible  # no FI ghost: the main arm runs the FI
    assert not demo.scene.ellipsoid.visible  # replaced by the per-arm wireframes
    text = panel.gui_readout.content
    assert "| main: FI composite" in text and "pinv ghost" in text and f"{f.arms['pinv'].sigma_min:.3g}" in text
    assert f"1 ↦ {METHOD_SCALE * reach:.3g} m" in text
    panel.gui_kind.value = "force"
    demo.runner.advance(1)
    assert demo.runner.frame.ellipsoid_view == (True, "force", "linear")
    panel.gui_open.value = False
    demo.runner.advance(1)
    demo.render_once()
    assert not drawn.method["main"].visible and panel.gui_readout.content == CLOSED_TEXT
    assert demo.scene.ellipsoid.visible
