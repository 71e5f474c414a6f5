"""The singularity atlas: σ_min and w of the task Jacobian over a slice of two joints, in one batched call.

Two joints (x and y) sweep a grid over their limits (at most ±π), the other joints stay at a given
configuration. Every cell's configuration goes through one batched forward kinematics and one batched SVD
(:func:`compute_atlas`). The cells that lie on a singular curve (``Atlas.singular``) are those where σ_min
has a V-shaped minimum along x or along y whose zero lies within about half a cell: with the neighbours a,
c and the cell b, ``b ≤ a``, ``b ≤ c`` and ``b ≤ 0.55 max(a − b, c − b)`` (``HALF_CELL``). A singular value
that crosses zero transversally is |slope · distance| near its zero set, so the test marks the cell nearest the curve; a
valley whose bottom stays above zero (a near-singular region) is parabolic there and is not marked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fi_core.chain import Chain
from fi_core.ellipsoid import compute_conditioning
from fi_core.exceptions import InvalidParameterError
from fi_core.task import TASKS
from fi_core.validation import check_choice

MAX_CELLS = 512
"""Most cells along one axis."""
HALF_CELL = 0.55
"""A V-shaped minimum is marked when its zero lies within this many cells of the cell: a little over half,
so that a zero exactly half-way between two cells (a symmetric grid over ±π has one at 0) marks both,
whatever the rounding."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Atlas:
    """σ_min and w over a grid of two joints; row iy, column ix is ``(y[iy], x[ix])``."""

    joints: tuple[int, int]
    """0-based indices of the actuated joints along x and y."""
    x: np.ndarray
    """(nx,) values of joint x, rad (m for a prismatic joint)."""
    y: np.ndarray
    """(ny,) values of joint y."""
    q: np.ndarray
    """(n,) configuration of the other joints (its x and y entries are not used)."""
    sigma_min: np.ndarray
    """(ny, nx) smallest singular value of the task Jacobian (m/rad on position rows)."""
    w: np.ndarray
    """(ny, nx) manipulability sqrt(det(K Kᵀ)) (m³ for a 3-D position task; 0 when m > n)."""
    singular: np.ndarray
    """(ny, nx) bool: the cell lies on a singular curve (module docstring)."""
    task: str
    """"position" or "pose"."""

    def cell_of(self, qx: float, qy: float) -> tuple[int, int]:
        """(iy, ix) of the cell nearest to joint values (qx, qy), clipped to the grid."""
        ix = int(np.argmin(np.abs(self.x - qx)))
        iy = int(np.argmin(np.abs(self.y - qy)))
        return iy, ix

    def configuration(self, iy: int, ix: int) -> np.ndarray:
        """(n,) the configuration of cell (iy, ix)."""
        q = self.q.copy()
        q[self.joints[0]], q[self.joints[1]] = self.x[ix], self.y[iy]
        return q


def joint_range(chain: Chain, joint: int) -> tuple[float, float]:
    """The range a joint sweeps: its limits, clipped to [-π, π] for a revolute joint (a full turn at most)."""
    lo, hi = float(chain.lower[joint]), float(chain.upper[joint])
    if chain._is_revolute[joint]:
        lo, hi = max(lo, -math.pi), min(hi, math.pi)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InvalidParameterError(f"range of joint {joint + 1}", (lo, hi), "finite limits lower < upper")
    return lo, hi


def _check_joints(chain: Chain, joints) -> tuple[int, int]:
    n = chain.n_dof
    try:
        jx, jy = (int(j) for j in joints)
        ok = all(not isinstance(j, bool) and float(j).is_integer() for j in joints)
    except (TypeError, ValueError):
        ok = False
    if not ok or not (0 <= jx < n and 0 <= jy < n) or jx == jy:
        raise InvalidParameterError("atlas joints", joints, f"two different joint indices in [0, {n - 1}]")
    return jx, jy


