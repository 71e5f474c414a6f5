"""The demo's session (app.session) driven by commands through the runner, synchronously and on its thread.

No viser here: these tests queue commands as the view's handlers would and assert on the simulations.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from conftest import wait_for

import fi_core as fc
from app import trajectories
from app.defaults import DEFAULT_SPEED_LIMIT
from app.paper import cases
from app.session import commands as cmd
from app.session.arms import method_label
from app.session.runner import Runner

ARMS = ("main", "dls", "pinv")
"""The arms running by default: the FI main arm and the DLS and pinv ghosts (no FI ghost of an FI arm)."""


def sim(runner, arm="main"):
    """The fi_core.Simulation of an arm (the runner's thread is stopped in these tests)."""
    return runner.session.arms.sims[arm]


def qdot_columns(runner, arm, rows):
    """(rows, n) joint velocities recorded for an arm."""
    buf = runner.session.recorder.history.buffers[arm]
    first = buf.column("qdot1")
    return buf.last(rows)[:, first : first + runner.session.chain.n_dof]


def finite_frame(frame) -> bool:
    arrays = [a.q for a in frame.arms.values()]
    arrays += [frame.ee_position, frame.target_position, frame.target_wxyz, frame.obstacle.points]
    return all(np.all(np.isfinite(a)) for a in arrays)


# ------------------------------------------------------------------ initial state
def test_initial_frame_has_every_arm_at_home_with_the_target_on_the_end_effector(runner, ur5):
    frame = runner.frame
    assert set(frame.arms) == set(ARMS)
    for arm in frame.arms.values():
        np.testing.assert_allclose(arm.q, ur5.q_default)
    np.testing.assert_allclose(frame.target_position, ur5.fk(ur5.q_default)[:3, 3], atol=1e-12)
    assert frame.target_source == "drag" and frame.playing and frame.error is None
    assert frame.params.joint_speed_limit == DEFAULT_SPEED_LIMIT
    assert frame.params.task == "pose"  # a spatial arm starts on the full pose
    assert frame.robot.name == "ur5" and len(frame.robot.joint_names) == 6


def test_advance_steps_every_arm_by_dt(runner):
    frame = runner.advance(25)
    assert frame.t == pytest.approx(25 * runner.dt)
    for name in ARMS:
        assert sim(runner, name).t == pytest.approx(25 * runner.dt)


def test_constructor_rejects_bad_dt_and_ghost(ur5):
    with pytest.raises(fc.InvalidParameterError, match="dt"):
        Runner(ur5, dt=0.0)
    with pytest.raises(fc.InvalidParameterError, match=r"ghost.*dls, pinv"):
        Runner(ur5, ghosts=("transpose",))


# ------------------------------------------------------------------ target
def test_dragging_the_target_makes_every_arm_track_it(runner, ur5):
    p0 = ur5.fk(ur5.q_default)[:3, 3]
    goal = p0 + np.array([0.05, -0.04, 0.03])
    runner.submit(cmd.SetTarget(tuple(goal), tuple(runner.frame.target_wxyz)))
    frame = runner.advance(3000)
    assert frame.target_source == "drag"
    np.testing.assert_allclose(frame.target_position, goal)
    for name in ARMS:
        assert frame.arms[name].diagnostics.error_position < 1e-3, name


def test_a_flood_of_gizmo_drags_is_coalesced_to_the_latest(runner):
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.5, 0.5, size=(500, 3))
    for p in points:
        runner.submit(cmd.SetTarget(tuple(p), (1.0, 0.0, 0.0, 0.0)))
        runner.submit(cmd.SetObstaclePose(tuple(p), (1.0, 0.0, 0.0, 0.0)))
    runner.submit(cmd.UpdateParams.of(lambda_p=7.0))
    assert len(runner._queue) == 3  # one drag of each kind, plus the slider
    runner.process_pending()
    np.testing.assert_allclose(runner.frame.target_position, points[-1])
    np.testing.assert_allclose(runner.frame.obstacle.center, points[-1])
    assert runner.session.params.lambda_p == 7.0


