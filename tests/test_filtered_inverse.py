"""The FI estimator against the paper's analysis (section 2) and an independent exact solution."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fi_core as fc
from fi_core.filtered_inverse import GAMMA_MAX


def exact_reference(theta0, K, gamma, t, law):
    """Closed-form Theta(t) for constant K and scalar gamma, via eigendecompositions (test-only).

    In the eigenbases A = K^T K = V diag(lam) V^T and B = K K^T = U diag(mu) U^T, every law decouples into
    scalar ODEs x' = -gamma (rate x - forcing) for the entries of V^T Theta U.
    """
    lam, V = np.linalg.eigh(K.T @ K)
    mu, U = np.linalg.eigh(K @ K.T)
    lam, mu = np.maximum(lam, 0.0), np.maximum(mu, 0.0)
    x0 = V.T @ theta0 @ U
    C = V.T @ K.T @ U
    if law == "composite":
        rate, force = lam[:, None] + mu[None, :], 2.0 * C
    elif law == "right":
        rate, force = np.broadcast_to(lam[:, None], x0.shape), C
    else:
        rate, force = np.broadcast_to(mu[None, :], x0.shape), C
    r = gamma * rate * t
    decay = np.exp(-r)
    # (1 - e^{-r}) / rate, with its limit gamma t as rate -> 0
    gain = np.where(r > 1e-12, -np.expm1(-r) / np.where(rate > 0, rate, 1.0), gamma * t)
    x = x0 * decay + force * gain
    return V @ x @ U.T


@pytest.mark.parametrize("shape", [(3, 6), (6, 6), (6, 3)])
@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("integrator", ["exact", "euler"])
def test_converges_to_pseudo_inverse_at_predicted_rate(shape, law, integrator):
    rng = np.random.default_rng(1)
    # Random singular vectors, singular values 0.5 .. 2: Euler's step count grows with the stiffness
    # (sigma_max / sigma_min)^2, and a random square K can have 1e4 (minutes of sub-steps for the same check).
    U, _, Vt = np.linalg.svd(rng.standard_normal(shape), full_matrices=False)
    K = U @ np.diag(np.linspace(2.0, 0.5, min(shape))) @ Vt
    gamma = 2.0
    sigma_min = np.linalg.svd(K, compute_uv=False)[-1]
    # From Theta(0) = 0 only the diagonal SVD modes are excited; the slowest decays at
    # 2 gamma sigma_min^2 (composite: both A and B act) or gamma sigma_min^2 (one-sided laws).
    predicted = (2.0 if law == "composite" else 1.0) * gamma * sigma_min**2
    fi = fc.FilteredInverse(shape[1], shape[0], gamma, law=law, integrator=integrator)
    K_pinv = np.linalg.pinv(K)
    errors, times = [], []
    t = 0.0
    t_end = 12.0 / predicted  # long enough for e^{-12}
    dt = t_end / 1500  # a small step relative to the slowest mode keeps Euler's rate error below 1 %
    while t < t_end:
        fi.update(K, dt)
        t += dt
        errors.append(np.linalg.norm(fi.theta - K_pinv))
        times.append(t)
    errors, times = np.array(errors), np.array(times)
    assert errors[-1] < 1e-4 * np.linalg.norm(K_pinv)
    # Fit the late-time log-slope: the measured rate matches the analysis.
    late = (times > 4.0 / predicted) & (errors > 1e-12)
    rate = -np.polyfit(times[late], np.log(errors[late]), 1)[0]
    assert rate == pytest.approx(predicted, rel=0.02)


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(2, 5), (4, 4), (6, 3), (1, 1), (7, 2)])
def test_exact_integrator_matches_closed_form(law, shape):
    rng = np.random.default_rng(2)
    K = rng.standard_normal(shape) * rng.uniform(0.1, 30.0)
    theta0 = rng.standard_normal(shape[::-1])
    for gamma, dt in [(1.0, 1e-3), (25.0, 1e-3), (1e4, 1e-3), (3.0, 0.7), (1e-3, 1e-4)]:
        got = fc.integrate_theta(theta0, K, gamma, dt, law, "exact")
        want = exact_reference(theta0, K, gamma, dt, law)
        np.testing.assert_allclose(got, want, atol=1e-9 * max(1.0, np.abs(want).max()))


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 7),
    n=st.integers(1, 7),
    log_c=st.floats(-6.0, 6.0),
    seed=st.integers(0, 2**31 - 1),
    law=st.sampled_from(fc.LAWS),
)
def test_exact_integrator_property(m, n, log_c, seed, law):
    """For every shape and every stiffness gamma dt ||K||^2 from 1e-6 to 1e6, the exact step is exact."""
    rng = np.random.default_rng(seed)
    K = rng.standard_normal((m, n))
    theta0 = rng.standard_normal((n, m))
    dt = 1e-3
    gamma = 10.0**log_c / dt / max(float(np.vdot(K, K)), 1e-12)
    got = fc.integrate_theta(theta0, K, gamma, dt, law, "exact")
    want = exact_reference(theta0, K, gamma, dt, law)
    np.testing.assert_allclose(got, want, atol=1e-8 * max(1.0, np.abs(want).max()))


def test_rank_deficient_limit_depends_on_initial_condition_and_solves_sylvester():
    rng = np.random.default_rng(3)
    K = rng.standard_normal((3, 2)) @ rng.standard_normal((2, 4))  # 3 x 4, rank 2
    U, _, Vt = np.linalg.svd(K)
    N_B = U[:, 2:] @ U[:, 2:].T  # projector onto Nul(K^T), 3 x 3
    N_A = Vt[2:].T @ Vt[2:]  # projector onto Nul(K), 4 x 4
    limits = []
    for scale in (0.0, 1.0):
        theta0 = scale * rng.standard_normal((4, 3))
        fi = fc.FilteredInverse(4, 3, 50.0, theta0=theta0)
        norms = []
        for _ in range(400):
            norms.append(np.linalg.norm(fi.update(K, 0.01)))
        theta = fi.theta
        assert max(norms) < 10 * (np.linalg.norm(np.linalg.pinv(K)) + np.linalg.norm(theta0))  # bounded
        # Eq. (19): Theta K K^T + K^T K Theta = 2 K^T at equilibrium, and so K^T S_r = 0 = S_l K^T.
        np.testing.assert_allclose(theta @ K @ K.T + K.T @ K @ theta, 2 * K.T, atol=1e-8)
        np.testing.assert_allclose(K.T @ (K @ theta - np.eye(3)), 0, atol=1e-8)
        np.testing.assert_allclose((theta @ K - np.eye(4)) @ K.T, 0, atol=1e-8)
        # The part of Theta(0) in the joint null spaces is never touched: the limit is K^+ + N_A Theta0 N_B.
        np.testing.assert_allclose(theta, np.linalg.pinv(K) + N_A @ theta0 @ N_B, atol=1e-8)
        limits.append(theta)
    assert np.linalg.norm(limits[0] - limits[1]) > 0.1


def test_equilibrium_conditions_full_rank():
    rng = np.random.default_rng(4)
    K = rng.standard_normal((3, 5))
    fi = fc.FilteredInverse(5, 3, 100.0)
    for _ in range(2000):
        fi.update(K, 0.01)
    theta = fi.theta
    np.testing.assert_allclose(K.T @ (K @ theta - np.eye(3)), 0, atol=1e-10)
    np.testing.assert_allclose((theta @ K - np.eye(5)) @ K.T, 0, atol=1e-10)
    assert fi.right_residual(K) < 1e-10
    # K is wide: no left inverse exists, Theta K is the projector onto Row(K).
    assert fi.left_residual(K) == pytest.approx(np.sqrt(2.0), rel=1e-8)


# ---------------------------------------------------------------------- scalar properties P1-P4
def _run_scalar(k_of_t, theta0, beta, t_end, dt=1e-3):
    fi = fc.FilteredInverse(1, 1, beta, theta0=[[theta0]])
    ts = np.arange(0.0, t_end, dt)
    thetas, rates = [], []
    for t in ts:
        k = k_of_t(t)
        before = fi.theta[0, 0]
        rates.append(fc.theta_dot([[before]], [[k]], beta)[0, 0])
        thetas.append(fi.update([[k]], dt)[0, 0])
    return ts, np.array(thetas), np.array(rates)


def test_p1_zero_gain_keeps_theta():
    _, thetas, _ = _run_scalar(lambda t: 0.0, 0.37, beta=5.0, t_end=2.0)
    assert np.all(thetas == 0.37)


@pytest.mark.parametrize("theta0", [-3.0, 0.0, 0.5, 4.0])
@pytest.mark.parametrize("k", [-2.0, 0.05, 1.5])
def test_p2_constant_gain_bounded_and_converges(theta0, k):
    beta = 2.0
    _, thetas, _ = _run_scalar(lambda t: k, theta0, beta, t_end=12.0 / (beta * k * k) if abs(k) > 0.1 else 40.0)
    bound = max(abs(theta0), abs(1.0 / k))
    assert np.max(np.abs(thetas)) <= bound + 1e-9  # the filter never overshoots (eq. 7)
    if abs(k) > 0.1:
        assert thetas[-1] == pytest.approx(1.0 / k, rel=1e-4)


def test_p3_bounded_gain_gives_bounded_rate():
    beta = 3.0
    _, thetas, rates = _run_scalar(lambda t: np.sin(0.7 * t) + 0.3 * np.sin(3.1 * t), 0.2, beta, t_end=60.0)
    assert np.all(np.isfinite(thetas))
    # |theta_dot| = beta |k| |k theta - 1|: bounded because theta stays bounded for bounded k.
    assert np.max(np.abs(rates)) < beta * 1.3 * (1.3 * np.max(np.abs(thetas)) + 1.0)
    assert np.max(np.abs(thetas)) < 50.0


def test_p4_no_finite_escape():
    beta = 4.0
    # k -> 0 exponentially (k_dot = -alpha k): theta stays bounded (eq. 9).
    _, thetas, _ = _run_scalar(lambda t: np.exp(-0.5 * t), 0.0, beta, t_end=40.0)
    assert np.max(np.abs(thetas)) < 1.0 + beta / 0.5
    assert abs(thetas[-1] - thetas[-5000]) < 1e-3  # frozen once k has vanished
    # k -> 0 slower than any exponential: theta may grow, but slower than 1/k (no escape in finite time).
    ts, thetas, _ = _run_scalar(lambda t: 1.0 / (1.0 + t), 0.0, beta, t_end=40.0)
    assert np.all(np.isfinite(thetas))
    assert np.all(thetas <= 1.0 + ts + 1e-9)


# ---------------------------------------------------------------------- robustness
@pytest.mark.parametrize("law", fc.LAWS)
def test_stable_at_the_largest_gain_and_any_step(law):
    rng = np.random.default_rng(5)
    K = rng.standard_normal((3, 6)) * 40.0  # lengths in cm: sigma^2 ~ 1e3..1e4
    V = []
    fi = fc.FilteredInverse(6, 3, GAMMA_MAX, law=law)
    for dt in (1e-3, 1e-1, 1.0):
        theta = fi.update(K, dt)
        assert np.all(np.isfinite(theta))
        S_r, S_l = K @ theta - np.eye(3), theta @ K - np.eye(6)
        V.append(np.sum(S_r**2) + np.sum(S_l**2))
    np.testing.assert_allclose(fi.theta, np.linalg.pinv(K), atol=1e-9)
    assert V[-1] <= V[0] + 1e-9


def test_euler_substeps_stay_stable_where_one_step_diverges():
    rng = np.random.default_rng(6)
    K = rng.standard_normal((3, 3)) * 40.0  # cm
    gamma, dt = 1.0, 1e-3
    assert gamma * dt * np.linalg.norm(K, 2) ** 2 > 1.0  # one plain Euler step would be unstable
    theta = np.zeros((3, 3))
    naive = theta.copy()
    with np.errstate(over="ignore", invalid="ignore"):  # the naive iteration is meant to blow up
        for _ in range(200):
            theta = fc.integrate_theta(theta, K, gamma, dt, integrator="euler")
            naive = naive + dt * fc.theta_dot(naive, K, gamma)
    np.testing.assert_allclose(theta, np.linalg.inv(K), atol=1e-6)
    assert not np.all(np.abs(naive) < 1e6)  # what the sub-stepping protects against


def test_matrix_gain():
    rng = np.random.default_rng(7)
    K = rng.standard_normal((3, 4))
    L = rng.standard_normal((4, 4))
    Gamma = L @ L.T + 0.5 * np.eye(4)
    fi = fc.FilteredInverse(4, 3, Gamma)
    slowest = np.linalg.eigvalsh(Gamma)[0] * np.linalg.svd(K, compute_uv=False)[-1] ** 2
    for _ in range(300):
        fi.update(K, 0.1 / slowest)
    np.testing.assert_allclose(fi.theta, np.linalg.pinv(K), atol=1e-6)
    np.testing.assert_allclose(fc.theta_dot(fi.theta, K, Gamma), 0, atol=1e-5)


def test_batched_update_equals_individual_updates():
    rng = np.random.default_rng(8)
    K = rng.standard_normal((5, 2, 3, 6)) * rng.uniform(0.1, 10, size=(5, 2, 1, 1))
    theta0 = rng.standard_normal((5, 2, 6, 3))
    got = fc.integrate_theta(theta0, K, 30.0, 1e-2, "composite", "exact")
    for i in range(5):
        for j in range(2):
            # A batch shares one scaling (the stiffest member's); the result is still exact for each.
            np.testing.assert_allclose(
                got[i, j], exact_reference(theta0[i, j], K[i, j], 30.0, 1e-2, "composite"), atol=1e-9
            )
    # Euler: members with the same ||K||_F take the same number of sub-steps, so batch == loop to round-off.
    K = K / np.linalg.norm(K, axis=(-2, -1), keepdims=True) * 3.1  # 57.66 sub-steps: no ceil() tie
    for law in fc.LAWS:
        got = fc.integrate_theta(theta0, K, 30.0, 1e-2, law, "euler")
        for i in range(5):
            for j in range(2):
                single = fc.integrate_theta(theta0[i, j], K[i, j], 30.0, 1e-2, law, "euler")
                np.testing.assert_allclose(got[i, j], single, rtol=1e-12, atol=1e-12)


def test_sub_step_budget_is_enforced():
    K = np.ones((3, 6)) * 100.0
    with pytest.raises(fc.InvalidParameterError, match=r"invalid integrator='euler': expected 'exact' or 'auto'"):
        fc.integrate_theta(np.zeros((6, 3)), K, 1e6, 1e-3, integrator="euler")
    with pytest.raises(fc.InvalidParameterError, match=r"invalid gamma=.*or a scalar gain \(exact at any stiffness\)"):
        fc.integrate_theta(np.zeros((6, 3)), K, 1e6 * np.eye(6), 1e-3)
    too_stiff = r"invalid gamma=1000000000000\.0: expected gamma dt \|\|K\|\|_F\^2 <= 1e\+20"
    with pytest.raises(fc.InvalidParameterError, match=too_stiff):
        fc.integrate_theta(np.zeros((6, 3)), K * 1e6, 1e12, 1e-3)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid law='both'"):
        fc.integrate_theta(np.zeros((6, 3)), K, 1.0, 1e-3, law="both")
    with pytest.raises(fc.InvalidParameterError, match=r"invalid integrator='rk4'"):
        fc.integrate_theta(np.zeros((6, 3)), K, 1.0, 1e-3, integrator="rk4")


def test_auto_switches_seamlessly_between_euler_and_exact():
    rng = np.random.default_rng(10)
    K = rng.standard_normal((3, 6))
    theta0 = rng.standard_normal((6, 3))
    dt = 1e-3
    gamma_switch = fc.filtered_inverse.EULER_THRESHOLD / (dt * float(np.vdot(K, K)))
    below = fc.integrate_theta(theta0, K, gamma_switch * 0.999, dt)  # one Euler step
    above = fc.integrate_theta(theta0, K, gamma_switch * 1.001, dt)  # exact
    exact_below = exact_reference(theta0, K, gamma_switch * 0.999, dt, "composite")
    step = np.linalg.norm(exact_below - theta0)
    assert np.linalg.norm(below - exact_below) < 5e-2 * step  # Euler's error is a small part of the step
    assert np.linalg.norm(above - below) < 5e-2 * step  # no jump at the switch


def test_theta_dot_matches_paper_formula():
    rng = np.random.default_rng(9)
    K = rng.standard_normal((3, 5))
    theta = rng.standard_normal((5, 3))
    S_r, S_l = K @ theta - np.eye(3), theta @ K - np.eye(5)
    np.testing.assert_allclose(fc.theta_dot(theta, K, 2.0, "right"), -2.0 * K.T @ S_r)  # eq. (14)
    np.testing.assert_allclose(fc.theta_dot(theta, K, 2.0, "left"), -2.0 * S_l @ K.T)  # eq. (16)
    np.testing.assert_allclose(fc.theta_dot(theta, K, 2.0), -2.0 * (K.T @ S_r + S_l @ K.T))  # eq. (18)


# ---------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gamma": -1.0}, r"invalid gamma=-1\.0: expected a finite number in \(0, 1e\+12\]"),
        ({"gamma": 0.0}, r"invalid gamma=0\.0"),
        ({"gamma": float("nan")}, r"invalid gamma=nan"),
        ({"gamma": float("inf")}, r"invalid gamma=inf"),
        ({"gamma": 2e12}, r"invalid gamma=2000000000000\.0: expected a finite number in \(0, 1e\+12\]"),
        ({"gamma": np.eye(3)}, r"invalid shape of gamma: got \(3, 3\), expected \(4, 4\) or a scalar"),
        ({"gamma": np.array([[1.0, 2.0], [0.0, 1.0]])}, r"shape of gamma"),
        ({"gamma": -np.eye(4)}, r"symmetric positive-definite matrix with eigenvalues in"),
        ({"gamma": np.triu(np.ones((4, 4)))}, r"not symmetric"),
        ({"law": "both"}, r"invalid law='both': expected one of 'composite', 'right', 'left'"),
        ({"integrator": "rk4"}, r"invalid integrator='rk4': expected one of 'auto', 'exact', 'euler'"),
        ({"theta0": np.zeros((3, 4))}, r"invalid shape of theta0: got \(3, 4\), expected \(\.\.\., 4, 3\)"),
        ({"theta0": np.full((4, 3), np.nan)}, r"invalid theta0=.*finite values"),
    ],
)
def test_estimator_validation(kwargs, match):
    args = {"n": 4, "m": 3, "gamma": 1.0} | kwargs
    with pytest.raises(fc.InvalidParameterError, match=match):
        fc.FilteredInverse(**args)


def test_estimator_size_validation():
    with pytest.raises(fc.InvalidParameterError, match=r"invalid n=0: expected a positive integer"):
        fc.FilteredInverse(0, 3, 1.0)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid m=2\.5: expected a positive integer"):
        fc.FilteredInverse(2, 2.5, 1.0)


def test_update_validation_and_state_preserved():
    fi = fc.FilteredInverse(4, 3, 1.0)
    fi.update(np.ones((3, 4)), 0.01)
    before = fi.theta
    with pytest.raises(fc.ShapeError, match=r"invalid shape of K: got \(4, 3\), expected \(\.\.\., 3, 4\)"):
        fi.update(np.ones((4, 3)), 0.01)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid K=.*finite values"):
        fi.update(np.full((3, 4), np.inf), 0.01)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid dt=-0\.1"):
        fi.update(np.ones((3, 4)), -0.1)
    np.testing.assert_array_equal(fi.theta, before)
    assert isinstance(fc.InvalidParameterError("x", 1, "y"), ValueError)
    fi.reset()
    assert not fi.theta.any()
