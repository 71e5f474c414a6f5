"""Control laws u(K, v) and the baselines the paper compares against, plus manipulability measures.

All functions accept leading batch axes: K (..., m, n), v (..., m), Theta (..., n, m); they return u (..., n).
They are pure and unvalidated (hot loop); the simulation validates its inputs once.
"""

from __future__ import annotations

import math

import numpy as np


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    # Matrix-vector product with batch axes on both sides (matmul treats a 1-D x specially).
    if x.ndim == 1 and A.ndim == 2:
        return A.dot(x)
    if x.ndim == 1:
        return A @ x
    return (A @ x[..., None])[..., 0]


def modified_control(theta: np.ndarray, K: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The paper's modified law ``u = Theta Theta^T K^T v`` (eqs. 20-21, 24).

    ``Theta Theta^T`` is PSD, so ``v^T K u >= 0`` whatever the quality of Theta (eq. 22), and the part of
    v in Nul(K^T) is cancelled exactly.
    """
    if v.ndim == 1 and theta.ndim == 2 and K.ndim == 2:
        return theta.dot(v.dot(K).dot(theta))  # (v^T K Theta)^T = Theta^T K^T v: no transposes, no @
    # einsum's inner loop runs over the batch: ~20 % cheaper than a BLAS call per robot for these 3 products.
    w = np.einsum("...ij,...i->...j", K, v)  # K^T v, (..., n)
    return np.einsum("...ij,...j->...i", theta, np.einsum("...ji,...j->...i", theta, w))


def plain_control(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``u = Theta v``: the direct use of the estimate, which the paper replaces by eq. (21).

    Kept for teaching: while Theta is far from K^+ (e.g. right after a singularity), Theta v can point
    against v, whereas the modified law never does.
    """
    return _mv(theta, v)


def pinv_control(K: np.ndarray, v: np.ndarray, rcond: float = 1e-15) -> np.ndarray:
    """``u = K^+ v`` with the Moore-Penrose pseudo-inverse (eqs. 11, 31): the singular baseline."""
    return _mv(np.linalg.pinv(K, rcond=rcond), v)


def manipulability(K: np.ndarray) -> np.ndarray:
    """Yoshikawa's measure ``w = sqrt(det(K K^T))`` (units of K to the power m), shape (...)."""
    K = np.asarray(K, dtype=float)
    det = np.linalg.det(K @ K.swapaxes(-1, -2))
    return np.sqrt(np.maximum(det, 0.0))


def singular_values(K: np.ndarray) -> np.ndarray:
    """(..., min(m, n)) singular values of K, largest first (for display, not for control)."""
    return np.linalg.svd(np.asarray(K, dtype=float), compute_uv=False)


def dls_damping(w: np.ndarray, delta: float | np.ndarray, w0: float | np.ndarray) -> np.ndarray:
    """Variable damping of Nakamura & Hanafusa: ``lambda^2 = delta (1 - w/w0)^2`` if ``w < w0``, else 0.

    ``delta`` and ``w0`` are scalars or arrays broadcasting with w (per-robot gains of a batch); w0 <= 0
    means no singular neighbourhood at all (plain, undamped least squares).
    """
    w = np.asarray(w, dtype=float)
    if np.ndim(w0) == 0 and w0 <= 0.0:
        return np.zeros_like(w)
    w0 = np.asarray(w0, dtype=float)
    ratio = w / np.where(w0 > 0.0, w0, 1.0)
    return np.where((w0 > 0.0) & (w < w0), delta * (1.0 - ratio) ** 2, 0.0)


def dls_control(
    K: np.ndarray, v: np.ndarray, delta: float | np.ndarray, w0: float | np.ndarray, w: np.ndarray | None = None
) -> np.ndarray:
    """Damped least squares ``u = K^T (K K^T + lambda^2 I)^{-1} v`` with the variable damping above.

    The damping schedule reads the manipulability ``w`` of the *task* rows. With an obstacle the inverted
    matrix is ``K_+ = [K; K_f]`` (eq. 23); on a 6-DoF arm with a pose task it has 7 rows, so its own
    ``sqrt(det(K_+ K_+^T))`` is always 0 and would keep DLS fully damped. Pass ``w`` of the task rows K
    then (``Simulation`` does). With more rows than columns the equivalent ``(K^T K + lambda^2 I)^{-1} K^T v``
    is solved, which is the least-squares solution when the damping is 0.

    Args:
        K: (..., m, n) matrix to invert (the task Jacobian, or K_+ with an obstacle row).
        v: (..., m) Cartesian command.
        delta: Maximum damping ``lambda^2`` (units of K squared; the paper: 300 with lengths in cm); a
            scalar or (...) over a batch.
        w0: Manipulability below which damping starts (units of w: m^3 for a 3-D position or pose task,
            m^2 for a planar 2-row task; the paper: 10^3 cm^3); a scalar or (...) over a batch.
        w: (...) manipulability of the task rows that the schedule uses; default ``sqrt(det(K K^T))`` of K.
    """
    K = np.asarray(K, dtype=float)
    m, n = K.shape[-2], K.shape[-1]
    if K.ndim == 2 and np.ndim(delta) == 0 and np.ndim(w0) == 0:
        return _dls_single(K, v, float(delta), float(w0), w)
    Kt = K.swapaxes(-1, -2)
    KKt = K @ Kt
    own_w = w is None
    if own_w:
        w = np.sqrt(np.maximum(np.linalg.det(KKt), 0.0))
    lam2 = dls_damping(w, delta, w0)
    undamped = lam2 == 0.0
    if np.all(undamped):
        # No damping: the least-squares solution K^+ v, which equals K^T (K K^T)^{-1} v when K K^T is regular
        # and stays defined when it is not (e.g. the obstacle row K_f of the end-effector point is a
        # combination of the position rows).
        return pinv_control(K, v)
    if m <= n:
        A, rhs, back = KKt + lam2[..., None, None] * np.eye(m), v, True
    else:  # K^T (K K^T + l I)^-1 = (K^T K + l I)^-1 K^T: the smaller system
        A, rhs, back = Kt @ K + lam2[..., None, None] * np.eye(n), _mv(Kt, v), False
    if np.any(undamped):  # a batch with both kinds: damp nothing where lam2 = 0, then redo those by pinv
        A = np.where(undamped[..., None, None], np.eye(A.shape[-1]), A)
    y = np.linalg.solve(A, rhs[..., None])[..., 0]  # A is regular: lambda^2 > 0 where it was not replaced
    u = _mv(Kt, y) if back else y
    if np.any(undamped):
        u[undamped] = pinv_control(K[undamped], v[undamped])
    return u


def _dls_single(K: np.ndarray, v: np.ndarray, delta: float, w0: float, w) -> np.ndarray:
    # dls_control for one (m, n) matrix and scalar gains: Python floats for the schedule, few calls.
    m, n = K.shape
    KKt = K.dot(K.T)
    own_w = w is None
    w = math.sqrt(max(float(np.linalg.det(KKt)), 0.0)) if own_w else float(w)
    lam2 = delta * (1.0 - w / w0) ** 2 if w0 > 0.0 and w < w0 else 0.0
    if lam2 == 0.0:
        if own_w and w0 > 0.0 and m <= n:
            # w >= w0 > 0: K K^T is regular (by the user's own threshold), K^T (K K^T)^{-1} v is K^+ v.
            return K.T.dot(np.linalg.solve(KKt, v))
        return pinv_control(K, v)  # w of other rows (K_+ may be rank-deficient) or singular: least squares
    if m <= n:
        return K.T.dot(np.linalg.solve(KKt + lam2 * np.eye(m), v))
    return np.linalg.solve(K.T.dot(K) + lam2 * np.eye(n), v.dot(K))


def transpose_control(K: np.ndarray, v: np.ndarray, alpha: float) -> np.ndarray:
    """Jacobian-transpose law ``u = alpha K^T v``: cheap and singularity-robust, but not exact tracking."""
    return alpha * _mv(K.swapaxes(-1, -2), v)
