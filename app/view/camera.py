"""Framing the camera on what matters: the robot, the target and (when on) the obstacle.

:func:`framing` is pure geometry (tested without a browser): the camera looks at the centre of the points'
bounding box from a fixed direction (front-right and above; from above, slightly tilted, for a planar arm),
far enough that the bounding sphere fits the vertical field of view with a margin.
"""

from __future__ import annotations

import numpy as np

FOV = np.deg2rad(50.0)
"""viser's default vertical field of view."""
MARGIN = 1.25
"""Room left around the bounding sphere."""
SPATIAL_DIRECTION = np.array([0.75, -0.55, 0.45])
PLANAR_DIRECTION = np.array([0.25, -0.45, 0.95])


def framing(points: np.ndarray, planar: bool) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), look_at (3,)) of a camera that sees every point, m.

    Args:
        points: (k, 3) points to keep in view, m (non-finite rows are ignored).
        planar: True for a planar arm (seen from above).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        pts = np.zeros((1, 3))
    low, high = pts.min(axis=0), pts.max(axis=0)
    center = 0.5 * (low + high)
    radius = max(0.5 * float(np.linalg.norm(high - low)), 0.05)
    direction = PLANAR_DIRECTION if planar else SPATIAL_DIRECTION
    direction = direction / np.linalg.norm(direction)
    distance = MARGIN * radius / np.sin(0.5 * FOV)
    return center + distance * direction, center
