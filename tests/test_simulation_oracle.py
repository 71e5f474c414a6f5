"""One step of ``Simulation.step`` against the paper's equations, written out here in plain NumPy.

Only the chain's forward kinematics and Jacobian (checked by finite differences in ``test_chain.py``) and the
reference's ``sample`` are borrowed from fi_core; the orientation error, the task command, the obstacle row,
the augmentation, the FI update and every control law are re-derived from the equations in this file.
"""

from __future__ import annotations

import numpy as np
import pytest

import fi_core as fc

DT = 1e-3  # s


def T(x=0.0, y=0.0, z=0.0, rpy_x=0.0):
    out = np.eye(4)
    c, s = np.cos(rpy_x), np.sin(rpy_x)
    out[1:3, 1:3] = [[c, -s], [s, c]]
    out[:3, 3] = (x, y, z)
    return out


def arm():
    """A 6-DoF arm with offsets, tilted joint frames and a fixed tool: no special structure to lean on."""
    joints = [
        fc.Joint("j1", "revolute", "base", "l1", T(z=0.2), [0, 0, 1]),
        fc.Joint("j2", "revolute", "l1", "l2", T(y=0.1, z=0.1, rpy_x=0.3), [0, 1, 0]),
        fc.Joint("j3", "revolute", "l2", "l3", T(x=0.35), [0, 1, 0]),
        fc.Joint("j4", "revolute", "l3", "l4", T(x=0.3, y=-0.05), [0.6, 0, 0.8]),
        fc.Joint("j5", "revolute", "l4", "l5", T(z=0.08), [0, 0, 1]),
        fc.Joint("j6", "revolute", "l5", "l6", T(x=0.07), [1, 0, 0]),
        fc.Joint("tool", "fixed", "l6", "tool", T(x=0.05, z=0.02), [0, 0, 1]),
    ]
    return fc.Chain(joints)


Q0 = np.array([0.3, -0.6, 1.1, 0.4, -0.7, 0.5])
EE_POINT = np.array([0.01, 0.02, 0.03])


# ------------------------------------------------------------------ the paper's equations, by hand
def quat_to_matrix(quat):
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def orientation_error(R_desired, R):
    """e_o of eq. (34) = vector part of phi_d phi^{-1} (scalar part >= 0), from the rotation R_d R^T:
    R_e - R_e^T = 4 eta [eps]x and eta = sqrt(1 + tr R_e) / 2."""
    R_e = R_desired @ R.T
    eta = 0.5 * np.sqrt(1.0 + np.trace(R_e))
    A = R_e - R_e.T
    return np.array([A[2, 1], A[0, 2], A[1, 0]]) / (4.0 * eta)


def theta_dot(theta, K, gamma, law):
    m, n = K.shape
    S_r = K @ theta - np.eye(m)  # eq. (12)
    S_l = theta @ K - np.eye(n)  # eq. (13)
    if law == "right":
        return -gamma * K.T @ S_r  # eq. (14)
    if law == "left":
        return -gamma * S_l @ K.T  # eq. (16)
    return -gamma * (K.T @ S_r + S_l @ K.T)  # eq. (18)


def theta_exact(theta, K, gamma, dt, law):
    """The FI law over dt with K frozen, solved exactly: vec(Theta)' = -L vec(Theta) + b, L symmetric PSD,
    integrated mode by mode in L's eigenbasis (row-major vec: vec(A X) = (A kron I) vec X, vec(X B) =
    (I kron B^T) vec X)."""
    m, n = K.shape
    L = np.zeros((n * m, n * m))
    b = np.zeros(n * m)
    if law in ("right", "composite"):
        L += gamma * np.kron(K.T @ K, np.eye(m))
        b += gamma * K.T.ravel()
    if law in ("left", "composite"):
        L += gamma * np.kron(np.eye(n), K @ K.T)
        b += gamma * K.T.ravel()
    lam, V = np.linalg.eigh(L)
    lam = np.maximum(lam, 0.0)
    y0, c = V.T @ theta.ravel(), V.T @ b
    decay = np.exp(-lam * dt)
    gain = np.where(lam > 1e-12, -np.expm1(-lam * dt) / np.where(lam > 1e-12, lam, 1.0), dt)
    return (V @ (decay * y0 + gain * c)).reshape(n, m)