def test_reset_target_puts_it_on_the_end_effector(runner):
    runner.submit(cmd.SetTarget((0.3, 0.3, 0.3), (1.0, 0.0, 0.0, 0.0)))
    runner.advance(200)
    version = runner.frame.target_version
    runner.submit(cmd.ResetTargetToEndEffector())
    frame = runner.process_pending()
    # Exactly on the end-effector, and a new version: the view moves the gizmo there.
    np.testing.assert_allclose(frame.target_position, frame.ee_position, rtol=0, atol=1e-12)
    assert frame.target_version == version + 1


@pytest.mark.parametrize("name", trajectories.TRAJECTORIES)
def test_trajectories_start_at_the_current_target_and_move(runner, name):
    before = runner.frame.target_position.copy()
    runner.submit(cmd.SetTargetSource(name))
    frame = runner.advance(1)
    assert frame.target_source == name
    # The trajectory starts exactly at the target (at the time it was chosen, one step ago).
    np.testing.assert_allclose(
        sim(runner).reference.sample(sim(runner).t - runner.dt).position, before, rtol=0, atol=1e-12
    )
    later = runner.advance(2000)
    assert np.linalg.norm(later.target_position - before) > 0.05
    assert finite_frame(later)


def test_trajectory_speed_keeps_the_phase_continuous(runner):
    runner.submit(cmd.SetTargetSource("circle"))
    runner.advance(1500)
    main = sim(runner)
    before = main.reference.sample(main.t).position
    runner.submit(cmd.SetTrajectorySpeed(3.0))
    runner.process_pending()
    after = main.reference.sample(main.t)
    np.testing.assert_allclose(after.position, before, atol=1e-12)
    assert runner.frame.trajectory_speed == 3.0
    runner.submit(cmd.SetTrajectorySpeed(0.0))
    runner.process_pending()
    assert "trajectory speed" in runner.session.notice and runner.frame.trajectory_speed == 3.0


def test_unknown_target_source_is_rejected_with_the_valid_names(runner):
    runner.submit(cmd.SetTargetSource("spiral"))
    runner.process_pending()
    assert "spiral" in runner.session.notice and "circle" in runner.session.notice and "drag" in runner.session.notice
    assert runner.session.target.name == "drag"


def test_dragging_during_a_trajectory_switches_back_to_drag(runner):
    runner.submit(cmd.SetTargetSource("circle"))
    runner.advance(100)
    runner.submit(cmd.SetTarget((0.4, 0.1, 0.4), (1.0, 0.0, 0.0, 0.0)))
    frame = runner.advance(1)
    assert frame.target_source == "drag"
    np.testing.assert_allclose(frame.target_position, (0.4, 0.1, 0.4))


# ------------------------------------------------------------------ parameters
@pytest.mark.parametrize(
    ("field", "value"),
    [("gamma", 3e6), ("lambda_p", 12.0), ("lambda_o", 0.7), ("dls_delta", 0.1), ("dls_w0", 1e-4),
     ("task", "position"), ("modified", False), ("law", "left")],
)  # fmt: skip
def test_parameter_updates_reach_every_arm(runner, field, value):
    runner.submit(cmd.UpdateParams.of(**{field: value}))
    runner.advance(2)
    for name in ARMS:
        assert getattr(sim(runner, name).params, field) == value, name
    assert sim(runner, "dls").params.method == "dls"
    assert sim(runner, "pinv").params.method == "pinv"


def test_method_changes_only_the_main_arm(runner):
    runner.submit(cmd.UpdateParams.of(method="transpose"))
    frame = runner.advance(2)
    assert sim(runner).params.method == "transpose"
    assert frame.arms["main"].label == "transpose"
    assert sim(runner, "pinv").params.method == "pinv"


