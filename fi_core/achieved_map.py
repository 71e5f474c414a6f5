"""What each method lets through: the map from a commanded task velocity v to the task velocity it produces.

Every method turns the command v (m, task space) into joint speeds ``u = M v`` with its own inverse M (n, m);
the arm then moves the task point at ``K u = K M v``. The *achieved map* ``A = K M`` (m, m) is therefore the
whole story of a method at one instant: the image of the unit ball of commands by A is the ellipsoid of
what the method actually produces (a sphere of radius 1: exact tracking in every direction).

The inverses (K (m, n), Θ (n, m)):

* FI, modified law (eq. 21): ``M = Θ Θᵀ Kᵀ``, so ``A = (KΘ)(KΘ)ᵀ = N Nᵀ`` is PSD (eq. 22);
* FI, plain law: ``M = Θ``, ``A = K Θ``;
* pinv (eq. 31): ``M = K⁺``, ``A = K K⁺``: the orthogonal projection onto the range of K (a unit sphere
  at a regular pose, whatever σ_min; a flat disc at a singularity, while ``‖K⁺‖ = 1/σ_min`` explodes);
* DLS: ``M = Kᵀ (K Kᵀ + λ² I)⁻¹`` with the damping λ² of :func:`fi_core.dls_damping`, so
  ``A = U diag(σ²/(σ² + λ²)) Uᵀ``;
* transpose: ``M = α Kᵀ``, ``A = α K Kᵀ``.

In the SVD of K these are the fractions of :mod:`fi_core.filter_analysis`: ``u_iᵀ A u_i`` is the fraction
of a command along u_i that each method produces (``fi_fraction_plain``, ``fi_fraction_modified``,
``dls_fraction``, ``pinv_fraction``). With objective rows (K₊ = [K; K_f], eqs. 23-24) pass K₊ and its Θ₊:
the task part of the map is ``A[..., :m, :m]`` (the command of the objective rows set to 0).

Every function accepts leading batch axes: K (..., m, n), Θ (..., n, m).
"""

from __future__ import annotations

import numpy as np

from fi_core import control
from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.params import METHODS
from fi_core.validation import check_array, check_choice, check_scalar


def _check(method, K, theta, task_rows) -> tuple[np.ndarray, np.ndarray | None, int]:
    check_choice("method", method, METHODS)
    K = check_array("K", K)
    if K.ndim < 2 or K.shape[-1] < 1 or K.shape[-2] < 1:
        raise ShapeError("K", K.shape, "(..., m, n) with m, n >= 1")
    m, n = K.shape[-2:]
    if method == "fi":
        if theta is None:
            raise InvalidParameterError("theta", None, f"the FI estimate Θ of shape (..., {n}, {m}) (method 'fi')")
        theta = check_array("theta", theta)
        if theta.ndim < 2 or theta.shape[-2:] != (n, m):
            raise ShapeError("theta", theta.shape, f"(..., {n}, {m}) to pair with K of shape {K.shape}")
    task_rows = m if task_rows is None else task_rows
    if isinstance(task_rows, bool) or not isinstance(task_rows, (int, np.integer)) or not 1 <= task_rows <= m:
        raise InvalidParameterError("task_rows", task_rows, f"an integer in [1, {m}] (the rows of K that are the task)")
    return K, theta, int(task_rows)


def method_inverse(
    method: str,
    K: np.ndarray,
    theta: np.ndarray | None = None,
    *,
    modified: bool = True,
    dls_delta: float = 0.0,
    dls_w0: float = 0.0,
    transpose_alpha: float = 1.0,
    task_rows: int | None = None,
    rcond: float = 1e-15,
) -> np.ndarray:
    """The matrix M (..., n, m) with which ``method`` turns a command v into joint speeds ``u = M v``.

    Args:
        method: One of ``fi_core.METHODS``.
        K: (..., m, n) the matrix the method inverts (K, or K₊ with objective rows last).
        theta: (..., n, m) the FI estimate Θ (method "fi" only).
        modified: FI: True for ``Θ Θᵀ Kᵀ`` (eq. 21), False for ``Θ``.
        dls_delta: DLS maximum damping λ² (units of K squared).
        dls_w0: DLS manipulability threshold on the task rows (units of K to the power task_rows).
        transpose_alpha: Gain α of the transpose law, 1/(s · units of K squared).
        task_rows: Leading rows of K that are the task (DLS's damping reads their manipulability); default all.
        rcond: pinv's relative cut-off (as :func:`fi_core.pinv_control`).

    Raises:
        InvalidParameterError: unknown method, NaN/inf input, Θ missing for "fi", bad rows or gains.
        ShapeError: K not (..., m, n), Θ not (..., n, m).
    """
    K, theta, task_rows = _check(method, K, theta, task_rows)
    Kt = K.swapaxes(-1, -2)
    if method == "fi":
        return theta @ (theta.swapaxes(-1, -2) @ Kt) if modified else theta  # eq. (21) / plain
    if method == "pinv":
        return np.linalg.pinv(K, rcond=rcond)
    if method == "transpose":
        return check_scalar("transpose_alpha", transpose_alpha, low=0.0) * Kt
    delta = check_scalar("dls_delta", dls_delta, low=0.0)
    w0 = check_scalar("dls_w0", dls_w0, low=0.0)
    lam2 = control.dls_damping(control.manipulability(K[..., :task_rows, :]), delta, w0)  # (...)
    m, n = K.shape[-2:]
    # Undamped (lam2 = 0): the least-squares K⁺, as dls_control does (K Kᵀ may be singular there); the
    # damped formula is evaluated with a stand-in damping of 1 there, and not used.
    reg = np.where(lam2 > 0, lam2, 1.0)[..., None, None]
    if m <= n:
        damped = Kt @ np.linalg.inv(K @ Kt + reg * np.eye(m))
    else:  # the equivalent smaller system (Kᵀ K + λ² I)⁻¹ Kᵀ
        damped = np.linalg.inv(Kt @ K + reg * np.eye(n)) @ Kt
    pinv = np.linalg.pinv(K, rcond=rcond)
    return np.where((lam2 > 0)[..., None, None], damped, pinv)


def achieved_map(method: str, K: np.ndarray, theta: np.ndarray | None = None, **options) -> np.ndarray:
    """``A = K M`` (..., m, m): the task velocity ``A v`` that ``method`` produces for a command v.

    Takes the arguments of :func:`method_inverse` (``options``: modified, dls_delta, dls_w0,
    transpose_alpha, task_rows, rcond). For K₊ with objective rows, the task's own map is
    ``A[..., :m, :m]``.
    """
    M = method_inverse(method, K, theta, **options)
    return np.asarray(K, dtype=float) @ M
