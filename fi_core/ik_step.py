"""The pieces of one IK iteration that the single and the batched loops share (``fi_core.solve_ik``).

Errors and the command of a batch, the stall rules and the final diagnosis: both loops call these, so a
batch makes exactly the decisions of single solves.
"""

from __future__ import annotations

import numpy as np

from fi_core.filtered_inverse import integrate_theta
from fi_core.ik_diagnosis import ALONG_FILTERED, diagnose
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import IKProblem
from fi_core.ik_result import JOINT_LIMIT, OUT_OF_REACH, REACH_AGREEMENT, SINGULAR
from fi_core.joint_limits import objective_unchecked
from fi_core.quaternion import from_matrix, orientation_error

STALL_PROGRESS = 1e-3
"""Relative decrease of the residual that counts as progress."""
STALL_PATIENCE = 6
"""Iterations without progress after which a search is diagnosed."""
KICK = 0.5
"""Joint step, rad, along the flat direction of a singular stall (``Diagnosis.joint_direction``) from which the
next search starts: a saddle of the residual (an elbow stretched towards a target slightly nearer) is left,
while the rim of the workspace draws the search back to the same residual."""
STIFFEN = 100.0
"""Factor on γ when a search stalls along filtered directions (see :func:`stiffen`)."""
GAMMA_STIFFEST = 1e11
"""Largest γ a search stiffens to, 1/(s m²) (γ dt = 1e8 m⁻² at the default dt: σ down to ~7e-5 inverted)."""
STIFFEN_BELOW = 1e-3
"""Residual (m and rad) below which a filtered stall stiffens rather than ends: the last digits of a
near-singular target, not the rim of the workspace (where inverting the weak direction only stalls)."""
OUTWARD = 0.9
"""Outwardness (:func:`outwardness`) from which a filtered stall is at the rim of the workspace."""

_RUNNING = ""  # a search that has not ended yet


def stall_reason(clipped: bool, along: float, outward: float) -> str:
    """The diagnosis of a stalled search, or _RUNNING when it is not explained (the search goes on).

    Args:
        clipped: The last step was clamped at a joint limit.
        along: Fraction of ‖e₊‖² in the filtered directions (``Diagnosis.along_filtered``).
        outward: Cosine between the position error and the direction from the first joint's origin to the
            point, times ``|e_p| / residual`` (:func:`outwardness`); near 1 for an arm stretched towards a
            target beyond its reach.

    Returns:
        JOINT_LIMIT, OUT_OF_REACH (a candidate: :func:`end_of_search` confirms it), SINGULAR or _RUNNING.
    """
    if clipped:
        return JOINT_LIMIT
    if along >= ALONG_FILTERED:
        return OUT_OF_REACH if outward >= OUTWARD else SINGULAR
    return _RUNNING


