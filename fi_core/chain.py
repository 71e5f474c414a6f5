"""Serial kinematic chains: forward kinematics of every link and geometric Jacobians of any point.

Conventions follow URDF: each joint has an origin ``T_parent_joint`` (4x4, the joint frame in the
parent link's frame at q = 0) and a unit ``axis`` expressed in the joint frame; the child link's frame
is ``T_parent_child(q) = T_parent_joint @ motion(axis, q)``. Revolute joints rotate by ``q`` radians
about the axis, prismatic joints translate by ``q`` metres along it, fixed joints never move.

Everything accepts leading batch axes: ``q`` of shape ``(..., n)`` gives link transforms of shape
``(..., L, 4, 4)`` and Jacobians of shape ``(..., 6, n)``. Jacobians are geometric, world-aligned,
linear rows first: ``[v; omega] = J @ q_dot`` for the velocity of the point itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fi_core.batch_kinematics import frame_soa, frames_from_soa, frames_soa, point_kinematics_soa
from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.validation import check_array, check_choice

JOINT_TYPES = ("revolute", "prismatic", "fixed")
# _LEVI_CIVITA[3 j + k, i] = eps_ijk, so that (z outer d).reshape(9) @ it = cross(z, d).
_LEVI_CIVITA = np.zeros((9, 3))
for _i, _j, _k, _sign in ((0, 1, 2, 1), (1, 2, 0, 1), (2, 0, 1, 1), (0, 2, 1, -1), (2, 1, 0, -1), (1, 0, 2, -1)):
    _LEVI_CIVITA[3 * _j + _k, _i] = _sign


_ONE = np.ones(1)


def _is_rigid(T: np.ndarray) -> bool:
    R = T[:3, :3]
    return bool(np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0 and np.allclose(T[3], [0, 0, 0, 1]))


def _rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking the z axis onto the unit ``axis`` (the identity when they coincide)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(axis @ z)
    w = np.cross(z, axis)
    s = float(np.linalg.norm(w))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = w / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Joint:
    """One joint of a serial chain (URDF semantics)."""

    name: str
    """Joint name, unique in the chain."""
    joint_type: str
    """One of ``JOINT_TYPES``: "revolute" (also URDF "continuous"), "prismatic" or "fixed"."""
    parent: str
    """Name of the parent link."""
    child: str
    """Name of the child link."""
    T_parent_joint: np.ndarray = field(default_factory=lambda: np.eye(4))
    """(4, 4) joint origin in the parent link frame, metres."""
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    """(3,) unit axis in the joint frame (ignored for fixed joints)."""
    lower: float = -np.inf
    """Lower position limit, rad or m (``-inf`` when unlimited)."""
    upper: float = np.inf
    """Upper position limit, rad or m (``inf`` when unlimited)."""

    def __post_init__(self) -> None:
        check_choice(f"joint_type of joint {self.name!r}", self.joint_type, JOINT_TYPES)
        T = check_array(f"T_parent_joint of joint {self.name!r}", self.T_parent_joint, (4, 4))
        if T.ndim != 2:
            raise ShapeError(f"T_parent_joint of joint {self.name!r}", T.shape, "(4, 4)")
        if not _is_rigid(T):
            raise InvalidParameterError(
                f"T_parent_joint of joint {self.name!r}", T, "a rigid transform (rotation + translation)"
            )
        axis = check_array(f"axis of joint {self.name!r}", self.axis, (3,))
        norm = float(np.linalg.norm(axis))
        if axis.ndim != 1 or (self.joint_type != "fixed" and norm < 1e-9):
            raise InvalidParameterError(f"axis of joint {self.name!r}", self.axis, "a non-zero 3-vector")
        if self.joint_type != "fixed":
            axis = axis / norm
        for name in ("lower", "upper"):
            try:
                value = float(getattr(self, name))
            except (TypeError, ValueError):
                raise InvalidParameterError(
                    f"{name} limit of joint {self.name!r}", getattr(self, name), "a number"
                ) from None
            if np.isnan(value):
                raise InvalidParameterError(f"{name} limit of joint {self.name!r}", value, "a number (inf for none)")
            object.__setattr__(self, name, value)
        if not (self.lower <= self.upper):
            raise InvalidParameterError(f"limits of joint {self.name!r}", (self.lower, self.upper), "lower <= upper")
        object.__setattr__(self, "T_parent_joint", T)
        object.__setattr__(self, "axis", axis)


class ChainState:
    """Forward kinematics of a chain at one configuration (or a batch of them).

    Link frames are derived from the joint frames on first use, so the hot loop pays only for the
    links it asks for (:meth:`link_frames`). A batch keeps its joint frames batch-last, (n, 4, 3, B): the
    products and the Jacobian then run on contiguous rows of B numbers; ``T_world_joint`` is built from
    them on first use.
    """

    __slots__ = ("_T_world_joint", "_T_world_link", "_chain", "_soa", "q")

    def __init__(self, chain: Chain, q: np.ndarray, T_world_joint: np.ndarray | None, soa: np.ndarray | None = None):
        self._chain = chain
        self.q = q
        """(..., n) joint positions."""
        self._T_world_joint = T_world_joint
        self._soa = soa  # (n, 4, 3, B) for a batch (then T_world_joint is None until asked for)
        self._T_world_link = None

    @property
    def T_world_joint(self) -> np.ndarray:
        """(..., n, 4, 4) frame at each actuated joint's origin, after its motion, whose z axis is the joint
        axis (world coordinates). Its x, y axes are a fixed rotation of the URDF joint frame's."""
        if self._T_world_joint is None:
            self._T_world_joint = frames_from_soa(self._soa, self.q.shape[:-1])
        return self._T_world_joint

    def link_frames(self, links: Sequence[int] | np.ndarray) -> np.ndarray:
        """(..., P, 4, 4) world frames of the given link indices."""
        links = np.asarray(links, dtype=int)
        chain = self._chain
        if self._soa is not None:  # a batch: the very arithmetic of the batched point kinematics
            frames = [frame_soa(self._soa, chain._owner[i], chain._link_offset[i]) for i in links.tolist()]
            soa = np.stack(frames) if frames else np.zeros((0, 4, 3, self._soa.shape[-1]))
            return frames_from_soa(soa, self.q.shape[:-1])
        owner = chain._owner[links]
        if np.all(owner > 0):
            return self.T_world_joint.take(owner - 1, axis=-3) @ chain._link_offset[links]
        ext = np.concatenate(
            (np.broadcast_to(np.eye(4), self.T_world_joint.shape[:-3] + (1, 4, 4)), self.T_world_joint), axis=-3
        )
        return ext.take(owner, axis=-3) @ chain._link_offset[links]

    @property
    def T_world_link(self) -> np.ndarray:
        """(..., L, 4, 4) frame of every link, in ``Chain.link_names`` order."""
        if self._T_world_link is None:
            self._T_world_link = self.link_frames(np.arange(len(self._chain.link_names)))
        return self._T_world_link


