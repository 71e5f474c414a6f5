"""Joint limits as an augmented objective (eqs. 23-25) and the velocity clamp."""

from __future__ import annotations

import numpy as np
import pytest

import fi_core as fc
from fi_core import joint_limits as jl


@pytest.fixture
def limits():
    # A continuous joint, a symmetric one, a one-sided one and a prismatic one (m), with per-joint margins.
    return jl.JointLimits(
        lower=[-np.inf, -1.0, -np.inf, 0.0],
        upper=[np.inf, 1.0, 2.0, 0.5],
        margin=[0.5, 0.3, 0.4, 0.1],
        gain=2.5,
        names=("base", "elbow", "wrist", "slider"),
    )


def finite_difference_gradient(limits, q, active, eps=1e-7):
    grad = np.zeros(len(active))
    for k, j in enumerate(active):
        dq = np.zeros_like(q)
        dq[j] = eps
        grad[k] = (jl.objective(limits, q + dq, active)[0] - jl.objective(limits, q - dq, active)[0]) / (2 * eps)
    return grad


def test_gradient_matches_finite_differences_everywhere_including_near_and_past_limits(limits):
    rng = np.random.default_rng(0)
    near = [limits.lower + 0.05, limits.upper - 0.05, limits.upper + 0.2, limits.lower - 0.1]
    samples = [rng.uniform([-5, -1.5, -1, -0.3], [5, 1.5, 3, 0.8]) for _ in range(50)]
    samples += [np.where(np.isfinite(x), x, 0.3) for x in near]
    for active in (np.arange(4), np.array([1, 3]), np.array([2])):
        for q in samples:
            f, K_l = jl.objective(limits, q, active)
            assert K_l.shape == (len(active),)
            np.testing.assert_allclose(K_l, finite_difference_gradient(limits, q, active), atol=1e-5)
            assert f >= 0.0


def test_objective_is_exactly_zero_well_inside_the_limits(limits):
    q = np.array([123.0, 0.0, 1.0, 0.25])  # the continuous joint anywhere, the others mid-range
    f, K_l = jl.objective(limits, q)
    assert f == 0.0 and np.all(K_l == 0.0)  # an inactive objective leaves a zero row (eq. 36's intent)
    K_plus, v_plus = jl.augment(limits, q, np.ones((2, 4)), np.ones(2))
    np.testing.assert_array_equal(K_plus[-1], 0.0)
    assert v_plus[-1] == 0.0


@pytest.mark.parametrize("joint, side", [(1, "upper"), (1, "lower"), (2, "upper"), (3, "upper"), (3, "lower")])
def test_objective_grows_towards_each_limit_and_beyond(limits, joint, side):
    q = np.array([0.0, 0.0, 1.0, 0.25])
    limit = getattr(limits, side)[joint]
    inward = -1.0 if side == "upper" else 1.0
    # From the band's inner edge, across the limit and past it: f strictly increases.
    path = limit + inward * np.linspace(limits.margin[joint], -0.5 * limits.margin[joint], 31)  # [20]: the limit
    values = []
    for x in path:
        q[joint] = x
        values.append(jl.objective(limits, q)[0])
    assert values[0] == 0.0
    assert np.all(np.diff(values) > 0)
    assert values[20] == pytest.approx(limits.gain)  # alpha at the limit
    q[joint] = limit
    K_l = jl.objective(limits, q)[1]
    assert np.sign(K_l[joint]) == -inward  # the gradient points out of the range: -f drives it back in


def test_gain_scales_the_objective_and_zero_disables_it(limits):
    q = np.array([0.0, 0.95, 1.9, 0.45])
    f, K_l = jl.objective(limits, q)
    off = jl.JointLimits(limits.lower, limits.upper, limits.margin, gain=0.0)
    assert jl.objective(off, q)[0] == 0.0 and np.all(jl.objective(off, q)[1] == 0.0)
    double = jl.JointLimits(limits.lower, limits.upper, limits.margin, gain=2 * limits.gain)
    np.testing.assert_allclose(jl.objective(double, q)[0], 2 * f)
    np.testing.assert_allclose(jl.objective(double, q)[1], 2 * K_l)


