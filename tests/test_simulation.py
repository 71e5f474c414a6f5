"""The closed loop (section 5): tracking, singular poses, locking, batches, obstacles and faults."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import fi_core as fc


def T(x=0.0, y=0.0, z=0.0):
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def puma_like():
    """A 6-DoF arm with a spherical wrist (shoulder above the base, elbow, wrist), metres."""
    joints = [
        fc.Joint("j1", "revolute", "base", "l1", T(z=0.3), [0, 0, 1]),
        fc.Joint("j2", "revolute", "l1", "l2", T(z=0.1), [1, 0, 0]),
        fc.Joint("j3", "revolute", "l2", "l3", T(y=0.3), [1, 0, 0]),
        fc.Joint("j4", "revolute", "l3", "l4", T(y=0.35), [0, 1, 0]),
        fc.Joint("j5", "revolute", "l4", "l5", T(), [1, 0, 0]),
        fc.Joint("j6", "revolute", "l5", "l6", T(), [0, 1, 0]),
        fc.Joint("tool", "fixed", "l6", "tool", T(y=0.1), [0, 0, 1]),
    ]
    return fc.Chain(joints)


Q_REGULAR = np.array([0.1, 0.5, -1.0, 0.3, 0.7, 0.2])


def run(sim, seconds, dt=1e-3):
    snaps = []
    for _ in range(round(seconds / dt)):
        snaps.append(sim.step(dt))
    return snaps


@pytest.mark.parametrize("method", fc.METHODS)
@pytest.mark.parametrize("task", fc.TASKS)
def test_every_method_reaches_a_static_target(method, task):
    chain = puma_like()
    params = fc.SimulationParams(method=method, task=task, gamma=1e4, lambda_p=5.0, lambda_o=5.0, transpose_alpha=20.0)
    sim = fc.Simulation(chain, params, q0=Q_REGULAR)
    start = sim.current_pose()
    target = fc.StaticPose(
        start.position + [0.04, 0.02, -0.03],
        fc.quaternion.multiply(fc.quaternion.from_axis_angle([1, 0, 0], 0.2), start.quat),
    )
    sim.set_reference(target)
    snaps = run(sim, 4.0)
    tol = 5e-3 if method == "transpose" else 1e-5  # the transpose law is not exact tracking
    assert snaps[-1].position_error_norm < tol
    if task == "pose":
        assert snaps[-1].orientation_error_norm < (2e-2 if method == "transpose" else 1e-3)
    assert all(np.all(np.isfinite(s.q)) for s in snaps)


def test_fi_tracks_a_moving_reference_with_small_error():
    chain = puma_like()
    sim = fc.Simulation(chain, fc.SimulationParams(gamma=1e5, lambda_p=10.0), q0=Q_REGULAR)
    p0 = sim.current_pose().position
    sim.set_reference(fc.Circle(center=p0 - [0.05, 0, 0], radius=0.05, period=4.0))
    snaps = run(sim, 6.0)
    late = [s.position_error_norm for s in snaps[3000:]]
    # Steady-state lag of v = r_dot + Lambda e with a well-converged Theta: ~|r_ddot| / Lambda^2.
    assert max(late) < 5e-3
    assert snaps[-1].residual < 1e-2


def test_fi_stays_bounded_through_a_singularity_where_pinv_explodes():
    chain = puma_like()
    # Straight arm along y: elbow (boundary) singularity. Ask for a point beyond reach.
    q_straight = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0])
    far = fc.StaticPose(chain.link_transform(q_straight, "tool")[:3, 3] + [0.0, 0.3, 0.0])
    peaks = {}
    for method in ("fi", "pinv"):
        sim = fc.Simulation(chain, fc.SimulationParams(method=method, gamma=1e4), far, q0=q_straight + 1e-4)
        snaps = run(sim, 1.0)
        peaks[method] = max(float(np.max(np.abs(s.q_dot))) for s in snaps)
        assert all(np.all(np.isfinite(s.q)) for s in snaps)
    assert peaks["fi"] < 20.0
    assert peaks["pinv"] > 100.0 * peaks["fi"]


def test_locked_joints_do_not_move_and_shrink_theta():
    chain = puma_like()
    mask = (True, True, True, False, False, False)
    sim = fc.Simulation(chain, fc.SimulationParams(joint_mask=mask), q0=Q_REGULAR)
    sim.set_reference(fc.StaticPose(sim.current_pose().position + [0.02, 0.01, 0.0]))
    assert sim.theta.shape == (3, 3)
    snaps = run(sim, 2.0)
    np.testing.assert_array_equal(sim.q[3:], Q_REGULAR[3:])
    assert np.all(snaps[-1].q_dot[3:] == 0)
    assert snaps[-1].position_error_norm < 1e-4


def test_every_joint_locked_is_harmless():
    chain = puma_like()
    sim = fc.Simulation(chain, fc.SimulationParams(joint_mask=(False,) * 6), q0=Q_REGULAR)
    sim.set_reference(fc.StaticPose([1.0, 1.0, 1.0]))
    snaps = run(sim, 0.05)
    np.testing.assert_array_equal(sim.q, Q_REGULAR)
    assert snaps[-1].manipulability == 0 and snaps[-1].position_error_norm > 0


def test_batched_simulation_equals_individual_runs():
    chain = puma_like()
    rng = np.random.default_rng(0)
    Q0 = Q_REGULAR + 0.2 * rng.standard_normal((4, 6))
    target = fc.StaticPose([0.05, 0.5, 0.35])
    params = fc.SimulationParams(gamma=1e4)
    batch = fc.Simulation(chain, params, target, q0=Q0)
    run(batch, 0.2)
    for i in range(4):
        single = fc.Simulation(chain, params, target, q0=Q0[i])
        run(single, 0.2)
        np.testing.assert_allclose(batch.q[i], single.q, atol=1e-9)
        np.testing.assert_allclose(batch.theta[i], single.theta, atol=1e-7)


def _targets_apart(chain, Q0, turn=0.2):
    """One target per robot: each one's own pose moved by its own offset and turned by its own angle (rad)."""
    start = fc.Simulation(chain, q0=Q0).current_poses()
    B = len(Q0)
    offsets = 0.04 * np.stack((np.cos(np.arange(B)), np.sin(np.arange(B)), np.linspace(-1.0, 1.0, B)), axis=1)
    turns = fc.quaternion.from_axis_angle(np.array([0.0, 0.0, 1.0]), turn * (np.arange(B) - 1.0))
    return fc.StaticPoses(start.position + offsets, fc.quaternion.multiply(turns, start.quat))


