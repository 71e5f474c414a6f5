"""The filter view's numbers against fi_core's own estimator and control laws."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fi_core as fc
from fi_core.filter_analysis import compute_filter_analysis, dls_damping_of, format_duration, mode_rates


def random_with_singular_values(rng, m, n, sigma):
    """(m, n) matrix with the given singular values (len min(m, n)) and random singular vectors."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = np.zeros((m, n))
    S[np.arange(len(sigma)), np.arange(len(sigma))] = sigma
    return U @ S @ V.T


@pytest.mark.parametrize("shape", [(3, 5), (3, 3), (4, 2)])
@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("modified", [True, False])
def test_every_direction_is_inverted_once_theta_has_converged(shape, law, modified):
    m, n = shape
    k = min(m, n)
    K = random_with_singular_values(np.random.default_rng(0), m, n, np.linspace(1.0, 0.3, k))
    gamma = 10.0
    fi = fc.FilteredInverse(n, m, gamma, law=law)
    before = compute_filter_analysis(K, fi.theta, gamma=gamma, law=law, modified=modified)
    np.testing.assert_allclose(before.fi_fraction, 0.0, atol=1e-12)  # Theta(0) = 0 inverts nothing
    t_end = 20.0 * np.max(before.fi_time_constant[:k])
    for _ in range(200):
        fi.update(K, t_end / 200)
    after = compute_filter_analysis(K, fi.theta, gamma=gamma, law=law, modified=modified)
    np.testing.assert_allclose(after.fi_fraction[:k], 1.0, atol=1e-6)
    # Beyond the rank (m > n) nothing can be inverted, by any method.
    for fraction in (after.fi_fraction, after.dls_fraction, after.pinv_fraction):
        np.testing.assert_allclose(fraction[k:], 0.0, atol=1e-12)
    np.testing.assert_allclose(after.pinv_fraction[:k], 1.0)


def test_a_tiny_direction_stays_filtered_out_long_before_its_time_constant():
    K = np.diag([1.0, 0.8, 1e-3])  # position rows, m/rad
    gamma = 1.0
    fi = fc.FilteredInverse(3, 3, gamma)
    tau = compute_filter_analysis(K, fi.theta, gamma=gamma).fi_time_constant
    np.testing.assert_allclose(tau, [0.5, 1 / (2 * 0.64), 5e5])  # 1 / (2 gamma sigma^2), composite
    for _ in range(100):
        fi.update(K, 0.1)  # 10 s: 20 tau for the strong directions, 2e-5 tau for the weak one
    a = compute_filter_analysis(K, fi.theta, gamma=gamma, modified=False)
    assert a.fi_fraction[0] > 0.99 and a.fi_fraction[1] > 0.99
    assert 0.0 < a.fi_fraction[2] < 1e-4
    assert a.weakest == 2
    assert "not inverting it" in a.text and "τ = 5e+05 s" in a.text
    np.testing.assert_allclose(a.arrow_direction, [0.0, 0.0, 1.0])  # the arm cannot move along z
    np.testing.assert_allclose(a.arrow_length, 1e-3)
    assert a.pinv_gain[2] == pytest.approx(1e3)  # what pinv would apply: the gain that explodes


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(3, 5), (4, 3)])
def test_time_constants_match_the_decay_of_the_integrated_estimate(law, shape):
    m, n = shape
    rng = np.random.default_rng(3)
    sigma = np.array([1.5, 1.0, 0.6][: min(m, n)])
    K = random_with_singular_values(rng, m, n, sigma)
    gamma = 2.0
    theta = 0.3 * rng.standard_normal((n, m))  # any start: each diagonal term relaxes on its own
    tau = compute_filter_analysis(K, theta, gamma=gamma, law=law).fi_time_constant
    times, rho = [], []
    dt = 0.02
    for step in range(1, 60):
        theta = fc.integrate_theta(theta, K, gamma, dt, law)
        times.append(step * dt)
        rho.append(compute_filter_analysis(K, theta, gamma=gamma, law=law, modified=False).fi_fraction_plain)
    log_gap = np.log(np.abs(1.0 - np.array(rho)))  # 1 - rho_i(t) = (1 - rho_i(0)) e^{-t / tau_i}
    for i in range(len(sigma)):
        slope = np.polyfit(times, log_gap[:, i], 1)[0]
        assert -1.0 / slope == pytest.approx(tau[i], rel=1e-6)
    assert np.all(np.isinf(tau[len(sigma) :]))  # sigma = 0: never


