"""Velocity and force ellipsoids of a linear map, and the conditioning measures σ_min, κ and w.

For a map A (..., k, l) (the task Jacobian K, or a method's achieved map of :mod:`fi_core.achieved_map`):

* velocity ellipsoid ``{A x : ‖x‖ ≤ 1}``: axes the left singular vectors u_i, semi-axes σ_i (zero-padded to
  k: a direction A cannot reach has a zero semi-axis);
* force ellipsoid, its dual ``{f : ‖Aᵀ f‖ ≤ 1}`` (for A = K the ellipsoid ``fᵀ (K Kᵀ) f ≤ 1`` of the task
  forces one unit of joint torque balances, (K Kᵀ)⁻¹'s ellipsoid): the same axes, semi-axes 1/σ_i (infinite
  along a singular direction: the arm resists any force there; capped by ``cap`` for drawing).

Conditioning of K (..., m, n): ``σ_min``, ``σ_max``, ``κ = σ_max/σ_min`` (inf at a singularity) and
Yoshikawa's ``w = sqrt(det(K Kᵀ)) = Π σ_i`` (0 when m > n).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fi_core.exceptions import ShapeError
from fi_core.validation import check_array, check_choice, check_scalar

KINDS = ("velocity", "force")


class Ellipsoid(NamedTuple):
    """An ellipsoid centred at the origin."""

    axes: np.ndarray
    """(..., k, k) rotation: column i is the unit direction of semi-axis i (right-handed when k = 3)."""
    semi_axes: np.ndarray
    """(..., k) semi-axis lengths, largest velocity semi-axis first (units of A's rows, or their inverse)."""


class Conditioning(NamedTuple):
    """How far K is from a singularity."""

    sigma_min: np.ndarray
    """(...) smallest singular value among min(m, n) (units of K)."""
    sigma_max: np.ndarray
    """(...) largest singular value."""
    kappa: np.ndarray
    """(...) condition number σ_max/σ_min (inf where σ_min = 0)."""
    w: np.ndarray
    """(...) manipulability sqrt(det(K Kᵀ)) (units of K to the power m; 0 when m > n)."""


def _matrix(name: str, A) -> np.ndarray:
    A = check_array(name, A)
    if A.ndim < 2 or A.shape[-1] < 1 or A.shape[-2] < 1:
        raise ShapeError(name, A.shape, "(..., k, l) with k, l >= 1")
    return A


def compute_ellipsoid(A: np.ndarray, kind: str = "velocity", *, cap: float = np.inf) -> Ellipsoid:
    """The velocity (``{A x : ‖x‖ ≤ 1}``) or force (``{f : ‖Aᵀ f‖ ≤ 1}``) ellipsoid of A (module docstring).

    Args:
        A: (..., k, l) map.
        kind: "velocity" or "force".
        cap: Largest force semi-axis returned (1/σ above it, and ∞ at σ = 0, become ``cap``); > 0.

    Raises:
        InvalidParameterError: NaN/inf in A, unknown kind, bad cap.
        ShapeError: A not (..., k, l).
    """
    A = _matrix("A", A)
    check_choice("kind", kind, KINDS)
    cap = check_scalar("cap", cap, low=0.0, low_inclusive=False) if np.isfinite(cap) else np.inf
    U, s, _ = np.linalg.svd(A, full_matrices=True)
    k = A.shape[-2]
    sigma = np.zeros(A.shape[:-2] + (k,))
    sigma[..., : s.shape[-1]] = s
    if k == 3:  # a rotation for the scene: flip the last axis of a reflection (an ellipsoid is symmetric)
        flip = np.linalg.det(U) < 0
        U = U.copy()
        U[..., :, 2] = np.where(flip[..., None], -U[..., :, 2], U[..., :, 2])
    if kind == "velocity":
        return Ellipsoid(U, sigma)
    with np.errstate(divide="ignore"):
        inverse = np.where(sigma > 0, 1.0 / np.where(sigma > 0, sigma, 1.0), np.inf)
    return Ellipsoid(U, np.minimum(inverse, cap))


def compute_conditioning(K: np.ndarray) -> Conditioning:
    """σ_min, σ_max, κ and w of K (..., m, n) (module docstring).

    Raises:
        InvalidParameterError: NaN/inf in K.
        ShapeError: K not (..., m, n).
    """
    K = _matrix("K", K)
    s = np.linalg.svd(K, compute_uv=False)  # (..., min(m, n))
    s_min, s_max = s[..., -1], s[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(s_min > 0, s_max / np.where(s_min > 0, s_min, 1.0), np.inf)
    m, n = K.shape[-2:]
    w = np.prod(s, axis=-1) if m <= n else np.zeros(K.shape[:-2])
    return Conditioning(s_min, s_max, kappa, w)
