"""The demo's joint-limit mode: the command, its validation, the frame's margins, the
cases (always without limits), a robot switch, and the Joint limits folder and chart on a headless server."""

from __future__ import annotations

import re

import numpy as np
import pytest
import viser

import fi_core as fc
import robots
from app.demo import Demo
from app.paper import cases
from app.session import commands as cmd
from app.session.joint_limits import MARGIN, JointLimitSettings, limits_of
from app.session.runner import Runner


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def apply(runner, command):
    runner.submit(command)
    return runner.process_pending()


def test_the_mode_is_off_by_default_and_the_frame_shows_each_arms_margin(runner, ur5):
    frame = runner.frame
    assert not frame.joint_limits.enabled and frame.params.joint_limits is None
    # UR5 home: the elbow at pi/2 is the joint nearest a limit (pi); the others have +-2 pi.
    for name in runner.session.arms.running:  # main and the ghosts shown
        assert frame.joint_limits.margins[name] == pytest.approx(np.pi / 2)


def test_turning_the_mode_on_and_off_changes_every_arm(runner, ur5):
    frame = apply(runner, cmd.SetJointLimits(enabled=True, gain=2.0))
    for name in runner.session.arms.sims:
        prm = runner.session.arms.sims[name].params
        assert prm.joint_limits is not None and prm.joint_limits.n == 6 and prm.joint_limits.gain == 2.0
        assert not prm.joint_limit_clamp
        assert runner.session.arms.sims[name].theta.shape[-1] == 7  # pose rows + the limit row
    assert frame.joint_limits.enabled and frame.joint_limits.gain == 2.0
    np.testing.assert_array_equal(frame.params.joint_limits.upper, ur5.chain.upper)
    frame = apply(runner, cmd.SetJointLimits(clamp=True))
    assert all(sim.params.joint_limit_clamp for sim in runner.session.arms.sims.values())
    assert frame.joint_limits.clamp
    frame = apply(runner, cmd.SetJointLimits(enabled=False))
    assert frame.params.joint_limits is None and not frame.params.joint_limit_clamp
    assert frame.joint_limits.clamp  # remembered for the next time the mode is on
    assert runner.session.arms.main.theta.shape[-1] == 6


def test_the_margin_is_a_quarter_of_a_short_range():
    chain = fc.Chain(
        [
            fc.Joint("short", "revolute", "base", "l1", np.eye(4), [0, 0, 1], lower=-0.1, upper=0.1),
            fc.Joint("long", "revolute", "l1", "l2", np.eye(4), [0, 1, 0], lower=-2.0, upper=2.0),
            fc.Joint("free", "revolute", "l2", "l3", np.eye(4), [1, 0, 0]),
        ]
    )
    np.testing.assert_allclose(limits_of(chain, 1.0).margin, [0.05, MARGIN, MARGIN])


@pytest.mark.parametrize(
    ("command", "match"),
    [
        (cmd.SetJointLimits(enabled="yes"), r"invalid joint limits enabled='yes': expected True or False"),
        (cmd.SetJointLimits(clamp=1), r"invalid joint limits clamp=1: expected True or False"),
        (
            cmd.SetJointLimits(gain=float("nan")),
            r"invalid joint limit gain=nan: expected a finite number in \[0.01, 100\]",
        ),
        (cmd.SetJointLimits(gain=1e9), r"invalid joint limit gain=1000000000.0"),
        (cmd.SetJointLimits(gain=True), r"invalid joint limit gain=True"),
        (cmd.SetJointLimits(gain="2"), r"invalid joint limit gain='2'"),
        (cmd.UpdateParams.of(joint_limits=None), r"invalid parameter='joint_limits'"),
        (cmd.UpdateParams.of(joint_limit_clamp=True), r"invalid parameter='joint_limit_clamp'"),
    ],
)
def test_bad_values_are_rejected_and_nothing_changes(runner, command, match):
    apply(runner, cmd.SetJointLimits(enabled=True))
    before = runner.session.params
    apply(runner, command)
    assert runner.session.notice.startswith("rejected") and re.search(match, runner.session.notice)
    assert runner.session.params is before and runner.session.joint_limits == JointLimitSettings(enabled=True)


