"""Kinematics of a batch of robots, batch last: the layout in which NumPy's element-wise work is cheapest.

The joint frames of B robots are kept as ``F[k, j, i, b]``, entry (i, j) of robot b's 4 x 4 frame of
actuated joint k (the constant last row left out), shape (n, 4, 3, B). Each column j of a frame is then a
contiguous (3, B) block: the product with a constant matrix is one BLAS call over the whole batch, and
the joint motion, the Jacobian's cross products and the quaternion rows run on contiguous rows of B.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fi_core.chain import Chain


def _cos_sin(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos q, sin q) from one tangent of the half angle: t = tan(q / 2), cos q = (1 - t^2) / (1 + t^2),
    sin q = 2 t / (1 + t^2) (NumPy's tan is vectorised, its sin and cos are several times slower; the
    results agree with them to a few ulps, also at q = pi where t is huge but finite)."""
    t = np.tan(0.5 * q)
    t2 = t * t
    inv = np.reciprocal(t2 + 1.0)
    np.subtract(1.0, t2, out=t2)
    t2 *= inv
    t *= inv
    t += t
    return t2, t


def frames_from_soa(soa: np.ndarray, lead: tuple[int, ...]) -> np.ndarray:
    """(*lead, P, 4, 4) frames from their batch-last columns (P, 4, 3, B)."""
    T = np.zeros((soa.shape[-1], soa.shape[0], 4, 4))
    T[..., :3, :] = soa.transpose(3, 0, 2, 1)
    T[..., 3, 3] = 1.0
    return T.reshape(lead + T.shape[1:])


def frame_soa(soa: np.ndarray, owner: int, offset: np.ndarray) -> np.ndarray:
    """(4, 3, B) columns of ``T_owner @ offset`` for a batch-last stack of joint frames (n, 4, 3, B).

    ``owner`` is the joint index + 1 (0: the constant ``offset`` itself, before any actuated joint).
    """
    B = soa.shape[-1]
    if owner == 0:
        return np.broadcast_to(offset[:3, :].T[:, :, None], (4, 3, B)).copy()
    # Column j of T @ C is sum_l C[l, j] column l of T: one product C^T @ (4, 3 B).
    return offset.T.dot(soa[owner - 1].reshape(4, 3 * B)).reshape(4, 3, B)


def point_kinematics_soa(
    chain: Chain, soa: np.ndarray, owner: int, offset: np.ndarray, rows: int = 6
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose and Jacobian of one point over a batch, from the batch-last joint frames (n, 4, 3, B).

    Args:
        chain: The chain.
        soa: Output of :func:`frames_soa`.
        owner: Index + 1 of the last actuated joint that moves the point (0: none).
        offset: (4, 4) frame of the point (with its link's orientation) in that joint's moved frame.
        rows: 6 for the whole Jacobian, 3 for its linear rows only (a position task needs no more).

    Returns:
        ``(p, R, J)``: (B, 3) world positions, (B, 3, 3) ``R_world_link`` (both views of batch-last arrays)
        and the (B, rows, n) geometric Jacobians (world-aligned, linear rows first; C-contiguous for rows=6, a
        view of (3, n, B) memory for rows=3).
    """
    T = frame_soa(soa, owner, offset)  # (4, 3, B)
    p = T[3]  # (3, B)
    n, B = chain.n_dof, soa.shape[-1]
    # Column k: [z_k x (p - o_k); z_k] (revolute), [z_k; 0] (prismatic); zero past the owner. Written out on
    # (k, B) rows, then transposed once to the (B, 6, n) layout of the batched products that follow.
    pris = np.flatnonzero(chain._prismatic[:owner]) if chain._has_prismatic else None
    Js = np.zeros((rows, n, B)) if owner < n or pris is not None else np.empty((rows, n, B))
    z = soa[:owner, 2]  # (owner, 3, B) world joint axes
    d = p - soa[:owner, 3]  # (owner, 3, B) joint origin -> point
    zx, zy, zz = z[:, 0], z[:, 1], z[:, 2]
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    lin = Js[:3, :owner]
    np.multiply(zy, dz, out=lin[0])
    lin[0] -= zz * dy
    np.multiply(zz, dx, out=lin[1])
    lin[1] -= zx * dz
    np.multiply(zx, dy, out=lin[2])
    lin[2] -= zy * dx
    if rows == 6:
        Js[3:, :owner] = z.transpose(1, 0, 2)
    if pris is not None:  # prismatic columns: [z; 0]
        Js[:3, pris] = z[pris].transpose(1, 0, 2)
        Js[3:, pris] = 0.0
    # A position task's (B, 3, n) stays a view of the batch-last rows: its exact FI step runs element-last
    # (exact_step._exact_last), and so do the modified law's einsums; the pose task's products want C order.
    J = Js.transpose(2, 0, 1)
    return p.T, T[:3].transpose(2, 1, 0), (J if rows == 3 else np.ascontiguousarray(J))


def frames_soa(chain: Chain, q: np.ndarray) -> np.ndarray:
    """(n, 4, 3, B) moved joint frames of a batch q (B, n), batch last: ``F[k, j, i, b]`` is entry
    (i, j) of robot b's 4 x 4 frame of joint k (its constant last row left out).

    A batch: the flops dominate. T_k = (T_{k-1} O_k) Rz(q_k): the product with the constant O_k is one
    BLAS call over the whole batch, and the joint motion mixes only columns 0 and 1 (a rotation about
    z; a prismatic joint moves column 3 along column 2), element-wise on contiguous blocks of 3 B.
    """
    n, B = chain.n_dof, q.shape[0]
    qT = np.ascontiguousarray(q.T)  # (n, B)
    c, s = _cos_sin(qT)
    F = np.empty((n, 4, 3, B))
    F[0] = chain._O_first
    flat = F.reshape(n, 4, 3 * B)
    for k in range(n):
        if k:
            chain._O_T[k].dot(flat[k - 1], out=flat[k])  # columns of T_{k-1} O_k: O_k^T @ (4, 3 B)
        M = F[k]
        if chain._is_revolute[k]:
            col0, col1 = M[0], M[1]
            t = col0 * s[k]
            col0 *= c[k]
            col0 += col1 * s[k]  # c x + s y
            col1 *= c[k]
            col1 -= t  # -s x + c y
        else:
            M[3] += M[2] * qT[k]
    return F