def test_off_diagonal_mode_rates_match_integration():
    rng = np.random.default_rng(4)
    m, n = 3, 4
    sigma = np.array([1.2, 0.9, 0.5])
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    K = U @ np.hstack((np.diag(sigma), np.zeros((m, 1)))) @ V.T
    theta0 = rng.standard_normal((n, m))
    t = 0.7
    for law in fc.LAWS:
        rates = mode_rates(np.append(sigma, 0.0), sigma, 1.5, law)
        X0 = V.T @ theta0 @ U
        X = V.T @ fc.integrate_theta(theta0, K, 1.5, t, law) @ U
        target = np.zeros((n, m))
        target[np.arange(m), np.arange(m)] = 1.0 / sigma
        off = ~np.eye(n, m, dtype=bool) & (rates > 0)
        np.testing.assert_allclose((X - target)[off], (X0 - target)[off] * np.exp(-rates[off] * t), atol=1e-10)
        np.testing.assert_allclose(X[rates == 0], X0[rates == 0], atol=1e-10)  # P1: untouched


def test_matrix_gain_that_commutes_with_KtK_gives_exact_time_constants():
    rng = np.random.default_rng(5)
    sigma = np.array([1.0, 0.7, 0.4])
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    K = U @ np.diag(sigma) @ V.T
    g = np.array([3.0, 1.0, 2.0])
    Gamma = V @ np.diag(g) @ V.T
    tau = compute_filter_analysis(K, np.zeros((3, 3)), gamma=Gamma, law="right").fi_time_constant
    np.testing.assert_allclose(tau, 1.0 / (g * sigma**2))
    theta = np.zeros((3, 3))
    for _ in range(1000):  # matrix gains are integrated by Euler: small steps
        theta = fc.integrate_theta(theta, K, Gamma, 5e-4, "right")
    rho = compute_filter_analysis(K, theta, gamma=Gamma, modified=False).fi_fraction
    np.testing.assert_allclose(rho, 1.0 - np.exp(-0.5 / tau), atol=2e-3)


@pytest.mark.parametrize("shape", [(3, 6), (3, 3), (6, 4)])
def test_fractions_and_gains_are_what_the_control_laws_deliver_along_each_direction(shape):
    rng = np.random.default_rng(6)
    K = rng.standard_normal(shape)
    theta = rng.standard_normal(shape[::-1])
    delta, w0 = 0.5, 50.0  # w0 above the manipulability: damped
    a = compute_filter_analysis(K, theta, dls_delta=delta, dls_w0=w0)
    assert a.dls_damping > 0
    for i in range(shape[0]):
        u_i = a.directions[:, i]
        laws = {
            "fi_fraction_plain": fc.plain_control(theta, u_i),
            "fi_fraction_modified": fc.modified_control(theta, K, u_i),
            "dls_fraction": fc.dls_control(K, u_i, delta, w0),
            "pinv_fraction": fc.pinv_control(K, u_i),
        }
        for name, u in laws.items():
            assert getattr(a, name)[i] == pytest.approx(u_i @ K @ u, abs=1e-9), name
        assert a.fi_gain[i] == pytest.approx(np.linalg.norm(laws["fi_fraction_modified"]), abs=1e-9)
        assert a.dls_gain[i] == pytest.approx(np.linalg.norm(laws["dls_fraction"]), abs=1e-9)
        assert a.pinv_gain[i] == pytest.approx(np.linalg.norm(laws["pinv_fraction"]), rel=1e-9)
    plain = compute_filter_analysis(K, theta, modified=False)
    np.testing.assert_allclose(plain.fi_fraction, a.fi_fraction_plain)
    np.testing.assert_allclose(plain.fi_gain, [np.linalg.norm(theta @ a.directions[:, i]) for i in range(shape[0])])


