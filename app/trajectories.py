"""Preset target trajectories for any serial arm, and a speed control that keeps their phase continuous.

The trajectories are built from the arm's own geometry, so they work for every bundled robot and any URDF:

* ``"circle"``: a circle through the current target, in the vertical plane that contains the base axis
  (the working plane for a planar arm), of radius 0.2 x the arm's reach;
* ``"line through singularity"``: back and forth along the segment from the current target to its mirror
  image across the first joint's axis. Halfway the end-effector point lies *on* that axis, where the first
  joint cannot move it: the position Jacobian loses rank (a shoulder singularity for spatial arms, the
  folded inner-boundary singularity for the planar 3R);
* ``"out of reach and back"``: radially out from the shoulder to 1.3 x the reach (a boundary
  singularity, outside the workspace) and back.

Every trajectory starts at the current target pose, so switching to one never makes the target jump.

Shared by the live demo (:mod:`app.session`) and the headless gain sweep (:mod:`app.sweep`), so it sits
below both and imports neither.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fi_core as fc

TRAJECTORIES = ("circle", "line through singularity", "out of reach and back")
PERIOD = 8.0
"""Nominal period of every preset trajectory at speed 1, s."""


@dataclass(frozen=True)
class ArmGeometry:
    """What the trajectories need to know about an arm, computed once per robot at its home pose."""

    base_point: np.ndarray
    """(3,) a point on the first actuated joint's axis, m (world)."""
    base_axis: np.ndarray
    """(3,) unit direction of that axis (world)."""
    shoulder: np.ndarray
    """(3,) the centre from which reach is measured, m (world)."""
    reach: float
    """Upper bound of the distance from ``shoulder`` to the end-effector point, m."""
    plane_normal: np.ndarray | None
    """(3,) normal of the working plane for a planar arm, else None."""

    @classmethod
    def from_chain(
        cls,
        chain: fc.Chain,
        q: np.ndarray,
        ee_link: int | str,
        ee_point: np.ndarray | None = None,
        planar_axes: tuple[int, ...] | None = None,
    ) -> ArmGeometry:
        """Measure an arm at configuration q (any regular pose; lengths do not depend on it)."""
        state = chain.forward(q)
        ee = chain.link_index(ee_link)
        T_ee = state.T_world_link[ee]
        point = np.zeros(3) if ee_point is None else np.asarray(ee_point, dtype=float)
        p_ee = T_ee[:3, :3] @ point + T_ee[:3, 3]
        origins = state.T_world_joint[:, :3, 3]  # (n, 3)
        axes = np.array([T[:3, :3] @ a for T, a in zip(state.T_world_joint, _actuated_axes(chain), strict=True)])
        # The shoulder of an anthropomorphic arm is its second joint (the first one only turns the arm
        # about the vertical); a planar arm measures its reach from its first joint.
        k = 1 if (planar_axes is None and chain.n_dof >= 3) else 0
        points = np.vstack((origins[k:], p_ee[None]))
        reach = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
        normal = None
        if planar_axes is not None and len(planar_axes) == 2:
            normal = np.zeros(3)
            normal[3 - sum(planar_axes)] = 1.0  # the axis that is not tracked
        return cls(origins[0].copy(), axes[0] / np.linalg.norm(axes[0]), origins[k].copy(), max(reach, 1e-3), normal)

    def project_on_base_axis(self, p: np.ndarray) -> np.ndarray:
        """(3,) the point of the first joint's axis nearest to p."""
        d = p - self.base_point
        return self.base_point + self.base_axis * (d @ self.base_axis)


def _actuated_axes(chain: fc.Chain) -> list[np.ndarray]:
    return [j.axis for j in chain.joints if j.joint_type != "fixed"]


