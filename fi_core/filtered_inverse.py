"""The filtered inverse (FI): a dynamic estimate Theta of the inverse of K (section 2 of the paper).

Three update laws, with ``S_r = K Theta - I_m`` (eq. 12) and ``S_l = Theta K - I_n`` (eq. 13):

* ``"right"``:     ``Theta_dot = -Gamma K^T S_r``                (eq. 14)
* ``"left"``:      ``Theta_dot = -Gamma S_l K^T``                (eq. 16)
* ``"composite"``: ``Theta_dot = -Gamma (K^T S_r + S_l K^T)``    (eq. 18)

Integration over one step with K frozen
---------------------------------------
With K constant, each law is a linear ODE in Theta whose stiffness is ``gamma * sigma_max(K)^2``. Forward
Euler is only stable for ``dt < 1 / (gamma sigma_max^2)`` (composite), which the paper's own gains break at
dt = 1 ms (Gamma = 25 I, lengths in cm: gamma sigma^2 dt ~ 100). So the default integrator solves the
ODE *exactly* for frozen K, using only matrix products (no inversion, no SVD). With ``P = K K^T``
(or ``K^T K`` when that is smaller), ``c = gamma dt``, ``F = exp(-c P)`` and ``G = c phi1(-c P)``
(``phi1(x) = (e^x - 1) / x``), the identity ``exp(-c K^T K) = I - K^T G K`` gives, for scalar Gamma:

* right:      ``Theta(dt) = Theta0 - K^T G (K Theta0 - I)``
* left:       ``Theta(dt) = Theta0 F + K^T G``
* composite:  ``Theta(dt) = (I - K^T G K) Theta0 F + K^T G (I + F) = Theta0 F - K^T G (K Theta0 F - I - F)``

F and G come from scaling and squaring of the augmented exponential
``exp([[-c P, 0], [c I, 0]]) = [[F, 0], [G, I]]``: a degree-4 Taylor polynomial at the scaled step
``h = c / 2^s``, then ``s`` squarings (one (2k x 2k) product each, since ``M(2h) = M(h)^2``). The scale is
``s = max(8, ceil(log2(c ||K||_F^2 / 2)))`` (the trace ``||K||_F^2 >= sigma_max^2`` is a cheap, safe bound).
Scalar error analysis of every mode ``y = c lambda`` from 1e-6 to 3e3: the result is exact to 5e-11; at
least 8 squarings are what lets a degree-4 base be that accurate, and stiff modes (F ~ 0) are squashed by
the squaring rather than amplified. The cost is about 20 + log2(stiffness) small matrix products per step.
When one Euler step is accurate (``c ||K||_F^2 <= 0.05``: 0.1 % error on the stiffest mode) the ``"auto"``
integrator takes that single Euler step instead (cheapest); over a batch each element decides for itself.
``"euler"`` takes ``ceil(c ||K||_F^2 / 0.05)`` Euler sub-steps (cost linear in the stiffness; refused beyond
10^4 sub-steps). A matrix Gamma (SPD, n x n) does not commute with the structure above, so it always uses
Euler sub-steps sized by ``||Gamma||_2 <= ||Gamma||_inf`` (stable; refused beyond 10^4 sub-steps per
update). A 1-D gain (B,) gives each element of a batch its own scalar Gamma. Unbatched inputs use
``ndarray.dot``, whose call overhead on 6 x 6 matrices is well below ``@``'s; the single-robot exponential
runs Horner and the squarings on the (2k x 2k) augmented matrix (one call per product); a batch of blocks
larger than 4 x 4 uses a degree-8 base (fewer squarings: the products, not the calls, dominate there).

Every function accepts leading batch axes: K (..., m, n), Theta (..., n, m).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from fi_core.exceptions import InvalidParameterError, NumericalError, ShapeError
from fi_core.validation import check_array, check_choice, check_gain, check_scalar

LAWS = ("composite", "right", "left")
INTEGRATORS = ("auto", "exact", "euler")
GAMMA_MAX = 1e12
"""Largest update gain accepted (any unit); the exact integrator's cost grows only with its log."""
EULER_THRESHOLD = 0.05
"""Stiffness ``gamma dt ||K||_F^2`` up to which one Euler step is used (its error on the stiffest mode is
then below 0.1 %, so switching between Euler and the exact step at this point is seamless)."""
MAX_STIFFNESS = 1e20
"""Largest ``gamma dt ||K||_F^2`` integrated (the app's sliders reach ~1e18); around 1e21 and beyond the
squaring overflows double precision, so such steps are refused with a message instead."""
MAX_EULER_SUBSTEPS = 10_000
"""Euler sub-steps allowed per update (matrix gains, or ``integrator="euler"``) before refusing."""