@pytest.mark.parametrize(
    ("method", "task", "axes", "per_robot_gain", "turn"),
    [("fi", "position", (0, 1, 2), False, 0.2), ("fi", "pose", (0, 1, 2), True, 0.2),
     ("fi", "position", (0, 2), True, 0.2), ("dls", "pose", (0, 1, 2), False, 0.2),
     ("pinv", "position", (0, 1, 2), False, 0.2),
     ("fi", "pose", (0, 1, 2), False, 2.3)],  # errors beyond 120 degrees: the quaternion path of a batch
)  # fmt: skip
def test_a_batch_with_one_target_per_robot_equals_each_robot_alone(method, task, axes, per_robot_gain, turn):
    # The classroom steps every student's arm in one batch, each towards that student's own target.
    chain = puma_like()
    rng = np.random.default_rng(1)
    Q0 = Q_REGULAR + 0.2 * rng.standard_normal((4, 6))
    targets = _targets_apart(chain, Q0, turn)
    lambda_p = np.array([2.0, 5.0, 8.0, 3.0]) if per_robot_gain else 5.0
    params = fc.SimulationParams(method=method, task=task, position_axes=axes, gamma=1e4, lambda_p=lambda_p)
    batch = fc.Simulation(chain, params, targets, q0=Q0)
    snaps = run(batch, 0.2)
    np.testing.assert_array_equal(snaps[-1].position_ref, targets.position)
    for i in range(4):
        alone = fc.Simulation(chain, params.robot(i), fc.StaticPose(targets.position[i], targets.quat[i]), q0=Q0[i])
        run(alone, 0.2)
        np.testing.assert_allclose(batch.q[i], alone.q, atol=1e-9, err_msg=f"robot {i}")
    moved = np.linalg.norm(batch.q - Q0, axis=1)
    assert np.all(moved > 1e-3), moved  # every robot went somewhere: the comparison is not of resting arms


