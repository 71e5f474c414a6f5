"""The exact FI step (fi_core.exact_step): every mode against closed forms, fast paths against each other."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import fi_core as fc
from fi_core.exact_step import squarings
from fi_core.filtered_inverse import MAX_STIFFNESS, integrate_scalar_single

DT = 1e-3  # s


def eigen_step(theta0, K, c, law):
    """Theta after one step of ``gamma dt = c`` with K frozen, from eigendecompositions (independent)."""
    lam, V = np.linalg.eigh(K.T @ K)
    mu, U = np.linalg.eigh(K @ K.T)
    lam, mu = np.maximum(lam, 0.0), np.maximum(mu, 0.0)
    x0, C = V.T @ theta0 @ U, V.T @ K.T @ U
    rate = {"composite": lam[:, None] + mu[None, :], "right": lam[:, None] + 0 * mu, "left": 0 * lam[:, None] + mu}
    force = 2.0 * C if law == "composite" else C
    r = c * rate[law]
    gain = np.where(r > 1e-12, -np.expm1(-r) / np.where(rate[law] > 0, rate[law], 1.0), c)  # (1 - e^-r) / rate
    return V @ (x0 * np.exp(-r) + force * gain) @ U.T


def diagonal_modes(y, c, batched):
    """F and G of every mode of K = diag(sqrt(y / c)), read back from the left law on both paths."""
    K = np.diag(np.sqrt(y / c))
    step = (
        (lambda t: fc.integrate_theta(t[None], K[None], c / DT, DT, "left", "exact")[0])
        if batched
        else (lambda t: integrate_scalar_single(t, K, c / DT, DT, "left", "exact"))
    )
    forced = np.diag(step(np.zeros_like(K)))  # K^T G per mode
    return np.diag(step(np.eye(len(y)))) - forced, forced / np.diag(K)  # Theta0 F + K^T G - K^T G


@pytest.mark.parametrize("batched", [False, True])
def test_every_mode_is_exact_over_the_stiffness_range(batched):
    # A diagonal K keeps the modes apart, so each is the scalar scheme of the module docstring, with the
    # stiffest mode fixing the common number of squarings: F = e^-y to 1e-10, G = (1 - e^-y) / lambda to
    # 1e-10 relative, plus the rounding that the 2^s squarings amplify (~1e-16 y_max, see the docstring).
    c = 10.0
    for y_max in (1e-2, 0.3, 3.0, 12.0, 20.0, 48.0, 50.0, 96.0, 700.0, 3e4, 1e6):
        y = np.concatenate((np.geomspace(1e-6, min(y_max, 3e3), 7), [y_max]))
        F, G = diagonal_modes(y, c, batched)
        np.testing.assert_allclose(F, np.exp(-y), rtol=0, atol=1e-10 + 1e-15 * y_max)
        np.testing.assert_allclose(G, -np.expm1(-y) / (y / c), rtol=1e-10 + 1e-15 * y_max, atol=0)
    # Up to MAX_STIFFNESS the step stays stable: 0 <= F <= 1 and 0 < G <= c on every mode.
    for y_max in (1e12, 0.5 * MAX_STIFFNESS):  # (the trace bound, of all modes, stays below the limit)
        y = np.concatenate((np.geomspace(1e-6, 3e3, 7), [y_max]))
        F, G = diagonal_modes(y, c, batched)
        assert np.all((F >= 0) & (F <= 1 + 1e-12)) and np.all((G > 0) & (G <= c * (1 + 1e-12)))
        np.testing.assert_allclose(G[-1], c / y_max, rtol=1e-10)  # the stiffest: G = 1 / lambda


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape,rank", [((6, 6), 6), ((6, 6), 4), ((3, 7), 3), ((3, 7), 2), ((7, 3), 3), ((7, 3), 1)])
def test_single_and_batched_paths_equal_the_eigen_closed_form(law, shape, rank):
    rng = np.random.default_rng(11)
    m, n = shape
    K = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n))
    theta0 = rng.standard_normal((n, m))
    bound = float(np.vdot(K, K))
    for log_y in np.linspace(-6.0, 6.0, 13):
        c = 10.0**log_y / bound
        want = eigen_step(theta0, K, c, law)
        tol = 1e-9 * max(1.0, np.abs(want).max())
        single = integrate_scalar_single(theta0, K, c / DT, DT, law, "exact")
        np.testing.assert_allclose(single, want, rtol=0, atol=tol)
        batched = fc.integrate_theta(np.stack([theta0, theta0]), np.stack([K, K]), c / DT, DT, law, "exact")
        np.testing.assert_allclose(batched[1], want, rtol=0, atol=tol)


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(6, 6), (3, 7), (7, 3)])
def test_very_stiff_steps_land_on_the_pseudo_inverse(law, shape):
    # Every mode stiff (c sigma_min^2 >= 100): one step reaches the equilibrium K^+ (for a full-rank K),
    # up to MAX_STIFFNESS, on both paths.
    rng = np.random.default_rng(12)
    K = rng.standard_normal(shape)
    theta0 = rng.standard_normal(shape[::-1])
    sigma = np.linalg.svd(K, compute_uv=False)
    if law != "composite":  # a one-sided law leaves the null-space part of Theta0 in place
        theta0 = np.zeros_like(theta0)
    for y in (1e6, 1e10, 1e14, 0.99 * MAX_STIFFNESS):
        c = y / float(np.vdot(K, K))
        assert c * sigma[-1] ** 2 >= 100.0
        for got in (
            integrate_scalar_single(theta0, K, c / DT, DT, law, "exact"),
            fc.integrate_theta(theta0[None], K[None], c / DT, DT, law, "exact")[0],
        ):
            np.testing.assert_allclose(got, np.linalg.pinv(K), rtol=0, atol=1e-9 * np.abs(np.linalg.pinv(K)).max())


def test_per_element_gains_over_a_wide_range_equal_single_robots():
    rng = np.random.default_rng(13)
    K = rng.standard_normal((6, 6, 6))
    theta = rng.standard_normal((6, 6, 6))
    gammas = np.geomspace(1.0, 1e9, 6)  # each element takes its own squarings
    got = fc.integrate_theta(theta, K, gammas, DT, "composite", "exact")
    for i, g in enumerate(gammas):
        want = integrate_scalar_single(theta[i], K[i], float(g), DT, "composite", "exact")
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-9 * max(1.0, np.abs(want).max()))


def test_threads_get_their_own_buffers():
    # The single-robot path writes into per-thread buffers: concurrent updates must not mix.
    rng = np.random.default_rng(14)
    Ks = [rng.standard_normal((6, 6)) * (1 + i) for i in range(4)]
    thetas = [rng.standard_normal((6, 6)) for _ in range(4)]
    want = [integrate_scalar_single(t, K, 1e4, DT, "composite", "exact") for t, K in zip(thetas, Ks, strict=True)]
    errors = []
    start = threading.Barrier(4)

    def work(i):
        start.wait()
        for _ in range(300):
            got = integrate_scalar_single(thetas[i], Ks[i], 1e4, DT, "composite", "exact")
            if not np.array_equal(got, want[i]):
                errors.append(i)
                return

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_update_refuses_a_non_finite_result_and_keeps_theta():
    theta0 = np.full((3, 3), 1e308)  # finite, but one Euler step overflows
    fi = fc.FilteredInverse(3, 3, 1.0, theta0=theta0)
    with np.errstate(all="ignore"), pytest.raises(fc.NumericalError, match=r"non-finite values; Theta was left"):
        fi.update(np.eye(3), DT)
    np.testing.assert_array_equal(fi.theta, theta0)


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(6, 6), (3, 6), (7, 3)])
def test_one_K_for_a_batch_of_estimates_equals_one_by_one(law, shape):
    rng = np.random.default_rng(15)
    K = rng.standard_normal(shape)
    thetas = rng.standard_normal((5, *shape[::-1]))
    got = fc.integrate_theta(thetas, K, 1e4, DT, law, "exact")
    for theta, one in zip(thetas, got, strict=True):
        want = integrate_scalar_single(theta, K, 1e4, DT, law, "exact")
        np.testing.assert_allclose(one, want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(6, 6), (3, 6), (7, 3)])
@pytest.mark.parametrize("size", [3, 9])  # 3: as many elements as a 3 x 3 has rows (layouts must not mix)
def test_elements_with_very_different_gains_each_equal_their_single_robot_step(law, shape, size):
    rng = np.random.default_rng(21)
    K = rng.standard_normal((size, *shape))
    theta = rng.standard_normal((size, *shape[::-1]))
    gammas = rng.permutation(np.geomspace(1e-1, 1e7, size))  # unsorted: the stiff ones are gathered
    s = [squarings(g * DT * np.vdot(k, k)) for g, k in zip(gammas, K, strict=True)]
    assert max(s) - min(s) >= 2  # each element takes its own squarings (exact_step._per_element)
    got = fc.integrate_theta(theta, K, gammas, DT, law, "exact")
    for i, g in enumerate(gammas):
        want = integrate_scalar_single(theta[i], K[i], float(g), DT, law, "exact")
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))


def test_a_nan_element_with_per_element_gains_stays_its_own_and_inf_is_refused():
    rng = np.random.default_rng(22)
    K = rng.standard_normal((5, 6, 6))
    theta = rng.standard_normal((5, 6, 6))
    gammas = np.geomspace(1e2, 1e6, 5)
    K[3, 1, 2] = np.nan
    with np.errstate(invalid="ignore"):
        got = fc.integrate_theta(theta, K, gammas, DT, "composite", "exact")
    assert np.all(np.isnan(got[3]))  # NaN does not pass for a number
    for i in (0, 1, 2, 4):  # and the other elements keep their own exact step
        want = integrate_scalar_single(theta[i], K[i], float(gammas[i]), DT, "composite", "exact")
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))
    K[3, 1, 2] = np.inf
    with pytest.raises(fc.InvalidParameterError, match=r"invalid gamma=.*gamma dt \|\|K\|\|_F\^2 <= 1e\+20"):
        fc.integrate_theta(theta, K, gammas, DT, "composite", "exact")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("shape", [(6, 6), (3, 6)])
def test_a_batched_update_with_one_non_finite_element_raises_and_keeps_theta(bad, shape):
    rng = np.random.default_rng(23)
    theta0 = rng.standard_normal((4, *shape[::-1]))
    fi = fc.FilteredInverse(shape[1], shape[0], 1e4, theta0=theta0)
    K = rng.standard_normal((4, *shape))
    K[2, 0, 1] = bad
    with np.errstate(all="ignore"), pytest.raises(fc.InvalidParameterError, match=r"invalid (K|gamma)="):
        fi.update(K, DT)
    np.testing.assert_array_equal(fi.theta, theta0)


# -- very stiff steps on singular and near-singular K -------------------------------------


def _factored(shape, sigma, seed):
    """K = U diag(sigma) V^T with known orthogonal U (m, m), V (n, n) and sigma (k,) (zeros allowed)."""
    rng = np.random.default_rng(seed)
    m, n = shape
    U = np.linalg.qr(rng.standard_normal((m, m)))[0]
    V = np.linalg.qr(rng.standard_normal((n, n)))[0]
    S = np.zeros((m, n))
    S[: len(sigma), : len(sigma)] = np.diag(sigma)
    return U @ S @ V.T, U, S, V


def _modal_step(theta0, U, S, V, c, law):
    """Theta after a frozen-K span of ``gamma t = c``, mode by mode in the exact factors (independent of K's
    rounding): X = V^T Theta U, rate lambda_i + mu_j (composite), forcing sigma_i on the diagonal."""
    lam = np.zeros(V.shape[0])
    mu = np.zeros(U.shape[0])
    k = min(S.shape)
    lam[:k] = mu[:k] = np.diag(S)[:k] ** 2
    rate = {"composite": lam[:, None] + mu[None, :], "right": lam[:, None] + 0 * mu, "left": 0 * lam[:, None] + mu}
    r = rate[law]
    force = (2.0 if law == "composite" else 1.0) * S.T
    gain = np.where(c * r > 0, -np.expm1(-c * r) / np.where(r > 0, r, 1.0), c)
    X = V.T @ theta0 @ U
    return V @ (X * np.exp(-c * r) + force * gain) @ U.T


STIFF_YS = (1.0, 1e3, 1e6, 2e6, 1e9, 1e13, 2e13, 1e16, 1e18, 0.99 * MAX_STIFFNESS)
"""gamma dt ||K||_F^2 from soft to the accepted maximum, across the switch to the SVD step (1e6)."""


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize(
    "shape,sigma",
    [((2, 3), (10.0, 0.0)), ((3, 2), (10.0, 0.0)), ((2, 2), (10.0, 0.0)), ((6, 6), (3.0, 2.0, 1.0, 0.5, 0.0, 0.0))],
    ids=["planar-wide-rank1", "tall-rank1", "planar-rank1", "6x6-rank4"],
)
def test_a_frozen_singular_K_never_grows_theta_and_keeps_what_it_cannot_see(law, shape, sigma):
    # Theta0 = K^+ + (the part of Theta the law cannot change) is an equilibrium: 200 frozen steps must leave
    # it where it is (the squaring on a rounded K K^T made |F| up to 1.2e8 at y = 1e18, and wiped the kept
    # part for y >= 1e15), on the single-robot and the batch paths; from anywhere else each step moves
    # Theta closer to that equilibrium, as the exact solution does.
    K, U, S, V = _factored(shape, sigma, seed=21)
    rng = np.random.default_rng(22)
    start = rng.standard_normal(shape[::-1])
    k2 = float(np.vdot(K, K))
    for y in STIFF_YS:
        c = y / k2
        limit = _modal_step(start, U, S, V, 1e30, law)  # K^+ + the kept part of start
        theta, batch = limit.copy(), np.stack([limit, start])
        for _ in range(200):
            theta = integrate_scalar_single(theta, K, c / DT, DT, law, "exact")
            # within rounding over 200 steps (1e-9 of it seen on some CPUs); the bug grew it by 1e8
            assert np.linalg.norm(theta) <= np.linalg.norm(limit) * (1 + 1e-8), (y, law)
        np.testing.assert_allclose(theta, limit, rtol=0, atol=1e-7 * np.abs(limit).max(), err_msg=f"y={y:g}")
        distance = np.linalg.norm(batch[1] - limit)
        for _ in range(20):
            batch = fc.integrate_theta(batch, np.stack([K, K]), c / DT, DT, law, "exact")
            now = np.linalg.norm(batch[1] - limit)
            assert now <= distance + 1e-9 * np.linalg.norm(limit), (y, law)
            distance = now
        np.testing.assert_allclose(batch[0], limit, rtol=0, atol=1e-7 * np.abs(limit).max(), err_msg=f"y={y:g}")
        want = _modal_step(start, U, S, V, 20 * c, law)
        np.testing.assert_allclose(batch[1], want, rtol=0, atol=1e-7 * np.abs(want).max(), err_msg=f"y={y:g}")


@pytest.mark.parametrize("law", fc.LAWS)
@pytest.mark.parametrize("shape", [(2, 3), (3, 3), (6, 6)])
def test_a_frozen_near_singular_K_follows_the_exact_solution(law, shape):
    # sigma_min / sigma_max = 1e-6: at small y its mode barely moves (it is "kept"), at large y it is
    # inverted; 50 steps must match the exact solution over 50 dt, on both paths, and ||Theta - K^+||
    # never grows.
    k = min(shape)
    K, U, S, V = _factored(shape, np.geomspace(1.0, 1e-6, k), seed=23)
    start = np.random.default_rng(24).standard_normal(shape[::-1])
    k2 = float(np.vdot(K, K))
    pinv = _modal_step(np.zeros_like(start), U, S, V, 1e40, law) if law == "composite" else None
    for y in STIFF_YS:
        c = y / k2
        single, batch = start, np.stack([start, start])
        for _ in range(50):
            before = None if pinv is None else np.linalg.norm(single - pinv)
            single = integrate_scalar_single(single, K, c / DT, DT, law, "exact")
            if pinv is not None:
                assert np.linalg.norm(single - pinv) <= before * (1 + 1e-9) + 1e-9, (y, law)
        for _ in range(50):
            batch = fc.integrate_theta(batch, np.stack([K, K * 1e-3]), c / DT, DT, law, "exact")
        want = _modal_step(start, U, S, V, 50 * c, law)
        tol = 1e-7 * np.abs(want).max()
        np.testing.assert_allclose(single, want, rtol=0, atol=tol, err_msg=f"y={y:g}")
        np.testing.assert_allclose(batch[0], want, rtol=0, atol=tol, err_msg=f"y={y:g} (batch)")


def test_stiffness_past_the_maximum_is_refused_naming_gamma():
    K = np.array([[10.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    with pytest.raises(fc.InvalidParameterError, match=r"invalid gamma=.*gamma dt \|\|K\|\|_F\^2 <= 1e\+20"):
        integrate_scalar_single(np.zeros((3, 2)), K, 2.0 * MAX_STIFFNESS / 100.0, 1.0, "composite", "exact")
