"""Where the arms' reference comes from: the dragged target, a preset trajectory, or the case being played.

A :class:`TargetSource` holds the current reference (an ``fi_core.Reference`` in the session's length
unit), the name of its source and the trajectory speed. ``version`` increases whenever the session moves
the target by itself (a reset, a preset, a new robot, a case): the view then moves the gizmo, which it
otherwise leaves to the browser dragging it.
"""

from __future__ import annotations

import numpy as np

import fi_core as fc
from app import trajectories

DRAG = "drag"


class TargetSource:
    """The reference of every arm, and where it comes from.

    Args:
        pose: The initial dragged pose.
    """

    def __init__(self, pose: fc.StaticPose) -> None:
        self.name = DRAG
        self.reference: fc.Reference = pose
        self.speed = 1.0
        self.version = 0

    def drag(self, pose: fc.StaticPose) -> None:
        """The browser moved the target (the gizmo already shows it: no new version)."""
        self.name, self.reference = DRAG, pose

    def place(self, pose: fc.StaticPose) -> None:
        """The session puts the dragged target somewhere (the gizmo must follow)."""
        self.name, self.reference = DRAG, pose
        self.version += 1

    def follow(self, name: str, geometry: trajectories.ArmGeometry, start: fc.StaticPose, t: float) -> None:
        """Play a preset trajectory from ``start`` at simulation time t."""
        inner = trajectories.build_trajectory(name, geometry, start)
        self.name, self.reference = name, trajectories.Retimed(inner, t, self.speed)

    def play(self, name: str, reference: fc.Reference) -> None:
        """Play a case's reference from t = 0 at the current speed."""
        self.name, self.reference = name, trajectories.Retimed(reference, 0.0, self.speed)
        self.version += 1

    def set_speed(self, t: float, speed: float) -> None:
        """Change the trajectory speed at time t, keeping the phase continuous."""
        self.speed = speed
        if isinstance(self.reference, trajectories.Retimed):
            self.reference = self.reference.with_speed(t, speed)

    def pose_at(self, t: float) -> fc.StaticPose:
        """The reference pose at time t, held still."""
        s = self.reference.sample(t)
        return fc.StaticPose(s.position, s.quat)

    def path(self, t: float, horizon: float, samples: int = 48) -> np.ndarray:
        """(k, 3) positions of the reference from t to t + ``horizon`` s, session unit (one point when dragged)."""
        if self.name == DRAG or horizon <= 0.0:
            return np.asarray(self.reference.sample(t).position, dtype=float)[None]
        times = t + np.linspace(0.0, horizon, samples)
        return np.array([self.reference.sample(float(x)).position for x in times], dtype=float)