def _check_shape(shape) -> tuple[int, int]:
    try:
        nx, ny = (int(s) for s in shape)
        ok = all(not isinstance(s, bool) and float(s).is_integer() for s in shape)
    except (TypeError, ValueError):
        ok = False
    if not ok or not (2 <= nx <= MAX_CELLS and 2 <= ny <= MAX_CELLS):
        raise InvalidParameterError("atlas grid", shape, f"(nx, ny), each an integer in [2, {MAX_CELLS}]")
    return nx, ny


def compute_atlas(
    chain: Chain,
    q: np.ndarray,
    joints: tuple[int, int],
    shape: tuple[int, int] = (128, 128),
    *,
    link: int | str,
    point: np.ndarray | None = None,
    task: str = "pose",
    position_axes: tuple[int, ...] = (0, 1, 2),
    active: np.ndarray | None = None,
) -> Atlas:
    """σ_min and w of the task Jacobian over a grid of two joints (module docstring).

    Args:
        chain: The chain (lengths in metres for SI σ and w).
        q: (n,) configuration of the other joints.
        joints: 0-based indices (x, y) of the two joints swept, each over :func:`joint_range`.
        shape: (nx, ny) cells, each in [2, MAX_CELLS].
        link: Link carrying the controlled point (name or index).
        point: (3,) the point in that link's frame, m (default its origin).
        task: "pose" (6 rows) or "position" (the rows ``position_axes``).
        position_axes: World axes of the position task.
        active: (n,) bool, the joints that move (others locked: their columns are dropped); default all.

    Raises:
        InvalidParameterError: bad joints, grid, task, configuration, axes or mask.
    """
    jx, jy = _check_joints(chain, joints)
    nx, ny = _check_shape(shape)
    check_choice("task", task, TASKS)
    q = chain.check_q(q)
    if q.ndim != 1:
        raise InvalidParameterError("q", q.shape, f"one configuration of {chain.n_dof} joints")
    axes = tuple(position_axes)
    if task == "position" and (not axes or any(a not in (0, 1, 2) for a in axes) or len(set(axes)) != len(axes)):
        raise InvalidParameterError("position_axes", position_axes, "distinct world axes among 0, 1, 2")
    columns = np.ones(chain.n_dof, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    if columns.shape != (chain.n_dof,) or not columns.any():
        raise InvalidParameterError("active", active, f"{chain.n_dof} booleans, at least one True")
    x = np.linspace(*joint_range(chain, jx), nx)
    y = np.linspace(*joint_range(chain, jy), ny)
    Q = np.tile(q, (ny * nx, 1))
    Q[:, jx] = np.tile(x, ny)
    Q[:, jy] = np.repeat(y, nx)
    state = chain.forward(Q)  # one batch: every cell at once
    _, _, J_lin, J_ang = chain.point_kinematics(state, chain.link_index(link), point)
    K = np.concatenate((J_lin, J_ang), axis=-2) if task == "pose" else J_lin[:, list(axes), :]
    measures = compute_conditioning(K[:, :, columns])
    sigma_min = measures.sigma_min.reshape(ny, nx)
    w = measures.w.reshape(ny, nx)
    return Atlas((jx, jy), x, y, q, sigma_min, w, singular_cells(sigma_min), task)


def singular_cells(sigma_min: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: cells where σ_min (ny, nx) has a V-shaped minimum reaching zero within half a cell."""
    s = np.asarray(sigma_min, dtype=float)
    out = np.zeros(s.shape, dtype=bool)
    for axis in (0, 1):
        b = np.moveaxis(s, axis, 0)
        a, mid, c = b[:-2], b[1:-1], b[2:]
        v = (mid <= a) & (mid <= c) & (mid <= HALF_CELL * np.maximum(a - mid, c - mid))
        view = np.moveaxis(out, axis, 0)
        view[1:-1] |= v
    return out | (s <= 1e-12 * max(float(np.max(s)), 1e-300))