@pytest.mark.parametrize(
    ("changes", "match"),
    [({"gamma": -1.0}, "gamma"), ({"gamma": float("inf")}, "gamma"), ({"lambda_p": float("nan")}, "lambda_p"),
     ({"method": "magic"}, "method"), ({"joint_mask": (True,)}, "joint_mask"), ({"obstacle": None}, "obstacle")],
)  # fmt: skip
def test_bad_parameter_values_are_rejected_and_the_run_continues(runner, changes, match):
    before = runner.session.params
    runner.submit(cmd.UpdateParams.of(**changes))
    frame = runner.advance(5)
    assert match in frame.notice and frame.notice.startswith("rejected")
    assert runner.session.params == before
    assert frame.playing and frame.error is None and frame.t > 0


def test_unknown_command_is_reported(runner):
    runner.submit(object())
    runner.process_pending()
    assert runner.session.notice.startswith("unknown command")


def test_speed_limit_bounds_every_arm_and_is_validated(runner):
    runner.submit(cmd.SetSpeedLimit(0.5))
    runner.submit(cmd.SetTarget((0.1, 0.6, 0.9), (0.0, 1.0, 0.0, 0.0)))
    frame = runner.advance(300)
    for name in ARMS:
        assert sim(runner, name).params.joint_speed_limit == 0.5
        assert np.max(np.abs(qdot_columns(runner, name, 1))) <= 0.5 + 1e-9
    assert frame.arms["main"].diagnostics.speed_commanded >= frame.arms["main"].diagnostics.speed_applied
    runner.submit(cmd.SetSpeedLimit(-1.0))
    runner.process_pending()
    assert "joint speed limit" in runner.session.notice


# ------------------------------------------------------------------ joints and presets
def test_locked_joint_does_not_move(runner):
    runner.submit(cmd.SetJointLock(0, True))
    runner.submit(cmd.SetTarget((0.3, 0.4, 0.4), (1.0, 0.0, 0.0, 0.0)))
    q_before = sim(runner).q
    runner.advance(500)
    for name in ARMS:
        arm = sim(runner, name)
        assert arm.params.joint_mask == (False, True, True, True, True, True)
        assert arm.q[0] == q_before[0]
    assert np.any(sim(runner).q[1:] != q_before[1:])
    runner.submit(cmd.SetJointLock(0, False))
    runner.process_pending()
    assert runner.session.params.joint_mask is None  # every joint active again


def test_bad_joint_index_is_rejected(runner):
    runner.submit(cmd.SetJointLock(6, True))
    runner.process_pending()
    assert "joint index" in runner.session.notice and "[0, 5]" in runner.session.notice


def test_every_joint_locked_keeps_the_arm_still_and_finite(runner):
    for i in range(6):
        runner.submit(cmd.SetJointLock(i, True))
    runner.submit(cmd.SetTarget((5.0, 5.0, 5.0), (1.0, 0.0, 0.0, 0.0)))
    q0 = sim(runner).q
    frame = runner.advance(300)
    assert frame.error is None and finite_frame(frame)
    for name in ARMS:
        np.testing.assert_array_equal(sim(runner, name).q, q0)


@pytest.mark.parametrize("preset", ["shoulder singular", "elbow singular", "wrist singular"])
def test_singular_presets_teleport_every_arm_and_warn(runner, ur5, preset):
    runner.submit(cmd.ApplyPreset(preset))
    frame = runner.advance(1)
    for name in ARMS:
        np.testing.assert_allclose(frame.arms[name].q, ur5.presets[preset], atol=1e-12)
    np.testing.assert_allclose(frame.target_position, frame.ee_position, atol=1e-9)
    # At a singular pose of the 6 x 6 pose Jacobian, w = 0 < w0: the status line says so, with the value.
    assert frame.warning is not None and "w0" in frame.warning
    assert frame.arms["main"].diagnostics.manipulability < runner.session.params.dls_w0


