"""What each method lets through: the achieved maps A = K M and the ellipsoids, against
closed forms (the FI's map is the identity once Θ has converged; at a rank-1 K, pinv's and the FI's maps
differ exactly as the filter analysis predicts)."""

from __future__ import annotations

import numpy as np
import pytest

import fi_core as fc
from fi_core.achieved_map import achieved_map, method_inverse
from fi_core.ellipsoid import compute_conditioning, compute_ellipsoid
from fi_core.filter_analysis import compute_filter_analysis


def _converged_theta(K: np.ndarray, law: str = "composite") -> np.ndarray:
    """Θ after integrating the update law from 0 for ~50 time constants at a constant K."""
    theta = np.zeros(K.shape[::-1])
    sigma_min = np.linalg.svd(K, compute_uv=False)[-1]
    gamma = 1.0 / sigma_min**2  # the slowest τ = 1/(2 γ σ_min²) = 0.5 s
    for _ in range(50):
        theta = fc.integrate_theta(theta, K, gamma, 0.5, law, "exact")
    return theta


@pytest.mark.parametrize("shape", [(3, 6), (6, 6), (2, 3)])
@pytest.mark.parametrize("modified", [True, False])
def test_the_fi_map_is_the_identity_once_theta_has_converged(shape, modified):
    K = np.random.default_rng(1).normal(size=shape)
    theta = _converged_theta(K)
    A = achieved_map("fi", K, theta, modified=modified)
    np.testing.assert_allclose(A, np.eye(shape[0]), atol=1e-8)
    np.testing.assert_allclose(achieved_map("pinv", K), np.eye(shape[0]), atol=1e-10)


def test_at_a_rank_one_k_pinv_and_fi_differ_as_the_filter_analysis_predicts():
    rng = np.random.default_rng(2)
    u, v = rng.normal(size=3), rng.normal(size=4)
    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    K = 0.3 * np.outer(u, v)  # rank 1, σ_1 = 0.3
    theta = rng.normal(size=(4, 3)) * 0.5  # any estimate: from a full-rank past, or half-converged
    A_pinv = achieved_map("pinv", K)
    np.testing.assert_allclose(A_pinv, np.outer(u, u), atol=1e-12)  # the projection onto range(K) = span(u)
    a = compute_filter_analysis(K, theta, modified=True)
    for modified, fraction in ((False, a.fi_fraction_plain), (True, a.fi_fraction_modified)):
        A = achieved_map("fi", K, theta, modified=modified)
        U = a.directions
        # Along each singular direction u_i, the fraction the filter analysis reports is A's u_i u_i entry.
        np.testing.assert_allclose(np.diag(U.T @ A @ U), fraction, atol=1e-12)
        # Nothing outside range(K) is produced, by either method: u_⊥ᵀ A = 0.
        np.testing.assert_allclose(U[:, 1:].T @ A, 0.0, atol=1e-12)
    # Modified: ρ = σ² Σ_j x_1j² ≥ 0 (eq. 22); here not 1, so the FI's disc is smaller than pinv's.
    A_mod = achieved_map("fi", K, theta)
    assert 0.0 <= u @ A_mod @ u != pytest.approx(1.0)
    np.testing.assert_allclose(A_mod, A_mod.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(A_mod) >= -1e-12)


def test_dls_and_transpose_maps_are_their_closed_forms():
    rng = np.random.default_rng(3)
    K = rng.normal(size=(3, 6)) * 0.1
    U, s, _ = np.linalg.svd(K)
    w = np.prod(s)
    lam2 = 0.03 * (1 - w / 0.1) ** 2  # damped: w < w0
    assert w < 0.1
    A = achieved_map("dls", K, dls_delta=0.03, dls_w0=0.1)
    np.testing.assert_allclose(A, U @ np.diag(s**2 / (s**2 + lam2)) @ U.T, atol=1e-12)
    # The inverse is dls_control's: the same u for any v.
    v = rng.normal(size=3)
    M = method_inverse("dls", K, dls_delta=0.03, dls_w0=0.1)
    np.testing.assert_allclose(M @ v, fc.dls_control(K, v, 0.03, 0.1), atol=1e-12)
    # Undamped (w >= w0): pinv's projection.
    np.testing.assert_allclose(achieved_map("dls", K, dls_delta=0.03, dls_w0=1e-9), np.eye(3), atol=1e-10)
    np.testing.assert_allclose(achieved_map("transpose", K, transpose_alpha=7.0), 7.0 * K @ K.T, atol=1e-12)