def theta_dot(theta: np.ndarray, K: np.ndarray, gamma: float | np.ndarray, law: str = "composite") -> np.ndarray:
    """Right-hand side of the FI update law, exactly as in the paper.

    Args:
        theta: (..., n, m) current estimate Theta.
        K: (..., m, n) matrix to invert (the Jacobian).
        gamma: Positive scalar or (n, n) SPD update gain Gamma.
        law: "composite" (eq. 18), "right" (eq. 14) or "left" (eq. 16).

    Returns:
        (..., n, m) time derivative of Theta.
    """
    check_choice("law", law, LAWS)
    return _theta_dot(np.asarray(theta, dtype=float), np.asarray(K, dtype=float), gamma, law)


def _is_matrix(gamma: float | np.ndarray) -> bool:
    return isinstance(gamma, np.ndarray) and gamma.ndim == 2


def _theta_dot(theta: np.ndarray, K: np.ndarray, gamma: float | np.ndarray, law: str) -> np.ndarray:
    Kt = K.swapaxes(-1, -2)
    if K.ndim == 2 and theta.ndim == 2:  # ndarray.dot: far less call overhead than @ on small matrices
        if law == "right":
            term = Kt.dot(K.dot(theta)) - Kt  # K^T S_r = K^T (K Theta - I)
        elif law == "left":
            term = theta.dot(K.dot(Kt)) - Kt  # S_l K^T = (Theta K - I) K^T
        else:
            term = Kt.dot(K.dot(theta)) + theta.dot(K.dot(Kt)) - 2.0 * Kt  # K^T S_r + S_l K^T
    elif law == "right":
        term = Kt @ (K @ theta) - Kt
    elif law == "left":
        term = theta @ (K @ Kt) - Kt
    else:
        term = Kt @ (K @ theta) + theta @ (K @ Kt) - 2.0 * Kt
    return -(gamma @ term if _is_matrix(gamma) else gamma * term)


class _Constants:
    """Read-only identity matrices of sizes k and 2k and the augmented template (built once per k)."""

    __slots__ = ("augmented", "eye", "eye2", "eye2k", "eye2k2", "eye2k6", "eye6")

    def __init__(self, k: int) -> None:
        self.eye = np.eye(k)
        self.eye2 = self.eye / 2.0
        self.eye6 = self.eye / 6.0
        self.eye2k = np.eye(2 * k)
        self.eye2k2 = self.eye2k / 2.0
        self.eye2k6 = self.eye2k / 6.0
        self.augmented = np.zeros((2 * k, 2 * k))  # [[P, 0], [-I, 0]] once P is written in, times -h
        self.augmented[k:, :k] = -self.eye
        for a in (self.eye, self.eye2, self.eye6, self.eye2k, self.eye2k2, self.eye2k6, self.augmented):
            a.setflags(write=False)


_CONSTANTS: dict[int, _Constants] = {}


def _constants(k: int) -> _Constants:
    # Cached: building them costs as much as a small product in the hot loop.
    found = _CONSTANTS.get(k)
    if found is None:
        found = _CONSTANTS[k] = _Constants(k)
    return found


