"""Reference trajectories r(t), r_dot(t) with orientation phi_d(t), omega_d(t) for the tracking task."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from fi_core import quaternion
from fi_core.exceptions import InvalidParameterError
from fi_core.validation import check_array, check_scalar

_IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)  # shared by every sample: read-only so that no caller can corrupt it


class ReferenceSample(NamedTuple):
    """The reference at one instant."""

    position: np.ndarray
    """(3,) desired position p_d, m."""
    velocity: np.ndarray
    """(3,) desired linear velocity, m/s."""
    quat: np.ndarray
    """(4,) desired orientation phi_d, unit wxyz."""
    omega: np.ndarray
    """(3,) desired angular velocity omega_d, rad/s (world frame)."""


class Reference(Protocol):
    """Anything with ``sample(t) -> ReferenceSample``."""

    def sample(self, t: float) -> ReferenceSample: ...


def _vec3(name, value):
    arr = check_array(name, value, (3,))
    if arr.ndim != 1:
        raise InvalidParameterError(name, value, "a 3-vector")
    return arr


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class StaticPose:
    """A fixed target pose (what dragging the gizmo sets)."""

    position: np.ndarray
    """(3,) m."""
    quat: np.ndarray = field(default_factory=lambda: np.array(_IDENTITY_QUAT))
    """(4,) unit wxyz."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3("target position", self.position))
        object.__setattr__(self, "quat", quaternion.normalize(self.quat, "target quaternion"))

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(self.position, _ZERO3, self.quat, _ZERO3)


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class StaticPoses:
    """One fixed target pose per robot of a batch: B dragged targets, stepped in one ``Simulation``.

    ``Simulation(chain, params, StaticPoses(P, Q), q0=Q0)`` with ``Q0`` of shape (B, n) moves robot i to
    ``(P[i], Q[i])``; robot i then equals a single-robot simulation towards ``StaticPose(P[i], Q[i])``.
    """

    position: np.ndarray
    """(B, 3) m."""
    quat: np.ndarray
    """(B, 4) unit wxyz (each row normalised)."""

    def __post_init__(self) -> None:
        position = check_array("target positions", self.position, (3,))
        quat = quaternion.normalize(self.quat, "target quaternions")
        if position.ndim < 2 or position.shape[:-1] != quat.shape[:-1]:
            raise InvalidParameterError(
                "target positions", self.position,
                f"(B, 3) with one row per row of the (B, 4) quaternions (got {position.shape} and {quat.shape})",
            )  # fmt: skip
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quat", quat)
        object.__setattr__(self, "_zeros", np.zeros(position.shape))
        self._zeros.setflags(write=False)

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(self.position, self._zeros, self.quat, self._zeros)


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Circle:
    """A circle of ``radius`` about ``center`` in the plane normal to ``normal``, at constant orientation.

    It starts at ``center + radius * u`` where ``u`` is ``start_direction`` projected onto the plane.
    """

    center: np.ndarray
    """(3,) m."""
    radius: float
    """m (> 0)."""
    period: float
    """Seconds per revolution (> 0)."""
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    """(3,) plane normal (any length > 0)."""
    start_direction: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    """(3,) direction of the starting point from the centre (projected onto the plane)."""
    quat: np.ndarray = field(default_factory=lambda: np.array(_IDENTITY_QUAT))
    """(4,) constant orientation, unit wxyz."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("circle center", self.center))
        object.__setattr__(self, "radius", check_scalar("circle radius", self.radius, low=0.0, low_inclusive=False))
        object.__setattr__(self, "period", check_scalar("circle period", self.period, low=0.0, low_inclusive=False))
        n = _vec3("circle normal", self.normal)
        if np.linalg.norm(n) < 1e-9:
            raise InvalidParameterError("circle normal", self.normal, "a non-zero 3-vector")
        n = n / np.linalg.norm(n)
        u = _vec3("circle start_direction", self.start_direction)
        u = u - n * (u @ n)
        if np.linalg.norm(u) < 1e-9:
            raise InvalidParameterError(
                "circle start_direction", self.start_direction, "a vector not parallel to normal"
            )
        object.__setattr__(self, "normal", n)
        u = u / np.linalg.norm(u)
        object.__setattr__(self, "start_direction", u)
        object.__setattr__(self, "quat", quaternion.normalize(self.quat, "circle quaternion"))
        # Precomputed for sample(), which the hot loop calls every step: [p; v] = M [cos a, sin a, 1] with
        # p = center + r (cos a u + sin a w) and v = r rate (cos a w - sin a u), w = n x u; M is (6, 3).
        w = np.cross(n, u)
        rate = 2.0 * math.pi / self.period
        M = np.zeros((6, 3))
        M[:3, 0], M[:3, 1], M[:3, 2] = self.radius * u, self.radius * w, self.center
        M[3:, 0], M[3:, 1] = self.radius * rate * w, -self.radius * rate * u
        object.__setattr__(self, "_M", M)
        object.__setattr__(self, "_rate", rate)

    def sample(self, t: float) -> ReferenceSample:
        a = self._rate * t
        pv = self._M.dot(np.array((math.cos(a), math.sin(a), 1.0)))
        return ReferenceSample(pv[:3], pv[3:], self.quat, _ZERO3)


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Line:
    """Back and forth along the segment ``start -> end`` with a smooth cosine profile.

    ``p(t) = start + (end - start) (1 - cos(2 pi t / period)) / 2``: at rest at both ends.
    """

    start: np.ndarray
    """(3,) m."""
    end: np.ndarray
    """(3,) m."""
    period: float
    """Seconds for one round trip (> 0)."""
    quat: np.ndarray = field(default_factory=lambda: np.array(_IDENTITY_QUAT))
    """(4,) constant orientation, unit wxyz."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vec3("line start", self.start))
        object.__setattr__(self, "end", _vec3("line end", self.end))
        object.__setattr__(self, "period", check_scalar("line period", self.period, low=0.0, low_inclusive=False))
        object.__setattr__(self, "quat", quaternion.normalize(self.quat, "line quaternion"))

    def sample(self, t: float) -> ReferenceSample:
        w = 2.0 * math.pi / self.period
        d = self.end - self.start
        p = self.start + d * ((1.0 - math.cos(w * t)) / 2.0)
        v = d * (w * math.sin(w * t) / 2.0)
        return ReferenceSample(p, v, self.quat, _ZERO3)


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Blend:
    """A reference that starts at ``start`` and moves smoothly onto ``then`` over ``duration`` seconds.

    Useful to start a preset trajectory from wherever the end-effector is, without a jump. The blend
    weight is the smoothstep ``s(t) = 3x^2 - 2x^3`` with ``x = t / duration``.
    """

    start: StaticPose
    then: Reference
    duration: float

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "duration", check_scalar("blend duration", self.duration, low=0.0, low_inclusive=False)
        )

    def sample(self, t: float) -> ReferenceSample:
        target = self.then.sample(t)
        if t >= self.duration:
            return target
        x = max(t, 0.0) / self.duration
        s, ds = 3 * x * x - 2 * x**3, (6 * x - 6 * x * x) / self.duration
        a = self.start.position
        p = a + s * (target.position - a)
        v = ds * (target.position - a) + s * target.velocity
        q, omega_blend = _slerp(self.start.quat, target.quat, s, ds)
        return ReferenceSample(p, v, q, omega_blend + s * target.omega)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float, ds: float) -> tuple[np.ndarray, np.ndarray]:
    """Slerp from q0 to q1 at fraction s, and the world angular velocity when s moves at rate ds.

    ``q(s) = q0 * exp(s angle n / 2)`` with n the relative axis in q0's frame, so
    ``omega = ds angle R(q0) n`` (exact for a constant target orientation).
    """
    if q0 @ q1 < 0:
        q1 = -q1
    rel = quaternion.multiply(quaternion.conjugate(q0), q1)
    norm = float(np.linalg.norm(rel[1:]))
    angle = 2.0 * np.arctan2(norm, rel[0])
    if angle < 1e-9:
        return q1, np.zeros(3)
    axis = rel[1:] / norm
    q = quaternion.multiply(q0, quaternion.from_axis_angle(axis, s * angle))
    return q, ds * angle * (quaternion.as_matrix(q0) @ axis)