def test_every_robot_held_at_its_own_current_pose_stays_where_it_is():
    chain = puma_like()
    Q0 = Q_REGULAR + np.linspace(-0.3, 0.3, 5)[:, None]
    sim = fc.Simulation(chain, fc.SimulationParams(task="pose", gamma=1e4), q0=Q0)
    sim.set_reference(sim.current_poses())
    snap = sim.step(1e-3)
    np.testing.assert_allclose(snap.position_error, 0.0, atol=1e-12)
    np.testing.assert_allclose(sim.q, Q0, atol=1e-12)


def test_targets_that_do_not_match_the_batch_are_refused_naming_the_shapes():
    chain = puma_like()
    Q0 = np.tile(Q_REGULAR, (4, 1))
    three = _targets_apart(chain, Q0[:3])
    with pytest.raises(fc.InvalidParameterError, match=r"reference position.*one per robot \(4, 3\).*StaticPoses"):
        fc.Simulation(chain, q0=Q0, reference=three)
    with pytest.raises(fc.InvalidParameterError, match=r"reference position.*\(one robot\)"):
        fc.Simulation(chain, q0=Q_REGULAR).set_reference(three)
    with pytest.raises(fc.InvalidParameterError, match=r"one row per row of the \(B, 4\) quaternions"):
        fc.StaticPoses(np.zeros((3, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)))
    with pytest.raises(fc.InvalidParameterError, match="non-zero quaternion"):
        fc.StaticPoses(np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(fc.InvalidParameterError, match="a batch"):
        fc.Simulation(chain, q0=Q_REGULAR).current_poses()


def test_the_readmes_batch_example_brings_every_arm_to_its_own_target():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    i = next(i for i, b in enumerate(blocks) if "fc.StaticPoses(" in b)
    scope: dict = {}
    for block in blocks[i - 1 : i + 1]:  # it follows the single-arm example and reuses its model
        exec(compile(block.replace("print(", "errors = ("), "README.md", "exec"), scope)
    errors = scope["errors"]
    assert errors.shape == (8,) and np.all(errors < 1e-4), errors
    np.testing.assert_allclose(scope["snap"].position_ref, scope["start"].position + [0.0, 0.1, 0.0])


def test_obstacle_with_zero_gain_reproduces_plain_tracking_and_positive_gain_keeps_away():
    chain = puma_like()
    sim_plain = fc.Simulation(chain, fc.SimulationParams(gamma=1e4), q0=Q_REGULAR)
    p0 = sim_plain.current_pose().position
    line = fc.Line(p0, p0 + [0.3, 0.0, 0.0], period=4.0)
    center = p0 + [0.15, 0.0, 0.0]  # right on the path
    closest = {}
    plain = run(fc.Simulation(chain, fc.SimulationParams(gamma=1e4), line, q0=Q_REGULAR), 2.0)
    for alpha in (0.0, 0.5, 2.0):
        obstacle = fc.Obstacle(center, radii=[0.05, 0.05, 0.05], alpha=alpha)
        sim = fc.Simulation(chain, fc.SimulationParams(gamma=1e4, obstacle=obstacle), line, q0=Q_REGULAR)
        assert sim.theta.shape == (6, 4)  # K_+ = [K; K_f] has one more row (eq. 23)
        snaps = run(sim, 2.0)
        closest[alpha] = min(float(np.linalg.norm(s.position - center)) for s in snaps)
        if alpha == 0.0:
            np.testing.assert_allclose([s.q for s in snaps], [s.q for s in plain], atol=1e-12)
    assert closest[0.0] < 0.01 < closest[0.5] < closest[2.0]


def test_numerical_error_leaves_state_unchanged():
    chain = puma_like()
    sim = fc.Simulation(chain, fc.SimulationParams(method="pinv"), q0=Q_REGULAR)
    run(sim, 0.01)
    t, q, theta = sim.t, sim.q, sim.theta

    class Exploding:
        def sample(self, t):
            return fc.ReferenceSample(np.full(3, 1e308), np.full(3, 1e308), np.array([1.0, 0, 0, 0]), np.zeros(3))

    sim.set_reference(Exploding())
    with np.errstate(all="ignore"), pytest.raises(fc.NumericalError, match=r"non-finite values; state left unchanged"):
        sim.step(1e-3)
    assert sim.t == t
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_array_equal(sim.theta, theta)
    sim.set_reference(sim.current_pose())
    sim.step(1e-3)  # recovers
    assert math.isfinite(sim.t)


def test_extreme_gains_stay_finite():
    chain = puma_like()
    target = fc.StaticPose([2.0, 2.0, 2.0])  # far out of reach
    for gamma in (fc.GAMMA_MAX, 1e-6):
        params = fc.SimulationParams(gamma=gamma, lambda_p=fc.LAMBDA_MAX / 10, task="pose", lambda_o=fc.LAMBDA_MAX / 10)
        sim = fc.Simulation(chain, params, target, q0=Q_REGULAR)
        snaps = run(sim, 0.2)
        assert all(np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.q_dot)) for s in snaps)


