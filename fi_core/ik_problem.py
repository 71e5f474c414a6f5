"""One IK problem, checked once: :class:`IKProblem` turns :func:`fi_core.solve_ik`'s arguments into arrays.

Every check names the argument, what it received and what it accepts (the project's own exceptions);
nothing here runs inside the solver's loop.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from fi_core import quaternion
from fi_core.chain import Chain
from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.joint_limits import JointLimits
from fi_core.point_kinematics import PointKinematics
from fi_core.task import TASKS
from fi_core.validation import check_array, check_choice, check_scalar

IK_METHODS = ("fi", "dls", "pinv")
"""Methods of :func:`fi_core.solve_ik`: the FI (eqs. 18, 21) and the two baselines on the same loop."""
RIGID_TOL = 1e-6
"""Largest deviation of a target's ``R Rᵀ`` from I (and of its last row from [0, 0, 0, 1]) accepted."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class IKProblem:
    """The validated inputs of one (batched) solve."""

    chain: Chain
    kinematics: PointKinematics
    """FK + Jacobian of the controlled point (the hot loop's fused path)."""
    task: str
    """"pose" or "position"."""
    method: str
    """One of ``IK_METHODS``."""
    p_target: np.ndarray
    """(B, 3) target positions, m."""
    quat_target: np.ndarray | None
    """(B, 4) target orientations, unit wxyz (None for the position task)."""
    batch: bool
    """False when one target was given (B = 1 then, and the result has no leading axis)."""
    q0: np.ndarray
    """(B, n) start of the first search."""
    tol_position: float
    """m."""
    tol_orientation: float
    """rad."""
    limits: JointLimits | None
    """Joint limits to respect (the limit row of eqs. 23-25 plus a clamp), or None."""
    starts: np.ndarray
    """(searches - 1, n) starts of the later searches: uniform within the limits (clipped to ±π), seeded."""
    max_iterations: int
    time_budget: float | None
    shoulder: np.ndarray
    """(3,) world origin of the first actuated joint (fixed whatever q): the centre of the reach test."""
    reach: float
    """An upper bound on the point's distance from ``shoulder`` over every q, m (:func:`reach_bound`)."""

    @property
    def m(self) -> int:
        """Task rows: 6 (pose) or 3 (position)."""
        return 6 if self.task == "pose" else 3