def test_batches_and_masks(limits):
    rng = np.random.default_rng(1)
    q = rng.uniform([-3, -1.2, 0, -0.1], [3, 1.2, 2.4, 0.6], size=(5, 2, 4))
    mask = np.array([False, True, True, True])
    f, K_l = jl.objective(limits, q, mask)
    assert f.shape == (5, 2) and K_l.shape == (5, 2, 3)
    f_one, K_one = jl.objective(limits, q[3, 1], np.array([1, 2, 3]))
    assert f[3, 1] == pytest.approx(f_one)
    np.testing.assert_allclose(K_l[3, 1], K_one)
    K_plus, v_plus = jl.augment(limits, q, np.ones((3, 3)), np.zeros((5, 2, 3)), mask)
    assert K_plus.shape == (5, 2, 4, 3) and v_plus.shape == (5, 2, 4)
    np.testing.assert_allclose(v_plus[..., -1], -f)  # eq. (25)
    np.testing.assert_allclose(K_plus[..., -1, :], K_l)  # eq. (23)
    d = jl.limit_distance(limits, q)
    assert d.shape == (5, 2, 4) and np.all(np.isinf(d[..., 0]))


def test_from_chain_takes_the_urdf_limits():
    joints = [
        fc.Joint("a", "revolute", "l0", "l1", lower=-2.0, upper=2.0),
        fc.Joint("b", "revolute", "l1", "l2"),  # continuous
    ]
    chain = fc.Chain(joints)
    lim = jl.JointLimits.from_chain(chain, margin=0.2, gain=3.0)
    np.testing.assert_array_equal(lim.lower, [-2.0, -np.inf])
    assert lim.names == ("a", "b") and lim.gain == 3.0 and lim.n == 2
    with pytest.raises(fc.InvalidParameterError, match=r"margin of a=3.0: expected a distance in \(0, 2\]"):
        jl.JointLimits.from_chain(chain, margin=3.0)


def test_clamp_never_pushes_past_a_limit(limits):
    q = np.array([0.0, 1.0, 1.95, 0.6])  # elbow at its upper limit, wrist near it, slider beyond it
    u = np.array([5.0, 2.0, 3.0, 1.0])
    np.testing.assert_allclose(jl.clamp_velocity(limits, q, u), [5.0, 0.0, 3.0, 0.0])
    np.testing.assert_allclose(jl.clamp_velocity(limits, q, -u), -u)  # coming back is always allowed
    dt = 0.1
    clipped = jl.clamp_velocity(limits, q, u, dt)
    np.testing.assert_allclose(clipped, [5.0, 0.0, 0.5, 0.0])  # the wrist may only reach 2.0 in this step
    assert np.all(q + dt * clipped <= np.maximum(q, limits.upper) + 1e-12)  # the slider stays where it is
    scaled = jl.clamp_velocity(limits, q, u, dt, mode="scale")
    np.testing.assert_allclose(scaled, 0.0)  # the elbow at its limit stops everything
    q_free = np.array([0.0, 0.0, 1.95, 0.25])
    scaled = jl.clamp_velocity(limits, q_free, u, dt, mode="scale")
    np.testing.assert_allclose(scaled, u * (0.05 / dt) / 3.0)  # the wrist's room sets the scale
    np.testing.assert_allclose(jl.clamp_velocity(limits, q, u[1:], dt, active=[1, 2, 3]), clipped[1:])
    rng = np.random.default_rng(2)
    qs = rng.uniform([-3, -1.2, 0, -0.1], [3, 1.2, 2.4, 0.6], size=(200, 4))
    us = rng.standard_normal((200, 4)) * 5
    out = jl.clamp_velocity(limits, qs, us, dt)
    after = qs + dt * out
    tol = 1e-12
    above, below = qs > limits.upper, qs < limits.lower
    assert np.all(after >= np.minimum(qs, limits.lower) - tol) and np.all(after <= np.maximum(qs, limits.upper) + tol)
    assert np.all(~above | (after <= qs)) and np.all(~below | (after >= qs))  # beyond: stay or come back
    assert np.all(np.abs(out) <= np.abs(us))  # never amplifies, never reverses
    assert np.all(out * us >= 0)