def test_unknown_preset_lists_the_valid_ones(runner):
    runner.submit(cmd.ApplyPreset("upside down"))
    runner.process_pending()
    assert "upside down" in runner.session.notice and "wrist singular" in runner.session.notice


# ------------------------------------------------------------------ bad inputs never hurt the thread
@pytest.mark.parametrize("method", ["fi", "pinv", "dls", "transpose"])
def test_target_far_out_of_reach_keeps_every_arm_bounded(runner, method):
    runner.submit(cmd.UpdateParams.of(method=method))
    runner.submit(cmd.SetTarget((40.0, -30.0, 25.0), (0.0, 0.0, 1.0, 0.0)))
    frame = runner.advance(2000)
    assert frame.error is None and finite_frame(frame)
    limit = runner.session.params.joint_speed_limit
    for name in frame.arms:  # the main arm and the ghosts of the other methods
        qdot = qdot_columns(runner, name, 50)
        assert np.max(np.abs(qdot)) <= limit * (1 + 1e-9), name
    # pinv's commanded speed is not hidden by the limit: the plots show it exploding.
    assert frame.arms["main" if method == "pinv" else "pinv"].diagnostics.speed_commanded > 10 * limit


def test_gamma_and_alpha_at_the_sliders_maximum_stay_finite(runner):
    from app.view.panel import ALPHA_EXPONENT_RANGE, GAMMA_EXPONENT_RANGE

    runner.submit(cmd.UpdateParams.of(gamma=10.0 ** GAMMA_EXPONENT_RANGE[1]))
    runner.submit(cmd.UpdateObstacle(enabled=True, alpha=10.0 ** ALPHA_EXPONENT_RANGE[1], control_points="links"))
    runner.submit(cmd.SetObstaclePose(tuple(runner.frame.ee_position + 0.01), (1.0, 0.0, 0.0, 0.0)))
    runner.submit(cmd.SetTargetSource("out of reach and back"))
    frame = runner.advance(1500)
    assert frame.error is None and finite_frame(frame)
    obstacle = runner.session.params.obstacle
    assert obstacle is not None and obstacle.alpha == 10.0 ** ALPHA_EXPONENT_RANGE[1]


def test_gamma_at_the_cores_maximum_is_refused_with_a_message_and_reset_recovers(runner):
    # Typed values beyond the sliders, up to what fi_core accepts: a stiffness it cannot integrate at
    # dt = 1 ms. It refuses the step (state unchanged): the run pauses, says why, and Reset recovers.
    runner.submit(cmd.UpdateParams.of(gamma=fc.GAMMA_MAX))
    runner.submit(cmd.UpdateObstacle(enabled=True, alpha=1e6, control_points="links"))
    runner.submit(cmd.SetObstaclePose(tuple(runner.frame.ee_position + 0.01), (1.0, 0.0, 0.0, 0.0)))
    runner.submit(cmd.SetTargetSource("out of reach and back"))
    with np.errstate(all="ignore"):
        frame = runner.advance(1500)
    assert finite_frame(frame)
    assert frame.error is not None and not frame.playing
    # fi_core refuses the very first step (the stiffness is checked before anything is integrated).
    assert frame.t == 0.0 and "gamma dt ||K||_F^2 <= 1e+20" in frame.error and "lower Gamma" in frame.error
    runner.submit(cmd.UpdateObstacle(enabled=False))
    runner.submit(cmd.UpdateParams.of(gamma=1e4))
    runner.submit(cmd.Reset())
    frame = runner.advance(100)
    assert frame.error is None and frame.playing and finite_frame(frame)


