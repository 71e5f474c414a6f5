"""The hot loop's fast paths against the general ones, and per-robot gains over a batch."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fi_core as fc
import robots
from fi_core.batch_kinematics import _cos_sin
from fi_core.filtered_inverse import integrate_scalar_single

DT = 1e-3  # s


def T(x=0.0, y=0.0, z=0.0):
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def arm(prismatic=False):
    """A 6-DoF arm (the third joint prismatic if asked) with a fixed tool."""
    joints = [
        fc.Joint("j1", "revolute", "base", "l1", T(z=0.2), [0, 0, 1]),
        fc.Joint("j2", "revolute", "l1", "l2", T(y=0.1, z=0.1), [0, 1, 0]),
        fc.Joint("j3", "prismatic" if prismatic else "revolute", "l2", "l3", T(x=0.35), [1, 0, 0.3]),
        fc.Joint("j4", "revolute", "l3", "l4", T(x=0.3, y=-0.05), [0.6, 0, 0.8]),
        fc.Joint("j5", "revolute", "l4", "l5", T(z=0.08), [0, 0, 1]),
        fc.Joint("j6", "revolute", "l5", "l6", T(x=0.07), [1, 0, 0]),
        fc.Joint("tool", "fixed", "l6", "tool", T(x=0.05, z=0.02), [0, 0, 1]),
    ]
    return fc.Chain(joints, T_world_base=T(0.1, -0.2, 0.05))


Q0 = np.array([0.4, 0.8, 0.0, -1.5, -0.8, 1.0])  # well away from singularities (sigma_min 0.03)


# ------------------------------------------------------------------ kinematics
@pytest.mark.parametrize("prismatic", [False, True])
@pytest.mark.parametrize("point", [np.zeros(3), np.array([0.01, -0.02, 0.03])])
def test_point_kinematics_equals_forward_and_point_kinematics(prismatic, point):
    chain = arm(prismatic)
    rng = np.random.default_rng(0)
    Q = Q0 + 0.5 * rng.standard_normal((3, 6))
    for link in range(1, len(chain.link_names)):  # every link, including those before the last joint
        fast = fc.PointKinematics(chain, link, point)
        for q in (Q[0], Q):
            p, R, J, state = fast(q)
            general = chain.forward(q)
            p2, R2, J_lin, J_ang = chain.point_kinematics(general, link, point if point.any() else None)
            # The same arithmetic: poses agree to the bit (a target read from the chain gives zero error).
            np.testing.assert_array_equal(state.T_world_joint, general.T_world_joint)
            np.testing.assert_array_equal(p, p2)
            np.testing.assert_array_equal(R, R2)
            np.testing.assert_allclose(J, np.concatenate((J_lin, J_ang), axis=-2), rtol=0, atol=1e-15)
            # And the Jacobian is the derivative of the pose (central differences).
            if q.ndim == 1:
                for k in range(6):
                    dq = np.zeros(6)
                    dq[k] = 1e-6
                    dp = (fast(q + dq)[0] - fast(q - dq)[0]) / 2e-6
                    np.testing.assert_allclose(J[:3, k], dp, atol=1e-8)


def test_point_kinematics_refuses_a_link_no_joint_moves():
    with pytest.raises(fc.InvalidParameterError, match=r"invalid link=0: expected a link moved by at least one"):
        fc.PointKinematics(arm(), 0, np.zeros(3))


def test_signed_error_single_and_batch_equal_the_quaternion_functions():
    rng = np.random.default_rng(1)
    quat_d = fc.quaternion.normalize(rng.standard_normal(4))
    quats = fc.quaternion.normalize(rng.standard_normal((50, 4)))
    R = fc.quaternion.as_matrix(quats)
    phi_b, e_b = fc.quaternion.signed_error(quat_d, R)
    for i in range(50):
        phi, e_o = fc.quaternion.signed_error(quat_d, R[i])
        want = fc.quaternion.from_matrix(R[i])
        want = -want if want @ quat_d < 0 else want
        np.testing.assert_allclose(phi, want, atol=1e-15)
        np.testing.assert_allclose(e_o, fc.quaternion.orientation_error(quat_d, want), atol=1e-15)
        np.testing.assert_allclose(phi_b[i], phi, atol=1e-15)
        np.testing.assert_allclose(e_b[i], e_o, atol=1e-15)
        assert phi @ quat_d >= 0


# ------------------------------------------------------------------ the FI update
@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("integrator", fc.INTEGRATORS)
@pytest.mark.parametrize("shape", [(6, 6), (3, 6), (7, 6)])
def test_single_robot_fast_path_equals_the_batched_path(law, integrator, shape):
    rng = np.random.default_rng(2)
    K = rng.standard_normal(shape)
    theta = rng.standard_normal(shape[::-1])
    for gamma in (1e-2, 30.0, 1e4):
        fast = integrate_scalar_single(theta, K, gamma, DT, law, integrator)
        general = fc.integrate_theta(theta[None], K[None], gamma, DT, law, integrator)[0]
        # The batched path uses a tighter stiffness bound (so maybe fewer squarings) and other products:
        # both are exact to the scheme's 5e-11, so they agree to that.
        np.testing.assert_allclose(fast, general, rtol=0, atol=1e-10 * max(1.0, np.abs(general).max()))
        np.testing.assert_array_equal(fc.integrate_theta(theta, K, gamma, DT, law, integrator), fast)


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("integrator", fc.INTEGRATORS)
def test_per_element_gains_in_integrate_theta(law, integrator):
    rng = np.random.default_rng(3)
    K = rng.standard_normal((4, 6, 6)) * 0.5
    theta = rng.standard_normal((4, 6, 6))
    gammas = np.array([1e-3, 5.0, 1e3, 1e4])
    got = fc.integrate_theta(theta, K, gammas, DT, law, integrator)
    for i, g in enumerate(gammas):
        want = fc.integrate_theta(theta[i], K[i], float(g), DT, law, integrator)
        if integrator == "exact":  # a batch shares one scaling: equal to the exactness of the scheme
            np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))
        elif integrator == "auto" and g * DT * np.vdot(K[i], K[i]) > 0.05:
            np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-2 * np.abs(want - theta[i]).max())
    with pytest.raises(fc.ShapeError, match=r"invalid shape of gamma: got \(3,\), expected \(4,\) over the batch"):
        fc.integrate_theta(theta, K, gammas[:3], DT)


def test_filtered_inverse_update_is_lean_but_still_checks():
    rng = np.random.default_rng(4)
    K = rng.standard_normal((6, 6))
    fi = fc.FilteredInverse(6, 6, 25.0)
    new = fi.update(K, DT)
    np.testing.assert_array_equal(new, fc.integrate_theta(np.zeros((6, 6)), K, 25.0, DT))
    assert not new.flags.writeable  # returned without a copy, so read-only
    with pytest.raises(ValueError, match="read-only"):
        new[0, 0] = 1.0
    bad = K.copy()
    bad[2, 3] = np.nan
    with pytest.raises(fc.InvalidParameterError, match=r"invalid K=.*finite values"):
        fi.update(bad, DT)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=0\.0"):
        fi.update(K, 0.0)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=nan"):
        fi.update(K, float("nan"))
    with pytest.raises(fc.ShapeError, match=r"invalid shape of K: got \(6, 5\)"):
        fi.update(K[:, :5], DT)
    np.testing.assert_array_equal(fi.theta, new)  # the failures left Theta alone


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(6, 6), (3, 6), (7, 6)])
def test_the_norm_bound_that_skips_the_finite_check_holds_over_euler_steps(law, shape):
    # One Euler step skips the NaN/inf product only while its bound on ||Theta||_F^2 stays below the safe
    # limit; the bound must never fall below the true value (a bound that did could let an overflow through).
    rng = np.random.default_rng(5)
    K0 = rng.standard_normal(shape)
    gamma = 0.049 / (DT * np.vdot(K0, K0))  # just below the one-Euler-step threshold
    fi = fc.FilteredInverse(shape[1], shape[0], gamma, law=law)
    theta = np.zeros(shape[::-1])
    skipped = 0
    for k in range(400):
        K = K0 * (1.0 + 0.01 * np.sin(0.1 * k))  # a moving K, slightly past and below the first stiffness
        if gamma * DT * np.vdot(K, K) > 0.05:
            K = K0
        before = fi._norm2
        new = fi.update(K, DT)
        theta = fc.integrate_theta(theta, K, gamma, DT, law)
        np.testing.assert_array_equal(new, theta)  # the same step as the raw function
        assert fi._norm2 >= np.vdot(new, new) * (1.0 - 1e-12)
        skipped += fi._norm2 != np.vdot(new, new) and before != math.inf
    assert skipped > 300  # the check was skipped on most steps: the bound is what was tested above


def test_a_huge_estimate_still_takes_the_full_check_and_an_overflow_is_refused():
    # Theta0 ~ 1e300 with a K small enough for one Euler step: the product overflows, so the step must be
    # checked (the bound of a given Theta0 is unknown) and refused, leaving Theta alone.
    K = np.full((6, 6), 1e4)
    fi = fc.FilteredInverse(6, 6, 1e-8, theta0=np.full((6, 6), 1e300))
    assert 1e-8 * DT * np.vdot(K, K) <= 0.05
    with np.errstate(over="ignore"), pytest.raises(fc.NumericalError, match="non-finite values; Theta was left"):
        fi.update(K, DT)
    np.testing.assert_array_equal(fi.theta, np.full((6, 6), 1e300))
    # A gain times dt that underflows to 0 makes y = 0 whatever K: a huge K must still get the full check.
    fi = fc.FilteredInverse(6, 6, 1e-12, theta0=10.0 * np.eye(6))
    fi.update(np.eye(6), 1e-320)  # a full check: the bound of Theta is now known (600)
    assert fi._norm2 == 600.0
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(fc.NumericalError, match="non-finite"):
        fi.update(np.full((6, 6), 2e153), 1e-320)  # K^T K Theta overflows, and 0 * inf is NaN
    # A bound that grew past the safe limit brings the full check back, which resets the bound.
    fi = fc.FilteredInverse(6, 6, 1e-8)
    fi._norm2 = 1e200
    new = fi.update(K, DT)
    assert fi._norm2 == np.vdot(new, new)


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(3, 6), (7, 3), (2, 5)])
@pytest.mark.parametrize("per_element", [False, True])
def test_the_element_last_batch_step_reads_any_layout_and_equals_single_robots(law, shape, per_element):
    # k <= 3 runs element-last: a C-ordered stack, a transposed view of batch-last memory (what the batch
    # kinematics give) and its own previous result must all give the single-robot steps.
    rng = np.random.default_rng(6)
    B = 7
    K = rng.standard_normal((B, *shape))
    theta = rng.standard_normal((B, *shape[::-1]))
    gamma = np.geomspace(10.0, 1e5, B) if per_element else 1e4  # a spread: each element its own squarings
    K_last = np.ascontiguousarray(K.transpose(1, 2, 0)).transpose(2, 0, 1)
    theta_last = np.ascontiguousarray(theta.transpose(1, 2, 0)).transpose(2, 0, 1)
    got = fc.integrate_theta(theta, K, gamma, DT, law, "exact")
    np.testing.assert_array_equal(fc.integrate_theta(theta_last, K_last, gamma, DT, law, "exact"), got)
    gammas = np.broadcast_to(gamma, (B,))
    for i in range(B):
        want = integrate_scalar_single(theta[i], K[i], float(gammas[i]), DT, law, "exact")
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))
    again = fc.integrate_theta(got, K_last, gamma, DT, law, "exact")  # the result's own layout as input
    for i in range(B):
        want = integrate_scalar_single(np.array(got[i]), K[i], float(gammas[i]), DT, law, "exact")
        np.testing.assert_allclose(again[i], want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))


def test_a_batch_of_K_makes_the_estimate_a_batch_and_later_single_K_broadcast_over_it():
    # After a (B, m, n) K the estimate is (B, n, m); a later (m, n) K must take the batched path (it
    # broadcasts), not the single-robot one (which gave a wrong step or a raw ValueError).
    rng = np.random.default_rng(8)
    for m, n in ((2, 2), (3, 2)):
        fi = fc.FilteredInverse(n, m, 1.0)
        fi.update(rng.normal(size=(4, m, n)), 0.01)
        theta = fi.theta
        K = 0.5 * np.eye(m, n)
        np.testing.assert_array_equal(fi.update(K, 0.01), fc.integrate_theta(theta, K, 1.0, 0.01))


def test_a_batch_of_K_that_does_not_broadcast_with_the_estimate_is_refused_as_a_shape_error():
    fi = fc.FilteredInverse(4, 3, 1e4, theta0=np.zeros((3, 4, 3)))
    with pytest.raises(fc.ShapeError, match=r"invalid shape of K: got \(4, 3, 4\).*broadcast.*\(3,\)"):
        fi.update(np.zeros((4, 3, 4)), DT)
    assert fi.update(np.zeros((1, 3, 4)), DT).shape == (3, 4, 3)  # (1,) broadcasts


@pytest.mark.parametrize("shape", [(6, 6), (3, 6)])
@pytest.mark.parametrize("integrator", fc.INTEGRATORS)
def test_a_nan_robot_of_a_scalar_gain_batch_leaves_the_stiff_ones_exact(shape, integrator):
    # The batch's squarings come from its stiffest robot: a NaN robot must not make them NaN (it was: the
    # other robots then got the minimum of squarings, and NaN or 1e303 for a result).
    rng = np.random.default_rng(9)
    K = rng.standard_normal((3, *shape)) * (3.0 if integrator != "euler" else 0.3)
    theta = rng.standard_normal((3, *shape[::-1])) * 0.1
    K[0, 0, 0] = np.nan
    with np.errstate(invalid="ignore"):
        got = fc.integrate_theta(theta, K, 1e4, DT, "composite", integrator)
    assert np.isnan(got[0]).all()
    # The other robots get exactly what they get without it (Euler sub-steps are shared by a batch)...
    np.testing.assert_array_equal(got[1:], fc.integrate_theta(theta[1:], K[1:], 1e4, DT, "composite", integrator))
    if integrator != "euler":  # ... and, exact, what each gets alone
        for i in (1, 2):
            want = integrate_scalar_single(theta[i], K[i], 1e4, DT, "composite", integrator)
            np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("integrator", fc.INTEGRATORS)
def test_a_step_whose_gamma_dt_overflows_is_refused_naming_dt(integrator):
    for K in (np.zeros((6, 6)), np.eye(6), np.zeros((2, 6, 6))):
        with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=1e\+300: .*gamma dt is finite"):
            fc.integrate_theta(np.zeros(K.shape[:-2] + (6, 6)), K, 1e12, 1e300, "composite", integrator)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=1e\+300"):
        fc.FilteredInverse(6, 6, 1e12).update(np.zeros((6, 6)), 1e300)


# ------------------------------------------------------------------ per-robot gains
OBSTACLE = fc.Obstacle(center=[0.65, 0.1, 0.0], radii=[0.1, 0.1, 0.1], alpha=0.7)
REFERENCE = fc.Circle(center=[0.58, 0.05, 0.0], radius=0.03, period=3.0, normal=[0.3, 0.2, 1.0])
GAINS = {
    "gamma": np.array([3.0, 1e3, 1e4, 3e5]),
    "lambda_p": np.array([1.0, 4.0, 9.0, 20.0]),
    "lambda_o": np.array([0.5, 2.0, 7.0, 12.0]),
    "dls_delta": np.array([0.0, 0.01, 0.05, 0.2]),
    "dls_w0": np.array([0.0, 1e-3, 0.02, 0.5]),
}


@pytest.mark.parametrize("method", fc.METHODS)
@pytest.mark.parametrize("task,obstacle", [("position", None), ("pose", None), ("pose", OBSTACLE)])
def test_every_robot_of_a_batch_with_per_robot_gains_equals_a_single_robot(method, task, obstacle):
    chain = arm()
    rng = np.random.default_rng(5)
    Q = Q0 + 0.05 * rng.standard_normal((4, 6))
    params = fc.SimulationParams(method=method, task=task, obstacle=obstacle, **GAINS)
    assert params.batch_size == 4 and params.per_robot_fields == tuple(GAINS)
    batch = fc.Simulation(chain, params, REFERENCE, q0=Q)
    singles = [fc.Simulation(chain, params.robot(i), REFERENCE, q0=Q[i]) for i in range(4)]
    for _ in range(40):
        snap = batch.step(DT)
        snaps = [s.step(DT) for s in singles]
    for i, (single, one) in enumerate(zip(singles, snaps, strict=True)):
        np.testing.assert_allclose(batch.q[i], single.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(snap.u_command[i], one.u_command, rtol=1e-9, atol=1e-9)
        if method == "fi":
            np.testing.assert_allclose(batch.theta[i], single.theta, rtol=1e-9, atol=1e-9)
    # The gains really differ per robot: a batch with the first robot's scalars everywhere differs.
    shared = fc.Simulation(chain, params.robot(0), REFERENCE, q0=Q)
    for _ in range(40):
        shared.step(DT)
    assert np.abs(shared.q[3] - batch.q[3]).max() > 1e-6


def test_per_robot_gains_validation():
    with pytest.raises(fc.ShapeError, match=r"invalid shape of lambda_p: got \(2, 2\), expected \(B,\): one value"):
        fc.SimulationParams(lambda_p=np.ones((2, 2)))
    with pytest.raises(
        fc.InvalidParameterError, match=r"invalid lambda_o\[2\]=-1\.0: expected a finite number in \(0, 1000\]"
    ):
        fc.SimulationParams(lambda_o=[1.0, 2.0, -1.0])
    with pytest.raises(
        fc.InvalidParameterError, match=r"invalid gamma\[0\]=0\.0: expected a finite number in \(0, 1e\+12\]"
    ):
        fc.SimulationParams(gamma=np.array([0.0, 1.0]))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dls_w0=.*finite values"):
        fc.SimulationParams(dls_w0=[1e-3, np.nan])
    with pytest.raises(fc.ShapeError, match=r"invalid shape of dls_delta: got \(0,\)"):
        fc.SimulationParams(dls_delta=np.array([]))
    with pytest.raises(fc.InvalidParameterError, match=r"invalid per-robot gains=\{'gamma': 3, 'lambda_p': 2\}"):
        fc.SimulationParams(gamma=[1.0, 2.0, 3.0], lambda_p=[1.0, 2.0])
    params = fc.SimulationParams(lambda_p=[1.0, 2.0, 3.0])
    chain = arm()
    with pytest.raises(
        fc.InvalidParameterError, match=r"invalid lambda_p=.*per-robot gains need a batch q of shape \(B, 6\)"
    ):
        fc.Simulation(chain, params)
    with pytest.raises(
        fc.InvalidParameterError, match=r"invalid lambda_p=.*\(4,\): one value per robot of the batch q"
    ):
        fc.Simulation(chain, params, q0=np.zeros((4, 6)))
    sim = fc.Simulation(chain, params, q0=np.zeros((3, 6)))
    with pytest.raises(fc.InvalidParameterError, match=r"\(5,\): one value per robot"):
        sim.reset(np.zeros((5, 6)))
    scalar = fc.Simulation(chain, q0=np.zeros((5, 6)))
    with pytest.raises(fc.InvalidParameterError, match=r"\(5,\): one value per robot"):
        scalar.set_params(params)
    assert fc.SimulationParams().batch_size is None and fc.SimulationParams().robot(3) is not None
    assert params.robot(1).lambda_p == 2.0


def test_dls_control_reads_the_given_manipulability_and_per_robot_thresholds():
    rng = np.random.default_rng(6)
    K = rng.standard_normal((3, 4, 6))
    v = rng.standard_normal((3, 4))
    w = np.array([0.5, 0.5, 0.5])
    u = fc.dls_control(K, v, np.array([0.1, 0.1, 0.1]), np.array([0.1, 1.0, 0.0]), w)
    np.testing.assert_allclose(u[0], np.linalg.pinv(K[0]) @ v[0], atol=1e-12)  # w >= w0: undamped
    lam2 = 0.1 * (1 - 0.5) ** 2
    want = K[1].T @ np.linalg.solve(K[1] @ K[1].T + lam2 * np.eye(4), v[1])
    np.testing.assert_allclose(u[1], want, atol=1e-12)
    np.testing.assert_allclose(u[2], np.linalg.pinv(K[2]) @ v[2], atol=1e-12)  # w0 = 0: never damped


# ------------------------------------------------------------------ fast paths against written-out references
def naive_point_kinematics(chain, q, link, point):
    """Pose and (6, n) Jacobian of ``point`` on ``link`` from the URDF joints one by one (Rodrigues about each
    joint's own axis, np.cross for every column): none of the chain's precomputed constants."""
    T = chain.T_world_base.copy()
    axes, origins, kinds = [], [], []
    k = 0
    for i, joint in enumerate(chain.joints):
        T = T @ joint.T_parent_joint
        if joint.joint_type != "fixed":
            axis = T[:3, :3] @ joint.axis
            axes.append(axis)
            origins.append(T[:3, 3].copy())
            kinds.append(joint.joint_type)
            motion = np.eye(4)
            if joint.joint_type == "revolute":
                K = fc.quaternion.skew(joint.axis)
                motion[:3, :3] = np.eye(3) + np.sin(q[k]) * K + (1 - np.cos(q[k])) * K @ K
            else:
                motion[:3, 3] = q[k] * joint.axis
            T = T @ motion
            k += 1
        if i + 1 == link:
            break
    T_link = T if link > 0 else chain.T_world_base
    p = T_link[:3, :3] @ point + T_link[:3, 3]
    J = np.zeros((6, chain.n_dof))
    for k, (z, o, kind) in enumerate(zip(axes, origins, kinds, strict=True)):
        J[:, k] = np.r_[np.cross(z, p - o), z] if kind == "revolute" else np.r_[z, 0.0, 0.0, 0.0]
    return p, T_link[:3, :3], J


@pytest.mark.parametrize("name", robots.available())
def test_point_kinematics_of_every_bundled_robot_single_and_batched_equal_a_naive_reference(name):
    chain = robots.load(name).chain
    rng = np.random.default_rng(11)
    Q = rng.uniform(-np.pi, np.pi, (5, chain.n_dof))
    Q[0] = np.pi  # the half-angle tangent of the batch path is at its largest there
    point = np.array([0.02, -0.01, 0.03])
    for link in (len(chain.link_names) - 1, max(1, len(chain.link_names) // 2)):
        if chain._owner[link] == 0:
            continue
        fast = fc.PointKinematics(chain, link, point)
        p_b, R_b, J_b, _ = fast(Q)
        _, _, J_b3, _ = fast(Q, rows=3)
        np.testing.assert_array_equal(J_b3, J_b[:, :3])
        for i, q in enumerate(Q):
            p_ref, R_ref, J_ref = naive_point_kinematics(chain, q, link, point)
            p, R, J, _ = fast(q)
            for got in ((p, R, J), (p_b[i], R_b[i], J_b[i])):
                np.testing.assert_allclose(got[0], p_ref, rtol=0, atol=1e-12)
                np.testing.assert_allclose(got[1], R_ref, rtol=0, atol=1e-12)
                np.testing.assert_allclose(got[2], J_ref, rtol=0, atol=1e-12)


def test_batch_cos_sin_agree_with_numpy_to_rounding():
    q = np.concatenate((np.random.default_rng(12).uniform(-50, 50, 10_000), [0.0, np.pi, -np.pi, np.pi / 2, 1e6]))
    c, s = _cos_sin(q)
    np.testing.assert_allclose(c, np.cos(q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(s, np.sin(q), rtol=0, atol=1e-15)


def test_batched_quaternions_near_the_identity_take_the_common_branch_and_agree():
    rng = np.random.default_rng(13)
    quat_d = fc.quaternion.normalize([0.9, 0.1, -0.2, 0.1])
    small = fc.quaternion.from_axis_angle(rng.standard_normal((30, 3)), rng.uniform(0, 1.5, 30))  # w largest
    R = fc.quaternion.as_matrix(small)
    phi_b, e_b = fc.quaternion.signed_error(quat_d, R)
    np.testing.assert_allclose(fc.quaternion.from_matrix(R), small * np.sign(small[:, :1]), atol=1e-15)
    for i in range(30):
        phi, e_o = fc.quaternion.signed_error(quat_d, R[i])
        np.testing.assert_allclose(phi_b[i], phi, atol=1e-15)
        np.testing.assert_allclose(e_b[i], e_o, atol=1e-15)


@pytest.mark.parametrize("method", fc.METHODS)
@pytest.mark.parametrize("task,axes", [("pose", (0, 1, 2)), ("position", (0, 1, 2))])
def test_lean_single_robot_step_equals_the_general_step(method, task, axes):
    params = fc.SimulationParams(method=method, task=task, position_axes=axes, joint_speed_limit=2.0)
    lean = fc.Simulation(arm(), params, REFERENCE, q0=Q0)
    general = fc.Simulation(arm(), params, REFERENCE, q0=Q0)
    assert lean._lean
    general._lean = False  # the general path, which batches and secondary objectives take
    for _ in range(30):
        a, b = lean.step(DT), general.step(DT)
    np.testing.assert_array_equal(lean.q, general.q)
    np.testing.assert_array_equal(lean.theta, general.theta)
    for field in ("q", "q_dot", "u_command", "position", "rotation", "position_error", "quat", "orientation_error"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.manipulability == b.manipulability and a.residual == b.residual


@pytest.mark.parametrize("method", fc.METHODS)
@pytest.mark.parametrize("batch", [False, True])
def test_a_non_finite_step_raises_and_leaves_the_state_alone(method, batch):
    class Exploding:
        def sample(self, t):
            return fc.ReferenceSample(np.full(3, 1e308), np.full(3, 1e308), np.array([1.0, 0, 0, 0]), np.zeros(3))

    q0 = np.stack((Q0, Q0 + 0.01)) if batch else Q0
    sim = fc.Simulation(arm(), fc.SimulationParams(method=method, task="pose"), REFERENCE, q0=q0)
    sim.step(DT)
    t, q, theta = sim.t, sim.q, sim.theta
    sim.set_reference(Exploding())
    with np.errstate(all="ignore"), pytest.raises(fc.NumericalError, match=r"non-finite values; state left unchanged"):
        sim.step(DT)
    assert sim.t == t
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_array_equal(sim.theta, theta)


@pytest.mark.parametrize("spread", [0.5, 2.0, 3.1])  # rad: the largest error angle in the batch
def test_batched_orientation_error_from_matrices_equals_the_quaternion_error(spread):
    rng = np.random.default_rng(14)
    quat_d = fc.quaternion.normalize([0.3, -0.5, 0.2, 0.7])
    turn = fc.quaternion.from_axis_angle(rng.standard_normal((200, 3)), rng.uniform(0, spread, 200))
    turn[0] = fc.quaternion.from_axis_angle([1.0, 2.0, 0.5], spread)  # the largest angle is present
    R = fc.quaternion.as_matrix(fc.quaternion.multiply(turn, quat_d))  # errors up to ``spread``
    e_o = fc.quaternion.orientation_error_batch(quat_d, R)
    if spread > 2 * np.pi / 3:  # past 120 degrees the matrix path declines, for Shepperd's method
        assert e_o is None
        return
    np.testing.assert_allclose(e_o, fc.quaternion.signed_error(quat_d, R)[1], rtol=0, atol=1e-15)


def test_check_q_fast_path_still_refuses_what_the_full_check_refuses():
    chain = arm()
    big = np.full((2, 6), 1e300)  # finite however large, one robot or a batch
    np.testing.assert_array_equal(chain.check_q(big), big)
    np.testing.assert_array_equal(chain.check_q(big[0]), big[0])
    q = chain.check_q(Q0)
    assert q is not Q0 and np.array_equal(q, Q0)  # a copy
    np.testing.assert_array_equal(chain.check_q(Q0.tolist()), Q0)
    for bad in (np.r_[Q0[:5], np.nan], np.r_[Q0[:5], -np.inf], np.stack((Q0, np.r_[np.inf, Q0[1:]]))):
        with pytest.raises(fc.InvalidParameterError, match=r"invalid q=.*expected finite values"):
            chain.check_q(bad)
    with pytest.raises(fc.ShapeError, match=r"invalid shape of q: got \(5,\), expected \(\.\.\., 6\)"):
        chain.check_q(Q0[:5])


@pytest.mark.parametrize("q0", [Q0, np.stack((Q0, Q0 + 0.1))])
@pytest.mark.parametrize("task", ["pose", "position"])
def test_a_simulation_started_on_its_own_pose_sees_exactly_zero_error(q0, task):
    sim = fc.Simulation(arm(), fc.SimulationParams(task=task), ee_point=[0.01, 0.02, -0.03], q0=q0)
    snap = sim.step(DT)
    first = (slice(None),) if q0.ndim == 1 else (0,)
    np.testing.assert_array_equal(snap.position_error[first], 0.0)
    if task == "pose":  # a batch's orientation goes through R_d R^T: zero to rounding
        np.testing.assert_allclose(snap.orientation_error[first], 0.0, rtol=0, atol=0 if q0.ndim == 1 else 1e-15)
