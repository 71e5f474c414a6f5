"""A joint velocity per control step, for users who run their own loop (pink's and mink's habit).

:class:`IKVelocity` keeps the FI's estimate Θ between calls; each :meth:`IKVelocity.compute` advances Θ
exactly over the caller's dt (eq. 18) and returns ``q̇ = Θ Θᵀ Kᵀ Λ e`` (eqs. 11, 21) for the caller to
integrate (``q += dt q̇``). Unlike :func:`fi_core.solve_ik` its gains are real-time ones, in 1/s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fi_core.control import modified_control
from fi_core.exceptions import ShapeError
from fi_core.filtered_inverse import integrate_theta
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import _targets, build_problem
from fi_core.ik_step import command, errors
from fi_core.joint_limits import clamp_velocity_unchecked
from fi_core.validation import check_scalar


class IKVelocity:
    """Velocity-level IK of one point (or a batch), with the FI's Θ kept from call to call.

    Args:
        chain: A :class:`fi_core.Chain`.
        task: "pose" or "position".
        ee_link: Link of the controlled point (name or index); default the chain's last link.
        ee_point: (3,) point in that link's frame, m; default its origin.
        lambda_p: Position gain Λ_p, 1/s (the error decays as e^{-Λ_p t} where the arm can follow).
        lambda_o: Orientation gain Λ_o on the rotation vector, 1/s.
        gamma: FI update gain γ, 1/(s m²).
        joint_limits: None, True (the chain's limits) or a :class:`fi_core.JointLimits`: the limit row
            (eqs. 23-25) joins K₊ and q̇ is clamped so that ``q + dt q̇`` stays within the limits.

    Raises:
        InvalidParameterError, ShapeError: as :func:`fi_core.solve_ik` for the same arguments.
    """

    def __init__(
        self,
        chain,
        *,
        task: str = "pose",
        ee_link=None,
        ee_point=None,
        lambda_p: float = 10.0,
        lambda_o: float = 10.0,
        gamma: float = 1e7,
        joint_limits=None,
    ) -> None:
        target = np.eye(4) if task == "pose" else np.zeros(3)
        self._problem = build_problem(
            chain,
            target,
            None,
            task=task,
            ee_link=ee_link,
            ee_point=ee_point,
            tol=1.0,
            max_iterations=1,
            time_budget=None,
            joint_limits=joint_limits,
            method="fi",
            searches=1,
            seed=0,
        )
        # dt = 1 in the gains: command() then returns v = Λ e itself (1/s), not a step.
        self._gains = IKGains(dt=1.0, lambda_p=lambda_p, lambda_o=lambda_o, gamma=gamma)
        self._theta: np.ndarray | None = None  # (B, n, m_e), B = 1 for one robot
        self._batch = False

    @property
    def theta(self) -> np.ndarray | None:
        """(n, m_e) or (B, n, m_e) the current estimate Θ₊ (a copy), None before the first call."""
        if self._theta is None:
            return None
        return self._theta.copy() if self._batch else self._theta[0].copy()

    def reset(self) -> None:
        """Forget Θ (the next call starts from Θ = 0, the paper's Θ(0))."""
        self._theta = None

    def compute(self, q: np.ndarray, target: np.ndarray, dt: float) -> np.ndarray:
        """The joint velocity q̇ for this step; advances Θ over dt.

        Args:
            q: (n,) configuration, rad or m; or (B, n) for a batch of B targets.
            target: (4, 4) pose or (3,) position (task "position"), or (B, 4, 4) / (B, 3).
            dt: The caller's step, s (> 0).

        Returns:
            (n,) or (B, n) q̇, rad/s or m/s. A batch of another size than the last call's starts from Θ = 0.

        Raises:
            ShapeError, InvalidParameterError: bad q, target or dt.
        """
        dt = check_scalar("dt", dt, low=0.0, low_inclusive=False)
        pb = self._problem
        p_target, quat_target, batch = _targets(pb.task, target)
        q = pb.chain.check_q(q)
        if q.ndim != 1 + batch or (batch and q.shape[0] != len(p_target)):
            n = pb.chain.n_dof
            raise ShapeError("q", q.shape, f"({len(p_target)}, {n}) like the targets" if batch else f"({n},)")
        q2 = q.reshape(-1, q.shape[-1])
        pb = dataclasses.replace(pb, p_target=p_target, quat_target=quat_target, batch=batch, q0=q2)
        p, R, J, _ = pb.kinematics(q2)
        e_p, e_o, _, to_vector = errors(pb, np.arange(len(q2)), p, R)
        K, v = command(pb, self._gains, q2, J, e_p, e_o, to_vector)  # v = Λ e (eqs. 11, 25)
        theta = self._theta
        if theta is None or theta.shape[0] != len(q2):
            theta = np.zeros((len(q2), K.shape[2], K.shape[1]))
        theta = integrate_theta(theta, K, self._gains.gamma, dt)  # eq. (18)
        q_dot = modified_control(theta, K, v)  # eq. (21)
        if pb.limits is not None:
            q_dot = clamp_velocity_unchecked(pb.limits, q2, q_dot, dt, np.arange(q2.shape[1]))
        self._theta, self._batch = theta, batch
        return q_dot if batch else q_dot[0]
