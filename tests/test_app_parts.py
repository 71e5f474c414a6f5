"""The demo's small parts: history ring buffers and CSV, trajectories, diagnostics, units, every GUI handler."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

import fi_core as fc
import robots
from app import trajectories
from app.session import commands as cmd
from app.session import diagnostics
from app.session.export import run_csv
from app.session.history import History, RingBuffer
from app.session.units import Units
from app.view import handlers


# ------------------------------------------------------------------ history
def test_ring_buffer_keeps_the_latest_rows_in_order():
    buf = RingBuffer(("t", "x"), capacity=5)
    assert len(buf) == 0 and buf.last().shape == (0, 2)
    for i in range(12):
        buf.append(np.array([i, 10.0 * i]))
    assert len(buf) == 5
    np.testing.assert_array_equal(buf.last()[:, 0], [7, 8, 9, 10, 11])
    np.testing.assert_array_equal(buf.last(2)[:, 1], [100.0, 110.0])
    np.testing.assert_array_equal(buf.last(every=2)[:, 0], [7, 9, 11])  # anchored on the newest row
    buf.clear()
    assert len(buf) == 0 and buf.last().shape == (0, 2)


@pytest.mark.parametrize("capacity", [1, 5, 256, 300, 1000])
def test_a_buffer_keeps_exactly_its_latest_rows_across_its_blocks(capacity):
    buf = RingBuffer(("t", "x"), capacity=capacity)
    for i in range(3 * capacity + 7):
        buf.append(np.array([i, -i]))
        kept = min(i + 1, capacity)
        if i % 97 == 0 or i > 3 * capacity:
            np.testing.assert_array_equal(buf.last()[:, 0], np.arange(i + 1 - kept, i + 1))
    total, k = 3 * capacity + 7, min(3, capacity)
    expected = -np.arange(total - k, total)[::-1][::2][::-1]  # decimation anchored on the newest row
    np.testing.assert_array_equal(buf.last(3, every=2)[:, 1], expected)


def test_a_view_keeps_its_rows_after_a_clear_and_after_the_buffer_moved_on():
    """Issue 19: a frame is immutable in fact; its history is not a window on live buffers."""
    buf = RingBuffer(("t", "x"), capacity=300)
    for i in range(400):
        buf.append(np.array([i, 2.0 * i]))
    view = buf.snapshot()
    before = view.last()
    buf.clear()  # a Reset
    for _ in range(1000):  # and the buffer fills again, past its capacity, several times over its blocks
        buf.append(np.array([-1.0, -1.0]))
    np.testing.assert_array_equal(view.last(), before)
    np.testing.assert_array_equal(before[:, 0], np.arange(100, 400))
    assert len(view) == 300 and view.last(2, every=1)[:, 1].tolist() == [796.0, 798.0]


ARMS = ("main", "dls", "pinv")
"""The arms running by default: the FI main arm and the DLS and pinv ghosts (no FI ghost of an FI arm)."""


def test_a_history_view_sees_the_rows_up_to_its_frame_only():
    history = History(("main",), n_dof=1, capacity=100)
    width = len(history.columns)
    for i in range(5):
        history.buffers["main"].append(np.full(width, float(i)))
    view = history.view(0.01)
    history.buffers["main"].append(np.full(width, 99.0))
    np.testing.assert_array_equal(view.buffers["main"].last()[:, 0], [0, 1, 2, 3, 4])
    assert view.record_period == 0.01 and view.column("q1") == 1


def test_ring_buffer_validates():
    with pytest.raises(fc.InvalidParameterError, match="capacity"):
        RingBuffer(("t",), 0)
    buf = RingBuffer(("t", "x"), 3)
    with pytest.raises(fc.InvalidParameterError, match=r"column.*t, x"):
        buf.column("y")


def test_history_csv_is_plain_with_one_header_row_and_one_row_per_arm_and_instant(runner):
    frame = runner.advance(200)
    text = run_csv(frame.history, 6, {name: arm.label for name, arm in frame.arms.items()}).decode()
    rows = list(csv.reader(io.StringIO(text)))  # no comment line: any CSV reader takes the first row as header
    header, body = rows[0], rows[1:]
    assert header[:5] == ["arm", "method", "t_s", "session_t_s", "q1_rad"]
    assert "q6_wrapped_rad" in header and "qdot1_rad_per_s" in header and "manipulability_m3" in header
    assert all(len(r) == len(header) for r in body)
    per_arm = {a: [r for r in body if r[0] == a] for a in ARMS}
    assert all(len(v) == 20 for v in per_arm.values())  # 200 steps, one row every 10
    assert per_arm["main"][0][1] == "FI composite (eq. 18)" and per_arm["pinv"][0][1] == "pinv"
    values = np.array([[float(x) for x in r[2:]] for r in per_arm["main"]])
    assert np.all(np.isfinite(values))
    assert values[0, 0] == 0.0  # the file starts at t = 0
    np.testing.assert_allclose(np.diff(values[:, 0]), 0.01, atol=1e-9)  # one row every 10 ms, increasing


def test_csv_time_starts_at_zero_and_angles_come_simulated_and_wrapped(ur5):
    from app.session.runner import Runner

    runner = Runner(ur5, history_seconds=1.0)
    runner.advance(3000)  # the history keeps the last second (from session t = 2 s): the file starts at 0
    with runner.lock:
        sims = runner.session.arms.sims
        for sim in sims.values():  # a joint that turned 7.5 times
            sim.set_q(sim.q + np.array([15 * np.pi, 0, 0, 0, 0, 0]))
    frame = runner.advance(100)
    rows = list(csv.DictReader(io.StringIO(run_csv(frame.history, 6, {}).decode())))
    main = [r for r in rows if r["arm"] == "main"]
    assert float(main[0]["t_s"]) == 0.0 and float(main[0]["session_t_s"]) > 0.0
    assert float(main[-1]["session_t_s"]) == pytest.approx(frame.t, abs=0.011)
    q1, wrapped = float(main[-1]["q1_rad"]), float(main[-1]["q1_wrapped_rad"])
    assert q1 > 40.0 and -np.pi <= wrapped < np.pi
    assert math.isclose(math.remainder(q1 - wrapped, 2 * np.pi), 0.0, abs_tol=1e-6)


def test_history_columns_and_clear():
    history = History(("main",), n_dof=2, capacity=4)
    assert history.columns[:5] == ("t", "q1", "q2", "qdot1", "qdot2")
    history.buffers["main"].append(np.zeros(len(history.columns)))
    history.clear()
    assert len(history.buffers["main"]) == 0


# ------------------------------------------------------------------ trajectories
@pytest.fixture(scope="module", params=["ur5", "zebra_zero", "planar_3r", "panda", "puma560"])
def arm(request):
    model = robots.load(request.param)
    geometry = trajectories.ArmGeometry.from_chain(model.chain, model.q_default, model.ee_link, None, model.planar_axes)
    T = model.fk(model.q_default)
    start = fc.StaticPose(T[:3, 3], fc.quaternion.from_matrix(T[:3, :3]))
    return model, geometry, start


def test_every_trajectory_starts_at_the_target_and_is_periodic(arm):
    model, geometry, start = arm
    for name in trajectories.TRAJECTORIES:
        ref = trajectories.build_trajectory(name, geometry, start)
        np.testing.assert_allclose(ref.sample(0.0).position, start.position, atol=1e-12)
        np.testing.assert_allclose(ref.sample(trajectories.PERIOD).position, start.position, atol=1e-9)
        np.testing.assert_allclose(ref.sample(1.3).quat, start.quat)
        if model.planar_axes is not None:  # stays in the arm's plane
            z = [ref.sample(t).position[2] for t in np.linspace(0, trajectories.PERIOD, 9)]
            np.testing.assert_allclose(z, start.position[2], atol=1e-12)


def test_the_singular_line_crosses_the_base_axis_halfway(arm):
    _, geometry, start = arm
    ref = trajectories.build_trajectory("line through singularity", geometry, start)
    mid = ref.sample(trajectories.PERIOD / 4).position  # cosine profile: half way at a quarter period
    np.testing.assert_allclose(mid, geometry.project_on_base_axis(mid), atol=1e-9)


def test_the_out_of_reach_path_leaves_the_workspace(arm):
    _, geometry, start = arm
    ref = trajectories.build_trajectory("out of reach and back", geometry, start)
    far = ref.sample(trajectories.PERIOD / 2).position
    assert np.linalg.norm(far - geometry.shoulder) == pytest.approx(1.3 * geometry.reach)


def test_reach_bounds_the_end_effector_distance(arm):
    model, geometry, _ = arm
    rng = np.random.default_rng(1)
    lo = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, np.pi)
    for q in rng.uniform(lo, hi, size=(200, model.n_dof)):
        state = model.chain.forward(q)
        k = 1 if (model.planar_axes is None and model.n_dof >= 3) else 0
        shoulder = state.T_world_joint[k, :3, 3]
        assert np.linalg.norm(model.fk(q)[:3, 3] - shoulder) <= geometry.reach + 1e-9


def test_unknown_trajectory_lists_the_valid_ones(arm):
    _, geometry, start = arm
    with pytest.raises(fc.InvalidParameterError, match=r"trajectory.*'circle'"):
        trajectories.build_trajectory("figure eight", geometry, start)


def test_retimed_scales_velocity_and_keeps_phase():
    line = fc.Line(np.zeros(3), np.array([1.0, 0.0, 0.0]), period=4.0)
    r = trajectories.Retimed(line, t0=2.0, speed=2.0)
    np.testing.assert_allclose(r.sample(1.0).position, line.sample(0.0).position)  # holds before t0
    np.testing.assert_allclose(r.sample(1.0).velocity, 0.0)
    np.testing.assert_allclose(r.sample(2.5).position, line.sample(1.0).position)
    np.testing.assert_allclose(r.sample(2.5).velocity, 2.0 * line.sample(1.0).velocity)
    slower = r.with_speed(2.5, 0.5)
    np.testing.assert_allclose(slower.sample(2.5).position, r.sample(2.5).position)
    np.testing.assert_allclose(slower.sample(3.5).position, line.sample(1.5).position)
    for bad in (0.0, -1.0, float("nan"), 1e3):
        with pytest.raises(fc.InvalidParameterError, match="trajectory speed"):
            trajectories.Retimed(line, speed=bad)


# ------------------------------------------------------------------ diagnostics
def test_commanded_speed_sees_through_the_speed_limit_and_the_obstacle_row(ur5):
    obstacle = fc.Obstacle(ur5.fk(ur5.q_default)[:3, 3] + 0.05, np.full(3, 0.1), np.eye(3), 5.0)
    free = fc.SimulationParams(method="pinv", obstacle=obstacle)
    limited = free.replace(joint_speed_limit=1e-3)
    ref = fc.StaticPose(np.array([3.0, 0.0, 0.5]))
    snaps = {}
    for name, params in (("free", free), ("limited", limited)):
        sim = fc.Simulation(ur5.chain, params, ref, q0=ur5.q_default, ee_link=ur5.ee_link)
        snaps[name] = (sim.step(1e-3), params)
    snap, params = snaps["limited"]
    d = diagnostics.compute(snap, params)
    assert d.speed_applied <= 1e-3 * math.sqrt(6) + 1e-12
    assert d.speed_commanded == pytest.approx(float(np.linalg.norm(snaps["free"][0].q_dot)))
    assert d.speed_commanded > 100 * d.speed_applied
    assert d.f > 0 and d.residual == 0.0


def test_diagnostics_of_a_centimetre_run_are_in_metres(ur5):
    rng = np.random.default_rng(3)
    q0 = ur5.q_default + rng.normal(scale=0.2, size=6)
    target = ur5.fk(q0)[:3, 3] + 0.05
    runs = {}
    for units in (Units("m"), Units("cm")):
        chain = ur5.chain if units.s == 1.0 else ur5.chain.scaled(100.0)
        params = fc.SimulationParams(task="position", gamma=1e4 * units.s**2, dls_w0=1e-3 / units.s**3)
        sim = fc.Simulation(chain, params, fc.StaticPose(units.from_si(target)), q0=q0, ee_link=ur5.ee_link)
        runs[units.name] = diagnostics.compute(sim.step(1e-3), params, units)
    m, cm = runs["m"], runs["cm"]
    assert cm.error_position == pytest.approx(m.error_position, rel=1e-9)
    assert cm.manipulability == pytest.approx(m.manipulability, rel=1e-9)
    assert cm.speed_commanded == pytest.approx(m.speed_commanded, rel=1e-6)


def test_near_singular_message_names_the_value_the_threshold_and_the_unit(ur5):
    params = fc.SimulationParams(task="pose")
    sim = fc.Simulation(ur5.chain, params, q0=ur5.presets["wrist singular"], ee_link=ur5.ee_link)
    d = diagnostics.compute(sim.step(1e-3), params)
    msg = diagnostics.near_singular_message(d, params)
    assert msg is not None and "w =" in msg and "w0 = 1.0e-03 m³" in msg
    sim = fc.Simulation(ur5.chain, params, q0=ur5.q_default, ee_link=ur5.ee_link)
    assert diagnostics.near_singular_message(diagnostics.compute(sim.step(1e-3), params), params) is None


def test_units_convert_gains_both_ways():
    cm = Units("cm")
    si = fc.SimulationParams(task="pose", gamma=2.5e5, dls_delta=0.03, dls_w0=1e-3, lambda_p=7.0)
    inside = si.replace(**cm.changes_from_si(si, {"gamma": 2.5e5, "dls_delta": 0.03, "dls_w0": 1e-3}))
    assert inside.gamma == pytest.approx(25.0) and inside.dls_delta == pytest.approx(300.0)
    assert inside.dls_w0 == pytest.approx(1e3) and inside.lambda_p == 7.0
    back = cm.params_to_si(inside)
    for name in ("gamma", "dls_delta", "dls_w0", "lambda_p"):
        assert getattr(back, name) == pytest.approx(getattr(si, name), rel=1e-12)
    np.testing.assert_allclose(cm.to_si(cm.from_si([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])
    with pytest.raises(fc.InvalidParameterError, match=r"units.*'m', 'cm'"):
        Units("mm")


# ------------------------------------------------------------------ handlers: value -> command
@pytest.mark.parametrize(
    ("handler", "value", "expected"),
    [
        (handlers.gamma, "2.5e5", cmd.UpdateParams.of(gamma=2.5e5)),
        (handlers.dls_w0, 1e-4, cmd.UpdateParams.of(dls_w0=1e-4)),
        (handlers.obstacle_alpha, 10.0, cmd.UpdateObstacle(alpha=10.0)),
        (handlers.lambda_p, 20.0, cmd.UpdateParams.of(lambda_p=20.0)),
        (handlers.lambda_o, "0.5", cmd.UpdateParams.of(lambda_o=0.5)),
        (handlers.dls_delta, 0.12, cmd.UpdateParams.of(dls_delta=0.12)),
        (handlers.task, "position only", cmd.UpdateParams.of(task="position")),
        (handlers.task, "full pose", cmd.UpdateParams.of(task="pose")),
        (handlers.modified, False, cmd.UpdateParams.of(modified=False)),
        (handlers.speed_limit, 3.0, cmd.SetSpeedLimit(3.0)),
        (handlers.time_scale, 0.5, cmd.SetTimeScale(0.5)),
        (handlers.trajectory_speed, 2.0, cmd.SetTrajectorySpeed(2.0)),
        (handlers.target_source, "circle", cmd.SetTargetSource("circle")),
        (handlers.robot, "puma560", cmd.SwitchRobot("puma560")),
        (handlers.preset, "elbow singular", cmd.ApplyPreset("elbow singular")),
        (handlers.obstacle_enabled, True, cmd.UpdateObstacle(enabled=True)),
        (handlers.obstacle_radii, (0.1, 0.2, 0.3), cmd.UpdateObstacle(radii=(0.1, 0.2, 0.3))),
        (handlers.control_points, "points along links", cmd.UpdateObstacle(control_points="links")),
        (handlers.play_pause, True, cmd.SetPlaying(False)),
    ],
)
def test_handlers_turn_a_value_into_a_command(handler, value, expected):
    assert handler(value) == expected


def test_button_and_gizmo_handlers():
    assert handlers.reset() == cmd.Reset() and handlers.step() == cmd.StepOnce(1)
    assert handlers.reset_theta() == cmd.ResetTheta() and handlers.reset_pose() == cmd.ApplyPreset("default")
    assert handlers.reset_target() == cmd.ResetTargetToEndEffector()
    assert handlers.ghost("dls", False) == cmd.SetGhost("dls", False)
    assert handlers.joint_lock(2, True) == cmd.SetJointLock(2, True)
    c = handlers.target_moved(np.array([0.3, 0.2, 0.4]), np.array([0.0, 1.0, 0.0, 0.0]))
    assert c == cmd.SetTarget((0.3, 0.2, 0.4), (0.0, 1.0, 0.0, 0.0))
    c = handlers.obstacle_moved([0.1, 0.1, 0.3], [0.0, 0.0, 0.0, 1.0])
    assert c == cmd.SetObstaclePose((0.1, 0.1, 0.3), (0.0, 0.0, 0.0, 1.0))


@pytest.mark.parametrize(("label", "method", "law"), [(k, *v) for k, v in handlers.METHOD_CHOICES.items()])
def test_method_handler_maps_every_label(runner, label, method, law):
    runner.submit(handlers.method(label))
    runner.process_pending()
    assert runner.session.params.method == method
    if method == "fi":
        assert runner.session.params.law == law
    assert handlers.method_choice(method, law) == label


def test_an_old_frame_keeps_its_history_after_a_reset(runner):
    """Issue 19: ``Frame`` is immutable in fact: a Reset (which clears the plots) leaves a published frame's rows."""
    frame = runner.advance(200)
    rows = {name: buf.last() for name, buf in frame.history.buffers.items()}
    assert [len(rows[a]) for a in ARMS] == [20, 20, 20]  # (the FI ghost of an FI arm never runs)
    runner.submit(cmd.Reset())
    later = runner.advance(400)
    assert len(later.history.buffers["main"].last()) < 41  # the live history did start again
    for name, buf in frame.history.buffers.items():
        np.testing.assert_array_equal(buf.last(), rows[name])
