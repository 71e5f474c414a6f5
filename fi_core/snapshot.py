"""What one step of the closed loop reports: :class:`Snapshot` (the instant t, with lazily derived diagnostics)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from fi_core import control, quaternion
from fi_core import joint_limits as limits_mod
from fi_core.joint_limits import JointLimits


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Snapshot:
    """The closed loop at one instant t. Derived diagnostics are computed on first access (the hot loop
    does not pay for what nobody reads)."""

    t: float
    """Time, s."""
    q: np.ndarray
    """(..., n) joint positions."""
    q_dot: np.ndarray
    """(..., n) joint velocities applied over the step, rad/s (m/s for prismatic joints): u after the joint
    speed limit, zero on locked joints."""
    u_command: np.ndarray
    """(..., n_active) the law's joint velocity u *before* the joint speed limit, rad/s (m/s for prismatic
    joints), over the active joints ``Simulation.active``: what the method asked for (pinv's speed explodes
    near a singularity even when the limit keeps q_dot bounded). Equal to ``q_dot[..., active]`` when no
    limit is set or it is not reached."""
    position: np.ndarray
    """(..., 3) end-effector position p, m."""
    rotation: np.ndarray = field(repr=False)
    """(..., 3, 3) end-effector orientation ``R_world_ee``."""
    position_ref: np.ndarray
    """(3,) reference position p_d."""
    quat_ref: np.ndarray
    """(4,) reference orientation phi_d."""
    position_error: np.ndarray
    """(..., 3) e_p = p_d - p over all three axes."""
    f: np.ndarray
    """(...) obstacle objective (0 without obstacle)."""
    f_limits: np.ndarray
    """(...) joint-limit objective f_l (``fi_core.joint_limits``; 0 without ``params.joint_limits``)."""
    joint_limits: JointLimits | None = field(repr=False)
    """The joint limits in force (``params.joint_limits``), or None."""
    method: str
    """The method that produced q_dot."""
    K: np.ndarray = field(repr=False)
    """(..., m, n_active) task Jacobian (without the obstacle row)."""
    theta: np.ndarray | None = field(repr=False)
    """(..., n_active, m_e) FI estimate after the step (None for the baselines)."""
    K_aug: np.ndarray = field(repr=False)
    """(..., m_e, n_active) the Jacobian that was inverted (K_+ with an obstacle, else K)."""
    quat_given: np.ndarray | tuple[float, ...] | None = field(default=None, repr=False)
    """Internal: phi when the step already computed it (pose task; a tuple of floats for one robot)."""

    @classmethod
    def _make(cls, fields: dict) -> Snapshot:
        # The hot loop's constructor: a frozen dataclass __init__ pays one object.__setattr__ per field
        # (a tenth of a whole step); every field is given here (a dict literal, cheaper than keywords), so
        # fill the instance dict directly.
        snap = object.__new__(cls)
        snap.__dict__.update(fields)
        return snap

    @cached_property
    def quat(self) -> np.ndarray:
        """(..., 4) end-effector orientation phi, wxyz, signed so that ``phi_d . phi >= 0``."""
        if self.quat_given is not None:
            return np.asarray(self.quat_given, dtype=float)
        return _signed_quat(self.rotation, self.quat_ref)

    @cached_property
    def orientation_error(self) -> np.ndarray:
        """(..., 3) e_o of eq. (34)."""
        return quaternion.orientation_error(self.quat_ref, self.quat)

    @cached_property
    def position_error_norm(self) -> np.ndarray:
        """||e_p||, m."""
        return np.linalg.norm(self.position_error, axis=-1)

    @cached_property
    def orientation_error_norm(self) -> np.ndarray:
        """||e_o|| (= sin of half the angle error)."""
        return np.linalg.norm(self.orientation_error, axis=-1)

    @cached_property
    def joint_speed(self) -> np.ndarray:
        """||q_dot||."""
        return np.linalg.norm(self.q_dot, axis=-1)

    @cached_property
    def manipulability(self) -> np.ndarray:
        """(...) w = sqrt(det(K K^T)) of the task Jacobian K (without the obstacle row): the w that DLS's
        damping schedule compares with ``dls_w0``. Units: m^3 for a 3-D position or pose task (the
        orientation rows are dimensionless), m^2 for a planar 2-row task (m^k for k position rows)."""
        if self.K.shape[-1] == 0:
            return np.zeros(self.K.shape[:-2])
        return control.manipulability(self.K)

    @cached_property
    def sigma_min(self) -> np.ndarray:
        """Smallest singular value of the task Jacobian (0 when it has fewer columns than rows)."""
        if self.K.shape[-1] < self.K.shape[-2]:
            return np.zeros(self.K.shape[:-2])
        return control.singular_values(self.K)[..., -1]

    @cached_property
    def limit_margin(self) -> np.ndarray:
        """(...) smallest signed distance of a joint to its nearest limit, rad (m for prismatic joints),
        negative past a limit; ``inf`` without ``joint_limits`` or when no joint has a finite limit."""
        if self.joint_limits is None:
            return np.full(self.q.shape[:-1], np.inf)
        return np.min(limits_mod.limit_distance(self.joint_limits, self.q), axis=-1)

    @cached_property
    def residual(self) -> np.ndarray | None:
        """||K_+ Theta - I||_F for FI (how far Theta is from a right inverse); None for the baselines."""
        if self.theta is None:
            return None
        m = self.K_aug.shape[-2]
        return np.linalg.norm(self.K_aug @ self.theta - np.eye(m), axis=(-2, -1))


def _signed_quat(R: np.ndarray, quat_ref: np.ndarray) -> np.ndarray:
    # phi and -phi are the same rotation; pick the one that makes the error quaternion's scalar part
    # phi_d . phi non-negative, so that e_o (eq. 34) turns the short way round.
    quat = quaternion.from_matrix(R)
    if quat.ndim == 1:
        return -quat if quat @ quat_ref < 0 else quat
    return quat * np.where(quat @ quat_ref < 0, -1.0, 1.0)[..., None]
