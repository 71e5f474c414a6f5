"""Framing the camera on what matters: the robot, the target (with its gizmo and its path), the obstacle.

:func:`framing` is pure geometry (tested without a browser): the camera looks from a fixed direction
(front-right and above; from above, slightly tilted, for a planar arm) at the points' bounding sphere, far
enough that the sphere fits the *narrower* of the two fields of view of the browser's 3D canvas with a
margin, and above the strip at the bottom that the floating status panel covers (issue 22, item 3: at
1280 x 800 the canvas between the docked panels is taller than wide, so the vertical field of view alone
clipped the arm and the gizmo at the sides).
"""

from __future__ import annotations

import numpy as np

FOV = np.deg2rad(75.0)
"""viser's default vertical field of view (``server.initial_camera.fov``)."""
MARGIN = 1.12
"""Room left around the points' projection (12 %)."""
ASPECT = 0.66
"""Canvas width / height assumed before a browser reports its own (1280 x 800 between the docked panels)."""
COVERED = 0.28
"""Fraction of the canvas height hidden at the bottom by the status panel, assumed (225 of 800 px)."""
SPATIAL_DIRECTION = np.array([0.75, -0.55, 0.45])
PLANAR_DIRECTION = np.array([0.25, -0.45, 0.95])


def framing(
    points: np.ndarray, planar: bool, aspect: float = ASPECT, fov: float = FOV, covered: float = COVERED
) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), look_at (3,)) of a camera that sees every point, m.

    The camera looks along a fixed direction; its distance is the smallest at which every point's perspective
    projection lies inside the visible part of the image (above the covered strip, within the width) with the
    margin: for a point at depth offset a and lateral offsets (x, y), distance >= a + MARGIN |x| / tan_h.

    Args:
        points: (k, 3) points to keep in view, m (non-finite rows are ignored).
        planar: True for a planar arm (seen from above).
        aspect: The canvas's width / height.
        fov: The camera's vertical field of view, rad.
        covered: Fraction of the canvas height hidden at its bottom (the status panel), in [0, 0.6].
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        pts = np.zeros((1, 3))
    direction = PLANAR_DIRECTION if planar else SPATIAL_DIRECTION
    direction = direction / np.linalg.norm(direction)  # from the scene towards the camera
    up = np.array([0.0, 0.0, 1.0]) - direction[2] * direction
    up /= np.linalg.norm(up)
    right = np.cross(up, direction)
    covered = float(np.clip(covered, 0.0, 0.6)) if np.isfinite(covered) else COVERED
    aspect = float(np.clip(aspect, 0.2, 5.0)) if np.isfinite(aspect) else ASPECT
    fov = float(np.clip(fov, np.deg2rad(10.0), np.deg2rad(150.0))) if np.isfinite(fov) else FOV
    t = np.tan(0.5 * fov)
    half_w, half_h = aspect * t, (1.0 - covered) * t  # tangents of the visible half-angles
    # Start from the centre of the points' extent across the image, then re-centre on their projection a few
    # times (perspective enlarges what is near the camera): a tight fit on both sides.
    x, y = pts @ right, pts @ up
    center = 0.5 * (x.min() + x.max()) * right + 0.5 * (y.min() + y.max()) * up
    center = center + float(np.mean(pts @ direction)) * direction
    mid = covered * t  # where the centre shows: the middle of the visible part, as an image tangent
    for _ in range(5):
        distance, v_offset = _fit(pts, center, direction, right, up, half_w, half_h, mid)
        rel = pts - center
        depth = distance - rel @ direction
        u, v = (rel @ right) / depth, v_offset / depth
        center = center + 0.5 * (u.min() + u.max()) * distance * right + 0.5 * (v.min() + v.max()) * distance * up
    distance, _ = _fit(pts, center, direction, right, up, half_w, half_h, mid)
    # Camera and look-at move down along the screen's up direction, so that the centre shows at ``mid``.
    shift = mid * distance * up
    return center + distance * direction - shift, center - shift


def _fit(pts, center, direction, right, up, half_w, half_h, mid) -> tuple[float, np.ndarray]:
    """The smallest camera distance from ``center`` at which every point fits, and each point's vertical offset
    from the visible part's middle times its depth (a point at depth offset a, lateral (x, y), seen by a camera
    moved down by mid x distance, shows at (y + mid a) / (distance - a) - mid)."""
    rel = pts - center
    a, x, y = rel @ direction, rel @ right, rel @ up
    v_offset = y + mid * a
    distance = float(np.max(a + MARGIN * np.maximum(np.abs(x) / half_w, np.abs(v_offset) / half_h)))
    return max(distance, float(np.max(a)) + 0.1), v_offset  # never inside the scene