def planar_3r():
    """The paper's Case IV arm (l = 2, 1, 1), moving in the xy plane."""

    def seg(i, x):
        T = np.eye(4)
        T[0, 3] = x
        return fc.Joint(f"j{i}", "revolute", f"l{i}", f"l{i + 1}", T)

    tip = np.eye(4)
    tip[0, 3] = 1.0
    return fc.Chain([seg(0, 0.0), seg(1, 2.0), seg(2, 1.0), fc.Joint("tip", "fixed", "l3", "l4", tip)])


def closed_loop(chain, q0, target, method, limits=None, clamp=None, T=4.0, dt=0.01, gamma=100.0):
    """q_dot = u (eq. 29) with v = Lambda e (eq. 11) on the xy position, optionally augmented (eqs. 23-25)."""
    q = np.array(q0, dtype=float)
    theta = np.zeros((3, 2 if limits is None else 3))
    peak = np.zeros(3)
    for _ in range(round(T / dt)):
        p, _, J_lin, _ = chain.point_kinematics(chain.forward(q), 4)
        K, v = J_lin[:2], 5.0 * (target - p[:2])
        if limits is not None:
            K, v = jl.augment(limits, q, K, v)
        if method == "fi":
            theta = fc.integrate_theta(theta, K, gamma, dt)  # eq. (18)
            u = fc.modified_control(theta, K, v)  # eq. (24)
        else:
            u = fc.pinv_control(K, v)
        if clamp is not None:
            u = jl.clamp_velocity(clamp, q, u, dt)
        q = q + dt * u
        peak = np.maximum(peak, np.abs(q))
    error = np.linalg.norm(chain.point_kinematics(chain.forward(q), 4)[0][:2] - target)
    return peak, error


def test_the_objective_keeps_a_joint_inside_its_limits_in_closed_loop():
    chain = planar_3r()
    limits = jl.JointLimits([-np.inf, -1.0, -1.0], [np.inf, 1.0, 1.0], margin=0.3, gain=1.0)
    q_goal = np.array([-0.98, -0.16, -0.51])  # a configuration inside the limits reaches the target...
    target = chain.point_kinematics(chain.forward(q_goal), 4)[0][:2]
    q0 = [0.0, 0.18, -0.27]
    # ...but the straight (minimum-norm) way there takes the last joint past its limit.
    for method in ("pinv", "fi"):
        peak, error = closed_loop(chain, q0, target, method)
        assert peak[2] > limits.upper[2] + 0.05 and error < 1e-6, method
    # With the limit row, the FI (eq. 24 on K+) stays inside, short of the limit, and still reaches the target.
    peak, error = closed_loop(chain, q0, target, "fi", limits)
    assert np.all(peak[1:] < limits.upper[1:] - 0.1), peak
    assert error < 1e-3
    # The clamp is a hard guarantee for a baseline (here pinv, which keeps pushing along the limit).
    peak, _ = closed_loop(chain, q0, target, "pinv", clamp=limits)
    assert np.all(peak[1:] <= limits.upper[1:] + 1e-12)


