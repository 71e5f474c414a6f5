"""The single-target IK loop of :func:`fi_core.solve_ik`, on Python floats and the one-robot fast paths.

:func:`run_single` runs one element to its end from an :class:`ElementState`: a fresh one for a single
solve, or the state of a batch element when only a few are left (their per-iteration cost is lower here
than in a batch of that size). It makes the very decisions of ``fi_core.ik_batch`` (see
``fi_core.solve_ik``'s module docstring for the loop).
"""

from __future__ import annotations

import math

import numpy as np

from fi_core.control import dls_control, pinv_control
from fi_core.filtered_inverse import integrate_scalar_single
from fi_core.ik_diagnosis import diagnose
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import IKProblem
from fi_core.ik_result import CONVERGED, MAX_ITERATIONS, SINGULAR, TIME_BUDGET
from fi_core.ik_step import (
    STALL_PATIENCE,
    STALL_PROGRESS,
    end_of_search,
    kick_start,
    outwardness,
    stall_reason,
    stiffen,
)
from fi_core.joint_limits import objective_unchecked
from fi_core.quaternion import signed_error_floats


class ElementState:
    """Everything one element's solve carries from iteration to iteration (a batch keeps it per element)."""

    __slots__ = (
        *("accepted", "best_q", "best_r", "best_reason", "best_theta", "clipped", "iterations", "kick", "kicked"),
        *("gamma", "last", "limit", "undone", "q", "reason", "rim_stalls", "search", "search_best", "stall", "steps"),
        "theta",
    )

    def __init__(self, pb: IKProblem, q0: np.ndarray, max_step: float, gamma: float) -> None:
        self.reason = ""  # "" while searching, else the final reason
        self.iterations = 0  # updates of q, over every search
        self.search = 1  # the current search, from 1
        self.best_r, self.best_q, self.best_theta, self.best_reason = math.inf, q0, None, ""
        self.rim_stalls: list[float] = []  # residuals of the stalls at the rim (ik_step.end_of_search)
        self.kick = None  # the start of the next search after a singular stall
        self.kicked = False  # the current search started from a kick
        self.start(pb, q0, max_step, gamma)

    def start(self, pb: IKProblem, q: np.ndarray, max_step: float, gamma: float) -> None:
        """Begin a search at q."""
        self.q = q.copy()
        self.theta = np.zeros((pb.chain.n_dof, pb.m + (pb.limits is not None)))
        self.steps = self.stall = 0  # updates in this search; iterations without progress
        self.search_best = self.last = math.inf  # best residual of the search; residual at the accepted q
        self.accepted = self.q  # the last accepted q (trust region)
        self.undone = False  # the last step was undone: q is the accepted one again
        self.limit = max_step  # trust region: the largest joint step of the next iteration
        self.clipped = False  # the last step was clamped at a joint limit
        self.gamma = gamma  # the search's FI gain (ik_step.stiffen)

    def next_search(self, pb: IKProblem, max_step: float, gamma: float) -> bool:
        """Start the next search (from the kick, else the next seeded start); False when none is left."""
        if self.search > len(pb.starts):
            return False
        self.search += 1
        start = pb.starts[self.search - 2] if self.kick is None else self.kick
        self.kicked, self.kick = self.kick is not None, None
        self.start(pb, start, max_step, gamma)
        return True


def end_search(pb: IKProblem, st: ElementState, why: str, residual: float, flat, g: IKGains) -> None:
    """The element's search ended with diagnosis ``why`` ("" for none) at ``st.accepted``: conclude or go on.

    ``flat`` is the (n,) flat joint direction of a stall (``Diagnosis.joint_direction``), None otherwise.
    """
    reason, why = end_of_search(pb, 0, why, residual, st.rim_stalls)
    if reason:
        st.reason = reason
        return
    if why and residual <= st.best_r:
        st.best_reason = why
    if why == SINGULAR and not st.kicked:
        st.kick = kick_start(pb, st.accepted, flat)
    if not st.next_search(pb, g.max_step, g.gamma):
        st.reason = st.best_reason or MAX_ITERATIONS


def single_command(pb: IKProblem, g: IKGains, q: np.ndarray):
    """``(p, e_p, pos_err, angle, K₊, v₊ dt)`` of element 0 at one configuration q (n,) (eqs. 11, 23, 25, 34).

    The errors are in m and rad; v₊ dt is ``[Λ_p dt e_p; Λ_o dt angle axis]`` (and ``-f_l`` on the limit row).
    """
    p, R, J, _ = pb.kinematics.single(q)
    e_p = pb.p_target[0] - p
    pos_err = math.sqrt(e_p.dot(e_p))
    scale_p = g.lambda_p * g.dt
    if pb.task == "pose":
        quat_d = pb.quat_target[0]
        quat, e_o = signed_error_floats(quat_d, R)  # eq. (34), the short way round
        s = math.sqrt(e_o[0] * e_o[0] + e_o[1] * e_o[1] + e_o[2] * e_o[2])
        w = quat[0] * quat_d[0] + quat[1] * quat_d[1] + quat[2] * quat_d[2] + quat[3] * quat_d[3]
        angle = 2.0 * math.atan2(s, w)  # |e_o| = sin(angle / 2)
        to_vector = angle / s if s > 1e-300 else 2.0
        K = J
        v = np.concatenate((e_p * scale_p, np.multiply(e_o, to_vector * g.lambda_o * g.dt)))
    else:
        angle = 0.0
        K = J[:3]
        v = e_p * scale_p
    if pb.limits is not None:
        f, K_l = objective_unchecked(pb.limits, q, np.arange(len(q)))
        K = np.vstack((K, K_l))  # eq. (23)
        v = np.append(v, -f)  # eq. (25): the whole objective in one step
    return p, e_p, pos_err, angle, K, v