@pytest.mark.parametrize("w0", [0.0, 1e-3, 50.0])
@pytest.mark.parametrize("shape", [(3, 6), (6, 6), (6, 3), (5, 3, 6)])
def test_dls_damping_reproduces_dls_control(shape, w0):
    rng = np.random.default_rng(7)
    K = rng.standard_normal(shape)
    v = rng.standard_normal(shape[:-1])
    delta = 0.3
    lam2 = dls_damping_of(K, delta, w0)
    U, s, Vh = np.linalg.svd(K, full_matrices=False)
    gains = s / (s**2 + np.asarray(lam2)[..., None])
    expected = np.einsum("...ji,...i,...ki,...k->...j", Vh.swapaxes(-1, -2), gains, U, v)
    np.testing.assert_allclose(fc.dls_control(K, v, delta, w0), expected, atol=1e-9)
    if w0 == 50.0:
        assert np.all(lam2 > 0)
    a = compute_filter_analysis(K, dls_delta=delta, dls_w0=w0)
    np.testing.assert_allclose(a.dls_damping, lam2)


def test_batches_give_the_per_element_results():
    rng = np.random.default_rng(8)
    K = rng.standard_normal((2, 3, 4, 6))
    theta = rng.standard_normal((2, 3, 6, 4))
    a = compute_filter_analysis(K, theta, gamma=4.0, dls_delta=0.1, dls_w0=1.0, task_rows=3)
    assert a.sigma.shape == a.fi_fraction.shape == a.task_share.shape == (2, 3, 4)
    assert a.directions.shape == (2, 3, 4, 4)
    assert a.weakest.shape == a.arrow_length.shape == a.dls_damping.shape == (2, 3)
    assert a.arrow_direction.shape == (2, 3, 3)
    assert a.text.shape == (2, 3)
    one = compute_filter_analysis(K[1, 2], theta[1, 2], gamma=4.0, dls_delta=0.1, dls_w0=1.0, task_rows=3)
    for name in ("sigma", "fi_fraction", "fi_time_constant", "dls_fraction", "arrow_length", "arrow_direction"):
        np.testing.assert_allclose(getattr(a, name)[1, 2], getattr(one, name), atol=1e-12, err_msg=name)
    assert a.text[1, 2] == one.text and isinstance(one.text, str)
    # One Theta broadcast over a batch of K.
    shared = compute_filter_analysis(K, theta[0, 0], gamma=4.0)
    np.testing.assert_allclose(shared.fi_fraction[0, 0], compute_filter_analysis(K[0, 0], theta[0, 0]).fi_fraction)


def test_the_reading_follows_the_weakest_direction():
    K = np.diag([1.0, 0.5, 0.003])
    fi = fc.FilteredInverse(3, 3, 1e6)
    for _ in range(20):
        fi.update(K, 0.01)  # tau_3 = 1 / (2e6 * 9e-6) = 56 ms: converged after 0.2 s
    text = compute_filter_analysis(K, fi.theta, gamma=1e6).text
    assert text.startswith("weakest direction: σ = 0.003 m/rad, τ = 55.6 ms: inverted like pinv")
    assert "gain 1/σ = 333" in text
    partly = compute_filter_analysis(K, fc.integrate_theta(np.zeros((3, 3)), K, 1e6, 0.05), gamma=1e6).text
    assert "partly inverted" in partly
    backwards = compute_filter_analysis(K, -np.linalg.inv(K), gamma=1e6, modified=False).text
    assert "drives it backwards (ρ = -1.00" in backwards
    baseline = compute_filter_analysis(K, None, dls_delta=0.03, dls_w0=0.01).text
    assert baseline == "weakest direction: σ = 0.003 m/rad: pinv gain 1/σ = 333, DLS inverts 0 %"
    singular = compute_filter_analysis(np.diag([1.0, 0.5, 0.0]), np.zeros((3, 3))).text
    assert "singular, no method can move along it" in singular
    pose = compute_filter_analysis(np.diag([1.0, 1.0, 1.0, 0.5, 0.5, 0.01]), np.zeros((6, 6)))
    assert "σ = 0.01," in pose.text  # mixed rows: no unit
    np.testing.assert_allclose(pose.arrow_direction, 0.0)  # a rotational direction: no linear arrow
    assert pose.arrow_length == 0.0
    assert [format_duration(x) for x in (11.0, 2e-3, 4e-5, np.inf)] == ["11 s", "2 ms", "40 µs", "∞"]