@pytest.mark.parametrize(
    "command",
    [cmd.SetTarget((float("nan"), 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)), cmd.SetTarget((0.0, 0.0, 0.0), (0.0,) * 4),
     cmd.SetObstaclePose((0.0, float("inf"), 0.0), (1.0, 0.0, 0.0, 0.0)), cmd.UpdateObstacle(radii=(0.1, -1.0, 0.1)),
     cmd.UpdateObstacle(radii=(0.1, 1e300, 0.1)), cmd.UpdateObstacle(radii=(11.0, 0.1, 0.1)),
     cmd.UpdateObstacle(alpha=float("inf")), cmd.UpdateObstacle(control_points="elbows"),
     cmd.SetTimeScale(0.0), cmd.SetTimeScale(float("nan")), cmd.StepOnce(0)],
)  # fmt: skip
def test_garbage_values_are_rejected_without_changing_anything(runner, command):
    before = runner.frame
    runner.submit(command)
    frame = runner.advance(3)
    assert frame.notice.startswith("rejected"), frame.notice
    np.testing.assert_array_equal(frame.target_position, before.target_position)
    np.testing.assert_array_equal(frame.obstacle.center, before.obstacle.center)
    np.testing.assert_array_equal(frame.obstacle.radii, before.obstacle.radii)
    assert frame.time_scale == before.time_scale and frame.error is None and finite_frame(frame)


@pytest.mark.parametrize("exc", [fc.NumericalError("non-finite Theta"), RuntimeError("boom")])
def test_a_failing_step_pauses_with_its_message_and_reset_recovers(runner, monkeypatch, exc):
    ghost = sim(runner, "pinv")

    def failing_step(dt):
        raise exc

    monkeypatch.setattr(ghost, "step", failing_step)
    frame = runner.advance(5)
    assert not frame.playing
    assert "pinv ghost" in frame.error and str(exc) in frame.error
    runner.submit(cmd.SetPlaying(True))  # refused until reset
    frame = runner.advance(5)
    assert not frame.playing and "Reset" in frame.notice
    monkeypatch.undo()
    runner.submit(cmd.Reset())
    frame = runner.advance(10)
    assert frame.playing and frame.error is None and frame.t == pytest.approx(10 * runner.dt)


# ------------------------------------------------------------------ ghosts
def test_ghosts_can_be_hidden_and_come_back_where_the_main_arm_is(runner):
    runner.submit(cmd.SetGhost("pinv", False))
    runner.submit(cmd.SetTarget((0.4, 0.2, 0.5), (1.0, 0.0, 0.0, 0.0)))
    frame = runner.advance(300)
    assert frame.ghosts == ("dls",) and "pinv" not in frame.arms
    t_pinv = sim(runner, "pinv").t
    runner.submit(cmd.SetGhost("pinv", True))
    frame = runner.advance(1)
    assert frame.ghosts == ("dls", "pinv")
    np.testing.assert_allclose(frame.arms["pinv"].q, frame.arms["main"].q, atol=0.05)
    # Its reference is seen on the main clock, whatever its own time.
    ghost = sim(runner, "pinv")
    assert ghost.t < frame.t and t_pinv < frame.t
    np.testing.assert_allclose(ghost.reference.sample(ghost.t).position, frame.target_position)
    runner.submit(cmd.SetGhost("dls", False))
    runner.submit(cmd.SetGhost("pinv", False))
    assert runner.advance(1).arms.keys() == {"main"}
    runner.submit(cmd.SetGhost("pid", True))
    runner.process_pending()
    assert "ghost" in runner.session.notice and "dls, pinv" in runner.session.notice


