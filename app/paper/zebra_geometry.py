"""Where the Zebra Zero's shoulder and wrist are, and its reachable shell: the geometry of Cases I-III.

The references of Cases I-III are built from it (the paper gives them only as pictures): a line past the
shoulder axis, circles whose far side leaves the shell of radius l1 + l2 about the shoulder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.paper.case_setup import Reach


def _closest_point(o1, d1, o2, d2) -> np.ndarray:
    """Midpoint of the common perpendicular of two lines (their intersection if they meet)."""
    w = o1 - o2
    a, b, c = d1 @ d1, d1 @ d2, d2 @ d2
    d, e = d1 @ w, d2 @ w
    den = a * c - b * b
    if den < 1e-12:  # parallel: any point of the first line
        return o1.copy()
    s = (b * e - c * d) / den
    t = (a * e - b * d) / den
    return 0.5 * ((o1 + s * d1) + (o2 + t * d2))


@dataclass(frozen=True)
class ZebraGeometry:
    """Where the Zebra Zero's shoulder and wrist are at q0, in setup units."""

    shoulder: np.ndarray
    """(3,) intersection of axes 1 and 2."""
    axis1: np.ndarray
    """(3,) unit direction of the base joint's axis (vertical)."""
    wrist: np.ndarray
    """(3,) intersection of axes 4 and 5."""
    wrist_link: str
    """Link moved by joints 1-3 only, carrying the wrist centre."""
    wrist_point: np.ndarray
    """(3,) wrist centre in that link's frame."""
    l1: float
    """Shoulder -> elbow."""
    l2: float
    """Elbow -> wrist."""

    @classmethod
    def from_chain(cls, chain: fc.Chain, q0: np.ndarray) -> ZebraGeometry:
        """Measure the arm at ``q0`` from its joint axes (no link lengths are assumed)."""
        state = chain.forward(q0)
        origins = state.T_world_joint[:, :3, 3]
        axes = state.T_world_joint[:, :3, 2]  # each actuated joint frame's z axis is its world axis
        shoulder = _closest_point(origins[0], axes[0], origins[1], axes[1])
        # Axes 2 and 3 are parallel: the elbow is the point of axis 3 closest to the shoulder.
        a3 = axes[2] / np.linalg.norm(axes[2])
        elbow = origins[2] + ((shoulder - origins[2]) @ a3) * a3
        wrist = _closest_point(origins[3], axes[3], origins[4], axes[4])
        actuated = [j for j in chain.joints if j.joint_type != "fixed"]
        wrist_link = actuated[2].child  # moved by joints 1-3 only
        T = state.T_world_link[chain.link_index(wrist_link)]
        return cls(
            shoulder=shoulder,
            axis1=axes[0] / np.linalg.norm(axes[0]),
            wrist=wrist,
            wrist_link=wrist_link,
            wrist_point=T[:3, :3].T @ (wrist - T[:3, 3]),
            l1=float(np.linalg.norm(elbow - shoulder)),
            l2=float(np.linalg.norm(wrist - elbow)),
        )

    def reach(self, offset: np.ndarray | None = None) -> Reach:
        """The shell |l2 - l1| .. l1 + l2 about the shoulder, for a point at ``offset`` from the wrist."""
        extra = {} if offset is None else {"offset": offset}
        return Reach(self.shoulder, abs(self.l2 - self.l1), self.l1 + self.l2, **extra)

    def radial(self, point: np.ndarray) -> tuple[float, float, np.ndarray]:
        """``point`` about the base axis: (height above the shoulder, distance to the axis, (3,) unit direction
        from the axis, horizontal)."""
        rel = point - self.shoulder
        h = float(rel @ self.axis1)
        radial = rel - h * self.axis1
        r = float(np.linalg.norm(radial))
        return h, r, radial / r

    def outward_circle(self, wrist_start: np.ndarray, excess: float) -> tuple[float, np.ndarray]:
        """A horizontal circle through the wrist centre at ``wrist_start`` whose far side lies ``excess``
        beyond the horizontal reach at that height: (radius, (3,) outward direction from the start)."""
        h0, r0, a = self.radial(wrist_start)
        reach_h = float(np.sqrt((self.l1 + self.l2) ** 2 - h0**2))  # horizontal reach at that height
        return 0.5 * (reach_h + excess - r0), a

    def radial_excess(self, point: np.ndarray) -> float:
        """How far ``point`` lies beyond the sphere of radius l1 + l2 about the shoulder."""
        return float(np.linalg.norm(point - self.shoulder) - (self.l1 + self.l2))


def last_joint_link(chain: fc.Chain) -> str:
    """The child link of the last actuated joint (the flange of a 6-DoF arm)."""
    return [j for j in chain.joints if j.joint_type != "fixed"][-1].child