def outwardness(pb: IKProblem, p: np.ndarray, e_p: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """(b,) ``cos(e_p, p - o) |e_p| / residual`` with o the first joint's origin (see :func:`stall_reason`)."""
    radial = p - pb.shoulder
    norms = np.linalg.norm(radial, axis=-1) * np.linalg.norm(e_p, axis=-1)
    cos = np.sum(radial * e_p, axis=-1) / np.where(norms > 0.0, norms, 1.0)
    share = np.linalg.norm(e_p, axis=-1) / np.where(residual > 0.0, residual, 1.0)
    return cos * share


def end_of_search(pb: IKProblem, b: int, why: str, residual: float, rim_stalls: list[float]) -> tuple[str, str]:
    """``(final reason or "", diagnosis of this search)`` when element b's search ends with ``why``.

    "Out of reach" needs a proof: a singular stall with the target farther from the first joint than the
    chain can ever reach (``IKProblem.reach``), or, for the position task, a stall at the rim (``why``
    OUT_OF_REACH) that reproduces an earlier one's residual (``REACH_AGREEMENT``; the earlier ones are kept
    in ``rim_stalls``, changed in place). Any other stall at the rim counts as SINGULAR (a pose target
    near the rim can be reachable with another wrist or elbow branch).
    """
    if why in (SINGULAR, OUT_OF_REACH) and float(np.linalg.norm(pb.p_target[b] - pb.shoulder)) > pb.reach:
        return OUT_OF_REACH, why
    if why != OUT_OF_REACH:
        return "", why
    if pb.task == "position":
        if any(abs(residual - r) <= REACH_AGREEMENT * max(residual, r) for r in rim_stalls):
            return OUT_OF_REACH, why
        rim_stalls.append(residual)
    return "", SINGULAR


def _rotation_vector_scale(s: np.ndarray | float, w: np.ndarray | float):
    """``(angle, angle / s)`` for ``e_o`` of norm ``s = sin(angle / 2)`` and ``w = cos(angle / 2) >= 0``."""
    angle = 2.0 * np.arctan2(s, w)
    return angle, np.where(s > 1e-300, angle / np.where(s > 1e-300, s, 1.0), 2.0)


def errors(pb: IKProblem, idx: np.ndarray, p: np.ndarray, R: np.ndarray):
    """``(e_p, e_o, angle, to_vector)`` of elements ``idx`` at positions p (b, 3) and rotations R (b, 3, 3)."""
    e_p = pb.p_target[idx] - p
    if pb.task != "pose":
        return e_p, None, np.zeros(len(idx)), None
    quat_d = pb.quat_target[idx]
    quat = from_matrix(R)
    w = np.sum(quat * quat_d, axis=-1)
    quat = np.where(w[:, None] < 0.0, -quat, quat)  # the short way round
    e_o = orientation_error(quat_d, quat)  # eq. (34)
    angle, to_vector = _rotation_vector_scale(np.linalg.norm(e_o, axis=-1), np.abs(w))
    return e_p, e_o, angle, to_vector


def command(pb: IKProblem, g: IKGains, q, J, e_p, e_o, to_vector):
    """``(K₊, v₊ dt)`` of a batch: the task rows, the limit row when limits are given (eqs. 11, 23, 25)."""
    if pb.task == "pose":
        K = J
        v = np.concatenate((e_p * (g.lambda_p * g.dt), e_o * (to_vector * g.lambda_o * g.dt)[:, None]), axis=-1)
    else:
        K = J[:, :3]
        v = e_p * (g.lambda_p * g.dt)
    if pb.limits is not None:
        f, K_l = objective_unchecked(pb.limits, q, np.arange(pb.chain.n_dof))
        K = np.concatenate((K, K_l[:, None, :]), axis=1)  # eq. (23)
        v = np.concatenate((v, -f[:, None]), axis=1)  # eq. (25)
    return np.ascontiguousarray(K), v


def finish(pb: IKProblem, g: IKGains, q: np.ndarray, theta: np.ndarray | None):
    """Errors, σ_min and the filtered directions at the returned q (b, n), with its Θ (b, n, m_e)."""
    idx = np.arange(len(q)) if pb.batch else np.zeros(1, dtype=int)
    p, R, J, _ = pb.kinematics(q)
    e_p, e_o, angle, to_vector = errors(pb, idx, p, R)
    K, v = command(pb, g, q, J, e_p, e_o, to_vector)
    if pb.method == "fi":
        start = np.zeros(K.shape[:1] + K.shape[:0:-1]) if theta is None else theta
        theta = integrate_theta(start, K, g.gamma, g.dt)
    d = diagnose(K, theta, v, pb.m, pb.method, g, with_directions=True)
    return q, np.linalg.norm(e_p, axis=-1), angle, d.sigma_min, d.filtered_directions


def kick_start(pb: IKProblem, q: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(n,) the start of the search after a singular stall at q: ``q + KICK direction``, within the limits."""
    start = q + KICK * direction
    if pb.limits is not None:
        start = np.clip(start, pb.limits.lower, pb.limits.upper)
    return start


def stiffen(pb: IKProblem, b: int, why: str, gamma: float, residual: float) -> float | None:
    """The stiffer γ with which a search stalled along filtered directions goes on, or None to end it.

    A stall near a singular target is the FI doing its job, filtering the weak direction that the last
    digits of the solution need: γ × ``STIFFEN`` lowers the filter's cut-off σ ~ 1/sqrt(2 γ dt) tenfold,
    up to ``GAMMA_STIFFEST``; only below ``STIFFEN_BELOW``. Not for the baselines, a joint-limit stall, or a
    target beyond reach.
    """
    if pb.method != "fi" or why not in (SINGULAR, OUT_OF_REACH) or gamma * STIFFEN > GAMMA_STIFFEST:
        return None
    if residual >= STIFFEN_BELOW:
        return None
    if float(np.linalg.norm(pb.p_target[b] - pb.shoulder)) > pb.reach:
        return None
    return gamma * STIFFEN


def wrap_into_limits(chain, q: np.ndarray) -> np.ndarray:
    """(..., n) q with every revolute joint outside the chain's limits turned by a multiple of 2π into them,
    when one fits (the same pose: the returned solution reads within the URDF's range)."""
    two_pi = 2.0 * np.pi
    shifted = q + two_pi * np.ceil((chain.lower - q) / two_pi)  # the smallest equivalent >= lower
    fits = (chain._revolute > 0.0) & ((q < chain.lower) | (q > chain.upper)) & (shifted <= chain.upper)
    return np.where(fits, shifted, q)