def finish_single(pb: IKProblem, g: IKGains, q: np.ndarray, theta: np.ndarray | None):
    """``(position error, angle, σ_min, filtered directions (m, m))`` at the returned q, with its Θ."""
    _, _, pos_err, angle, K, v = single_command(pb, g, q)
    if pb.method == "fi":
        theta = np.zeros(K.shape[::-1]) if theta is None else theta
        theta = integrate_scalar_single(theta, K, g.gamma, g.dt, "composite", "auto")
    d = diagnose(K[None], None if theta is None else theta[None], v[None], pb.m, pb.method, g, with_directions=True)
    return pos_err, angle, float(d.sigma_min[0]), d.filtered_directions[0]


def run_single(pb: IKProblem, g: IKGains, search_iterations: int, deadline: float, clock, st: ElementState) -> None:
    """Iterate element 0 of ``pb`` from ``st`` until it ends (``st.reason`` set); ``deadline`` on ``clock``."""
    m, method = pb.m, pb.method
    fi = method == "fi"
    tol_p, tol_o = pb.tol_position, pb.tol_orientation
    limits = pb.limits
    q, theta, limit, last, stall, clipped = st.q, st.theta, st.limit, st.last, st.stall, st.clipped
    gamma = st.gamma
    while True:
        p, e_p, pos_err, angle, K, v = single_command(pb, g, q)
        residual = math.sqrt(pos_err * pos_err + angle * angle)
        if residual < st.best_r:
            st.best_r, st.best_q, st.best_theta, st.best_reason = residual, q, theta, ""
        if pos_err <= tol_p and angle <= tol_o:
            st.reason, st.best_q, st.best_theta = CONVERGED, q, theta
            return
        if st.iterations >= pb.max_iterations:
            st.reason = MAX_ITERATIONS
            return
        if clock() > deadline:
            st.reason = TIME_BUDGET
            return
        why, flat = "", None
        if st.steps >= search_iterations:
            st.accepted = q
            end_search(pb, st, "", residual, None, g)
        elif residual > last and not st.undone:  # a trust region: the step raised the residual: undo it,
            q, limit = st.accepted, 0.5 * limit  # and halve the next
            stall += 1
            st.iterations += 1
            st.steps += 1
            st.undone = True
            continue
        else:
            # After an undo this is the accepted q again; its residual is not compared (a batch may evaluate it
            # in another batch composition, a few ulps off).
            if residual < last and not st.undone:
                limit = min(g.max_step, 2.0 * limit)
            last, st.accepted, st.undone = residual, q, False
            if residual < (1.0 - STALL_PROGRESS) * st.search_best:
                st.search_best, stall = residual, 0
            else:
                stall += 1
            if fi:
                theta = integrate_scalar_single(theta, K, gamma, g.dt, "composite", "auto")  # eq. (18)
            if stall >= STALL_PATIENCE:
                d = diagnose(K[None], None if theta is None else theta[None], v[None], m, method, g)
                outward = float(outwardness(pb, p, e_p, np.array(residual)))
                why = stall_reason(clipped, float(d.along_filtered[0]), outward)
                flat = d.joint_direction[0]
                stiffer = stiffen(pb, 0, why, gamma, residual)
                if stiffer is not None:
                    gamma, why = stiffer, ""
                if not why:
                    stall = 0
            if why:
                st.theta = theta
                end_search(pb, st, why, residual, flat, g)
            else:
                if fi:
                    dq = theta.dot(v.dot(K).dot(theta))  # eq. (21): dt Theta Theta^T K^T Lambda e
                elif method == "dls":
                    dq = dls_control(K, v, g.dls_delta, g.dls_w0)
                else:
                    dq = pinv_control(K, v)
                largest = float(np.abs(dq).max())
                if largest > limit:
                    dq *= limit / largest
                q = q + dq
                if limits is not None:
                    moved = q
                    q = np.clip(q, limits.lower, limits.upper)
                    clipped = bool((q != moved).any())
                st.iterations += 1
                st.steps += 1
                continue
        # The search ended: the element is done, or a new search has begun in st.
        if st.reason:
            return
        q, theta, limit, last, stall, clipped = st.q, st.theta, st.limit, st.last, st.stall, st.clipped
        gamma = st.gamma