def test_planar_axes_place_the_arrow_in_the_world():
    K = np.array([[0.0, 0.2], [1.0, 0.0]])  # rows: x, y of a planar arm; weak along world x
    a = compute_filter_analysis(K, None, position_axes=(0, 1), arrow_scale=2.0)
    np.testing.assert_allclose(a.arrow_direction, [1.0, 0.0, 0.0], atol=1e-12)
    assert a.arrow_length == pytest.approx(0.4)
    b = compute_filter_analysis(K, None, position_axes=(2, 0))
    np.testing.assert_allclose(b.arrow_direction, [0.0, 0.0, 1.0], atol=1e-12)


def _planar_3r():
    def seg(i, x):
        T = np.eye(4)
        T[0, 3] = x
        return fc.Joint(f"j{i}", "revolute", f"l{i}", f"l{i + 1}", T)

    tip = np.eye(4)
    tip[0, 3] = 1.0
    return fc.Chain([seg(0, 0.0), seg(1, 2.0), seg(2, 1.0), fc.Joint("tip", "fixed", "l3", "l4", tip)])


def test_snapshot_analysis_skips_an_inactive_obstacle_row():
    chain = _planar_3r()
    far = fc.Obstacle(center=[50.0, 50.0, 0.0], alpha=1.0)  # f ~ 0: K_f ~ 0
    params = fc.SimulationParams(position_axes=(0, 1), obstacle=far, gamma=5.0, lambda_p=5.0)
    sim = fc.Simulation(chain, params, q0=[0.3, 0.4, 0.0])  # q3 = 0: the last two links aligned
    sim.set_reference(fc.StaticPose([2.5, 1.5, 0.0]))
    snap = sim.step(0.01)
    a = fc.analyze_snapshot(snap, params)
    assert a.sigma.shape == (3,)  # two task rows + the obstacle row
    assert a.sigma[-1] < 1e-12 and a.task_share[-1] < 1e-12  # the obstacle row: empty direction
    assert a.weakest == 1  # the weaker task direction, not the empty obstacle one
    assert np.all(a.fi_fraction[:2] > 0) and a.fi_fraction[2] == 0.0  # nothing to invert along the empty row
    sim.set_params(params.replace(method="pinv"))
    base = fc.analyze_snapshot(sim.step(0.01), sim.params)
    assert base.fi_fraction is None and base.text.startswith("weakest direction: σ = ")


