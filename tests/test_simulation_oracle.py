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
    """(q_new, theta_new, u) of one closed-loop step from the equations of sections 3-5."""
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
    return q + dt * u, theta_new, u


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
        q_new, theta_new, u = oracle_step(chain, params, REFERENCE, q, theta, t, DT)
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
    # Issue 8, defect 5: K_+ of a pose task with the obstacle on a 6-DoF arm is 7 x 6, so sqrt(det(K_+ K_+^T))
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