def _eye(k: int) -> np.ndarray:
    return _constants(k).eye


_MIN_SQUARINGS = 4  # with the degree-8 base, >= 4 squarings keep every mode exact to ~5e-11
_THETA_MAX = 3.0  # largest ||h P|| at the scaled step (|T_8(-x)| <= 0.1 there: stiff modes are squashed)
_INV_THETA_MAX = 1.0 / _THETA_MAX
_DEGREE = 8
_TAYLOR = tuple(1.0 / math.factorial(j) for j in range(_DEGREE + 1))  # e^x = sum_j x^j / j!
_PHI1_COEFFICIENTS = tuple(1.0 / math.factorial(j + 1) for j in range(_DEGREE))  # phi1(x) = sum x^j/(j+1)!


def _squarings(y: float) -> int:
    """Squarings for the stiffest mode ``y = c ||K||_F^2`` (see the module docstring)."""
    return max(_MIN_SQUARINGS, math.ceil(math.log2(y / _THETA_MAX)) if y > _THETA_MAX else 0)


class _Workspace:
    """Preallocated buffers of the single-robot exact step for K of shape (m, n) (one set per thread).

    ``powers`` stacks ``[I; X; X^2; ...; X^8]`` (9k, k), k = min(m, n), so that each doubling
    ``[X^(j+1); ..; X^2j] = [X; ..; X^j] X^j`` is one product written in place, and ``[T_8(X)^T |
    phi_8(X)^T] = powers^T C`` is one more (C holds the Taylor coefficients times I). ``top`` is the top
    (k, 2k) of ``augmented_t``, the transpose ``[[F^T, G^T], [0, I]]`` of the augmented exponential, which
    the squarings square (ping-pong between two buffers). Every product writes into these buffers with
    ``ndarray.dot(b, out)``, the cheapest call on small matrices; only the returned Theta is a new array.
    """

    __slots__ = (
        *("coefficients", "eye", "f", "fg", "gs", "high", "low", "low12", "low34", "powers_t", "squares"),
        *("tf", "top", "w", "x", "x2", "x4", "z"),
    )

    def __init__(self, m: int, n: int) -> None:
        k = min(m, n)
        powers = np.zeros((9 * k, k))
        powers[:k] = np.eye(k)
        self.powers_t = powers.T
        self.x, self.x2, self.x4 = powers[k : 2 * k], powers[2 * k : 3 * k], powers[4 * k : 5 * k]
        self.low, self.high = powers[k : 5 * k], powers[5 * k :]  # [X..X^4] and [X^5..X^8]
        self.low12, self.low34 = powers[k : 3 * k], powers[3 * k : 5 * k]  # [X; X^2] and [X^3; X^4]
        self.eye = _constants(k).eye
        self.coefficients = np.zeros((9 * k, 2 * k))
        for j in range(_DEGREE + 1):
            self.coefficients[j * k : (j + 1) * k, :k] = _TAYLOR[j] * np.eye(k)
            if j < _DEGREE:
                self.coefficients[j * k : (j + 1) * k, k:] = _PHI1_COEFFICIENTS[j] * np.eye(k)
        self.squares = []  # (M, M^T, M[:k]^T) for the start matrix and the two ping-pong buffers
        for _ in range(3):
            M = np.zeros((2 * k, 2 * k))
            M[k:, k:] = np.eye(k)
            self.squares.append((M, M.T, M[:k].T))
        self.top = self.squares[0][0][:k]
        self.fg = np.empty((2 * k, k))  # [F; G / h] after the last squaring
        self.f, self.gs = self.fg[:k], self.fg[k:]
        self.tf = np.empty((n, m))  # Theta F (m <= n) or F Theta (m > n)
        self.z, self.w = np.empty((k, k)), np.empty((k, k))


_LOCAL = threading.local()  # one _Workspace per shape of K and per thread (several simulations may run)