def test_bad_inputs_raise_clear_errors():
    K = np.eye(3)
    cases = [
        (dict(K=np.ones(3)), fc.ShapeError, r"shape of K: got \(3,\), expected \(\.\.\., m, n\)"),
        (dict(K=np.ones((3, 0))), fc.ShapeError, r"at least one active joint"),
        (dict(K=[[np.nan]]), fc.InvalidParameterError, r"invalid K=.*finite values"),
        (dict(K=K, theta=np.ones((3, 2))), fc.ShapeError, r"shape of theta: got \(3, 2\), expected \(\.\.\., 3, 3\)"),
        (dict(K=np.ones((2, 3, 3)), theta=np.ones((4, 3, 3))), fc.ShapeError, r"theta.*broadcast with K's \(2,\)"),
        (dict(K=K, gamma=-1.0), fc.InvalidParameterError, r"invalid gamma=-1.0"),
        (dict(K=K, gamma=np.ones((2, 2))), fc.ShapeError, r"gamma.*\(3, 3\) or a scalar"),
        (dict(K=K, law="middle"), fc.InvalidParameterError, r"invalid law='middle': expected one of 'composite'"),
        (dict(K=K, modified="yes"), fc.InvalidParameterError, r"invalid modified='yes': expected True or False"),
        (dict(K=K, task_rows=4), fc.InvalidParameterError, r"invalid task_rows=4: expected an integer in \[1, 3\]"),
        (dict(K=K, task_rows=True), fc.InvalidParameterError, r"invalid task_rows=True"),
        (dict(K=K, position_axes=(0, 0)), fc.InvalidParameterError, r"position_axes=\(0, 0\).*distinct world axes"),
        (dict(K=K, position_axes=(3,)), fc.InvalidParameterError, r"position_axes=\(3,\)"),
        (dict(K=K, position_axes=5), fc.InvalidParameterError, r"position_axes=5"),
        (dict(K=K, task_rows=1, position_axes=(0, 1)), fc.InvalidParameterError, r"at most 1 distinct"),
        (dict(K=K, dls_delta=-1), fc.InvalidParameterError, r"invalid dls_delta=-1"),
        (dict(K=K, dls_w0=np.inf), fc.InvalidParameterError, r"invalid dls_w0=inf"),
        (dict(K=K, arrow_scale=0.0), fc.InvalidParameterError, r"invalid arrow_scale=0.0"),
        (dict(K=K, rcond=1.0), fc.InvalidParameterError, r"invalid rcond=1.0"),
    ]
    for kwargs, error, match in cases:
        with pytest.raises(error, match=match):
            compute_filter_analysis(**kwargs)
    with pytest.raises(fc.InvalidParameterError, match=r"invalid law='up'"):
        mode_rates(np.ones(3), np.ones(3), 1.0, "up")
    assert issubclass(fc.ShapeError, ValueError) and issubclass(fc.InvalidParameterError, fc.FiError)


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 6),
    n=st.integers(1, 6),
    rank=st.integers(0, 6),
    scale=st.sampled_from([0.0, 1e-9, 1e-3, 1.0, 1e3]),
    seed=st.integers(0, 2**16),
)
def test_numbers_stay_finite_and_in_range_for_any_matrix(m, n, rank, scale, seed):
    rng = np.random.default_rng(seed)
    r = min(rank, m, n)
    K = scale * rng.standard_normal((m, r)) @ rng.standard_normal((r, n))  # rank <= r, possibly all zeros
    theta = rng.standard_normal((n, m))
    a = compute_filter_analysis(K, theta, gamma=10.0, dls_delta=0.1, dls_w0=1.0, task_rows=max(1, m - 1))
    for name in ("sigma", "task_share", "fi_fraction", "fi_gain", "dls_fraction", "dls_gain", "pinv_gain"):
        assert np.all(np.isfinite(getattr(a, name))), name
    assert np.all(np.isfinite(a.arrow_direction)) and np.isfinite(a.arrow_length)
    assert np.all((a.dls_fraction >= 0) & (a.dls_fraction <= 1)) and np.all(a.fi_fraction_modified >= 0)
    assert set(np.unique(a.pinv_fraction)) <= {0.0, 1.0}
    assert np.all(np.isinf(a.fi_time_constant) == (a.sigma == 0))
    assert np.linalg.norm(a.arrow_direction) in (0.0, pytest.approx(1.0))
    assert isinstance(a.text, str) and a.text.startswith("weakest direction: σ = ")


def test_dls_damping_reads_the_task_rows_not_the_objective_row():
    # A 6-DoF pose task at a regular K plus an (inactive) obstacle row: K_+ is 7 x 6, det(K_+ K_+^T) = 0.
    rng = np.random.default_rng(7)
    K = rng.normal(size=(6, 6))
    K_aug = np.vstack((K, np.zeros((1, 6))))
    w = float(np.sqrt(np.linalg.det(K @ K.T)))
    analysis = compute_filter_analysis(K_aug, dls_delta=0.5, dls_w0=0.5 * w, task_rows=6)
    assert float(analysis.dls_damping) == 0.0


def test_rho_exceeds_one_while_sigma_grows_faster_than_the_estimate_follows():
    # Θ converged on K (Θ = K⁺); then σ_2 doubles at once: Θ still inverts the old σ, it over-inverts by 2x,
    # ρ^M = (σ_new / σ_old)² = 4 along that direction (the filter view's legend explains values above 1).
    K_old = np.diag([1.0, 0.5, 0.1])
    K_new = np.diag([1.0, 0.5, 0.2])
    a = compute_filter_analysis(K_new, np.linalg.pinv(K_old), gamma=1.0)
    np.testing.assert_allclose(a.fi_fraction, [1.0, 1.0, 4.0], rtol=1e-12)
