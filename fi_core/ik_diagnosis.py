"""Why an IK search stalled, from what the method was inverting: the filtered directions at the final q.

With the SVD ``K₊ = U Σ Vᵀ`` of the matrix the method inverts (the task rows, plus the joint-limit row
when limits are given), direction u_i is *filtered* when the method inverts less than
``FILTERED_FRACTION`` of it: for the FI the modified law's fraction ``‖Θᵀ Kᵀ u_i‖²`` (eq. 21; see
``fi_core.filter_analysis``), for DLS ``σ²/(σ² + λ²)``, for pinv 0 only where it drops σ. A stall whose
remaining error lies mostly (``ALONG_FILTERED``) in the filtered directions is the arm at a singular
configuration where the error points where it cannot move: the edge of the workspace, or a singular
stationary point of the residual. Everything here runs on a batch (b, ...) and only when a search stalls
or a solve ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fi_core.filter_analysis import _baselines, _fi_fractions, dls_damping_of
from fi_core.ik_gains import IKGains

FILTERED_FRACTION = 0.5
"""A direction is filtered when the method inverts less than this fraction of it."""
ALONG_FILTERED = 0.5
"""A stall is "along filtered directions" when at least this fraction of ‖e‖² lies in them."""
PINV_RCOND = 1e-15
"""pinv's relative cut-off (as :func:`fi_core.pinv_control`)."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Diagnosis:
    """The filtered directions of b solver states."""

    sigma_min: np.ndarray
    """(b,) smallest singular value of the task rows K."""
    filtered_directions: np.ndarray | None
    """(b, m, m) unit task-space directions that are filtered, weakest first, zero rows padding."""
    along_filtered: np.ndarray
    """(b,) fraction of ‖e₊‖² in the filtered directions of K₊."""
    joint_direction: np.ndarray
    """(b, n) unit joint-space direction v of the task rows' smallest σ (``K v = σ_min u``): the move the
    first-order model sees as flat, which a search stalled at a singular configuration is kicked along."""


def diagnose(
    K: np.ndarray,
    theta: np.ndarray | None,
    e: np.ndarray,
    m: int,
    method: str,
    gains: IKGains,
    with_directions: bool = False,
) -> Diagnosis:
    """The filtered directions of b states (module docstring).

    Args:
        K: (b, m_e, n) the inverted matrix K₊: m task rows first, then the joint-limit row if any.
        theta: (b, n, m_e) the FI estimate Θ₊ (``method="fi"``), else unused.
        e: (b, m_e) the command the step inverts (errors times Λ dt).
        m: Task rows of K.
        method: "fi", "dls" or "pinv".
        gains: The solve's gains (DLS damping).
        with_directions: Also the filtered task-space directions (else ``filtered_directions`` is None).
    """
    U, s, Vh = np.linalg.svd(K, full_matrices=True)
    m_e = K.shape[-2]
    sigma = np.zeros(K.shape[:-2] + (m_e,))
    sigma[..., : s.shape[-1]] = s
    if method == "fi":
        _, fraction, _ = _fi_fractions(K, theta, U, modified=True)
    else:
        lam2 = dls_damping_of(K[..., :m, :], gains.dls_delta, gains.dls_w0)
        dls_fraction, _, pinv_fraction, _ = _baselines(sigma, lam2, PINV_RCOND)
        fraction = dls_fraction if method == "dls" else pinv_fraction
    filtered = fraction < FILTERED_FRACTION  # (b, m_e)
    weight = np.einsum("bij,bi->bj", U, e) ** 2  # (u_i^T e)^2
    total = np.sum(e * e, axis=-1)
    along = np.where(total > 0.0, np.sum(weight * filtered, axis=-1) / np.where(total > 0.0, total, 1.0), 0.0)
    if m_e != m:  # the limit row is in K: sigma_min and v of the task rows alone
        _, s, Vh = np.linalg.svd(K[:, :m, :])
    k = s.shape[-1]
    sigma_min = s[:, -1] if m <= K.shape[-1] else np.zeros(len(K))
    directions = None
    if with_directions:
        # Task-space directions: the task rows of the filtered u_i that lie mostly in them (a direction along
        # the limit row is not one the task lacks), normalised, weakest (largest index) first.
        task_part = U[:, :m, :]  # (b, m, m_e)
        share = np.sum(task_part**2, axis=1)
        keep = filtered & (share >= 0.5)
        directions = np.zeros(K.shape[:-2] + (m, m))
        for b, i in zip(*np.nonzero(keep[:, ::-1]), strict=True):
            col = m_e - 1 - i
            row = int(np.count_nonzero(np.any(directions[b] != 0.0, axis=1)))
            if row < m:
                directions[b, row] = task_part[b, :, col] / np.sqrt(share[b, col])
    return Diagnosis(sigma_min, directions, along, Vh[:, k - 1, :])