def damped_least_squares(K, v, lam2):
    """u = K^T (K K^T + lambda^2 I)^{-1} v written with the SVD (valid for lambda = 0 too: least squares)."""
    U, s, Vt = np.linalg.svd(K, full_matrices=False)
    keep = s > 1e-12 * s[0]
    gains = np.where(keep, s / np.where(keep, s**2 + lam2, 1.0), 0.0)
    return Vt.T @ (gains * (U.T @ v))


def oracle_step(chain, params, ref, q, theta, t, dt):
    """(q_new, theta_new, u_command, u) of one closed-loop step from the equations of sections 3-5 (u_command:
    the law's u; u: after the speed limit and the joint-limit clamp)."""
    ee = len(chain.link_names) - 1
    T_ee = chain.link_transform(q, ee)
    R = T_ee[:3, :3]
    p = R @ EE_POINT + T_ee[:3, 3]
    J = chain.jacobian(q, ee, EE_POINT)  # (6, n), linear rows first
    r = ref.sample(t)
    e_p = r.position - p
    if params.task == "pose":
        K = J
        e_o = orientation_error(quat_to_matrix(r.quat), R)  # eq. (34)
        v = np.concatenate((r.velocity + params.lambda_p * e_p, r.omega + params.lambda_o * e_o))  # eq. (35)
    else:
        K = J[:3]
        v = r.velocity + params.lambda_p * e_p  # eq. (11)
    w = np.sqrt(max(np.linalg.det(K @ K.T), 0.0))  # task rows only
    if params.obstacle is not None:
        obs = params.obstacle
        M = obs.rotation @ np.diag(1.0 / obs.radii**2) @ obs.rotation.T  # eq. (36)
        d = p - obs.center
        f = obs.alpha * np.exp(-d @ M @ d)
        K_f = -2.0 * f * (M @ d) @ J[:3]  # df/dq through the point's Jacobian
        K = np.vstack((K, K_f))  # eq. (23)
        v = np.append(v, -f)  # eq. (25)
    if params.joint_limits is not None:
        K, v = K_plus_limits(params.joint_limits, q, K, v)
    theta_new = theta
    if params.method == "fi":
        gamma = params.gamma
        if gamma * dt * np.sum(K * K) <= 0.05:  # the one-Euler-step regime
            theta_new = theta + dt * theta_dot(theta, K, gamma, params.law)
        else:
            theta_new = theta_exact(theta, K, gamma, dt, params.law)
        u = theta_new @ theta_new.T @ K.T @ v if params.modified else theta_new @ v  # eq. (21) / plain
    elif params.method == "pinv":
        u = damped_least_squares(K, v, 0.0)
    elif params.method == "dls":
        lam2 = params.dls_delta * (1.0 - w / params.dls_w0) ** 2 if w < params.dls_w0 else 0.0
        u = damped_least_squares(K, v, lam2)
    else:
        u = params.transpose_alpha * K.T @ v
    u_command = u
    if params.joint_speed_limit is not None:  # uniform scaling down to max |u_i| = the limit
        u = u * min(1.0, params.joint_speed_limit / np.max(np.abs(u)))
    if params.joint_limit_clamp:  # q + dt u may not cross a limit; a joint past one may only come back
        lim = params.joint_limits
        u = np.array(
            [
                min(max(u_i, min(0.0, (lo - q_i) / dt)), max(0.0, (hi - q_i) / dt))
                for u_i, q_i, lo, hi in zip(u, q, lim.lower, lim.upper, strict=True)
            ]
        )
    return q + dt * u, theta_new, u_command, u


def K_plus_limits(limits, q, K, v):
    """The joint-limit row appended to (K, v) (eqs. 23, 25), joint by joint: in the band of width d inside a
    limit, s = (depth into the band) / d, f_l = alpha sum s^2 and df_l/dq_i = +-2 alpha s / d."""
    f, row = 0.0, np.zeros(len(q))
    for i, (q_i, lo, hi, d) in enumerate(zip(q, limits.lower, limits.upper, limits.margin, strict=True)):
        if q_i > hi - d:
            s_i = (q_i - (hi - d)) / d
            f, row[i] = f + limits.gain * s_i**2, 2.0 * limits.gain * s_i / d
        elif q_i < lo + d:
            s_i = ((lo + d) - q_i) / d
            f, row[i] = f + limits.gain * s_i**2, -2.0 * limits.gain * s_i / d
    return np.vstack((K, row)), np.append(v, -f)