def test_set_params_keeps_or_resets_theta():
    chain = puma_like()
    sim = fc.Simulation(chain, fc.SimulationParams(gamma=1e4), q0=Q_REGULAR)
    sim.set_reference(fc.StaticPose(sim.current_pose().position + 0.01))
    run(sim, 0.05)
    theta = sim.theta
    sim.set_params(sim.params.replace(gamma=2e4))  # same shape: Theta carries over
    np.testing.assert_array_equal(sim.theta, theta)
    sim.set_params(sim.params.replace(task="pose"))  # 6 rows now: restarts at Theta = 0
    assert sim.theta.shape == (6, 6) and not sim.theta.any()
    sim.reset()
    assert sim.t == 0.0
    np.testing.assert_array_equal(sim.q, Q_REGULAR)


def test_joint_speed_limit_scales_uniformly():
    chain = puma_like()
    sim = fc.Simulation(chain, fc.SimulationParams(method="pinv", joint_speed_limit=0.5), q0=Q_REGULAR)
    sim.set_reference(fc.StaticPose(sim.current_pose().position + [0.2, 0.0, 0.0]))
    free = fc.Simulation(chain, fc.SimulationParams(method="pinv"), sim.reference, q0=Q_REGULAR).step(1e-3)
    limited = sim.step(1e-3)
    assert np.max(np.abs(limited.q_dot)) == pytest.approx(0.5)
    np.testing.assert_allclose(limited.q_dot / 0.5, free.q_dot / np.max(np.abs(free.q_dot)))


def test_planar_task_uses_selected_axes():
    joints = [fc.Joint(f"j{i}", "revolute", f"l{i}", f"l{i + 1}", T(x=[0, 2, 1][i]), [0, 0, 1]) for i in range(3)]
    joints.append(fc.Joint("tip", "fixed", "l3", "ee", T(x=1.0)))
    chain = fc.Chain(joints)
    params = fc.SimulationParams(position_axes=(0, 1), gamma=5.0, lambda_p=5.0)
    sim = fc.Simulation(chain, params, fc.StaticPose([2.5, 1.0, 0.0]), q0=[0.3, 0.5, 0.4])
    assert sim.theta.shape == (3, 2)  # Theta(0) = 0_{3x2} as in Case IV
    snaps = run(sim, 5.0)
    assert snaps[-1].position_error_norm < 1e-4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "newton"}, r"invalid method='newton': expected one of 'fi', 'pinv', 'dls', 'transpose'"),
        ({"task": "orientation"}, r"invalid task='orientation': expected one of 'position', 'pose'"),
        ({"lambda_p": 0.0}, r"invalid lambda_p=0\.0: expected a finite number in \(0, 1000\]"),
        ({"lambda_o": float("nan")}, r"invalid lambda_o=nan"),
        ({"gamma": -5.0}, r"invalid gamma=-5\.0"),
        ({"dls_delta": -1.0}, r"invalid dls_delta=-1\.0: expected a finite number in \[0, 1e\+12\]"),
        ({"dls_w0": float("inf")}, r"invalid dls_w0=inf"),
        ({"transpose_alpha": 0.0}, r"invalid transpose_alpha=0\.0"),
        ({"position_axes": (0, 3)}, r"invalid position_axes=\(0, 3\): expected distinct axes among 0, 1, 2"),
        ({"position_axes": ()}, r"invalid position_axes=\(\)"),
        ({"modified": "yes"}, r"invalid modified='yes': expected True or False"),
        ({"obstacle": "ball"}, r"invalid obstacle='ball': expected an fi_core.Obstacle or None"),
        ({"joint_speed_limit": -1.0}, r"invalid joint_speed_limit=-1\.0"),
    ],
)
def test_params_validation(kwargs, match):
    with pytest.raises(fc.InvalidParameterError, match=match):
        fc.SimulationParams(**kwargs)