def build_trajectory(name: str, geometry: ArmGeometry, start: fc.StaticPose) -> fc.Reference:
    """One of ``TRAJECTORIES``, starting at ``start`` (at speed 1; wrap it in :class:`Retimed`).

    Raises:
        InvalidParameterError: unknown name (lists the valid ones).
    """
    p0 = np.asarray(start.position, dtype=float)
    if name == "circle":
        radius = 0.2 * geometry.reach
        radial = p0 - geometry.project_on_base_axis(p0)
        if geometry.plane_normal is not None:
            normal = geometry.plane_normal
        elif np.linalg.norm(radial) > 1e-6:
            # Vertical plane through the base axis: the circle goes up/down and in/out.
            normal = np.cross(geometry.base_axis, radial)
        else:
            normal = np.cross(geometry.base_axis, _any_perpendicular(geometry.base_axis))
        normal = normal / np.linalg.norm(normal)
        u = _any_perpendicular(normal) if np.linalg.norm(radial) < 1e-6 else radial - normal * (radial @ normal)
        if np.linalg.norm(u) < 1e-9:
            u = _any_perpendicular(normal)
        u = u / np.linalg.norm(u)
        # Centre inward from the start so that the circle starts exactly at the current target.
        return fc.Circle(p0 - radius * u, radius, PERIOD, normal=normal, start_direction=u, quat=start.quat)
    if name == "line through singularity":
        c = geometry.project_on_base_axis(p0)
        end = 2.0 * c - p0  # the mirror image across the axis: the segment crosses it halfway
        if np.linalg.norm(end - p0) < 1e-3:  # already on the axis: cross it sideways
            end = p0 + 0.5 * geometry.reach * _any_perpendicular(geometry.base_axis)
        return fc.Line(p0, end, PERIOD, quat=start.quat)
    if name == "out of reach and back":
        d = p0 - geometry.shoulder
        if geometry.plane_normal is not None:
            d = d - geometry.plane_normal * (d @ geometry.plane_normal)
        if np.linalg.norm(d) < 1e-6:
            d = _any_perpendicular(geometry.base_axis)
        out = geometry.shoulder + 1.3 * geometry.reach * d / np.linalg.norm(d)
        return fc.Line(p0, out, PERIOD, quat=start.quat)
    raise fc.InvalidParameterError("trajectory", name, "one of " + ", ".join(repr(t) for t in TRAJECTORIES))


def _any_perpendicular(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    trial = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    w = np.cross(v, trial)
    return w / np.linalg.norm(w)


@dataclass(frozen=True)
class Retimed:
    """``inner`` played at ``speed`` x its nominal rate from simulation time ``t0`` on (a reference).

    ``sample(t) = inner.sample(phase0 + speed (t - t0))`` with velocities scaled by ``speed``; before
    ``t0`` it holds the pose at ``phase0``.
    """

    inner: fc.Reference
    t0: float = 0.0
    """Simulation time at which the phase is ``phase0``, s."""
    speed: float = 1.0
    """Rate multiplier (> 0)."""
    phase0: float = 0.0
    """Phase of ``inner`` at ``t0``, s."""

    def __post_init__(self) -> None:
        speed = float(self.speed)
        if not (np.isfinite(speed) and 0.0 < speed <= 100.0):
            raise fc.InvalidParameterError("trajectory speed", self.speed, "a finite number in (0, 100]")

    def phase(self, t: float) -> float:
        """Phase of ``inner`` at simulation time t, s."""
        return self.phase0 + self.speed * max(t - self.t0, 0.0)

    def with_speed(self, t: float, speed: float) -> Retimed:
        """The same trajectory at another speed, continuing from where it is at time t."""
        return Retimed(self.inner, t, speed, self.phase(t))

    def sample(self, t: float) -> fc.ReferenceSample:
        moving = t >= self.t0
        s = self.inner.sample(self.phase(t))
        k = self.speed if moving else 0.0
        return fc.ReferenceSample(s.position, k * s.velocity, s.quat, k * s.omega)


@dataclass(frozen=True)
class TimeShifted:
    """A reference seen from ``offset`` seconds on: ``sample(t) = inner.sample(t + offset)`` (it pickles)."""

    inner: fc.Reference
    offset: float

    def sample(self, t: float) -> fc.ReferenceSample:
        return self.inner.sample(t + self.offset)