def test_bad_limits_raise_clear_errors(limits):
    q = np.zeros(4)
    cases = [
        (dict(lower=[0.0, 1.0], upper=[1.0]), fc.ShapeError, r"shape of upper: got \(1,\), expected \(2,\) like lower"),
        (dict(lower=[[0.0]], upper=[[1.0]]), fc.ShapeError, r"shape of lower: got \(1, 1\), expected \(n,\)"),
        (dict(lower=[], upper=[]), fc.ShapeError, r"shape of lower: got \(0,\)"),
        (dict(lower=["a"], upper=[1.0]), fc.InvalidParameterError, r"invalid lower=\['a'\]: expected a vector"),
        (dict(lower=[np.nan], upper=[1.0]), fc.InvalidParameterError, r"invalid lower=.*no NaN"),
        (dict(lower=[1.0], upper=[1.0]), fc.InvalidParameterError, r"limits of joint 0=\(1.0, 1.0\).*lower < upper"),
        (dict(lower=[-np.inf], upper=[-np.inf]), fc.InvalidParameterError, r"limits of joint 0"),
        (dict(lower=[0.0], upper=[1.0], margin=0.0), fc.InvalidParameterError, r"margin of joint 0=0.0"),
        (dict(lower=[0.0], upper=[1.0], margin=0.6), fc.InvalidParameterError, r"\(0, 0.5\] \(half its range\)"),
        (dict(lower=[0.0], upper=[1.0], margin=np.inf), fc.InvalidParameterError, r"invalid margin=inf"),
        (dict(lower=[0.0], upper=[1.0], margin=[0.1, 0.1]), fc.ShapeError, r"shape of margin: got \(2,\)"),
        (dict(lower=[0.0], upper=[1.0], gain=-1.0), fc.InvalidParameterError, r"invalid joint limit gain=-1.0"),
        (
            dict(lower=[0.0], upper=[1.0], gain=1e7),
            fc.InvalidParameterError,
            r"joint limit gain=10000000.0: expected a finite number in \[0, 1e\+06\]",
        ),
        (dict(lower=[0.0], upper=[1.0], names=("a", "b")), fc.InvalidParameterError, r"names=\('a', 'b'\).*1 joint"),
    ]
    for kwargs, error, match in cases:
        with pytest.raises(error, match=match):
            jl.JointLimits(**kwargs)
    with pytest.raises(fc.InvalidParameterError, match=r"limits of elbow=\(2.0, 1.0\)"):
        jl.JointLimits([0, 2.0, 0, 0], [1, 1.0, 1, 1], margin=0.1, names=limits.names)
    with pytest.raises(fc.ShapeError, match=r"shape of q: got \(3,\), expected \(\.\.\., 4\)"):
        jl.objective(limits, np.zeros(3))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid q=.*finite"):
        jl.objective(limits, [0.0, np.nan, 0.0, 0.0])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid active=\[4\]: expected indices in \[0, 3\]"):
        jl.objective(limits, q, [4])
    with pytest.raises(fc.ShapeError, match=r"shape of active: got \(3,\), expected \(4,\) booleans"):
        jl.objective(limits, q, np.array([True, False, True]))
    with pytest.raises(fc.ShapeError, match=r"shape of K: got \(2, 3\), expected \(\.\.\., m, 4\)"):
        jl.augment(limits, q, np.ones((2, 3)), np.ones(2))
    with pytest.raises(fc.ShapeError, match=r"shape of u: got \(3,\), expected \(\.\.\., 4\)"):
        jl.clamp_velocity(limits, q, np.ones(3))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=0.0"):
        jl.clamp_velocity(limits, q, np.ones(4), dt=0.0)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid clamp mode='soft': expected one of 'clip', 'scale'"):
        jl.clamp_velocity(limits, q, np.ones(4), mode="soft")


def test_unchecked_hot_loop_variants_agree_with_the_checked_ones(limits):
    rng = np.random.default_rng(3)
    q = rng.uniform([-3, -1.2, 0, -0.1], [3, 1.2, 2.4, 0.6], size=(7, 4))
    u = rng.standard_normal((7, 3))
    idx = np.array([1, 2, 3])
    f, K_l = jl.objective(limits, q, idx)
    f_fast, K_fast = jl.objective_unchecked(limits, q, idx)
    np.testing.assert_array_equal(f, f_fast)
    np.testing.assert_array_equal(K_l, K_fast)
    for mode in jl.CLAMP_MODES:
        for dt in (None, 0.05):
            expected = jl.clamp_velocity(limits, q, u, dt, idx, mode)
            np.testing.assert_array_equal(jl.clamp_velocity_unchecked(limits, q, u, dt, idx, mode), expected)
