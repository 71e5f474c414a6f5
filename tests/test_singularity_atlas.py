"""The singularity atlas: its zero set against the analytic singular configurations of
the planar 3R and the UR5, to the grid's resolution, and its validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fi_core as fc
from fi_core.singularity_atlas import compute_atlas, joint_range, singular_cells

UR5_A2, UR5_A3, UR5_D5 = 0.425, 0.39225, 0.09465  # m, the UR5's upper arm, forearm and wrist-2 offset


def _dilate(mask: np.ndarray, cells: int = 1) -> np.ndarray:
    out = mask.copy()
    for _ in range(cells):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


def _crossings(g: np.ndarray) -> np.ndarray:
    """Cells on either side of a sign change of g (the analytic curve passes between them), or where g = 0."""
    out = np.abs(g) < 1e-12
    h = np.sign(g[:, 1:]) != np.sign(g[:, :-1])
    v = np.sign(g[1:]) != np.sign(g[:-1])
    out[:, 1:] |= h
    out[:, :-1] |= h
    out[1:] |= v
    out[:-1] |= v
    return out


def _grid(atlas, q0):
    Q = np.tile(q0, (len(atlas.y), len(atlas.x), 1))
    Q[..., atlas.joints[0]], Q[..., atlas.joints[1]] = np.meshgrid(atlas.x, atlas.y)
    return Q


def _matches(atlas, g, found=1.0):
    """Every marked cell is within one cell of the analytic zero set of g, and (a fraction ``found`` of) the
    cells the analytic curve passes through are within one cell of a mark."""
    cross = _crossings(g)
    assert cross.any()
    stray = atlas.singular & ~_dilate(cross)
    assert not stray.any(), f"{stray.sum()} cells marked away from the analytic singular set"
    missed = cross & ~_dilate(atlas.singular)
    assert missed.sum() <= (1.0 - found) * cross.sum(), f"{missed.sum()} of {cross.sum()} analytic cells unmarked"


def test_planar_3r_stretched_zero_set_is_q3_zero_or_pi(planar):
    chain = planar.chain
    q0 = np.array([0.3, 0.0, 0.5])  # q2 = 0: the first two links in line
    atlas = compute_atlas(chain, q0, (0, 2), (64, 65), link=planar.ee_link, task="position", position_axes=(0, 1))
    assert atlas.sigma_min.shape == (65, 64) and atlas.x[0] == -math.pi and atlas.y[-1] == math.pi
    q3 = atlas.y
    _matches(atlas, np.sin(_grid(atlas, q0)[..., 2]))
    # Joint 1 turns the whole arm: σ_min does not depend on it, and every row at q3 = 0 (odd grid) is marked.
    first = np.broadcast_to(atlas.sigma_min[:, :1], atlas.sigma_min.shape)
    np.testing.assert_allclose(atlas.sigma_min, first, atol=1e-12)
    assert atlas.singular[np.argmin(np.abs(q3))].all() and atlas.sigma_min[32].max() < 1e-12


def test_planar_3r_position_task_is_singular_only_where_all_links_line_up(planar):
    q0 = np.zeros(3)
    atlas = compute_atlas(
        planar.chain, q0, (1, 2), (63, 63), link=planar.ee_link, task="position", position_axes=(0, 1)
    )
    Q = _grid(atlas, q0)
    # Rank < 2 iff the three links are collinear: (q2, q3) in {0, ±π}², four points of the slice (9 with ±π).
    g = np.hypot(np.sin(Q[..., 1]), np.sin(Q[..., 2]))
    iy, ix = np.nonzero(atlas.singular)
    assert len(iy) > 0
    assert np.all(g[iy, ix] <= np.hypot(*(2 * math.pi / 62,) * 2) + 1e-12)  # within a cell of a point
    for q2 in (-math.pi, 0.0, math.pi):
        for q3 in (-math.pi, 0.0, math.pi):
            assert atlas.singular[atlas.cell_of(q2, q3)]


def test_ur5_elbow_and_shoulder_singularities_on_the_shoulder_lift_elbow_slice(ur5):
    q0 = np.asarray(ur5.q_default, dtype=float)
    atlas = compute_atlas(ur5.chain, q0, (1, 2), (128, 128), link=ur5.ee_link, task="pose")
    Q = _grid(atlas, q0)
    q2, q23, q234 = Q[..., 1], Q[..., 1] + Q[..., 2], Q[..., 1] + Q[..., 2] + Q[..., 3]
    elbow = np.sin(Q[..., 2])  # elbow straight or folded: q3 = 0 or ±π
    # Shoulder: the wrist lies over the base axis (in the URDF's convention, q2 = 0 points the upper arm up).
    shoulder = UR5_A2 * np.cos(q2) + UR5_A3 * np.cos(q23) - UR5_D5 * np.sin(q234)
    # Where the two curves cross σ_min vanishes quadratically (no V): allow those few cells unmarked.
    _matches(atlas, elbow * shoulder, found=0.98)
    # The elbow lines themselves: every column has a mark within a cell of q3 = 0.
    rows = np.flatnonzero(np.abs(atlas.y) < 2 * (atlas.y[1] - atlas.y[0]))
    assert atlas.singular[rows].any(axis=0).mean() > 0.95


def test_ur5_wrist_singularity_is_q5_zero_or_pi(ur5):
    q0 = np.asarray(ur5.q_default, dtype=float)
    atlas = compute_atlas(ur5.chain, q0, (4, 5), (100, 101), link=ur5.ee_link)
    _matches(atlas, np.sin(_grid(atlas, q0)[..., 4]))


def test_the_atlas_is_the_jacobian_cell_by_cell(ur5):
    q0 = np.asarray(ur5.q_default, dtype=float)
    atlas = compute_atlas(ur5.chain, q0, (1, 2), (7, 5), link=ur5.ee_link, task="position")
    for iy, ix in [(0, 0), (2, 3), (4, 6)]:
        q = atlas.configuration(iy, ix)
        K = ur5.chain.jacobian(q, ur5.ee_link)[:3]
        s = np.linalg.svd(K, compute_uv=False)
        assert atlas.sigma_min[iy, ix] == pytest.approx(s[-1], abs=1e-12)
        assert atlas.w[iy, ix] == pytest.approx(fc.manipulability(K), rel=1e-9, abs=1e-15)
    locked = compute_atlas(ur5.chain, q0, (1, 2), (7, 5), link=ur5.ee_link, active=np.array([1, 1, 1, 0, 0, 0], bool))
    K = ur5.chain.jacobian(locked.configuration(2, 3), ur5.ee_link)[:, :3]
    assert locked.sigma_min[2, 3] == pytest.approx(np.linalg.svd(K, compute_uv=False)[-1], abs=1e-12)


def test_joint_ranges_are_the_limits_at_most_a_turn(ur5, planar):
    assert joint_range(ur5.chain, 1) == (-math.pi, math.pi)  # the UR5's ±2π clipped
    assert joint_range(planar.chain, 0) == (-math.pi, math.pi)


def test_a_smooth_valley_that_stays_above_zero_is_not_marked():
    x = np.linspace(-1, 1, 41)
    valley = 0.1 + x[None, :] ** 2 + 0 * x[:, None]
    assert not singular_cells(valley).any()
    v = np.abs(x[None, :] - 0.013) + 0 * x[:, None]
    marked = singular_cells(v)
    assert marked.any(axis=1).all() and np.all(np.abs(x[np.nonzero(marked)[1]] - 0.013) <= 0.55 * 0.05)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(joints=(1, 1)), r"atlas joints.*two different joint indices in \[0, 5\]"),
        (dict(joints=(0, 6)), r"atlas joints"),
        (dict(joints=(0.5, 1)), r"atlas joints"),
        (dict(shape=(1, 128)), r"atlas grid.*\[2, 512\]"),
        (dict(shape=(128, 10_000)), r"atlas grid"),
        (dict(task="orientation"), r"task.*'position', 'pose'"),
        (dict(q=np.full(6, np.nan)), r"q"),
        (dict(active=np.zeros(6, bool)), r"active"),
        (dict(link="nowhere"), r"link.*one of"),
    ],
)
def test_bad_atlas_requests_are_refused(ur5, kwargs, match):
    args = dict(q=np.zeros(6), joints=(1, 2), shape=(8, 8), link=ur5.ee_link) | kwargs
    with pytest.raises(fc.InvalidParameterError, match=match):
        compute_atlas(ur5.chain, args.pop("q"), args.pop("joints"), args.pop("shape"), **args)