def _workspace(shape: tuple[int, int]) -> _Workspace:
    spaces = getattr(_LOCAL, "spaces", None)
    if spaces is None:
        spaces = _LOCAL.spaces = {}
    found = spaces.get(shape)
    if found is None:
        found = spaces[shape] = _Workspace(*shape)
    return found


_MIN_SQUARINGS_BATCH = 5  # the batched path's degree-8 base
_THETA_MAX_BATCH = 3.0


def _exp_blocks(P: np.ndarray, c: float | np.ndarray, y: float) -> tuple[np.ndarray, np.ndarray]:
    """``F = exp(-c P)`` and ``G = c phi1(-c P)`` for symmetric PSD P (..., k, k), see the module docstring.

    ``c`` is a scalar or, over a batch, an array (...) of per-element ``gamma dt``; ``y`` bounds the
    stiffness ``c ||P||`` of every element (it fixes the common number of squarings).
    """
    k = P.shape[-1]
    s = max(8, math.ceil(math.log2(y / 2.0)) if y > 2.0 else 0)
    cst = _constants(k)
    if k > 4:
        return _exp_blocks_large(P, c, y, cst)
    # A small batch of blocks: square only the non-trivial blocks, stacked [F; G]: [F; G] @ F = [F^2; G F],
    # then G += G F (a third of the flops of the full (2k, 2k) square).
    h = np.ldexp(np.asarray(c, dtype=float), -s)[..., None, None]  # (..., 1, 1) or a scalar
    X = P * -h
    phi = X @ (X @ (X * (1.0 / 24.0) + cst.eye6) + cst.eye2) + cst.eye
    FG = np.concatenate((X @ phi + cst.eye, phi * h), axis=-2)
    for _ in range(s):
        nxt = FG @ FG[..., :k, :]
        nxt[..., k:, :] += FG[..., k:, :]
        FG = nxt
    return FG[..., :k, :], FG[..., k:, :]