def _drive_behind(runner, steps=3000):
    """Drag the Panda's target behind it at shoulder height; the smallest margin of the main arm on the way."""
    quat = runner.frame.ee_wxyz
    apply(runner, cmd.SetTarget((-0.5, 0.0, 0.3), tuple(quat)))
    lowest = np.inf
    for _ in range(steps // 100):
        lowest = min(lowest, runner.advance(100).joint_limits.margins["main"])
    return lowest


def test_a_target_behind_the_panda_crosses_a_limit_unless_the_mode_is_on(panda):
    free, held = Runner(panda), Runner(panda)
    try:
        for r in (free, held):
            apply(r, cmd.UpdateParams.of(task="position"))
        apply(held, cmd.SetJointLimits(enabled=True))
        assert _drive_behind(free) < -0.3  # past a limit, and the frame says so
        assert _drive_behind(held) > 0.0
    finally:
        free.stop()
        held.stop()


def test_a_robot_switch_keeps_the_mode_with_the_new_robots_limits(runner, panda):
    apply(runner, cmd.SetJointLimits(enabled=True, clamp=True))
    apply(runner, cmd.SwitchRobot("panda"))
    frame = runner.settle()
    assert frame.robot.name == "panda" and frame.joint_limits.enabled
    assert frame.params.joint_limits.n == 7 and frame.params.joint_limit_clamp
    np.testing.assert_array_equal(frame.joint_limits.lower, panda.chain.lower)


@pytest.mark.parametrize("name", list(cases.CASES))
def test_the_paper_cases_run_without_joint_limits(runner, name):
    assert cases.build(name).params.joint_limits is None
    apply(runner, cmd.SetJointLimits(enabled=True))
    apply(runner, cmd.LoadCase(name))
    frame = runner.settle()
    assert frame.case == name and not frame.joint_limits.enabled
    assert all(runner.session.arms.sims[n].params.joint_limits is None for n in runner.session.arms.running)


def test_the_folder_and_the_chart_on_a_headless_server(ur5):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    runner = Runner(ur5)
    demo = Demo(server, runner, {name: (name, None) for name in robots.available()})
    try:
        controls = demo.gui.joint_limit_controls
        runner.advance(300)
        demo.render_once()
        assert controls.gui_clamp.disabled and not controls.gui_enabled.value
        data = controls.gui_plot.data
        # t, the 0 line, one series per running arm
        assert len(data) == 2 + len(runner.session.arms.running) and len(data[0]) > 2
        np.testing.assert_allclose(data[2], np.pi / 2, atol=0.05)  # the UR5's elbow, pi/2 from its limit
        y = controls.gui_plot.scales["y"]["range"]  # the browser's fit always includes the limit, 0
        assert y["min"] == {"soft": 0.0, "mode": 1, "pad": 0.0} and y["max"]["soft"] > 0
        controls.gui_enabled.value = True
        controls.gui_gain.value = 1.0  # log10: alpha_l = 10
        runner.settle()
        demo.render_once()
        prm = runner.session.params
        assert prm.joint_limits is not None and prm.joint_limits.gain == pytest.approx(10.0)
        assert not controls.gui_clamp.disabled and controls.gui_gain.label == "αl = 10"
        controls.gui_clamp.value = True
        runner.settle()
        assert runner.session.params.joint_limit_clamp
    finally:
        demo.stop()
        server.stop()


def test_the_status_warns_when_the_main_arm_is_past_a_joint_limit(runner):
    import dataclasses

    from app.session.joint_limits import JointLimitFrame
    from app.view.status import status_text

    frame = runner.advance(1)
    assert "past a joint limit" not in status_text(frame)
    chain = frame.robot.chain
    q = np.clip(np.array(frame.arms["main"].q), chain.lower + 0.5, chain.upper - 0.5)
    q[1] = chain.lower[1] - 0.25  # as a case or a drag can leave it, with the mode off
    past = JointLimitFrame.of(runner.session.joint_limits, chain, {"main": q})
    text = status_text(dataclasses.replace(frame, joint_limits=past))
    assert "past a joint limit by 0.25 rad" in text and "Respect joint limits" in text
