"""Forward kinematics + pose + geometric Jacobian of one point fixed on one link, fused: the hot loop's path.

:class:`PointKinematics` holds, once per (chain, link, point), the constants of one controlled point. One
call runs the chain's own forward kinematics (:meth:`Chain.forward`'s arithmetic, so that poses agree to
the bit with :meth:`Chain.point_kinematics`, and a simulation started on its own pose sees a zero error).
One robot gets the whole (6, n) Jacobian from one product: column k, ``[z_k x (p - o_k); z_k]``, is linear
in the outer product of the joint axis z_k with ``[o_k - p, 1]``. A batch runs batch last
(``fi_core.batch_kinematics``): the cross products are written out on contiguous rows of B.

Everything accepts leading batch axes: q (n,), (B, n) or (..., n).
"""

from __future__ import annotations

import numpy as np

from fi_core.batch_kinematics import frames_soa, point_kinematics_soa
from fi_core.chain import Chain, ChainState
from fi_core.exceptions import InvalidParameterError

_MASK4 = np.array([1.0, 1.0, 1.0, 0.0])  # [p, 1] -> [p, 0]


class PointKinematics:
    """Pose and geometric Jacobian of one controlled point, with the chain's constants folded in.

    Args:
        chain: The chain.
        link: Link index of the controlled point (see :meth:`Chain.link_index`); at least one actuated
            joint must move it.
        point: (3,) point in that link's frame, m.

    Raises:
        InvalidParameterError: no actuated joint moves the link.
    """

    def __init__(self, chain: Chain, link: int, point: np.ndarray) -> None:
        owner = int(chain._owner[link])
        if owner == 0:
            raise InvalidParameterError("link", link, "a link moved by at least one actuated joint")
        n = chain.n_dof
        self.chain, self.link, self.owner, self.n = chain, link, owner, n
        self._point = np.array(point, dtype=float) if np.any(point) else None
        self._point_offset = chain._point_offset(link, self._point)  # (4, 4) owner's moved frame -> point
        self._prismatic = chain._has_prismatic
        # W maps vec(z [o - p, 1]^T) (12, index 4 j + k) to [J_lin; J_ang] per column: J_lin_i = sum eps_ijl
        # z_j (p - o)_k = -sum eps_ijk z_j (o - p)_k, J_ang_i = z_i (times 1); prismatic: J_lin = z, J_ang = 0.
        W_rev, W_pris = np.zeros((12, 6)), np.zeros((12, 6))
        for i, j, k, sign in ((0, 1, 2, 1), (1, 2, 0, 1), (2, 0, 1, 1), (0, 2, 1, -1), (2, 1, 0, -1), (1, 0, 2, -1)):
            W_rev[4 * j + k, i] = -sign
        for i in range(3):
            W_rev[4 * i + 3, 3 + i] = 1.0
            W_pris[4 * i + 3, i] = 1.0
        self._W_T = np.ascontiguousarray(W_rev.T)  # (6, 12)
        # Prismatic joints: a W per column, blending the two kinds, (n, 12, 6).
        rev, pris = chain._revolute[:, None, None], chain._prismatic[:, None, None]
        self._W_joint = rev * W_rev + pris * W_pris if self._prismatic else None
        # Columns of joints after the owner do not move the point.
        self._mask = None if owner == n else (np.arange(n) < owner).astype(float)

    def __call__(self, q: np.ndarray, rows: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray, ChainState]:
        """Kinematics at q.

        Args:
            q: (n,) or (B, n) joint positions (rad or m), unvalidated (hot loop).
            rows: 6, or 3 for the linear rows of J only (a batch's position task; one robot always gets 6).

        Returns:
            ``(p, R, J, state)``: (..., 3) world position of the point, (..., 3, 3) ``R_world_link``,
            the (..., 6, n) geometric Jacobian (world-aligned, linear rows first; (B, 3, n) with rows=3), the
            :class:`ChainState` (joint frames) for other points (the obstacle's control points).
        """
        owner = self.owner
        if q.ndim != 1:
            soa = frames_soa(self.chain, q if q.ndim == 2 else q.reshape(-1, self.n))
            p, R, J = point_kinematics_soa(self.chain, soa, owner, self._point_offset, rows)
            if q.ndim != 2:
                lead = q.shape[:-1]
                p, R, J = p.reshape(lead + (3,)), R.reshape(lead + (3, 3)), J.reshape(lead + J.shape[1:])
            return p, R, J, ChainState(self.chain, q, None, soa)
        p, R, J, Tj = self.single(q)
        return p, R, J, ChainState(self.chain, q, Tj)

    def single(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`__call__` for one robot, q (n,), with the (n, 4, 4) joint frames in place of the state."""
        Tj = self.chain._joint_frames(q)  # (n, 4, 4), the very arithmetic of Chain.forward
        T_pt = Tj[self.owner - 1].dot(self._point_offset)  # the point's frame (the link's orientation)
        # Column k of J is [z_k x (p - o_k); z_k] (revolute): both are linear in the entries of the outer
        # product z_k [o_k - p, 1]^T (3 x 4), so one product with the constant W gives all of J, laid out
        # (6, n) and C-contiguous (the products that follow are then the cheapest).
        p4 = T_pt[:, 3]
        z = Tj[:, :3, 2]  # (n, 3) world joint axes
        d1 = Tj[:, :, 3] - p4 * _MASK4  # (n, 4): [o_k - p, 1]
        outer = (z[:, :, None] * d1[:, None, :]).reshape(-1, 12)
        if self._W_joint is not None:  # prismatic joints: a W per column, (n, 1, 12) @ (n, 12, 6)
            J = (outer[:, None, :] @ self._W_joint)[:, 0, :].T
        else:
            J = self._W_T.dot(outer.T)  # (6, n)
        if self._mask is not None:
            J = J * self._mask
        return p4[:3], T_pt[:3, :3], J, Tj
