"""Inverse kinematics as a library call: :func:`solve_ik` runs the FI (or a baseline) to a static target.

One iteration is one closed-loop step on a static target with Newton-like gains (``fi_core.ik_gains``):
FK + Jacobian of the point (``PointKinematics``), the error ``e = [p_d - p; angle axis of R_d Rᵀ]``, the
exact FI update of Θ over dt (eq. 18, ``fi_core.exact_step``) and ``Δq = dt Θ Θᵀ Kᵀ Λ e`` (eqs. 11, 21),
scaled down to ``max_step``, then clamped to the joint limits when given (with the limit row of eqs. 23-25
in K₊). A *search* runs from one start until it converges or stalls (the residual ‖e‖ fell by less than
``STALL_PROGRESS`` over ``STALL_PATIENCE`` iterations) at a diagnosed place (``fi_core.ik_diagnosis``): a
joint held at a limit, or an error lying along the directions the FI filters. Then the next search starts
from a seeded random configuration; two filtered stalls at the same residual mean "out of reach"
(``fi_core.ik_result`` lists every reason). A search that makes slow, undiagnosed progress ends after
``search_iterations``.

A batch of targets runs the same decisions element by element, on one fi_core batch (batch-last
kinematics, stacked exact steps): the elements still searching are gathered each iteration, and each
element sees exactly the starts and decisions a single solve sees.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from fi_core.control import dls_control, pinv_control
from fi_core.exceptions import InvalidParameterError
from fi_core.filtered_inverse import integrate_scalar_single
from fi_core.ik_batch import run_batch
from fi_core.ik_diagnosis import diagnose
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import IKProblem, build_problem
from fi_core.ik_result import CONVERGED, MAX_ITERATIONS, SINGULAR, TIME_BUDGET, IKResult
from fi_core.ik_step import (
    _RUNNING,
    STALL_PATIENCE,
    STALL_PROGRESS,
    end_of_search,
    finish,
    kick_start,
    outwardness,
    stall_reason,
)
from fi_core.joint_limits import objective_unchecked
from fi_core.quaternion import signed_error_floats


def solve_ik(
    chain,
    target,
    q0=None,
    *,
    task: str = "pose",
    ee_link: str | int | None = None,
    ee_point=None,
    tol: float | tuple[float, float] = 1e-6,
    max_iterations: int = 1000,
    time_budget: float | None = None,
    joint_limits=None,
    method: str = "fi",
    searches: int = 20,
    search_iterations: int = 50,
    seed: int = 0,
    clock: Callable[[], float] = time.perf_counter,
    **gains,
) -> IKResult:
    """Solve the inverse kinematics of one point of a chain (module docstring).

    Args:
        chain: A :class:`fi_core.Chain` (``robots.load("ur5").chain``).
        target: (4, 4) pose ``T_world_point`` (task "pose") or (3,) position, m (task "position"); or a
            batch (B, 4, 4) / (B, 3): then everything runs as one batch and every result field gains a
            leading B.
        q0: (n,) start of the first search, rad or m (or (B, n) for a batch); default zeros (within limits).
        task: "pose" or "position".
        ee_link: Link of the controlled point (name or index); default the chain's last link.
        ee_point: (3,) the point in that link's frame, m; default its origin.
        tol: Tolerance on both errors (m and rad), or a pair (position m, orientation rad).
        max_iterations: Updates of q allowed in all, over every search.
        time_budget: Wall-clock budget, s (checked once per iteration); None for none.
        joint_limits: None, True (the chain's limits), or a :class:`fi_core.JointLimits`: the limit row of
            eqs. 23-25 joins K₊ and every step is clamped into the limits.
        method: "fi" (eqs. 18, 21), "dls" or "pinv" (the same loop with the baseline's step).
        searches: Searches allowed: the first from q0, the others from seeded random configurations within
            the limits (RTB ``ik_LM``'s ``slimit``).
        search_iterations: Iterations after which a search that neither converged nor stalled gives up.
        seed: Seed of the random starts (the same for every element of a batch).
        clock: Monotonic clock, s (injected by tests of the time budget).
        **gains: Fields of :class:`fi_core.IKGains` (``dt`` s, ``lambda_p`` and ``lambda_o`` 1/s, ``gamma``
            1/(s m²), ``max_step`` rad, ``dls_delta``, ``dls_w0``); the defaults make each step Newton-like.

    Returns:
        An :class:`fi_core.IKResult`; ``success`` only when both tolerances hold.

    Raises:
        ShapeError, InvalidParameterError: a bad argument (shape, NaN/inf, non-rigid target, unknown link,
            task, method or gain), named with its valid choices.
    """
    settings = IKGains.from_keywords(gains)
    problem = build_problem(
        chain,
        target,
        q0,
        task=task,
        ee_link=ee_link,
        ee_point=ee_point,
        tol=tol,
        max_iterations=max_iterations,
        time_budget=time_budget,
        joint_limits=joint_limits,
        method=method,
        searches=searches,
        seed=seed,
    )
    if (
        isinstance(search_iterations, bool)
        or not isinstance(search_iterations, (int, np.integer))
        or search_iterations < 1
    ):
        raise InvalidParameterError("search_iterations", search_iterations, "an integer >= 1")
    if not callable(clock):
        raise InvalidParameterError("clock", clock, "a callable returning seconds")
    if problem.batch:
        return _solve_batch(problem, settings, int(search_iterations), clock)
    return _solve_single(problem, settings, int(search_iterations), clock)


# ---------------------------------------------------------------------- one target
def _solve_single(pb: IKProblem, g: IKGains, search_iterations: int, clock) -> IKResult:
    chain, kin = pb.chain, pb.kinematics.single
    n, m = chain.n_dof, pb.m
    pose = pb.task == "pose"
    p_d = pb.p_target[0]
    quat_d = pb.quat_target[0] if pose else None
    scale_p, scale_o = g.lambda_p * g.dt, g.lambda_o * g.dt
    limits = pb.limits
    all_joints = np.arange(n)
    m_e = m + (limits is not None)
    deadline = math.inf if pb.time_budget is None else clock() + pb.time_budget
    fi, method = pb.method == "fi", pb.method
    iterations, rim_stalls = 0, []
    best_r, best_q, best_theta, best_reason = math.inf, pb.q0[0], None, _RUNNING
    reason = _RUNNING
    search = 0
    kick = None  # the start of the next search after a singular stall
    for search in range(1, len(pb.starts) + 2):
        if search == 1:
            q = pb.q0[0].copy()
        else:
            q = pb.starts[search - 2].copy() if kick is None else kick
        kicked, kick = kick is not None, None
        theta = np.zeros((n, m_e))
        search_best, stall, clipped, steps = math.inf, 0, False, 0
        limit, last, accepted = g.max_step, math.inf, q
        search_reason = _RUNNING
        while True:
            p, R, J, _ = kin(q)
            e_p = p_d - p
            pos_err = math.sqrt(e_p.dot(e_p))
            if pose:
                quat, e_o = signed_error_floats(quat_d, R)
                s = math.sqrt(e_o[0] * e_o[0] + e_o[1] * e_o[1] + e_o[2] * e_o[2])
                w = quat[0] * quat_d[0] + quat[1] * quat_d[1] + quat[2] * quat_d[2] + quat[3] * quat_d[3]
                angle = 2.0 * math.atan2(s, w)
                to_vector = angle / s if s > 1e-300 else 2.0
            else:
                angle = 0.0
            residual = math.sqrt(pos_err * pos_err + angle * angle)
            if residual < best_r:
                best_r, best_q, best_theta, best_reason = residual, q, theta, _RUNNING
            if pos_err <= pb.tol_position and angle <= pb.tol_orientation:
                return _finish_single(pb, g, q, theta, CONVERGED, iterations, search)
            if iterations >= pb.max_iterations:
                reason = MAX_ITERATIONS
                break
            if clock() > deadline:
                reason = TIME_BUDGET
                break
            if steps >= search_iterations:
                break
            if residual > last:  # a trust region: the step raised the residual, so undo it and halve the next
                q, limit = accepted, 0.5 * limit
                stall, iterations, steps = stall + 1, iterations + 1, steps + 1
                continue
            if residual < last:  # (equal: the undone step's q evaluated again)
                limit = min(g.max_step, 2.0 * limit)
            last, accepted = residual, q
            if residual < (1.0 - STALL_PROGRESS) * search_best:
                search_best, stall = residual, 0
            else:
                stall += 1
            if pose:
                K = J
                v = np.concatenate((e_p * scale_p, np.multiply(e_o, to_vector * scale_o)))
            else:
                K = J[:3]
                v = e_p * scale_p
            if limits is not None:
                f, K_l = objective_unchecked(limits, q, all_joints)
                K = np.vstack((K, K_l))  # eq. (23)
                v = np.append(v, -f)  # eq. (25): the whole objective in one step
            if fi:
                theta = integrate_scalar_single(theta, K, g.gamma, g.dt, "composite", "auto")  # eq. (18)
            if stall >= STALL_PATIENCE:
                d = diagnose(K[None], theta[None], v[None], m, method, g)
                along = float(d.along_filtered[0])
                outward = float(outwardness(pb, p, e_p, np.array(residual)))
                search_reason = stall_reason(clipped, along, outward)
                if search_reason:
                    break
                stall = 0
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
            iterations += 1
            steps += 1
        if reason:  # a budget ran out
            break
        if search_reason:
            reason, why = end_of_search(pb, 0, search_reason, residual, rim_stalls)
            if reason:
                break
            if why == SINGULAR and not kicked:
                kick = kick_start(pb, q, d.joint_direction[0])
            if residual <= best_r:
                best_reason = why
    if not reason:
        reason = best_reason or MAX_ITERATIONS
    return _finish_single(pb, g, best_q, best_theta, reason, iterations, search)


def _finish_single(pb: IKProblem, g: IKGains, q, theta, reason: str, iterations: int, searches: int) -> IKResult:
    batch = finish(pb, g, q[None], None if theta is None else theta[None])
    q_out, pos_err, ang_err, sigma_min, directions = batch
    success = bool(pos_err[0] <= pb.tol_position and ang_err[0] <= pb.tol_orientation)
    return IKResult(
        q=q_out[0],
        success=success,
        reason=CONVERGED if success else (reason if reason != CONVERGED else MAX_ITERATIONS),
        iterations=int(iterations),
        searches=int(searches),
        position_error=float(pos_err[0]),
        orientation_error=float(ang_err[0]),
        sigma_min=float(sigma_min[0]),
        filtered_directions=directions[0],
    )


# ---------------------------------------------------------------------- a batch of targets
def _solve_batch(pb: IKProblem, g: IKGains, search_iterations: int, clock) -> IKResult:
    state = run_batch(pb, g, search_iterations, clock)
    q_out, pos_err, ang_err, sigma_min, directions = finish(pb, g, state.best_q, state.best_theta)
    success = (pos_err <= pb.tol_position) & (ang_err <= pb.tol_orientation)
    reason = np.where(success, CONVERGED, np.where(state.reason == CONVERGED, MAX_ITERATIONS, state.reason))
    return IKResult(
        q=q_out,
        success=success,
        reason=reason.astype(str),
        iterations=state.iterations,
        searches=state.search,
        position_error=pos_err,
        orientation_error=ang_err,
        sigma_min=sigma_min,
        filtered_directions=directions,
    )
