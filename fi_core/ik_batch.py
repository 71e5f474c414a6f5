"""The batched IK loop of :func:`fi_core.solve_ik`: B targets as one fi_core batch, no loop over targets.

Each iteration gathers the elements still searching, runs the batch-last kinematics, the stacked exact FI
step and the modified law on them at once, and makes for each element the decisions a single solve makes
(``fi_core.solve_ik``: convergence, budgets, stalls, restarts from the same seeded starts). Only the rare
end of a search is handled element by element.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from fi_core.control import dls_control, modified_control, pinv_control
from fi_core.filtered_inverse import integrate_theta
from fi_core.ik_diagnosis import diagnose
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import IKProblem
from fi_core.ik_result import CONVERGED, MAX_ITERATIONS, SINGULAR, TIME_BUDGET
from fi_core.ik_single import ElementState, run_single
from fi_core.ik_step import (
    STALL_PATIENCE,
    STALL_PROGRESS,
    command,
    end_of_search,
    errors,
    kick_start,
    outwardness,
    stall_reason,
    stiffen,
)

HANDOFF = 12
"""Elements left from which the batch hands them over to the single-robot path (whose iteration is cheaper
than a batch's of a few elements, where Python overhead is all the cost)."""


@dataclass
class BatchState:
    """The per-element state of a batched solve (B elements)."""

    q: np.ndarray
    """(B, n) current configurations."""
    theta: np.ndarray
    """(B, n, m_e) FI estimates."""
    best_q: np.ndarray
    """(B, n) lowest-residual configuration so far."""
    best_theta: np.ndarray
    """(B, n, m_e) the estimate at best_q."""
    best_r: np.ndarray
    """(B,) its residual sqrt(|e_p|² + angle²)."""
    best_reason: np.ndarray
    """(B,) object: the diagnosis of the search that stalled at best_q ("" if none)."""
    reason: np.ndarray
    """(B,) object: "" while searching, else the final reason."""
    search: np.ndarray
    """(B,) current search, from 1."""
    iterations: np.ndarray
    """(B,) updates of q so far."""
    steps: np.ndarray = field(init=False)
    """(B,) updates in the current search."""
    stall: np.ndarray = field(init=False)
    """(B,) iterations without progress."""
    search_best: np.ndarray = field(init=False)
    """(B,) best residual of the current search."""
    clipped: np.ndarray = field(init=False)
    """(B,) the last step was clamped at a joint limit."""
    gamma: np.ndarray = field(init=False)
    """(B,) each search's FI gain (``ik_step.stiffen``), 1/(s m²)."""
    limit: np.ndarray = field(init=False)
    """(B,) trust region: the largest joint step of the next iteration."""
    last: np.ndarray = field(init=False)
    """(B,) residual at the last accepted q."""
    accepted: np.ndarray = field(init=False)
    """(B, n) the last accepted q."""
    undone: np.ndarray = field(init=False)
    """(B,) the last step was undone: q is the accepted one again."""
    kick: list = field(init=False)
    """Per element, the start of its next search after a singular stall (None: the next seeded start)."""
    kicked: np.ndarray = field(init=False)
    """(B,) the current search started from a kick."""
    stalls: list = field(init=False)
    """Per element, the residuals of its stalls at the rim (``ik_step.end_of_search``)."""

    def __post_init__(self) -> None:
        B = len(self.q)
        self.steps = np.zeros(B, dtype=int)
        self.stall = np.zeros(B, dtype=int)
        self.search_best = np.full(B, math.inf)
        self.clipped = np.zeros(B, dtype=bool)
        self.limit = np.zeros(B)
        self.gamma = np.zeros(B)
        self.last = np.full(B, math.inf)
        self.accepted = self.q.copy()
        self.undone = np.zeros(B, dtype=bool)
        self.stalls = [[] for _ in range(B)]
        self.kick = [None] * B
        self.kicked = np.zeros(B, dtype=bool)

    def restart(self, b: int, pb: IKProblem, g: IKGains) -> None:
        """Start element b's next search from the next seeded start."""
        self.search[b] += 1
        kick = self.kick[b]
        self.q[b] = pb.starts[self.search[b] - 2] if kick is None else kick
        self.kicked[b], self.kick[b] = kick is not None, None
        self.theta[b] = 0.0
        self.steps[b] = self.stall[b] = 0
        self.search_best[b] = math.inf
        self.clipped[b] = self.undone[b] = False
        self.limit[b], self.last[b], self.gamma[b] = g.max_step, math.inf, g.gamma


def _new_state(pb: IKProblem) -> BatchState:
    B, n = pb.q0.shape
    m_e = pb.m + (pb.limits is not None)
    theta = np.zeros((B, n, m_e))
    return BatchState(
        q=pb.q0.copy(),
        theta=theta,
        best_q=pb.q0.copy(),
        best_theta=theta.copy(),
        best_r=np.full(B, math.inf),
        best_reason=np.full(B, "", dtype=object),
        reason=np.full(B, "", dtype=object),
        search=np.ones(B, dtype=int),
        iterations=np.zeros(B, dtype=int),
    )


def run_batch(pb: IKProblem, g: IKGains, search_iterations: int, clock) -> BatchState:
    """Run every element to its end (module docstring); returns the final state."""
    st = _new_state(pb)
    st.limit[:] = g.max_step
    st.gamma[:] = g.gamma
    deadline = math.inf if pb.time_budget is None else clock() + pb.time_budget
    while True:
        a = np.flatnonzero(st.reason == "")
        if len(a) <= HANDOFF:
            for b in a:
                _finish_alone(pb, g, search_iterations, deadline, clock, st, int(b))
            return st
        q = st.q[a]
        p, R, J, _ = pb.kinematics(q)
        e_p, e_o, angle, to_vector = errors(pb, a, p, R)
        pos_err = np.linalg.norm(e_p, axis=-1)
        residual = np.sqrt(pos_err * pos_err + angle * angle)
        better = residual < st.best_r[a]
        if better.any():
            i = a[better]
            st.best_r[i], st.best_q[i], st.best_theta[i], st.best_reason[i] = (
                residual[better],
                q[better],
                st.theta[i],
                "",
            )
        converged = (pos_err <= pb.tol_position) & (angle <= pb.tol_orientation)
        if converged.any():
            i = a[converged]
            st.reason[i] = CONVERGED
            st.best_q[i], st.best_theta[i] = q[converged], st.theta[i]
        out = ~converged & (st.iterations[a] >= pb.max_iterations)
        st.reason[a[out]] = MAX_ITERATIONS
        going = ~converged & ~out
        if going.any() and clock() > deadline:
            st.reason[a[going]] = TIME_BUDGET
            going[:] = False
        capped = going & (st.steps[a] >= search_iterations)
        going &= ~capped
        ended = {int(b): "" for b in a[capped]}  # element -> its search's diagnosis
        flat = {}  # element -> its flat joint direction at a stall
        # The trust region (as in the single loop): a step that raised the residual is undone, the next halved.
        gi = np.flatnonzero(going)  # positions in a
        c = a[gi]
        r = residual[gi]
        rejected = (r > st.last[c]) & ~st.undone[c]
        if rejected.any():
            k = c[rejected]
            st.q[k], st.limit[k] = st.accepted[k], 0.5 * st.limit[k]
            st.stall[k] += 1
            st.iterations[k] += 1
            st.steps[k] += 1
            st.undone[k] = True
            gi, c, r = gi[~rejected], c[~rejected], r[~rejected]
        grow = (r < st.last[c]) & ~st.undone[c]  # after an undo the residual is not compared (see ik_single)
        st.limit[c] = np.where(grow, np.minimum(g.max_step, 2.0 * st.limit[c]), st.limit[c])
        st.last[c], st.accepted[c], st.undone[c] = r, q[gi], False
        if len(c):
            progress = r < (1.0 - STALL_PROGRESS) * st.search_best[c]
            st.search_best[c] = np.where(progress, r, st.search_best[c])
            st.stall[c] = np.where(progress, 0, st.stall[c] + 1)
            e_o_g = None if e_o is None else e_o[gi]
            K, v = command(pb, g, q[gi], J[gi], e_p[gi], e_o_g, None if to_vector is None else to_vector[gi])
            theta = None
            if pb.method == "fi":
                theta = integrate_theta(st.theta[c], K, st.gamma[c], g.dt)  # eq. (18), one stacked exact step
                st.theta[c] = theta
            stalled = np.flatnonzero(st.stall[c] >= STALL_PATIENCE)
            if len(stalled):
                s = stalled
                d = diagnose(K[s], None if theta is None else theta[s], v[s], pb.m, pb.method, g)
                outward = outwardness(pb, p[gi[s]], e_p[gi[s]], r[s])
                keep = np.ones(len(c), dtype=bool)
                for j, k in enumerate(s):
                    why = stall_reason(bool(st.clipped[c[k]]), float(d.along_filtered[j]), float(outward[j]))
                    stiffer = stiffen(pb, int(c[k]), why, float(st.gamma[c[k]]), float(r[k]))
                    if stiffer is not None:
                        st.gamma[c[k]], why = stiffer, ""
                    if why:
                        ended[int(c[k])] = why
                        flat[int(c[k])] = d.joint_direction[j]
                        keep[k] = False
                    else:
                        st.stall[c[k]] = 0
                c, K, v, theta = c[keep], K[keep], v[keep], None if theta is None else theta[keep]
            _step(pb, g, st, c, K, v, theta)
        for b, why in ended.items():
            _end_search(pb, st, b, why, float(residual[np.searchsorted(a, b)]), g, flat.get(b))


def _finish_alone(pb: IKProblem, g: IKGains, search_iterations: int, deadline: float, clock, st, b: int) -> None:
    """Run element b to its end on the single-robot path, from its state in the batch, and store the outcome."""
    one = dataclasses.replace(
        pb,
        p_target=pb.p_target[b : b + 1],
        quat_target=None if pb.quat_target is None else pb.quat_target[b : b + 1],
        q0=pb.q0[b : b + 1],
        batch=False,
    )
    es = ElementState(one, st.q[b], g.max_step, g.gamma)
    for name in ("search_best", "last", "limit", "gamma", "best_r", "kicked", "undone", "iterations", "search"):
        setattr(es, name, getattr(st, name)[b].item())  # Python scalars, as a single solve keeps them
    es.steps, es.stall, es.clipped = int(st.steps[b]), int(st.stall[b]), bool(st.clipped[b])
    es.q, es.theta, es.accepted = st.q[b].copy(), st.theta[b].copy(), st.accepted[b].copy()
    es.best_q, es.best_theta = st.best_q[b].copy(), st.best_theta[b].copy()
    es.kick, es.rim_stalls = st.kick[b], st.stalls[b]
    run_single(one, g, search_iterations, deadline, clock, es)
    st.reason[b], st.iterations[b], st.search[b] = es.reason, es.iterations, es.search
    st.best_q[b] = es.best_q
    st.best_theta[b] = 0.0 if es.best_theta is None else es.best_theta


def _step(pb: IKProblem, g: IKGains, st: BatchState, c: np.ndarray, K, v, theta) -> None:
    """``Δq`` of elements c (eq. 21 or a baseline), scaled to max_step, clamped into the limits."""
    if not len(c):
        return
    if pb.method == "fi":
        dq = modified_control(theta, K, v)  # eq. (21)
    elif pb.method == "dls":
        dq = dls_control(K, v, g.dls_delta, g.dls_w0)
    else:
        dq = pinv_control(K, v)
    largest = np.abs(dq).max(axis=-1)
    limit = st.limit[c]
    dq *= np.where(largest > limit, limit / np.where(largest > 0.0, largest, 1.0), 1.0)[:, None]
    q = st.q[c] + dq
    if pb.limits is not None:
        moved = q
        q = np.clip(q, pb.limits.lower, pb.limits.upper)
        st.clipped[c] = (q != moved).any(axis=-1)
    st.q[c] = q
    st.iterations[c] += 1
    st.steps[c] += 1


def _end_search(pb: IKProblem, st: BatchState, b: int, why: str, residual: float, g: IKGains, flat) -> None:
    """Element b's search ended with diagnosis ``why`` ("" for none): conclude or restart."""
    reason, why = end_of_search(pb, b, why, residual, st.stalls[b])
    if reason:
        st.reason[b] = reason
        return
    if why and residual <= st.best_r[b]:
        st.best_reason[b] = why
    if why == SINGULAR and not st.kicked[b]:
        st.kick[b] = kick_start(pb, st.accepted[b], flat)
    if st.search[b] <= len(pb.starts):
        st.restart(b, pb, g)
    else:
        st.reason[b] = st.best_reason[b] or MAX_ITERATIONS
