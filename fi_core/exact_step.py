"""The exact FI step for frozen K: ``F = exp(-c P)`` and ``G = c phi1(-c P)`` by scaling and squaring.

See :mod:`fi_core.filtered_inverse` for the closed forms that use F and G and for the error analysis.
Both paths evaluate the degree-8 Taylor polynomials ``T_8(X)`` (of ``e^X``) and ``phi_8(X)`` (of
``phi1``) at the scaled step ``X = -c P / 2^s`` and then square the augmented exponential ``s`` times
(``M(2h) = M(h)^2``: ``F <- F^2``, ``G <- G (I + F)``; one robot squares its (2k, 2k) transpose, a batch
the stacked blocks ``[F, G]``), with
``s = max(4, ceil(log2(y / 3)))`` for a bound ``y >= c lambda_max(P)``:

* one robot (:func:`exact_single`, the hot loop): every product is one ``ndarray.dot(b, out)`` call into
  per-thread buffers (the call, not the arithmetic, is the cost on 6 x 6 matrices); the powers ``X^2 ..
  X^8`` take 3 products by doubling a stacked ``[X; ..; X^j]``, both polynomials one more; ``y`` is
  ``c ||K||_F^2``.
* a batch (:func:`exact_batch`): every product is one ``np.matmul`` over the stack (here the arithmetic
  and the per-matrix BLAS call are the cost), so the powers of the unscaled ``c P`` come first, the bound
  is the tighter ``||(c P)^4||_F^(1/4)`` (usually one squaring fewer than the trace), the scale ``2^-s``
  and the Taylor coefficients go into one (2 x 5) coefficient product, a Paterson-Stockmeyer split at
  ``P^4`` gives ``phi_8`` in one more product and ``T_8 = I - P Gs`` in another. For ``k <= 3`` (the
  position task) the whole step is element-last (every stack (..., B)) einsums instead, whose inner
  loops run over the batch (~0.6x the batched matmul, whose per-matrix call dominates on 3 x 3): the batch
  kinematics hand K over as a view of such memory, the result is one too, and the modified law's einsums
  then also run over the batch (3x cheaper than over the rows), with no copy between them.
  Per-element gains ``c`` (an array) cost nothing extra in the products (``c`` is in ``c K^T``); when
  their bounds ``c_b ||K_b||_F^2`` ask for squarings two or more apart, each element gets its own ``s_b``
  (the same rule, elementwise): the scale goes into ``c 2^-s_b K^T`` (exact), all elements take the common
  squarings, and only the elements that need more are gathered (stiffest first, so each further squaring
  is a prefix of them) and squared on.

Very stiff steps (:func:`svd_step`): the squaring scheme works on ``P = K K^T`` formed in floating point,
whose eigenvalues are known only to ``~eps lambda_max(P)``; times ``c`` that is ``~eps y`` on every mode,
so a mode of K's null space, which the step must keep (``F = 1``), comes out as ``e^(+-1e-16 y)``: measured
on rank-1 K, ``|F| - 1`` reaches 1e-8 at ``y = 1e8``, 1e-4 at 1e12 and 2.4 at 1e16 (Theta grows, or its
kept part is wiped out). Past ``SVD_STIFFNESS`` the step is therefore taken from the SVD of K itself, whose
singular values are exact to ``eps sigma_max``: a null mode then has ``c sigma^2 <= eps^2 y`` (5e-12 at
``y = 1e20``), every ``e^(-c sigma^2)`` lies in [0, 1] by construction, and ``K^T G`` is formed from
``sigma``, ``(1 - e^(-c sigma^2)) / sigma``, never as the product of a huge ``c`` and a tiny ``G``.
"""

from __future__ import annotations

import math
import threading

import numpy as np