def test_simulation_validation():
    chain = puma_like()
    with pytest.raises(
        fc.InvalidParameterError,
        match=r"invalid joint_mask=\(True, False\): expected 6 booleans, one per joint of j1, j2",
    ):
        fc.Simulation(chain, fc.SimulationParams(joint_mask=(True, False)))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid gamma=.*one row per active joint"):
        fc.Simulation(chain, fc.SimulationParams(gamma=np.eye(3)))
    with pytest.raises(fc.ShapeError, match=r"invalid shape of q0: got \(5,\), expected \(\.\.\., 6\)"):
        fc.Simulation(chain, q0=np.zeros(5))
    sim = fc.Simulation(chain)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=0\.0: expected a finite number in \(0, 1\]"):
        sim.step(0.0)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=nan"):
        sim.step(float("nan"))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid reference=3: expected an object with sample\(t\)"):
        sim.set_reference(3)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid link='hand'"):
        fc.Simulation(chain, ee_link="hand")


def test_references():
    circle = fc.Circle(center=[0, 0, 1], radius=0.5, period=2.0, normal=[0, 0, 1])
    for t in (0.0, 0.3, 1.7):
        s = circle.sample(t)
        assert np.linalg.norm(s.position - [0, 0, 1]) == pytest.approx(0.5)
        eps = 1e-6
        np.testing.assert_allclose(
            s.velocity, (circle.sample(t + eps).position - circle.sample(t - eps).position) / (2 * eps), atol=1e-6
        )
    line = fc.Line([0, 0, 0], [1, 0, 0], period=2.0)
    np.testing.assert_allclose(line.sample(1.0).position, [1, 0, 0])
    blend = fc.Blend(fc.StaticPose([0, 0, 0]), line, duration=0.5)
    np.testing.assert_allclose(blend.sample(0.0).position, [0, 0, 0])
    np.testing.assert_allclose(blend.sample(0.7).position, line.sample(0.7).position)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid circle radius=-1"):
        fc.Circle([0, 0, 0], -1, 1.0)
    with pytest.raises(fc.InvalidParameterError, match=r"start_direction.*not parallel to normal"):
        fc.Circle([0, 0, 0], 1.0, 1.0, normal=[1, 0, 0], start_direction=[2, 0, 0])


