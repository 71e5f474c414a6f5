"""The obstacle settings: on/off, the ellipsoid (centre mu, axes R_f, semi-axes), alpha_f, the control points.

An :class:`ObstacleSettings` is a frozen value in the session's length unit; every change builds a new one
that is validated (``fi_core.Obstacle`` and ``fi_core.make_control_points``) before the session installs
it, so a rejected change leaves the obstacle as it was.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.session.units import Units

CONTROL_POINT_MODES = fc.CONTROL_POINT_MODES


@dataclass(frozen=True, eq=False)
class ObstacleSettings:
    """What the Obstacle folder sets (lengths in the session's unit)."""

    enabled: bool
    center: np.ndarray
    """(3,) mu, session unit."""
    rotation: np.ndarray
    """(3, 3) R_f."""
    radii: np.ndarray
    """(3,) semi-axes, session unit."""
    alpha: float = 1.0
    """Gain alpha_f (eq. 36)."""
    control_points: str = "ee"
    """Where f is evaluated (``fi_core.CONTROL_POINT_MODES``)."""

    def __post_init__(self) -> None:
        obstacle = self.as_obstacle()  # validates centre, radii, rotation and alpha
        for name in ("center", "radii", "rotation"):
            object.__setattr__(self, name, np.array(getattr(obstacle, name), dtype=float))
        object.__setattr__(self, "alpha", float(obstacle.alpha))
        object.__setattr__(self, "enabled", bool(self.enabled))
        if self.control_points not in CONTROL_POINT_MODES:
            raise fc.InvalidParameterError(
                "control points", self.control_points, "one of " + ", ".join(map(repr, CONTROL_POINT_MODES))
            )

    @classmethod
    def around(cls, shoulder: np.ndarray, ee: np.ndarray, reach: float) -> ObstacleSettings:
        """Off; a sphere of 0.15 x reach half way between the shoulder and the end-effector."""
        return cls(False, 0.5 * (np.asarray(ee) + np.asarray(shoulder)), np.eye(3), np.full(3, 0.15 * reach))

    @classmethod
    def from_obstacle(cls, obstacle: fc.Obstacle | None, control_points: str, fallback: ObstacleSettings):
        """On with a case's obstacle, or the fallback switched off when the case has none."""
        if obstacle is None:
            return dataclasses.replace(fallback, enabled=False, control_points=control_points)
        return cls(True, obstacle.center, obstacle.rotation, obstacle.radii, float(obstacle.alpha), control_points)

    def replace(self, **changes) -> ObstacleSettings:
        return dataclasses.replace(self, **changes)

    def as_obstacle(self) -> fc.Obstacle:
        return fc.Obstacle(self.center, self.radii, self.rotation, self.alpha)

    def in_force(self) -> fc.Obstacle | None:
        """The ``fi_core.Obstacle`` the arms avoid, None when off."""
        return self.as_obstacle() if self.enabled else None

    def converted(self, old: Units, new: Units) -> ObstacleSettings:
        """The same obstacle in another length unit."""
        k = old.s / new.s
        return dataclasses.replace(self, center=self.center * k, radii=self.radii * k)

    @property
    def wxyz(self) -> np.ndarray:
        return fc.quaternion.from_matrix(self.rotation)