DEGREE = 8
SVD_STIFFNESS = 1.0e6
"""Largest ``y = gamma dt ||K||_F^2`` taken by scaling and squaring; stiffer steps use :func:`svd_step`. Up
to here the rounding of ``P`` moves a null mode's ``F`` by at most ~1e-10 per step (measured: 1e-10 at
1e6 on rank-1 K), and the hot loop (y ~ 1 .. 1e3) never pays for an SVD (~3x the step's cost)."""
MIN_SQUARINGS = 4
"""With the degree-8 base, at least 4 squarings keep every mode exact to ~5e-11 (module docstring of
:mod:`fi_core.filtered_inverse`)."""
THETA_MAX = 3.0
"""Largest ``||X||`` at the scaled step: ``|T_8(-x)| <= 0.1`` up to there, so stiff modes are squashed."""
_INV_THETA_MAX = 1.0 / THETA_MAX
_TAYLOR = tuple(1.0 / math.factorial(j) for j in range(DEGREE + 1))  # e^x = sum_j x^j / j!
_PHI1 = tuple(1.0 / math.factorial(j + 1) for j in range(DEGREE))  # phi1(x) = sum_j x^j / (j + 1)!
_EPS = float(np.finfo(float).eps)
_EYES: dict[int, np.ndarray] = {}
_LOCAL = threading.local()  # per-thread buffers (several simulations may run in threads)
_MAX_BATCH_SPACES = 8  # batch buffers kept per thread (a sweep over batch sizes must not pile them up)


def eye(k: int) -> np.ndarray:
    """A cached read-only (k, k) identity."""
    found = _EYES.get(k)
    if found is None:
        found = _EYES[k] = np.eye(k)
        found.setflags(write=False)
    return found


def squarings(y: float) -> int:
    """Squarings for a bound ``y`` on the stiffest mode ``c lambda_max(P)`` (NaN: the minimum)."""
    if y > THETA_MAX:
        return max(MIN_SQUARINGS, math.frexp(y * _INV_THETA_MAX)[1])  # frexp: >= ceil(log2(y / theta))
    return MIN_SQUARINGS


def squarings_each(y: np.ndarray) -> np.ndarray:
    """:func:`squarings` elementwise, for bounds y (...) of each element of a batch (integers, same shape)."""
    return np.maximum(MIN_SQUARINGS, np.frexp(y * _INV_THETA_MAX)[1])