# ------------------------------------------------------------------ obstacle
def test_obstacle_commands_build_the_objective_of_eqs_36_37(runner):
    runner.submit(cmd.UpdateObstacle(enabled=True, alpha=2.5, radii=(0.1, 0.2, 0.3), control_points="joints"))
    R = fc.quaternion.as_matrix(fc.quaternion.from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.4))
    wxyz = fc.quaternion.from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.4)
    runner.submit(cmd.SetObstaclePose((0.2, 0.3, 0.4), tuple(wxyz)))
    frame = runner.advance(2)
    obstacle = runner.session.params.obstacle
    assert obstacle is not None and obstacle.alpha == 2.5
    np.testing.assert_allclose(obstacle.center, (0.2, 0.3, 0.4))
    np.testing.assert_allclose(obstacle.radii, (0.1, 0.2, 0.3))
    np.testing.assert_allclose(obstacle.rotation, R, atol=1e-12)
    for name in ARMS:
        assert sim(runner, name).params.obstacle == obstacle
        assert len(sim(runner, name).control_points.links) == 7  # six joints + the end-effector
    assert frame.obstacle.points.shape == (7, 3) and frame.obstacle.enabled
    runner.submit(cmd.UpdateObstacle(enabled=False))
    frame = runner.advance(1)
    assert runner.session.params.obstacle is None and frame.obstacle.points.shape == (0, 3)


# ------------------------------------------------------------------ simulation controls
def test_pause_step_and_time_scale(runner):
    runner.submit(cmd.SetPlaying(False))
    frame = runner.advance(100)
    assert not frame.playing and frame.t == 0.0
    runner.submit(cmd.StepOnce(3))
    frame = runner.advance(1)
    assert frame.t == pytest.approx(3 * runner.dt) and not frame.playing
    runner.submit(cmd.SetTimeScale(0.25))
    runner.submit(cmd.SetPlaying(True))
    frame = runner.advance(1)
    assert frame.time_scale == 0.25 and frame.playing


def test_reset_goes_back_to_t0_at_home_and_clears_history(runner, ur5):
    runner.submit(cmd.SetTarget((0.4, 0.2, 0.5), (1.0, 0.0, 0.0, 0.0)))
    runner.advance(500)
    assert len(runner.session.recorder.history.buffers["main"]) > 0
    runner.submit(cmd.Reset())
    frame = runner.advance(0)
    assert frame.t == 0.0 and len(runner.session.recorder.history.buffers["main"]) == 0
    for name in ARMS:
        np.testing.assert_allclose(sim(runner, name).q, ur5.q_default)
        assert not np.any(sim(runner, name).theta)
    np.testing.assert_allclose(frame.target_position, frame.ee_position, atol=1e-12)


def test_reset_theta_zeroes_the_estimate(runner):
    runner.advance(50)
    assert np.any(sim(runner).theta)
    runner.submit(cmd.ResetTheta())
    runner.process_pending()
    assert not np.any(sim(runner).theta)


# ------------------------------------------------------------------ robots
def test_switching_robot_rebuilds_every_arm(runner):
    version = runner.frame.robot.version
    runner.submit(cmd.SwitchRobot("planar_3r"))
    frame = runner.settle()
    assert frame.robot.name == "planar_3r" and len(frame.robot.joint_names) == 3
    assert frame.robot.version == version + 1
    assert runner.session.params.position_axes == (0, 1) and runner.session.params.task == "position"
    for name in ARMS:
        assert sim(runner, name).q.shape == (3,)
    assert runner.session.recorder.history.columns.count("q3") == 1
    assert "q4" not in runner.session.recorder.history.columns
    runner.submit(cmd.SwitchRobot("planar_3r"))  # the same robot again: nothing happens
    assert runner.settle().robot.version == version + 1


def test_unknown_robot_is_refused_with_the_valid_labels(runner):
    runner.submit(cmd.SwitchRobot("r2d2"))
    frame = runner.settle()
    assert frame.robot.name == "ur5" and "r2d2" in frame.notice and "zebra_zero" in frame.notice