def _exp_blocks_large(P: np.ndarray, c: float | np.ndarray, y: float, cst: _Constants) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_exp_blocks` for a batch of larger blocks (k > 4), where products cost more than elementwise ops.

    A degree-8 base (Paterson-Stockmeyer: 5 products) allows a larger scaled step, ``||h P|| <= 3``, so that
    5 squarings suffice up to a stiffness of 96 (3 fewer than the degree-4 base; the same scalar error
    analysis gives 7e-12); each squaring is two contiguous products.
    """
    s = max(_MIN_SQUARINGS_BATCH, math.ceil(math.log2(y / _THETA_MAX_BATCH)) if y > _THETA_MAX_BATCH else 0)
    h = np.ldexp(np.asarray(c, dtype=float), -s)[..., None, None]  # (..., 1, 1) or a scalar
    X = P * -h
    X2 = X @ X
    X3 = X2 @ X
    X4 = X2 @ X2
    a = _PHI1_COEFFICIENTS  # phi1(x) = sum_j x^j / (j + 1)!, j = 0..7
    low = X * a[1] + X2 * a[2] + X3 * a[3] + cst.eye
    high = X * a[5] + X2 * a[6] + X3 * a[7] + cst.eye * a[4]
    phi = low + X4 @ high
    F, G = X @ phi + cst.eye, phi * h
    for _ in range(s):
        G = G @ F + G  # G(2h) = G(h) (I + F(h))
        F = F @ F
    return F, G


def _gain_array(gamma: np.ndarray, batch: tuple[int, ...]) -> np.ndarray:
    # Per-element scalar gains (B,) over the leading batch axis of K (..., m, n).
    if not batch or gamma.shape[0] != batch[0]:
        raise ShapeError("gamma", gamma.shape, f"({batch[0] if batch else 'B'},) over the batch axis of K {batch}")
    return gamma.reshape(gamma.shape + (1,) * (len(batch) - 1))


def integrate_theta(
    theta: np.ndarray,
    K: np.ndarray,
    gamma: float | np.ndarray,
    dt: float,
    law: str = "composite",
    integrator: str = "auto",
) -> np.ndarray:
    """Advance Theta by ``dt`` with K frozen, stably for every gain and step (see the module docstring).

    Args:
        theta: (..., n, m) estimate at the start of the step.
        K: (..., m, n) matrix, held constant over the step.
        gamma: The update gain (validated by the caller, e.g. :class:`FilteredInverse`): a positive scalar
            (Gamma = gamma I), an (n, n) SPD matrix, or a 1-D array (B,) of positive scalars, one per
            element of the leading batch axis of K (B, ..., m, n) (a gain sweep).
        dt: Step, seconds (> 0).
        law: "composite", "right" or "left".
        integrator: "auto", "exact" or "euler".

    Returns:
        (..., n, m) Theta at the end of the step (a new array).

    Raises:
        InvalidParameterError: unknown law or integrator; a stiffness beyond ``MAX_STIFFNESS``, or Euler
            sub-steps beyond ``MAX_EULER_SUBSTEPS``. ShapeError: per-element gains not matching K's batch.
    """
    if law not in LAWS:
        check_choice("law", law, LAWS)
    if integrator not in INTEGRATORS:
        check_choice("integrator", integrator, INTEGRATORS)
    K = np.asarray(K, dtype=float)
    theta = np.asarray(theta, dtype=float)
    single = K.ndim == 2 and theta.ndim == 2
    if single and not isinstance(gamma, np.ndarray):
        return integrate_scalar_single(theta, K, float(gamma), dt, law, integrator)
    # ||K||_F^2 >= sigma_max^2: a cheap, safe bound on the stiffness (the largest over a batch).
    bound = float(np.vdot(K, K)) if single else np.sum(K * K, axis=(-2, -1))
    if _is_matrix(gamma):
        return _matrix_gain(theta, K, gamma, dt, law, float(np.max(bound, initial=0.0)))
    if isinstance(gamma, np.ndarray) and gamma.ndim == 1:  # per-element gains over the batch
        gamma = _gain_array(gamma, K.shape[:-2])
        c = gamma * dt
        y = float(np.max(c * bound, initial=0.0))
        gamma_e = gamma[..., None, None]
    else:
        c = float(gamma) * dt
        y = c * float(np.max(bound, initial=0.0))
        gamma_e = float(gamma)
    _check_stiffness(gamma, y)
    if integrator == "auto" and y <= EULER_THRESHOLD:
        return _euler(theta, K, gamma_e, dt, law, 1)
    if integrator == "euler":
        return _euler(theta, K, gamma_e, dt, law, _euler_substeps(integrator, y))
    exact = _exact_batch(theta, K, c, y, law)
    if integrator == "auto":
        # Each element takes the step a single robot would take: one Euler step where its own stiffness
        # is below the threshold (so that a batch equals the robots run one by one).
        soft = c * bound <= EULER_THRESHOLD  # (...)
        if np.any(soft):
            exact = np.where(soft[..., None, None], _euler(theta, K, gamma_e, dt, law, 1), exact)
    return exact


def integrate_scalar_single(
    theta: np.ndarray, K: np.ndarray, gamma: float, dt: float, law: str, integrator: str
) -> np.ndarray:
    """:func:`integrate_theta` for one robot and a scalar gain, with no argument checks (the hot loop's path).

    Args:
        theta: (n, m) float array. K: (m, n) float array. gamma: > 0. dt: > 0. law, integrator: valid names.
    """
    c = gamma * dt
    flat = K.ravel("K")  # a view whatever K's memory order (np.vdot would copy a Fortran-ordered K)
    y = c * float(flat.dot(flat))  # ||K||_F^2 >= sigma_max^2: a cheap, safe bound on the stiffness
    if y <= EULER_THRESHOLD and integrator == "auto":  # one Euler step: Theta - gamma dt (law's term)
        Kt = K.T
        if law == "composite":  # K^T S_r + S_l K^T, eq. (18)
            S_r = K.dot(theta) - _constants(K.shape[0]).eye
            S_l = theta.dot(K) - _constants(K.shape[1]).eye
            return theta - c * (Kt.dot(S_r) + S_l.dot(Kt))
        return theta + dt * _theta_dot(theta, K, gamma, law)
    if not y <= MAX_STIFFNESS:  # too stiff, or NaN / inf somewhere in K (y is then NaN or inf)
        if not np.all(np.isfinite(K)):
            raise InvalidParameterError("K", K, "finite values (no NaN or inf)")
        _check_stiffness(gamma, y)
    if integrator == "euler":
        return _euler(theta, K, gamma, dt, law, _euler_substeps(integrator, y))
    return _exact_single(theta, K, c, y, law)


def _check_stiffness(gamma, y: float) -> None:
    if y > MAX_STIFFNESS:
        raise InvalidParameterError(
            "gamma",
            gamma,
            f"gamma dt ||K||_F^2 <= {MAX_STIFFNESS:g} (here {y:.3g}): lower Gamma, or the gains that make "
            "K this large (e.g. the obstacle gain alpha_f)",
        )


def _euler_substeps(integrator: str, y: float) -> int:
    n_sub = math.ceil(y / EULER_THRESHOLD)
    if n_sub > MAX_EULER_SUBSTEPS:
        raise InvalidParameterError(
            "integrator", integrator, f"'exact' or 'auto' at this stiffness (gamma dt ||K||_F^2 = {y:.3g})"
        )
    return n_sub


def _matrix_gain(theta, K, gamma, dt, law, bound):
    gnorm = float(np.max(np.sum(np.abs(gamma), axis=-1)))  # ||Gamma||_2 <= ||Gamma||_inf
    n_sub = math.ceil(2.0 * gnorm * dt * bound)
    if n_sub > MAX_EULER_SUBSTEPS:
        raise InvalidParameterError(
            "gamma",
            gamma,
            f"a matrix gain with ||Gamma|| dt ||K||_F^2 <= {MAX_EULER_SUBSTEPS // 2} (here "
            f"{gnorm * dt * bound:.3g}; matrix gains use Euler sub-steps), "
            "or a scalar gain (exact at any stiffness)",
        )
    return _euler(theta, K, gamma, dt, law, n_sub)


def _exact_batch(theta: np.ndarray, K: np.ndarray, c: float | np.ndarray, y: float, law: str) -> np.ndarray:
    # The closed forms of the module docstring, with @ over the batch axes.
    m, n = K.shape[-2], K.shape[-1]
    Kt = K.swapaxes(-1, -2)
    if min(m, n) > 4:
        Kt = np.ascontiguousarray(Kt)  # read by several products of larger blocks: contiguous once
    if m <= n:  # functions of K K^T, (..., m, m)
        F, G = _exp_blocks(K @ Kt, c, y)
        if law == "right":
            return theta - (Kt @ G) @ (K @ theta - _eye(m))
        if law == "left":
            return theta @ F + Kt @ G
        theta_F = theta @ F
        return theta_F - Kt @ (G @ (K @ theta_F - F - _eye(m)))
    # m > n: the same formulas written with functions of K^T K, (..., n, n).
    F, G = _exp_blocks(Kt @ K, c, y)
    if law == "right":
        return F @ theta + G @ Kt
    if law == "left":
        return theta - (theta @ K - _eye(n)) @ (G @ Kt)
    F_theta = F @ theta
    return F_theta - ((F_theta @ K - F - _eye(n)) @ G) @ Kt


def _exact_single(theta: np.ndarray, K: np.ndarray, c: float, y: float, law: str) -> np.ndarray:
    """The closed forms of :func:`_exact_batch` for one (m, n) matrix, in few calls (the hot path).

    With ``Kh = -h K`` (``h = c / 2^s``), ``X = -h P`` is one product, and ``G = h Gs`` where ``Gs`` is
    the lower-left block of the exponential of ``[[X, 0], [I, 0]]`` (similar to the module docstring's
    augmented matrix by ``diag(I, h I)``, so its squarings are the same): ``K^T G = -Kh^T Gs``.
    """
    shape = K.shape
    m, n = shape
    s = math.frexp(y * _INV_THETA_MAX)[1]  # >= ceil(log2(y / theta_max)), one more on exact powers of 2
    if s < _MIN_SQUARINGS:
        s = _MIN_SQUARINGS
    Kh = K * -math.ldexp(c, -s)
    try:
        ws = _LOCAL.spaces[shape]
    except (AttributeError, KeyError):
        ws = _workspace(shape)
    if m <= n:
        Kh.dot(K.T, ws.x)  # X = -h K K^T
    else:
        Kh.T.dot(K, ws.x)  # X = -h K^T K
    ws.x.dot(ws.x, ws.x2)
    ws.low12.dot(ws.x2, ws.low34)  # [X^3; X^4] = [X; X^2] X^2
    ws.low.dot(ws.x4, ws.high)  # [X^5; ..; X^8] = [X; ..; X^4] X^4
    ws.powers_t.dot(ws.coefficients, ws.top)  # [T_8(X)^T | phi_8(X)^T]: the scaled step, transposed
    squares = ws.squares
    M, M_t, top_t = squares[0]
    for i in range(s - 1):
        nxt = squares[1 + (i & 1)]
        M.dot(M, nxt[0])  # M(2h) = M(h)^2: F <- F^2, Gs <- Gs (I + F) (transposed)
        M, M_t, top_t = nxt
    # The last squaring only for the first block column of the untransposed M, [F; Gs] = M^T (M[:k])^T:
    # (2k, k) C-ordered, so that F and Gs are contiguous (products would copy strided blocks).
    M_t.dot(top_t, ws.fg)
    F, Gs, eye = ws.f, ws.gs, ws.eye
    if m <= n:
        if law == "right":  # Theta - K^T G (K Theta - I)
            Z = K.dot(theta, ws.z)
            Z -= eye
            out = Kh.T.dot(Gs.dot(Z, ws.w))
            out += theta
            return out
        if law == "left":  # Theta F + K^T G
            return theta.dot(F) - Kh.T.dot(Gs)
        theta_F = theta.dot(F, ws.tf)  # Theta F - K^T G (K Theta F - F - I)
        Z = K.dot(theta_F, ws.z)
        Z -= F
        Z -= eye
        out = Kh.T.dot(Gs.dot(Z, ws.w))
        out += theta_F
        return out
    if law == "right":  # F Theta + G K^T
        return F.dot(theta) - Gs.dot(Kh.T)
    if law == "left":  # Theta - (Theta K - I) G K^T
        Z = theta.dot(K, ws.z)
        Z -= eye
        out = Z.dot(Gs, ws.w).dot(Kh.T)
        out += theta
        return out
    F_theta = F.dot(theta, ws.tf)  # F Theta - (F Theta K - F - I) G K^T
    Z = F_theta.dot(K, ws.z)
    Z -= F
    Z -= eye
    out = Z.dot(Gs, ws.w).dot(Kh.T)
    out += F_theta
    return out


def _euler(theta, K, gamma, dt, law, n_sub):
    n_sub = max(1, int(n_sub))
    h = dt / n_sub
    for _ in range(n_sub):
        theta = theta + h * _theta_dot(theta, K, gamma, law)
    return theta


def _fro(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(x * x, axis=(-2, -1)))


def right_residual(theta: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``||K Theta - I_m||_F`` (norm of S_r, eq. 12), shape (...)."""
    return _fro(np.asarray(K) @ theta - np.eye(np.shape(K)[-2]))


def left_residual(theta: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``||Theta K - I_n||_F`` (norm of S_l, eq. 13), shape (...)."""
    return _fro(np.asarray(theta) @ K - np.eye(np.shape(K)[-1]))


class FilteredInverse:
    """Stateful FI estimator of the (pseudo-)inverse of an m x n matrix.

    Args:
        n: Columns of K (joints).
        m: Rows of K (task dimension).
        gamma: Update gain Gamma: positive scalar (Gamma = gamma I) or (n, n) SPD matrix, in (0, 1e12].
        law: "composite" (eq. 18, default), "right" (eq. 14) or "left" (eq. 16).
        theta0: (n, m) or (..., n, m) initial estimate; zeros by default (the paper's Theta(0) = 0).
        integrator: "auto" (default), "exact" or "euler"; see the module docstring.

    Raises:
        InvalidParameterError: bad sizes, gain, law or integrator; ShapeError: theta0 of the wrong shape.
    """

    def __init__(
        self,
        n: int,
        m: int,
        gamma: float | np.ndarray,
        law: str = "composite",
        theta0: np.ndarray | None = None,
        integrator: str = "auto",
    ) -> None:
        for name, value in (("n", n), ("m", m)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InvalidParameterError(name, value, "a positive integer")
        self.n, self.m = int(n), int(m)
        self.gamma = check_gain("gamma", gamma, self.n, high=GAMMA_MAX)
        self.law = check_choice("law", law, LAWS)
        self.integrator = check_choice("integrator", integrator, INTEGRATORS)
        self.reset(theta0)

    def reset(self, theta0: np.ndarray | None = None) -> np.ndarray:
        """Set Theta to ``theta0`` (zeros when None) and return it."""
        if theta0 is None:
            self._theta = np.zeros((self.n, self.m))
        else:
            self._theta = check_array("theta0", theta0, (self.n, self.m))
        self._single = self._theta.ndim == 2 and not isinstance(self.gamma, np.ndarray)
        self._shape_K = (self.m, self.n)
        return self.theta

    @property
    def theta(self) -> np.ndarray:
        """(..., n, m) current estimate (a copy)."""
        return self._theta.copy()

    def update(self, K: np.ndarray, dt: float) -> np.ndarray:
        """Advance Theta over ``dt`` seconds with K frozen and return the new estimate.

        The returned (n, m) or (..., n, m) array is the stored estimate itself, read-only (no copy).

        Raises:
            ShapeError: K is not (..., m, n). InvalidParameterError: NaN/inf in K or a bad dt.
            NumericalError: the update produced NaN/inf (Theta is left unchanged).
        """
        if type(K) is not np.ndarray or K.dtype != np.float64:
            K = np.asarray(K, dtype=float)
        if K.shape[-2:] != self._shape_K:
            raise ShapeError("K", K.shape, f"(..., {self.m}, {self.n})")
        if type(dt) is not float or not dt > 0.0 or dt == math.inf:  # checked in full off the fast path
            dt = check_scalar("dt", dt, low=0.0, low_inclusive=False)
        if self._single and K.ndim == 2:
            new = integrate_scalar_single(self._theta, K, self.gamma, dt, self.law, self.integrator)
        else:
            new = integrate_theta(self._theta, K, self.gamma, dt, self.law, self.integrator)
        # One reduction over the result: a NaN or inf in K, or one produced by the update, lands there.
        if not math.isfinite(float(new.sum())) and not np.all(np.isfinite(new)):
            if not np.all(np.isfinite(K)):
                raise InvalidParameterError("K", K, "finite values (no NaN or inf)")
            raise NumericalError("the FI update produced non-finite values; Theta was left unchanged")
        new.setflags(write=False)  # returned without a copy: nobody can change the stored estimate
        self._theta = new
        return new

    def right_residual(self, K: np.ndarray) -> np.ndarray:
        """``||K Theta - I_m||_F`` for the current Theta."""
        return right_residual(self._theta, K)

    def left_residual(self, K: np.ndarray) -> np.ndarray:
        """``||Theta K - I_n||_F`` for the current Theta."""
        return left_residual(self._theta, K)