class _Workspace:
    """Preallocated buffers of the single-robot step for K of shape (m, n), k = min(m, n).

    ``powers`` stacks ``[I; X; X^2; ..; X^8]`` (9k, k) so that each doubling ``[X^(j+1); ..; X^2j] =
    [X; ..; X^j] X^j`` is one product written in place, and ``[T_8(X)^T | phi_8(X)^T] = powers^T C`` is
    one more (C holds the Taylor coefficients times I), written into the top of the first augmented matrix.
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
        self.eye = eye(k)
        self.coefficients = np.zeros((9 * k, 2 * k))
        for j in range(DEGREE + 1):
            self.coefficients[j * k : (j + 1) * k, :k] = _TAYLOR[j] * np.eye(k)
            if j < DEGREE:
                self.coefficients[j * k : (j + 1) * k, k:] = _PHI1[j] * np.eye(k)
        self.squares = []  # (M, M^T, M[:k]^T): the start matrix [[*, *], [0, I]] and two ping-pong buffers
        for _ in range(3):
            M = np.zeros((2 * k, 2 * k))
            M[k:, k:] = np.eye(k)
            self.squares.append((M, M.T, M[:k].T))
        self.top = self.squares[0][0][:k]
        self.fg = np.empty((2 * k, k))  # [F; G / h] after the last squaring
        self.f, self.gs = self.fg[:k], self.fg[k:]
        self.tf = np.empty((n, m))  # Theta F (m <= n) or F Theta (m > n)
        self.z, self.w = np.empty((k, k)), np.empty((k, k))


def _workspace(shape: tuple[int, int]) -> _Workspace:
    spaces = getattr(_LOCAL, "spaces", None)
    if spaces is None:
        spaces = _LOCAL.spaces = {}
    found = spaces.get(shape)
    if found is None:
        found = spaces[shape] = _Workspace(*shape)
    return found


def exact_single(theta: np.ndarray, K: np.ndarray, c: float, y: float, law: str) -> np.ndarray:
    """The exact step for one (m, n) K, scalar ``c = gamma dt`` and ``y = c ||K||_F^2``, in few calls.

    With ``Kh = -h K`` (``h = c / 2^s``), ``X = -h P`` is one product, and ``G = h Gs`` where ``Gs`` is
    the lower-left block of the exponential of ``[[X, 0], [I, 0]]`` (similar to ``[[X, 0], [h I, 0]]`` by
    ``diag(I, h I)``, so its squarings are the same): ``K^T G = -Kh^T Gs``.

    Returns:
        (n, m) Theta after the step (a new array).
    """
    if y > SVD_STIFFNESS:
        return svd_step(theta, K, c, law)
    shape = K.shape
    m, n = shape
    s = squarings(y)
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
        M.dot(M, nxt[0])  # M(2h) = M(h)^2, transposed
        M, M_t, top_t = nxt
    # The last squaring only for the first block column of the untransposed M, [F; Gs] = M^T (M[:k])^T:
    # (2k, k) C-ordered, so that F and Gs are contiguous (products would copy strided blocks).
    M_t.dot(top_t, ws.fg)
    return _closed_form_single(theta, K, Kh, ws, law)


def _closed_form_single(theta, K, Kh, ws: _Workspace, law: str) -> np.ndarray:
    # The closed forms of the filtered_inverse docstring with K^T G = -Kh^T Gs, intermediates in buffers.
    m, n = K.shape
    F, Gs, eye_k = ws.f, ws.gs, ws.eye
    if m <= n:
        if law == "right":  # Theta - K^T G (K Theta - I)
            Z = K.dot(theta, ws.z)
            Z -= eye_k
            out = Kh.T.dot(Gs.dot(Z, ws.w))
            out += theta
            return out
        if law == "left":  # Theta F + K^T G
            return theta.dot(F) - Kh.T.dot(Gs)
        theta_F = theta.dot(F, ws.tf)  # Theta F - K^T G (K Theta F - F - I)
        Z = K.dot(theta_F, ws.z)
        Z -= F
        Z -= eye_k
        out = Kh.T.dot(Gs.dot(Z, ws.w))
        out += theta_F
        return out
    if law == "right":  # F Theta + G K^T
        return F.dot(theta) - Gs.dot(Kh.T)
    if law == "left":  # Theta - (Theta K - I) G K^T
        Z = theta.dot(K, ws.z)
        Z -= eye_k
        out = Z.dot(Gs, ws.w).dot(Kh.T)
        out += theta
        return out
    F_theta = F.dot(theta, ws.tf)  # F Theta - (F Theta K - F - I) G K^T
    Z = F_theta.dot(K, ws.z)
    Z -= F
    Z -= eye_k
    out = Z.dot(Gs, ws.w).dot(Kh.T)
    out += F_theta
    return out


def svd_step(theta: np.ndarray, K: np.ndarray, c: float | np.ndarray, law: str) -> np.ndarray:
    """The exact step from the SVD ``K = U diag(sigma) V^T``, for very stiff steps (see the module docstring).

    With ``P = U sigma^2 U^T`` (or ``V sigma^2 V^T`` when ``K^T K`` is the smaller), ``F = exp(-c P)`` has
    the eigenvalues ``f = e^(-c sigma^2)`` in [0, 1], and ``K^T G`` (``G K^T`` when m > n) is
    ``H = V diag(c sigma phi1(-c sigma^2)) U^T``: ``(1 - f) / sigma`` on a stiff mode (the pseudo-inverse),
    0 on a null one (a singular value below ``max(m, n) eps sigma_max`` counts as 0). The closed forms are
    those of the squaring path with ``K^T G = H``.

    Args:
        theta: (..., n, m). K: (..., m, n). c: ``gamma dt``, a scalar or an array broadcasting over K's batch.
        law: "composite", "right" or "left".

    Returns:
        (..., n, m) Theta after the step (a new array).
    """
    m, n = K.shape[-2:]
    U, sigma, Vt = np.linalg.svd(K, full_matrices=False)  # (..., m, k), (..., k), (..., k, n)
    # A singular value within rounding of zero (NumPy's matrix_rank rule) is zero: it is the noise of a
    # rank-deficient K's floating-point entries, and taking it at its word would move Theta by c sigma per
    # step (0.03 at y = 1e16 on a rank-1 K) along a direction K does not have.
    sigma = np.where(sigma > sigma[..., :1] * (max(m, n) * _EPS), sigma, 0.0)
    c_e = c[..., None] if isinstance(c, np.ndarray) else c
    x = c_e * (sigma * sigma)  # each mode's c lambda
    f = np.exp(-x)
    # c sigma phi1(-x) = (1 - e^-x) / sigma, written so that sigma = 0 (phi1 = 1) needs no division.
    phi1 = np.divide(-np.expm1(-x), x, out=np.ones_like(x), where=x > 0.0)
    h = c_e * sigma * phi1
    H = np.matmul(Vt.swapaxes(-1, -2) * h[..., None, :], U.swapaxes(-1, -2))  # (..., n, m)
    basis = U if m <= n else Vt.swapaxes(-1, -2)  # the eigenvectors of the smaller of K K^T, K^T K
    F = np.matmul(basis * f[..., None, :], basis.swapaxes(-1, -2))
    I_k = eye(min(m, n))
    return _closed_form_batch(theta, K, H, F, I_k, law, np.matmul, I_k, m <= n)  # (K^T G = H I)


def _batch_powers(shape: tuple[int, ...], last: bool) -> np.ndarray:
    # The powers [I, P, P^2, P^3, P^4], power-major, kept per thread and shape of K: (5, ..., k, k), or
    # element-last (5, k, k, B) for small k (see _exact_last).
    key = (shape, last)
    spaces = getattr(_LOCAL, "batch_spaces", None)
    if spaces is None or (len(spaces) >= _MAX_BATCH_SPACES and key not in spaces):
        spaces = _LOCAL.batch_spaces = {}
    found = spaces.get(key)
    if found is None:
        k = min(shape[-2:])
        if last:
            found = spaces[key] = np.zeros((5, k, k, math.prod(shape[:-2])))
            found[0] = np.eye(k)[..., None]
        else:
            found = spaces[key] = np.zeros((5, *shape[:-2], k, k))
            found[0] = np.eye(k)
    return found


def _mul_last(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    # Matrix products of element-last stacks (..., k, k, B): inner loops over the batch.
    return np.einsum("...ijb,jkb->...ikb", a, b, out=out)


def _batch_coefficients(s: int) -> np.ndarray:
    """(2, 5) weights of ``[I, P, P^2, P^3, P^4]`` giving ``[Phi_low, Phi_high]``.

    With ``X = -P / 2^s``: ``2^-s phi_8(X) = Phi_low + Phi_high P^4`` (Paterson-Stockmeyer split at the 4th
    power; the scale ``2^-s`` is exact in floating point), and ``T_8(X) = I + X phi_8(X)``.
    """
    x = -math.ldexp(1.0, -s)
    b = [-x * _PHI1[j] * x**j for j in range(DEGREE)]
    return np.array([[*b[:4], 0.0], [*b[4:], 0.0]])


def _spread_squarings(c, y_each: np.ndarray | None) -> np.ndarray | None:
    # Per-element squarings (...) when per-element gains ask for squarings two or more apart, else None:
    # the trace can ask for one squaring more than the tight bound gives all, so a spread of one is not
    # worth the gathering.
    if y_each is None or not isinstance(c, np.ndarray):
        return None
    s_b = squarings_each(y_each)
    return s_b if s_b.size and s_b.max() - s_b.min() >= 2 else None


def _tight_squarings(P4: np.ndarray, y: float) -> int:
    # lambda_max(c P) <= ||(c P)^4||_F^(1/4), mostly within a few % (the trace y can be 2x too large);
    # P4 (k k, B) holds each element's (c P)^4.
    # fmax: a NaN element (a NaN in its K) stays its own instead of setting everyone's squarings.
    tight = float(np.fmax.reduce(np.einsum("ib,ib->b", P4, P4), initial=0.0)) ** 0.125
    return squarings(min(tight, y) if tight == tight else y)


def exact_batch(
    theta: np.ndarray, K: np.ndarray, c: float | np.ndarray, y: float, law: str, y_each: np.ndarray | None = None
) -> np.ndarray:
    """The exact step over a batch: K (..., m, n), theta (..., n, m), ``c = gamma dt`` scalar or (...).

    ``y`` is the largest ``c ||K||_F^2`` of the batch (the bound used when the tighter one is NaN). Powers
    and the state ``[F, G / c]`` are stacked power-major (j, ..., k, k), so that the coefficients are one
    2-D product, a squaring one broadcast product and one contiguous add (elementwise ops on per-element
    slices are slow), and every operand of a product is C-ordered per matrix (NumPy's batched matmul
    takes a much slower path for transposed views). With per-element gains, ``y_each`` (...) (each
    ``c ||K||_F^2``) gives each element its own squarings when they differ. For ``k = min(m, n) <= 3``
    the whole step runs element-last instead (:func:`_exact_last`).

    Returns:
        (..., n, m) Theta after the step (a new array; for k <= 3 a transposed view of (n, m, B) memory).
    """
    if min(K.shape[-2:]) <= 3:
        return _exact_last(theta, K, c, y, law, y_each)
    K = np.ascontiguousarray(K)  # a no-op for the usual C-ordered stack (see the docstring)
    s_b = _spread_squarings(c, y_each)
    if s_b is not None:
        # The scale goes into Kh^T = c 2^-s_b K^T (exact in floating point): X = -K Kh^T and the state
        # [F, 2^s_b Gs] come out as at s = 0, and K^T G = Kh^T (2^s_b Gs) needs no rescaling.
        c = np.ldexp(c, -s_b)
    c_e = c[..., None, None] if isinstance(c, np.ndarray) else c
    Kct = np.multiply(K.swapaxes(-1, -2), c_e, order="C")  # c K^T, C-ordered: G = c Gs below
    return _step_stacks(theta, K, Kct, K.shape, y, s_b, law, last=False)


def _exact_last(theta: np.ndarray, K: np.ndarray, c, y: float, law: str, y_each) -> np.ndarray:
    """:func:`exact_batch` for ``k <= 3`` (the position task), element-last: every stack is (..., B).

    Every product is then an einsum whose inner loop runs over the batch (~0.6x the batched matmul of
    3 x 3, whose per-matrix BLAS call is the cost), and a K or Theta that is a transposed view of
    (m, n, B) / (n, m, B) memory (the batch kinematics', and this function's own result) needs no copy:
    the modified law's einsums that follow then also run over the batch.
    """
    (m, n), batch = K.shape[-2:], K.shape[:-2]
    if theta.shape[:-2] != batch:  # one K for many estimates, or the reverse: the stacks broadcast
        batch = np.broadcast_shapes(batch, theta.shape[:-2])
        K, theta = np.broadcast_to(K, batch + (m, n)), np.broadcast_to(theta, batch + (n, m))
    KL = np.ascontiguousarray(K.reshape(-1, m, n).transpose(1, 2, 0))  # (m, n, B)
    s_b = _spread_squarings(c, y_each)
    scale = c if s_b is None else np.ldexp(c, -s_b)  # as in exact_batch
    scale = np.broadcast_to(scale, batch).reshape(-1) if isinstance(scale, np.ndarray) else scale
    KctL = np.multiply(KL.transpose(1, 0, 2), scale, order="C")  # (n, m, B): c K^T
    s_b = None if s_b is None else np.broadcast_to(s_b, batch)
    thetaL = theta.reshape(-1, n, m).transpose(1, 2, 0)  # (n, m, B): a view
    new = _step_stacks(thetaL, KL, KctL, K.shape, y, s_b, law, last=True)
    return new.transpose(2, 0, 1).reshape(batch + (n, m))


def _step_stacks(theta, K, Kct, shape: tuple[int, ...], y: float, s_b, law: str, last: bool) -> np.ndarray:
    """Powers, squarings and closed form over stacks of either layout, for K of logical ``shape``.

    Batch-first (``last`` False: K (..., m, n), np.matmul) or element-last (K (m, n, B), einsums). ``Kct`` is
    ``c K^T`` (scaled by ``2^-s_b`` per element when ``s_b``, the per-element squarings, is given).
    """
    m, n = shape[-2:]
    k = min(m, n)
    mul = _mul_last if last else np.matmul
    W = _batch_powers(shape, last)
    mul(K, Kct, out=W[1]) if m <= n else mul(Kct, K, out=W[1])  # c K K^T or c K^T K
    mul(W[1], W[1], out=W[2])
    mul(W[1:3], W[2], out=W[3:])  # [P^3, P^4] = [P, P^2] P^2
    if s_b is None:
        s = _tight_squarings(W[4].reshape(k * k, -1) if last else W[4].reshape(-1, k * k).T, y)
        S = _square(_scaled_step(_batch_coefficients(s), W, mul), s, mul)
    else:
        done = int(s_b.min())
        S = _square(_scaled_step(_batch_coefficients(0), W, mul), done, mul)
        # (2, B, k, k): for the element-last layout a view, so that the writes land in S.
        _square_stiff(np.moveaxis(S, -1, 1) if last else S.reshape(2, -1, k, k), s_b.ravel(), done)
    I_k = eye(k)[..., None] if last else eye(k)
    return _closed_form_batch(theta, K, Kct, S[0], S[1], law, mul, I_k, m <= n)  # S[1] is G / c


def _scaled_step(coefficients: np.ndarray, W: np.ndarray, mul) -> np.ndarray:
    # [F, Gs] (2, ...) at the scaled step from the powers W (5, ...) and the (2, 5) coefficients.
    R = coefficients.dot(W.reshape(5, -1)).reshape((2, *W.shape[1:]))  # [Phi_low, Phi_high]
    S = np.empty((2, *W.shape[1:]))
    mul(R[1], W[4], out=S[1])
    S[1] += R[0]  # Gs = 2^-s phi_8(X)
    mul(W[1], S[1], out=S[0])
    np.subtract(W[0], S[0], out=S[0])  # F = I + X phi_8(X) = I - P Gs
    return S


def _square(S: np.ndarray, s: int, mul) -> np.ndarray:
    """``s`` squarings of the state ``[F, Gs]`` (2, ...): ``F <- F^2``, ``Gs <- Gs (I + F)``."""
    for _ in range(s):
        nxt = mul(S, S[0])  # [F^2, Gs F]
        nxt[1] += S[1]  # Gs (I + F)
        S = nxt
    return S


def _square_stiff(S: np.ndarray, s_b: np.ndarray, done: int) -> None:
    """The squarings beyond ``done`` of the elements that need them, in place in S (2, B, k, k).

    Those elements are gathered once, stiffest first, so that every squaring takes a contiguous prefix
    (a view), and each block goes back to S as soon as it has had its own ``s_b`` squarings.
    """
    order = np.argsort(-s_b, kind="stable")[: int(np.count_nonzero(s_b > done))]
    s_sorted = s_b[order]
    count = len(order)
    cur = np.take(S, order, axis=1)
    nxt = np.empty_like(cur)
    for i in range(done, int(s_sorted[0])):
        active = int(np.count_nonzero(s_sorted > i))
        if active < count:  # these have had their s_b = i squarings
            S[:, order[active:count]] = cur[:, active:count]
            count = active
        np.matmul(cur[:, :count], cur[0, :count], out=nxt[:, :count])
        nxt[1, :count] += cur[1, :count]
        cur, nxt = nxt, cur
    S[:, order[:count]] = cur[:, :count]


def _closed_form_batch(theta, K, Kct, F, G, law: str, mul, I_k, wide: bool) -> np.ndarray:
    # The closed forms of the filtered_inverse docstring over a stack, with its product ``mul`` and
    # identity ``I_k``; ``wide``: m <= n (F and G are m x m); G here is G / c (c is in Kct).
    if wide:
        if law == "right":  # Theta - K^T G (K Theta - I)
            return theta - mul(Kct, mul(G, mul(K, theta) - I_k))
        if law == "left":  # Theta F + K^T G
            return mul(theta, F) + mul(Kct, G)
        theta_F = mul(theta, F)  # Theta F - K^T G (K Theta F - F - I)
        Z = mul(K, theta_F)
        Z -= F
        Z -= I_k
        return theta_F - mul(Kct, mul(G, Z))
    if law == "right":  # F Theta + G K^T
        return mul(F, theta) + mul(G, Kct)
    if law == "left":  # Theta - (Theta K - I) G K^T
        return theta - mul(mul(mul(theta, K) - I_k, G), Kct)
    F_theta = mul(F, theta)  # F Theta - (F Theta K - F - I) G K^T
    Z = mul(F_theta, K)
    Z -= F
    Z -= I_k
    return F_theta - mul(mul(Z, G), Kct)