def test_custom_loader_is_used_for_urdfs_known_at_start_up(ur5, planar):
    calls = []

    def loader(name, ee_link):
        calls.append((name, ee_link))
        return planar

    choices = {"mine": ("/some/arm.urdf", None), "other": ("/other/arm.urdf", "tool")}
    r = Runner(ur5, load_model=loader, model_source=("/some/arm.urdf", None), robot_choices=choices)
    r.submit(cmd.SwitchRobot("mine"))  # what it was started from: ignored
    r.submit(cmd.SwitchRobot("other"))
    frame = r.settle()
    assert calls == [("/other/arm.urdf", "tool")] and r.session.model is planar and frame.robot.label == "other"


# ------------------------------------------------------------------ the paper's case studies
@pytest.mark.parametrize("name", ["case1", "case2", "case3", "case4"])
def test_case_studies_load_their_robot_gains_and_reference(runner, name):
    setup = cases.build(name, units="cm" if name == "case3" else "m")
    runner.submit(cmd.LoadCase(name))
    runner.settle()
    frame = runner.advance(200)
    assert frame.case == name and frame.robot.name == setup.robot and frame.target_source == name
    prm = runner.session.params
    assert prm.gamma == setup.params.gamma and prm.task == setup.params.task
    assert prm.joint_mask == setup.joint_mask and prm.joint_speed_limit == DEFAULT_SPEED_LIMIT
    assert frame.obstacle.enabled == (setup.obstacle is not None)
    # Same closed loop as the reproduction's own simulation, given the demo's joint speed limit.
    reference = setup.simulation()
    reference.set_params(reference.params.replace(joint_speed_limit=DEFAULT_SPEED_LIMIT))
    for _ in range(200):
        reference.step(runner.dt)
    np.testing.assert_allclose(sim(runner).q, reference.q, atol=1e-9)
    # Leaving the case: the controlled point is the robot's end-effector again, in metres.
    runner.submit(cmd.SetTargetSource("drag"))
    frame = runner.process_pending()
    model = runner.session.model
    assert frame.case is None and frame.units == "m"
    assert runner.session.arms.ee_index == model.chain.link_index(model.ee_link)
    assert not np.any(runner.session.arms.ee_point)


def test_unknown_case_is_rejected(runner):
    runner.submit(cmd.LoadCase("case9"))
    runner.process_pending()
    assert "case9" in runner.session.notice and "case4" in runner.session.notice


def test_method_labels_name_the_paper_equations():
    assert method_label(fc.SimulationParams()) == "FI composite (eq. 18)"
    assert method_label(fc.SimulationParams(law="right", modified=False)).startswith("FI right (eq. 14), plain")
    assert method_label(fc.SimulationParams(method="dls")) == "DLS"


# ------------------------------------------------------------------ the real thread
def test_thread_applies_commands_and_stops_cleanly(ur5):
    r = Runner(ur5, ghosts=())
    r.start()
    try:
        assert r.running
        assert wait_for(lambda: r.frame.t > 0.2)
        goal = (0.45, 0.15, 0.45)
        r.submit(cmd.SetTarget(goal, tuple(r.frame.target_wxyz)))
        assert wait_for(lambda: np.allclose(r.frame.target_position, goal))
        t_sim = r.frame.t
        assert wait_for(lambda: r.frame.t > t_sim + 0.05)  # still stepping after the command
    finally:
        r.stop()
    assert not r.running
    assert not any(t.name == "fi-demo-simulation" for t in threading.enumerate())


def test_thread_survives_a_failing_step_and_recovers_on_reset(ur5, monkeypatch):
    r = Runner(ur5, ghosts=("pinv",))
    ghost = r.session.arms.sims["pinv"]
    monkeypatch.setattr(ghost, "step", lambda dt: (_ for _ in ()).throw(fc.NumericalError("injected")))
    r.start()
    try:
        assert wait_for(lambda: r.frame.error is not None)
        assert "injected" in r.frame.error and not r.frame.playing and r.running
        monkeypatch.undo()
        r.submit(cmd.Reset())
        assert wait_for(lambda: r.frame.error is None and r.frame.t > 0.05)
        assert r.running
    finally:
        r.stop()
    assert not r.running