REFERENCE = fc.Circle(
    center=[0.45, 0.1, 0.35],
    radius=0.08,
    period=3.0,
    normal=[0.3, 0.2, 1.0],
    quat=fc.quaternion.from_axis_angle([0.2, 1.0, 0.3], 1.2),
)
OBSTACLE = fc.Obstacle(center=[0.5, 0.2, 0.3], radii=[0.3, 0.2, 0.25], alpha=0.7)

CASES = [
    {"method": "fi", "law": "composite", "gamma": 2.0},  # one Euler step
    {"method": "fi", "law": "right", "gamma": 2.0},
    {"method": "fi", "law": "left", "gamma": 2.0},
    {"method": "fi", "law": "composite", "gamma": 2.0, "modified": False},
    {"method": "fi", "law": "composite", "gamma": 1e4},  # the exact integrator
    {"method": "fi", "law": "right", "gamma": 1e4},
    {"method": "fi", "law": "left", "gamma": 1e4, "modified": False},
    {"method": "pinv"},
    {"method": "dls", "dls_w0": 1e-6},  # regular: no damping
    {"method": "dls", "dls_w0": 10.0, "dls_delta": 0.05},  # damped
    {"method": "transpose", "transpose_alpha": 7.0},
]


@pytest.mark.parametrize("obstacle", [None, OBSTACLE], ids=["free", "obstacle"])
@pytest.mark.parametrize("task", ["position", "pose"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(str(v) for v in c.values()))
def test_one_step_matches_the_equations(case, task, obstacle):
    chain = arm()
    params = fc.SimulationParams(task=task, obstacle=obstacle, lambda_p=3.0, lambda_o=2.0, **case)
    sim = fc.Simulation(chain, params, REFERENCE, q0=Q0, ee_point=EE_POINT)
    # Two steps, so that the second starts from a non-zero Theta (the paper's Theta(0) = 0 hides terms).
    for _ in range(2):
        q, theta, t = sim.q, sim.theta, sim.t
        snap = sim.step(DT)
        q_new, theta_new, u, _ = oracle_step(chain, params, REFERENCE, q, theta, t, DT)
        scale = max(1.0, float(np.max(np.abs(u))))
        np.testing.assert_allclose(snap.u_command, u, rtol=1e-8, atol=1e-10 * scale)
        np.testing.assert_allclose(snap.q_dot, u, rtol=1e-8, atol=1e-10 * scale)
        np.testing.assert_allclose(sim.q, q_new, rtol=0, atol=1e-12 * scale)
        if params.method == "fi":
            np.testing.assert_allclose(sim.theta, theta_new, rtol=1e-8, atol=1e-9 * np.max(np.abs(theta_new)))
            np.testing.assert_allclose(snap.theta, sim.theta, rtol=0, atol=0)
        np.testing.assert_array_equal(snap.q, q)


def test_u_command_is_the_law_before_the_speed_limit():
    chain = arm()
    far = fc.StaticPose([0.9, 0.6, 0.9])
    limited = fc.Simulation(chain, fc.SimulationParams(method="pinv", joint_speed_limit=0.05), far, q0=Q0)
    free = fc.Simulation(chain, fc.SimulationParams(method="pinv"), far, q0=Q0)
    snap_l, snap_f = limited.step(DT), free.step(DT)
    np.testing.assert_allclose(snap_l.u_command, snap_f.u_command, rtol=1e-14)
    assert np.max(np.abs(snap_l.q_dot)) == pytest.approx(0.05)
    assert np.max(np.abs(snap_l.u_command)) > 0.5  # the law asked for far more


def test_u_command_covers_the_active_joints_only():
    chain = arm()
    mask = (True, False, True, True, False, True)
    sim = fc.Simulation(chain, fc.SimulationParams(method="pinv", joint_mask=mask), REFERENCE, q0=Q0)
    snap = sim.step(DT)
    assert snap.u_command.shape == (4,)
    np.testing.assert_array_equal(snap.q_dot[sim.active], snap.u_command)
    assert np.all(snap.q_dot[[1, 4]] == 0)


def test_dls_with_the_obstacle_row_is_undamped_at_a_regular_configuration():
    # K_+ of a pose task with the obstacle on a 6-DoF arm is 7 x 6, so sqrt(det(K_+ K_+^T))
    # is always 0; the damping schedule must read w of the task rows K.
    chain = arm()
    params = fc.SimulationParams(method="dls", task="pose", obstacle=OBSTACLE, dls_w0=1e-3, dls_delta=0.03)
    sim = fc.Simulation(chain, params, REFERENCE, q0=Q0, ee_point=EE_POINT)
    snap = sim.step(DT)
    assert snap.K_aug.shape == (7, 6)
    assert snap.manipulability > params.dls_w0  # a regular configuration
    assert fc.dls_damping(snap.manipulability, params.dls_delta, params.dls_w0) == 0.0
    pinv = fc.Simulation(chain, params.replace(method="pinv"), REFERENCE, q0=Q0, ee_point=EE_POINT).step(DT)
    np.testing.assert_allclose(snap.u_command, pinv.u_command, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("method", fc.METHODS)
def test_batched_pose_task_with_obstacle_equals_single_robots(method):
    chain = arm()
    rng = np.random.default_rng(3)
    Q = Q0 + 0.3 * rng.standard_normal((5, 6))
    params = fc.SimulationParams(
        method=method, task="pose", obstacle=OBSTACLE, gamma=1e4, dls_w0=0.015
    )  # DLS: some damped, some not
    batch = fc.Simulation(chain, params, REFERENCE, q0=Q, ee_point=EE_POINT)
    singles = [fc.Simulation(chain, params, REFERENCE, q0=q, ee_point=EE_POINT) for q in Q]
    for _ in range(30):
        snap = batch.step(DT)
        snaps = [s.step(DT) for s in singles]
    for i, (single, one) in enumerate(zip(singles, snaps, strict=True)):
        np.testing.assert_allclose(batch.q[i], single.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(snap.u_command[i], one.u_command, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(snap.f[i], one.f, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(snap.manipulability[i], one.manipulability, rtol=1e-9, atol=1e-12)
        if method == "fi":
            np.testing.assert_allclose(batch.theta[i], single.theta, rtol=0, atol=1e-7)


# ------------------------------------------------------------------ the joint-limit row (fi_core.joint_limits)
# At Q0 = (0.3, -0.6, 1.1, 0.4, -0.7, 0.5): j1 is 0.05 into its upper band, j2 0.05 into its lower band,
# j3 past its upper limit by 0.05, j4 unlimited, j5 far inside, j6 one-sided far away.
LIMITS = fc.JointLimits(
    lower=[-1.0, -0.65, -2.0, -np.inf, -2.0, -np.inf],
    upper=[0.35, 1.0, 1.05, np.inf, 2.0, 3.0],
    margin=0.1,
    gain=2.0,
)


def test_the_limit_row_by_hand():
    # alpha = 2, d = 0.1: s = 0.5 (j1, upper), 0.5 (j2, lower), 1.5 (j3, 0.1 + 0.05 past the band's edge).
    # f_l = 2 (0.25 + 0.25 + 2.25) = 5.5; K_l = (2 alpha / d) (s_up - s_lo) = 40 (0.5, -0.5, 1.5, 0, 0, 0).
    chain = arm()
    params = fc.SimulationParams(method="pinv", joint_limits=LIMITS)
    snap = fc.Simulation(chain, params, REFERENCE, q0=Q0, ee_point=EE_POINT).step(DT)
    assert snap.f_limits == pytest.approx(5.5, rel=1e-12)
    np.testing.assert_allclose(snap.K_aug[-1], [20.0, -20.0, 60.0, 0.0, 0.0, 0.0], rtol=1e-12)
    assert snap.K_aug.shape == (4, 6)
    assert snap.limit_margin == pytest.approx(-0.05, rel=1e-12)  # j3, past its limit
    plain = fc.Simulation(chain, params.replace(joint_limits=None), REFERENCE, q0=Q0, ee_point=EE_POINT).step(DT)
    assert plain.f_limits == 0.0 and plain.limit_margin == np.inf and plain.K_aug.shape == (3, 6)


@pytest.mark.parametrize("obstacle", [None, OBSTACLE], ids=["free", "obstacle"])
@pytest.mark.parametrize("task", ["position", "pose"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(str(v) for v in c.values()))
def test_one_step_with_the_limit_row_matches_the_equations(case, task, obstacle):
    chain = arm()
    params = fc.SimulationParams(task=task, obstacle=obstacle, joint_limits=LIMITS, lambda_p=3.0, **case)
    sim = fc.Simulation(chain, params, REFERENCE, q0=Q0, ee_point=EE_POINT)
    assert sim.theta.shape == (6, params.task_dim + (obstacle is not None) + 1)
    for _ in range(2):
        q, theta, t = sim.q, sim.theta, sim.t
        snap = sim.step(DT)
        q_new, theta_new, u, _ = oracle_step(chain, params, REFERENCE, q, theta, t, DT)
        scale = max(1.0, float(np.max(np.abs(u))))
        np.testing.assert_allclose(snap.u_command, u, rtol=1e-8, atol=1e-10 * scale)
        np.testing.assert_allclose(sim.q, q_new, rtol=0, atol=1e-12 * scale)
        if params.method == "fi":
            np.testing.assert_allclose(sim.theta, theta_new, rtol=1e-8, atol=1e-9 * np.max(np.abs(theta_new)))


@pytest.mark.parametrize("method", fc.METHODS)
def test_the_clamp_matches_the_equations_and_never_passes_a_limit(method):
    chain = arm()
    far = fc.StaticPose([0.9, 0.6, 0.9])  # asks every joint to move fast
    params = fc.SimulationParams(
        method=method, joint_limits=LIMITS, joint_limit_clamp=True, gamma=1e4, joint_speed_limit=5.0
    )
    sim = fc.Simulation(chain, params, far, q0=Q0, ee_point=EE_POINT)
    free = fc.Simulation(
        chain, params.replace(joint_limits=None, joint_limit_clamp=False), far, q0=Q0, ee_point=EE_POINT
    )
    crossed = np.zeros(6, dtype=bool)
    for k in range(300):
        q, theta, t = sim.q, sim.theta, sim.t
        snap = sim.step(DT)
        if k < 2:
            q_new, _, u_command, u = oracle_step(chain, params, far, q, theta, t, DT)
            np.testing.assert_allclose(snap.u_command, u_command, rtol=1e-8, atol=1e-9)
            np.testing.assert_allclose(snap.q_dot, u, rtol=1e-8, atol=1e-10 * max(1.0, float(np.max(np.abs(u)))))
            np.testing.assert_allclose(sim.q, q_new, rtol=0, atol=1e-10)
        # Within the limits, or (a joint already past one) no further out than before the step.
        allowed_hi = np.maximum(LIMITS.upper, q) + 1e-12
        allowed_lo = np.minimum(LIMITS.lower, q) - 1e-12
        assert np.all((sim.q <= allowed_hi) & (sim.q >= allowed_lo)), (k, sim.q)
        free.step(DT)
        crossed |= (free.q > LIMITS.upper) | (free.q < LIMITS.lower)
    assert crossed[[0, 1, 4, 5]].any()  # without the mode a joint that started inside does cross


@pytest.mark.parametrize("method", fc.METHODS)
def test_batched_limits_and_clamp_equal_single_robots(method):
    chain = arm()
    rng = np.random.default_rng(5)
    Q = Q0 + 0.05 * rng.standard_normal((5, 6))  # some inside a band, some past a limit, per element
    params = fc.SimulationParams(
        method=method, task="pose", obstacle=OBSTACLE, joint_limits=LIMITS, joint_limit_clamp=True, gamma=1e4
    )
    batch = fc.Simulation(chain, params, REFERENCE, q0=Q, ee_point=EE_POINT)
    singles = [fc.Simulation(chain, params, REFERENCE, q0=q, ee_point=EE_POINT) for q in Q]
    for _ in range(30):
        snap = batch.step(DT)
        snaps = [s.step(DT) for s in singles]
    assert len({float(s.f_limits) for s in snaps}) == len(snaps)  # the elements differ
    for i, (single, one) in enumerate(zip(singles, snaps, strict=True)):
        np.testing.assert_allclose(batch.q[i], single.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(snap.q_dot[i], one.q_dot, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(snap.f_limits[i], one.f_limits, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(snap.limit_margin[i], one.limit_margin, rtol=0, atol=1e-9)
        if method == "fi":
            np.testing.assert_allclose(batch.theta[i], single.theta, rtol=0, atol=1e-7)