def test_a_batch_of_maps_is_the_maps_one_by_one():
    rng = np.random.default_rng(4)
    K = rng.normal(size=(5, 3, 4))
    theta = rng.normal(size=(5, 4, 3))
    batch = achieved_map("fi", K, theta)
    for i in range(5):
        np.testing.assert_allclose(batch[i], achieved_map("fi", K[i], theta[i]), atol=1e-12)
    dls = achieved_map("dls", K * 0.01, dls_delta=0.03, dls_w0=1e-3)
    for i in range(5):
        np.testing.assert_allclose(dls[i], achieved_map("dls", K[i] * 0.01, dls_delta=0.03, dls_w0=1e-3), atol=1e-12)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: achieved_map("newton", np.eye(3)), r"method.*'fi', 'pinv', 'dls', 'transpose'"),
        (lambda: achieved_map("fi", np.eye(3)), r"theta.*\(\.\.\., 3, 3\)"),
        (lambda: achieved_map("fi", np.eye(3), np.zeros((2, 3))), r"theta.*\(\.\.\., 3, 3\)"),
        (lambda: achieved_map("pinv", np.array([1.0, np.nan])), r"K"),
        (lambda: achieved_map("pinv", np.full((2, 2), np.inf)), r"finite"),
        (lambda: achieved_map("dls", np.eye(3), task_rows=4), r"task_rows.*\[1, 3\]"),
        (lambda: achieved_map("transpose", np.eye(3), transpose_alpha=-1.0), r"transpose_alpha"),
        (lambda: compute_ellipsoid(np.eye(3), "torque"), r"kind.*'velocity', 'force'"),
        (lambda: compute_ellipsoid(np.eye(3), "force", cap=-1.0), r"cap"),
        (lambda: compute_conditioning(np.zeros(3)), r"K.*\(\.\.\., k, l\)"),
    ],
)
def test_bad_inputs_are_refused_naming_the_choices(call, match):
    with pytest.raises(fc.InvalidParameterError, match=match):
        call()


def test_ellipsoids_are_the_svd_and_its_dual():
    rng = np.random.default_rng(5)
    K = rng.normal(size=(3, 6))
    s = np.linalg.svd(K, compute_uv=False)
    vel = compute_ellipsoid(K)
    np.testing.assert_allclose(vel.semi_axes, s)
    assert np.linalg.det(vel.axes) == pytest.approx(1.0)  # a rotation, for the scene
    # The semi-axis i is reached: K x = σ_i u_i with ‖x‖ = 1.
    for i in range(3):
        x = np.linalg.pinv(K) @ (vel.semi_axes[i] * vel.axes[:, i])
        assert np.linalg.norm(x) == pytest.approx(1.0)
    force = compute_ellipsoid(K, "force")
    np.testing.assert_allclose(force.semi_axes, 1.0 / s)
    # On the force ellipsoid's boundary fᵀ K Kᵀ f = 1.
    for i in range(3):
        f = force.semi_axes[i] * force.axes[:, i]
        assert f @ K @ K.T @ f == pytest.approx(1.0)
    flat = compute_ellipsoid(np.diag([1.0, 0.5, 0.0]), "force", cap=100.0)
    np.testing.assert_allclose(flat.semi_axes, [1.0, 2.0, 100.0])
    np.testing.assert_allclose(compute_ellipsoid(np.ones((3, 1))).semi_axes, [np.sqrt(3), 0, 0], atol=1e-12)


def test_conditioning_measures():
    K = np.diag([2.0, 0.5, 0.1])
    c = compute_conditioning(K)
    assert (c.sigma_min, c.sigma_max, c.kappa) == pytest.approx((0.1, 2.0, 20.0))
    assert c.w == pytest.approx(fc.manipulability(K))
    singular = compute_conditioning(np.diag([1.0, 0.0]))
    assert singular.sigma_min == 0.0 and singular.kappa == np.inf and singular.w == 0.0
    tall = compute_conditioning(np.ones((4, 2)))
    assert tall.w == 0.0 and fc.manipulability(np.ones((4, 2))) == pytest.approx(0.0, abs=1e-6)