def _count(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise InvalidParameterError(name, value, f"an integer >= {low}")
    return int(value)


def _rigid(T: np.ndarray) -> np.ndarray:
    """(B,) whether each (B, 4, 4) T is a rigid transform (within ``RIGID_TOL``)."""
    R = T[:, :3, :3]
    if len(T) == 1:  # one target: the determinant on floats (np.linalg.det costs more than the whole check)
        (a, b, c), (d, e, f), (g, h, i) = R[0].tolist()
        det = np.array([a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)])
    else:
        det = np.linalg.det(R)
    orthogonal = np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2)) <= RIGID_TOL
    bottom = np.abs(T[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) <= RIGID_TOL
    return orthogonal & bottom & (det > 0.0)


def _targets(task: str, target) -> tuple[np.ndarray, np.ndarray | None, bool]:
    trailing, expected = (
        ((3,), "(3,) or (B, 3) for the position task")
        if task == "position"
        else ((4, 4), "(4, 4) or (B, 4, 4) for the pose task")
    )
    try:
        arr = check_array("target", target, trailing)
    except ShapeError as err:
        raise ShapeError("target", err.shape, expected) from None
    if arr.ndim > len(trailing) + 1:
        raise ShapeError("target", arr.shape, expected)
    if task == "position":
        return arr.reshape(-1, 3), None, arr.ndim == 2
    T = arr.reshape(-1, 4, 4)
    good = _rigid(T)
    if not good.all():
        bad = int(np.flatnonzero(~good)[0])
        name = f"target[{bad}]" if arr.ndim == 3 else "target"
        raise InvalidParameterError(
            name,
            T[bad],
            f"a rigid transform: a rotation (R Rᵀ = I within {RIGID_TOL:g}, det R = +1) and last row 0 0 0 1",
        )
    quat = quaternion.from_matrix(T[0, :3, :3])[None] if len(T) == 1 else quaternion.from_matrix(T[:, :3, :3])
    return T[:, :3, 3].copy(), quat, arr.ndim == 3


def _tolerances(tol) -> tuple[float, float]:
    valid = "a positive number (m and rad) or a pair (position m, orientation rad)"
    if np.ndim(tol) == 0:
        value = check_scalar("tol", tol, low=0.0, low_inclusive=False)
        return value, value
    if np.shape(tol) != (2,):
        raise InvalidParameterError("tol", tol, valid)
    return tuple(check_scalar("tol", t, low=0.0, low_inclusive=False) for t in tol)  # type: ignore[return-value]


def _limits(chain: Chain, joint_limits) -> JointLimits | None:
    if joint_limits is None or joint_limits is False:
        return None
    if joint_limits is True:
        return JointLimits.from_chain(chain)
    if not isinstance(joint_limits, JointLimits) or joint_limits.n != chain.n_dof:
        raise InvalidParameterError(
            "joint_limits",
            joint_limits,
            f"None, True (the chain's own limits) or a JointLimits of {chain.n_dof} joints",
        )
    return joint_limits


def build_problem(
    chain: Chain,
    target,
    q0,
    *,
    task: str,
    ee_link,
    ee_point,
    tol,
    max_iterations,
    time_budget,
    joint_limits,
    method: str,
    searches,
    seed,
) -> IKProblem:
    """Check every argument of :func:`fi_core.solve_ik` (see there) and build the problem.

    Raises:
        ShapeError, InvalidParameterError: naming the argument, the value and the valid choices.
    """
    if not isinstance(chain, Chain):
        raise InvalidParameterError("chain", chain, "a fi_core.Chain (e.g. robots.load('ur5').chain)")
    check_choice("task", task, TASKS)
    check_choice("method", method, IK_METHODS)
    try:
        link = chain.link_index(len(chain.link_names) - 1 if ee_link is None else ee_link)
    except InvalidParameterError as err:
        raise InvalidParameterError("ee_link", ee_link, err.valid) from None
    point = np.zeros(3) if ee_point is None else check_array("ee_point", ee_point, (3,))
    if point.shape != (3,):
        raise ShapeError("ee_point", point.shape, "(3,)")
    kinematics, shoulder, reach = _point_constants(chain, link, point)
    p_target, quat_target, batch = _targets(task, target)
    B, n = p_target.shape[0], chain.n_dof
    limits = _limits(chain, joint_limits)
    lower = np.maximum(chain.lower if limits is None else limits.lower, -math.pi)
    upper = np.minimum(chain.upper if limits is None else limits.upper, math.pi)
    if q0 is None:
        q0 = np.clip(np.zeros(n), chain.lower, chain.upper)
    q0 = chain.check_q(q0, "q0")
    if q0.ndim > 2 or (q0.ndim == 2 and (not batch or q0.shape[0] != B)):
        raise ShapeError("q0", q0.shape, f"({n},)" + (f" or ({B}, {n}) like the target's batch" if batch else ""))
    tol_position, tol_orientation = _tolerances(tol)
    searches = _count("searches", searches, 1)
    if time_budget is not None:
        time_budget = check_scalar("time_budget", time_budget, low=0.0, low_inclusive=False)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidParameterError("seed", seed, "a non-negative integer")
    starts = _starts(int(seed), searches, lower, upper)
    return IKProblem(
        chain=chain,
        kinematics=kinematics,
        task=task,
        method=method,
        p_target=p_target,
        quat_target=quat_target,
        batch=batch,
        q0=np.broadcast_to(q0, (B, n)).copy(),
        tol_position=tol_position,
        tol_orientation=tol_orientation if task == "pose" else math.inf,
        limits=limits,
        starts=starts,
        max_iterations=_count("max_iterations", max_iterations, 1),
        time_budget=time_budget,
        shoulder=shoulder,
        reach=reach,
    )


# Per chain, what a solve needs of its controlled point, built once (a solve is often a few hundred µs).
_POINTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_STARTS: dict = {}
_MAX_STARTS = 64


def _point_constants(chain: Chain, link: int, point: np.ndarray) -> tuple[PointKinematics, np.ndarray, float]:
    """``(kinematics, shoulder, reach)`` of a point of a chain (cached per chain, link and point)."""
    per_chain = _POINTS.setdefault(chain, {})
    key = (link, point.tobytes())
    found = per_chain.get(key)
    if found is None:
        kinematics = PointKinematics(chain, link, point)
        shoulder = chain.forward(np.zeros(chain.n_dof)).T_world_joint[0, :3, 3].copy()
        shoulder.setflags(write=False)
        found = per_chain[key] = (kinematics, shoulder, reach_bound(kinematics))
    return found


def _starts(seed: int, searches: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(searches - 1, n) seeded uniform starts within [lower, upper] (cached, read-only)."""
    key = (seed, searches, lower.tobytes(), upper.tobytes())
    found = _STARTS.get(key)
    if found is None:
        if len(_STARTS) >= _MAX_STARTS:
            _STARTS.clear()
        found = _STARTS[key] = np.random.default_rng(seed).uniform(lower, upper, (searches - 1, len(lower)))
        found.setflags(write=False)
    return found


def reach_bound(kinematics: PointKinematics) -> float:
    """An upper bound on the distance from the first joint's origin to the point over every q, m.

    The origin of joint k + 1 is fixed in the frame that joint k moves, so their distance is the same for
    every q (a revolute joint turns about its own origin); a prismatic joint adds its largest travel (inf
    when unlimited). The bound is the sum of these distances along the chain, plus the point's from the
    last joint that moves it: no q puts the point farther.
    """
    chain = kinematics.chain
    q = np.zeros(chain.n_dof)
    frames = chain.forward(q).T_world_joint[: kinematics.owner]
    p = kinematics.single(q)[0]
    points = np.vstack((frames[:, :3, 3], p))
    bound = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    for k in range(kinematics.owner):
        if not chain._is_revolute[k]:
            bound += max(abs(chain.lower[k]), abs(chain.upper[k]))
    return bound