class Chain:
    """A serial chain of revolute, prismatic and fixed joints rooted at ``base_link``.

    Fixed joints are folded into constant transforms once, at construction, so the hot loop only
    multiplies one 4x4 per actuated joint.

    Args:
        joints: Joints from the base outwards; each joint's parent must be the previous joint's child.
        T_world_base: (4, 4) pose of the base link in the world frame.
    """

    def __init__(self, joints: Sequence[Joint], T_world_base: np.ndarray | None = None) -> None:
        joints = tuple(joints)
        if not joints:
            raise InvalidParameterError("joints", joints, "at least one joint")
        for j in joints:
            if not isinstance(j, Joint):
                raise InvalidParameterError("joints", j, "fi_core.Joint objects")
        for prev, cur in zip(joints[:-1], joints[1:], strict=True):
            if cur.parent != prev.child:
                raise InvalidParameterError(
                    f"parent of joint {cur.name!r}",
                    cur.parent,
                    f"the previous joint's child link {prev.child!r} (a serial chain)",
                )
        names = [j.name for j in joints]
        if len(set(names)) != len(names):
            raise InvalidParameterError("joint names", names, "unique names")
        T_wb = np.eye(4) if T_world_base is None else check_array("T_world_base", T_world_base, (4, 4))
        if T_wb.shape != (4, 4) or not _is_rigid(T_wb):
            raise InvalidParameterError("T_world_base", T_world_base, "a rigid transform (rotation + translation)")
        self.joints = joints
        self.T_world_base = T_wb
        self.base_link = joints[0].parent
        self.link_names: tuple[str, ...] = (self.base_link, *(j.child for j in joints))
        actuated = [i for i, j in enumerate(joints) if j.joint_type != "fixed"]
        if not actuated:
            raise InvalidParameterError("joints", names, "at least one revolute or prismatic joint")
        self.actuated_joint_names: tuple[str, ...] = tuple(joints[i].name for i in actuated)
        self.n_dof = len(actuated)
        self.lower = np.array([joints[i].lower for i in actuated])
        self.upper = np.array([joints[i].upper for i in actuated])

        # Precomputation. Each actuated joint k gets a frame J_k at its origin whose z axis is its axis
        # (J_k = joint frame @ A_k with A_k rotating z onto the axis), so its motion is a rotation about
        # (or a translation along) z and its world axis is a column of its frame. Fixed joints fold into
        # constants: O[k] maps J_{k-1} after its motion (the world for k = 0) to J_k at q = 0; C[l] maps
        # the moved J of the last actuated joint at or before link l (the world if none) to link l;
        # owner[l] is that joint's index + 1 (0 = before any actuated joint).
        origins, owner, link_offsets = [], [0], [T_wb.copy()]
        acc = T_wb.copy()
        k = 0
        for j in joints:
            if j.joint_type == "fixed":
                acc = acc @ j.T_parent_joint
            else:
                A = np.eye(4)
                A[:3, :3] = _rotation_z_to(j.axis)
                origins.append(acc @ j.T_parent_joint @ A)
                acc = np.eye(4)
                acc[:3, :3] = A[:3, :3].T
                k += 1
            owner.append(k)
            link_offsets.append(acc.copy())
        O_all = np.array(origins)  # (n, 4, 4)
        self._O_T = np.ascontiguousarray(O_all.transpose(0, 2, 1))  # (n, 4, 4): O_k^T, for the batch products
        self._O_first = O_all[0, :3, :].T[:, :, None]  # (4, 3, 1): the first joint's frame at q = 0, batch last
        self._owner = np.array(owner)  # (L,)
        self._link_offset = np.array(link_offsets)  # (L, 4, 4)
        revolute = np.array([joints[i].joint_type == "revolute" for i in actuated], dtype=float)
        self._revolute = revolute  # (n,)
        self._is_revolute = tuple(bool(r) for r in revolute)  # the same as Python bools, for the batch loop
        self._prismatic = 1.0 - revolute
        self._has_prismatic = bool(np.any(self._prismatic))
        self._build_basis(O_all, revolute)
        self._freeze()

    def _build_basis(self, O_all: np.ndarray, revolute: np.ndarray) -> None:
        """The single-robot forward kinematics' constants, from the joint frames at q = 0 (n, 4, 4)."""
        # local_k(q) = O_k @ Rz(q) = O_k + sin(q) O_k Z1 + (1 - cos(q)) O_k Z2 for revolute joints
        # (Rodrigues with Z1 = [z]x, Z2 = [z]x^2), O_k + q O_k Tz for prismatic: no product at run time.
        Z1 = np.zeros((4, 4))
        Z1[0, 1], Z1[1, 0] = -1.0, 1.0
        Z2 = Z1 @ Z1
        Tz = np.zeros((4, 4))
        Tz[2, 3] = 1.0
        r = revolute[:, None, None]
        n = len(revolute)
        O_sin, O_cos, O_lin = (O_all @ Z1) * r, (O_all @ Z2) * r, (O_all @ Tz) * (1.0 - r)
        basis = np.zeros((3 * n, n, 16))
        for k in range(n):
            basis[k, k], basis[n + k, k], basis[2 * n + k, k] = O_sin[k].ravel(), -O_cos[k].ravel(), O_lin[k].ravel()
        rows = 3 * n if self._has_prismatic else 2 * n
        # (2n + 1 or 3n + 1, 16 n) over [sin q, cos q, (q,) 1]: the last row is the constant O_k + O_k Z2.
        self._basis1 = np.vstack((basis[:rows].reshape(rows, 16 * n), (O_all + O_cos).reshape(1, 16 * n)))
        # [q, q + pi/2, pi/2] = q @ _select + _shift, whose sine is [sin q, cos q, 1] (revolute chains).
        self._select = np.hstack((np.eye(n), np.eye(n), np.zeros((n, 1))))
        self._shift = np.concatenate((np.zeros(n), np.full(n + 1, np.pi / 2)))

    def _freeze(self) -> None:
        """Make every array of the chain read-only: one chain may serve many simulations (and an app's
        sessions); a write into one of them would change them all, so it raises instead."""
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    # ------------------------------------------------------------------ lookup
    def link_index(self, link: str | int) -> int:
        """Index of ``link`` in ``link_names``; raises naming the valid links."""
        if isinstance(link, (int, np.integer)):
            if not 0 <= int(link) < len(self.link_names):
                raise InvalidParameterError("link", link, f"an index in [0, {len(self.link_names) - 1}]")
            return int(link)
        try:
            return self.link_names.index(link)
        except ValueError:
            raise InvalidParameterError("link", link, "one of " + ", ".join(self.link_names)) from None

    def ancestor_mask(self, link: str | int) -> np.ndarray:
        """(n,) boolean: which actuated joints move ``link``."""
        owner = self._owner[self.link_index(link)]
        return np.arange(self.n_dof) < owner

    # ------------------------------------------------------------------ kinematics
    def forward(self, q: np.ndarray) -> ChainState:
        """Forward kinematics.

        Args:
            q: (..., n) joint positions (rad for revolute, m for prismatic). Not validated here (hot
                loop); use :meth:`check_q` on user input.

        Returns:
            The moved frame of every actuated joint and of every link, in world coordinates.
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            return ChainState(self, q, self._joint_frames(q))
        return ChainState(self, q, None, frames_soa(self, q.reshape(-1, self.n_dof)))

    def _joint_frames(self, q: np.ndarray) -> np.ndarray:
        """(n, 4, 4) moved frames of the actuated joints, for one float configuration q (n,)."""
        n = self.n_dof
        # All local transforms in one product: local_k = O_k + sin(q_k) O_k Z1 + (1 - cos(q_k)) O_k Z2
        # (+ q_k O_k Tz for prismatic joints), written as a linear map of [sin q, cos q (, q)].
        # [sin q, cos q, (q,) 1]: the trailing 1 picks the constant row of _basis1 (one call fewer).
        if self._has_prismatic:
            x = np.concatenate((np.sin(q), np.cos(q), q, _ONE))
        else:  # the same vector from one sine: cos q = sin(q + pi/2), and sin(pi/2) = 1 exactly
            x = np.sin(q.dot(self._select) + self._shift)
        # Cumulative products T_k = local_0 ... local_k: n - 1 ndarray.dot calls on 4 x 4 matrices are
        # cheaper than a log2(n) parallel scan of stacked products (call overhead dominates).
        L = x.dot(self._basis1).reshape(n, 4, 4)
        T = L[0]
        frames = [T]
        for k in range(1, n):
            T = T.dot(L[k])
            frames.append(T)
        return np.array(frames)

    def point_kinematics(
        self, state: ChainState, link: int, point: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pose and Jacobian rows of one point fixed on one link: the hot loop's lean path.

        Args:
            state: Output of :meth:`forward`.
            link: Link index (see :meth:`link_index`).
            point: (3,) point in the link frame, m; None for the link origin.

        Returns:
            ``(p, R, J_lin, J_ang)``: (..., 3) world position, (..., 3, 3) link orientation ``R_world_link``,
            and the (..., 3, n) linear and angular Jacobian rows (world-aligned).
        """
        owner = self._owner[link]
        if state._soa is None:  # one robot: plain indexing and ndarray.dot (much less overhead than @)
            Tj = state.T_world_joint
            offset = self._point_offset(link, point)
            T = Tj[owner - 1].dot(offset) if owner else offset
            R, p = T[:3, :3], T[:3, 3]
            z = Tj[:, :3, 2]  # (n, 3) world joint axes: the z columns of the joint frames
            d = p - Tj[:, :3, 3]  # (n, 3) joint origin -> point
            # cross(z, d) = eps_ijk z_j d_k as one product with the Levi-Civita tensor (np.cross is slower).
            lin = (z[:, :, None] * d[:, None, :]).reshape(-1, 9).dot(_LEVI_CIVITA)  # (n, 3)
            ang = z
            if self._has_prismatic:
                lin = lin * self._revolute[:, None] + z * self._prismatic[:, None]
                ang = z * self._revolute[:, None]
            if owner < self.n_dof:  # joints after the link do not move it
                mask = (np.arange(self.n_dof) < owner).astype(float)[:, None]
                lin, ang = lin * mask, ang * mask
            return p, R, lin.T, ang.T
        p, R, J = point_kinematics_soa(self, state._soa, int(owner), self._point_offset(link, point))
        lead = state.q.shape[:-1]
        J = J.reshape(lead + J.shape[1:])
        return p.reshape(lead + (3,)), R.reshape(lead + (3, 3)), J[..., :3, :], J[..., 3:, :]

    def _point_offset(self, link: int, point: np.ndarray | None) -> np.ndarray:
        """(4, 4) ``C_link @ Trans(point)``: the frame at the point, with the link's orientation, in the
        moved frame of the link's owner joint."""
        offset = self._link_offset[link]
        if point is None or not np.any(point):
            return offset
        out = offset.copy()
        out[:3, 3] = offset[:3, :3] @ point + offset[:3, 3]
        return out

    def check_q(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Validate a configuration (finite, trailing size ``n``) and return a float copy."""
        if type(q) is np.ndarray and q.dtype == np.float64 and q.ndim and q.shape[-1] == self.n_dof:
            # The common case, cheaply; anything else gets the full check, which names the problem.
            if all(map(math.isfinite, q.tolist())) if q.ndim == 1 else np.isfinite(q).all():
                return q.copy()
        return check_array(name, q, (self.n_dof,))

    def point_jacobians(
        self, state: ChainState, links: Sequence[int], points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """World positions and geometric Jacobians of points fixed on links.

        Args:
            state: Output of :meth:`forward`.
            links: (P,) link indices (see :meth:`link_index`).
            points: (P, 3) point coordinates in their link's frame, metres.

        Returns:
            ``(p_world, J)``: (..., P, 3) positions and (..., P, 6, n) Jacobians, linear rows first.
        """
        links = np.asarray(links, dtype=int)
        return self.point_jacobians_from_frames(state, state.link_frames(links), links, points)

    def point_jacobians_from_frames(
        self, state: ChainState, T: np.ndarray, links: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`point_jacobians` when the (..., P, 4, 4) link frames ``T`` are already at hand."""
        points = np.asarray(points, dtype=float)
        if points.ndim == 2 and not points.any():
            p = T[..., :3, 3]  # (..., P, 3): the link origins (the common case, no product needed)
        else:
            p = (T[..., :3, :3] @ points[..., None])[..., 0] + T[..., :3, 3]
        Tj = state.T_world_joint
        z = Tj[..., None, :, :3, 2]  # (..., 1, n, 3) world joint axes: the z columns of the J frames
        d = p[..., :, None, :] - Tj[..., None, :, :3, 3]  # (..., P, n, 3) joint origin -> point
        # cross(z, d) = eps_ijk z_j d_k as one product with the Levi-Civita tensor (np.cross is far slower).
        outer = (z[..., :, None] * d[..., None, :]).reshape(d.shape[:-1] + (9,))
        lin = outer @ _LEVI_CIVITA  # (..., P, n, 3)
        ang = z
        if self._has_prismatic:
            lin = lin * self._revolute[:, None] + z * self._prismatic[:, None]
            ang = z * self._revolute[:, None]
        ang = np.broadcast_to(ang, lin.shape)
        owner = self._owner[links]
        if np.any(owner < self.n_dof):  # zero the columns of joints that do not move the point
            mask = (np.arange(self.n_dof)[None, :] < owner[:, None]).astype(float)[..., None]  # (P, n, 1)
            lin, ang = lin * mask, ang * mask
        J = np.concatenate((lin, ang), axis=-1)  # (..., P, n, 6)
        return p, J.swapaxes(-1, -2)

    def jacobian(self, q: np.ndarray, link: str | int, point: np.ndarray | None = None) -> np.ndarray:
        """(..., 6, n) geometric Jacobian of ``point`` (link frame, m; default its origin) on ``link``."""
        pt = None if point is None else check_array("point", point, (3,))
        if pt is not None and pt.shape != (3,):
            raise ShapeError("point", pt.shape, "(3,)")
        _, _, J_lin, J_ang = self.point_kinematics(self.forward(self.check_q(q)), self.link_index(link), pt)
        return np.concatenate((J_lin, J_ang), axis=-2)

    def link_transform(self, q: np.ndarray, link: str | int) -> np.ndarray:
        """(..., 4, 4) pose ``T_world_link`` of one link."""
        return self.forward(self.check_q(q)).link_frames([self.link_index(link)])[..., 0, :, :]

    def scaled(self, factor: float) -> Chain:
        """A copy with every length multiplied by ``factor`` (e.g. 100 for the paper's centimetres)."""
        joints = []
        for j in self.joints:
            T = j.T_parent_joint.copy()
            T[:3, 3] *= factor
            scale = factor if j.joint_type == "prismatic" else 1.0
            joints.append(Joint(j.name, j.joint_type, j.parent, j.child, T, j.axis, j.lower * scale, j.upper * scale))
        T_wb = self.T_world_base.copy()
        T_wb[:3, 3] *= factor
        return Chain(joints, T_wb)
