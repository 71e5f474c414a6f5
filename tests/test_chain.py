"""Kinematic chains: FK against a naive URDF-semantics product, Jacobians against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

import fi_core as fc


def rodrigues(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = fc.quaternion.skew(a)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def random_transform(rng, scale=0.3):
    T = np.eye(4)
    T[:3, :3] = rodrigues(rng.standard_normal(3), rng.uniform(-np.pi, np.pi))
    T[:3, 3] = rng.standard_normal(3) * scale
    return T


def naive_fk(joints, q, T_world_base):
    """Link frames by multiplying origin @ motion joint after joint, exactly as URDF defines them."""
    T, frames, k = T_world_base.copy(), [T_world_base.copy()], 0
    for j in joints:
        M = np.eye(4)
        if j.joint_type == "revolute":
            M[:3, :3] = rodrigues(j.axis, q[k])
            k += 1
        elif j.joint_type == "prismatic":
            M[:3, 3] = j.axis * q[k]
            k += 1
        T = T @ j.T_parent_joint @ M
        frames.append(T)
    return np.array(frames)


TYPES = ["revolute", "prismatic", "fixed", "revolute", "revolute", "fixed", "prismatic", "revolute", "fixed"]


@pytest.fixture
def mixed_chain():
    rng = np.random.default_rng(0)
    joints = [
        fc.Joint(f"j{i}", t, f"l{i}", f"l{i + 1}", random_transform(rng), rng.standard_normal(3))
        for i, t in enumerate(TYPES)
    ]
    T_wb = random_transform(rng)
    return fc.Chain(joints, T_wb), joints, T_wb


def finite_difference_jacobian(chain, q, link, point, eps=1e-6):
    n = chain.n_dof
    J = np.zeros((6, n))
    R0 = chain.link_transform(q, link)[:3, :3]
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = eps
        Tp, Tm = chain.link_transform(q + dq, link), chain.link_transform(q - dq, link)
        J[:3, i] = (Tp[:3, :3] @ point + Tp[:3, 3] - Tm[:3, :3] @ point - Tm[:3, 3]) / (2 * eps)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * eps) @ R0.T  # skew(omega) for a unit joint speed
        J[3:, i] = (W[2, 1], W[0, 2], W[1, 0])
    return J


def test_forward_kinematics_matches_naive_product(mixed_chain):
    chain, joints, T_wb = mixed_chain
    rng = np.random.default_rng(1)
    assert chain.n_dof == sum(t != "fixed" for t in TYPES)
    for _ in range(20):
        q = rng.uniform(-3, 3, chain.n_dof)
        np.testing.assert_allclose(chain.forward(q).T_world_link, naive_fk(joints, q, T_wb), atol=1e-12)


def test_joint_frames_carry_axes_and_origins(mixed_chain):
    chain, joints, T_wb = mixed_chain
    q = np.random.default_rng(2).uniform(-2, 2, chain.n_dof)
    frames = naive_fk(joints, q, T_wb)
    state = chain.forward(q)
    actuated = [i for i, j in enumerate(joints) if j.joint_type != "fixed"]
    for k, i in enumerate(actuated):
        T_child = frames[i + 1]  # the joint frame after its motion is the child link frame
        np.testing.assert_allclose(state.T_world_joint[k, :3, 2], T_child[:3, :3] @ joints[i].axis, atol=1e-12)
        if joints[i].joint_type == "revolute":
            np.testing.assert_allclose(state.T_world_joint[k, :3, 3], T_child[:3, 3], atol=1e-12)


@pytest.mark.parametrize("link", [0, 2, 4, 6, 9])
def test_point_jacobian_matches_finite_differences(mixed_chain, link):
    chain, _, _ = mixed_chain
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-3, 3, chain.n_dof)
        point = rng.standard_normal(3) * 0.2
        J = chain.jacobian(q, link, point)
        np.testing.assert_allclose(J, finite_difference_jacobian(chain, q, link, point), atol=1e-7)
        # Joints after the link never move it.
        np.testing.assert_array_equal(J[:, ~chain.ancestor_mask(link)], 0.0)


def test_point_jacobians_for_many_points_agree_with_single(mixed_chain):
    chain, _, _ = mixed_chain
    rng = np.random.default_rng(4)
    q = rng.uniform(-3, 3, chain.n_dof)
    links = [1, 5, 9, 9]
    points = rng.standard_normal((4, 3))
    p, J = chain.point_jacobians(chain.forward(q), links, points)
    for i, (link, point) in enumerate(zip(links, points, strict=True)):
        T = chain.link_transform(q, link)
        np.testing.assert_allclose(p[i], T[:3, :3] @ point + T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(J[i], chain.jacobian(q, link, point), atol=1e-12)


def test_batches_broadcast(mixed_chain):
    chain, _, _ = mixed_chain
    rng = np.random.default_rng(5)
    Q = rng.uniform(-3, 3, (3, 4, chain.n_dof))
    T = chain.forward(Q).T_world_link
    J = chain.jacobian(Q, 9, [0.1, 0.0, 0.2])
    assert T.shape == (3, 4, len(chain.link_names), 4, 4) and J.shape == (3, 4, 6, chain.n_dof)
    for i in range(3):
        for j in range(4):
            np.testing.assert_allclose(T[i, j], chain.forward(Q[i, j]).T_world_link, atol=1e-13)
            np.testing.assert_allclose(J[i, j], chain.jacobian(Q[i, j], 9, [0.1, 0.0, 0.2]), atol=1e-13)


def test_scaled_chain_scales_lengths_not_angles(mixed_chain):
    chain, _, _ = mixed_chain
    q = np.random.default_rng(6).uniform(-1, 1, chain.n_dof)
    big = chain.scaled(100.0)
    q_big = q.copy()
    prismatic = [j.joint_type == "prismatic" for j in chain.joints if j.joint_type != "fixed"]
    q_big[prismatic] *= 100.0
    T, T_big = chain.link_transform(q, 9), big.link_transform(q_big, 9)
    np.testing.assert_allclose(T_big[:3, :3], T[:3, :3], atol=1e-12)
    np.testing.assert_allclose(T_big[:3, 3], 100.0 * T[:3, 3], atol=1e-10)


def test_chain_validation():
    T = np.eye(4)
    with pytest.raises(
        fc.InvalidParameterError, match=r"joint_type of joint 'a'.*one of 'revolute', 'prismatic', 'fixed'"
    ):
        fc.Joint("a", "floating", "p", "c")
    with pytest.raises(fc.InvalidParameterError, match=r"axis of joint 'a'.*a non-zero 3-vector"):
        fc.Joint("a", "revolute", "p", "c", T, [0, 0, 0])
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(fc.InvalidParameterError, match=r"T_parent_joint of joint 'a'.*a rigid transform"):
        fc.Joint("a", "revolute", "p", "c", bad)
    with pytest.raises(fc.ShapeError, match=r"invalid shape of T_parent_joint of joint 'a': got \(3, 3\)"):
        fc.Joint("a", "revolute", "p", "c", np.eye(3))
    with pytest.raises(fc.InvalidParameterError, match=r"limits of joint 'a'.*lower <= upper"):
        fc.Joint("a", "revolute", "p", "c", lower=1.0, upper=0.0)
    with pytest.raises(fc.InvalidParameterError, match=r"at least one joint"):
        fc.Chain([])
    with pytest.raises(fc.InvalidParameterError, match=r"at least one revolute or prismatic joint"):
        fc.Chain([fc.Joint("a", "fixed", "p", "c")])
    with pytest.raises(fc.InvalidParameterError, match=r"parent of joint 'b'.*child link 'c' \(a serial chain\)"):
        fc.Chain([fc.Joint("a", "revolute", "p", "c"), fc.Joint("b", "revolute", "x", "d")])
    with pytest.raises(fc.InvalidParameterError, match=r"joint names.*unique names"):
        fc.Chain([fc.Joint("a", "revolute", "p", "c"), fc.Joint("a", "revolute", "c", "d")])
    chain = fc.Chain([fc.Joint("a", "revolute", "p", "c")])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid link='hand': expected one of p, c"):
        chain.link_index("hand")
    with pytest.raises(fc.InvalidParameterError, match=r"invalid link=5: expected an index in \[0, 1\]"):
        chain.link_index(5)
    with pytest.raises(fc.ShapeError, match=r"invalid shape of q: got \(2,\), expected \(\.\.\., 1\)"):
        chain.check_q([0.0, 1.0])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid q=.*finite values"):
        chain.check_q([np.nan])


def test_a_chains_arrays_are_read_only_so_one_chain_can_serve_many_users(mixed_chain):
    # One chain serves every simulation of a session (and the app shares a robot between sessions): a write
    # into one of its arrays would change all of them, so it raises instead.
    chain, _, _ = mixed_chain
    arrays = {name: v for name, v in vars(chain).items() if isinstance(v, np.ndarray)}
    assert {"lower", "upper", "_O_T", "_basis1"} <= set(arrays)
    for array in arrays.values():
        with pytest.raises(ValueError, match="read-only"):
            array.flat[0] = 0.0
    scaled = chain.scaled(0.01)
    assert not scaled.lower.flags.writeable and not scaled._O_T.flags.writeable
