"""Inverse kinematics as a library call: :func:`solve_ik` runs the FI (or a baseline) to a static target.

One iteration is one closed-loop step on a static target with Newton-like gains (``fi_core.ik_gains``):
FK + Jacobian of the point (``PointKinematics``), the error ``e = [p_d - p; angle axis of R_d Rᵀ]``, the
exact FI update of Θ over dt (eq. 18, ``fi_core.exact_step``) and ``Δq = dt Θ Θᵀ Kᵀ Λ e`` (eqs. 11, 21),
scaled down to a trust region (undo and halve after a step that raised the residual), then clamped to the
joint limits when given (with the limit row of eqs. 23-25 in K₊). A *search* runs from one start until it
converges or stalls (the residual fell by less than ``ik_step.STALL_PROGRESS`` over ``STALL_PATIENCE``
iterations) at a diagnosed place (``fi_core.ik_diagnosis``): a joint held at a limit, or an error lying
along the directions the FI filters. Near the target such a stall first stiffens the FI (``ik_step.stiffen``);
otherwise the next search starts, from the stalled q kicked along its flat joint direction or from a seeded
random configuration. "Out of reach" needs a proof (``ik_step.end_of_search``); ``fi_core.ik_result`` lists
every reason. A search that makes slow, undiagnosed progress ends after ``search_iterations``.

A batch of targets (``fi_core.ik_batch``) runs the same decisions element by element, on one fi_core batch
(batch-last kinematics, stacked exact steps) of the elements still searching, until only a few are left
(they finish on the single-robot path, ``fi_core.ik_single``): each element sees exactly the starts and
decisions a single solve sees. The loop itself, with every threshold, is described in docs/ik.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from fi_core.exceptions import InvalidParameterError
from fi_core.ik_batch import run_batch
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import IKProblem, build_problem
from fi_core.ik_result import CONVERGED, MAX_ITERATIONS, IKResult
from fi_core.ik_single import ElementState, finish_single, run_single
from fi_core.ik_step import finish, wrap_into_limits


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
    deadline = math.inf if pb.time_budget is None else clock() + pb.time_budget
    st = ElementState(pb, pb.q0[0], g.max_step, g.gamma)
    run_single(pb, g, search_iterations, deadline, clock, st)
    return _finish_single(pb, g, st.best_q, st.best_theta, st.reason, st.iterations, st.search)


def _finish_single(pb: IKProblem, g: IKGains, q, theta, reason: str, iterations: int, searches: int) -> IKResult:
    q = wrap_into_limits(pb.chain, q)
    pos_err, angle, sigma_min, directions = finish_single(pb, g, q, theta)
    success = pos_err <= pb.tol_position and angle <= pb.tol_orientation
    return IKResult(
        q=q,
        success=success,
        reason=CONVERGED if success else (reason if reason != CONVERGED else MAX_ITERATIONS),
        iterations=int(iterations),
        searches=int(searches),
        position_error=pos_err,
        orientation_error=angle,
        sigma_min=sigma_min,
        filtered_directions=directions,
    )


def _solve_batch(pb: IKProblem, g: IKGains, search_iterations: int, clock) -> IKResult:
    state = run_batch(pb, g, search_iterations, clock)
    q_out, pos_err, ang_err, sigma_min, directions = finish(
        pb, g, wrap_into_limits(pb.chain, state.best_q), state.best_theta
    )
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