def test_fi_core_is_pure_numpy_and_exports_what_it_says():
    code = (
        "import sys, fi_core; "
        "mods = ('viser', 'yourdfpy', 'trimesh', 'matplotlib', 'robots', 'app'); "
        "print(','.join(m for m in mods if m in sys.modules)); "
        "print(all(hasattr(fi_core, name) for name in fi_core.__all__))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "", f"fi_core imported {out[0]}"
    assert out[1] == "True"


def _finite_difference_rates(reference, t, eps=1e-6):
    a, b = reference.sample(t - eps), reference.sample(t + eps)
    velocity = (b.position - a.position) / (2 * eps)
    dq = fc.quaternion.multiply(b.quat, fc.quaternion.conjugate(a.quat))  # world-frame rotation over 2 eps
    omega = 2.0 * dq[1:] / (2 * eps) * np.sign(dq[0])
    return velocity, omega


def test_reference_rates_match_finite_differences():
    q_end = fc.quaternion.from_axis_angle([0.3, -1.0, 0.5], 2.0)
    references = [
        fc.Line([0, 0, 0], [1, 0.5, 0], period=3.0, quat=q_end),
        fc.Circle([0, 0, 1], 0.4, 2.0, normal=[1, 1, 0], start_direction=[0, 0, 1]),
        fc.Blend(fc.StaticPose([0.2, 0, 0], [1, 0, 0, 0]), fc.Line([0, 0, 0], [1, 0, 0], 4.0, quat=q_end), 0.8),
    ]
    for ref in references:
        for t in (0.1, 0.37, 0.75, 1.3):
            s = ref.sample(t)
            velocity, omega = _finite_difference_rates(ref, t)
            np.testing.assert_allclose(s.velocity, velocity, atol=1e-6)
            np.testing.assert_allclose(s.omega, omega, atol=1e-6)


def test_more_validation_branches():
    chain = puma_like()
    with pytest.raises(fc.InvalidParameterError, match=r"invalid control points=.*one point per link, at least one"):
        fc.ControlPoints((1, 2), np.zeros((1, 3)))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid control point links=\('a',\): expected link indices"):
        fc.ControlPoints(("a",), np.zeros((1, 3)))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid circle normal=.*a non-zero 3-vector"):
        fc.Circle([0, 0, 0], 1.0, 1.0, normal=[0, 0, 0])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid circle period=0"):
        fc.Circle([0, 0, 0], 1.0, 0)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid line period=-2"):
        fc.Line([0, 0, 0], [1, 0, 0], -2)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid blend duration=0"):
        fc.Blend(fc.StaticPose([0, 0, 0]), fc.StaticPose([1, 0, 0]), 0)
    with pytest.raises(fc.ShapeError, match=r"invalid shape of obstacle center: got \(2,\)"):
        fc.Obstacle([0.0, 1.0])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid q=\'abc\': expected a numeric array"):
        chain.check_q("abc")
    with pytest.raises(fc.InvalidParameterError, match=r"invalid position_axes=\(0\.0, 1\)"):
        fc.SimulationParams(position_axes=(0.0, 1))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid joint_mask=5: expected a sequence of booleans"):
        fc.SimulationParams(joint_mask=5)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid parameter name='gama': expected one of"):
        fc.SimulationParams().replace(gama=1.0)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid T_world_base=.*a rigid transform"):
        fc.Chain(chain.joints, 2.0 * np.eye(4))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid joints='x': expected fi_core.Joint objects"):
        fc.Chain(["x"])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid lower limit of joint 'a'='low': expected a number"):
        fc.Joint("a", "revolute", "p", "c", lower="low")
    with pytest.raises(fc.InvalidParameterError, match=r"invalid params=1: expected a SimulationParams"):
        fc.Simulation(chain, params=1)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid reference=3: expected an object with sample"):
        fc.Simulation(chain, reference=3)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid link=99"):
        fc.Simulation(chain, control_points=fc.ControlPoints((99,), np.zeros((1, 3))))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid per_link=-1: expected a non-negative integer"):
        fc.make_control_points(chain, "links", 7, np.zeros(3), per_link=-1)
    with pytest.raises(fc.ShapeError, match=r"invalid shape of point: got \(2, 3\), expected \(3,\)"):
        chain.jacobian(Q_REGULAR, 7, np.zeros((2, 3)))
    sim = fc.Simulation(chain, q0=Q_REGULAR)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid control_points='ee': expected a ControlPoints"):
        sim.set_control_points("ee")
    with pytest.raises(fc.ShapeError, match=r"invalid shape of q: got \(4, 6\), expected \(6,\)"):
        sim.set_q(np.zeros((4, 6)))
    for bad in ("0.001", None, True, np.array([1e-3, 1e-3])):
        with pytest.raises(fc.InvalidParameterError, match=r"invalid dt="):
            sim.step(bad)
    sim.step(np.float64(1e-3))  # NumPy scalars are fine
