"""The outcome of :func:`fi_core.solve_ik`: :class:`IKResult` and the closed set of reasons it can give.

``success`` is True only when both tolerances hold at the returned q; every other outcome names why the
solve stopped, and the two diagnoses that no iterative solver gives on its own ("out of reach",
"singular: ...") come from what the FI knows: the task-space directions it is filtering, i.e. the singular
directions of K whose σ its estimate Θ is not inverting (``fi_core.filter_analysis``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CONVERGED = "converged"
"""Both tolerances hold at ``q`` (the only reason with ``success=True``)."""
MAX_ITERATIONS = "max iterations"
"""The iteration budget (``max_iterations``, summed over the searches) ran out, or every search gave up
after ``search_iterations`` without a diagnosed stall."""
TIME_BUDGET = "time budget"
"""The time budget (``time_budget``, s) ran out."""
OUT_OF_REACH = "out of reach"
"""Proven unreachable: a search stalled with the remaining error along filtered directions and the target
farther from the first joint than the chain can ever reach (``IKProblem.reach``); or, for the position task,
two searches stalled at the rim (the error pointing away from the first joint) at the same residual (within
``REACH_AGREEMENT``). ``q`` is then the closest configuration found."""
SINGULAR = "singular: the remaining error lies along a filtered direction"
"""The search that found ``q`` stalled with most of the remaining error along directions the method was not
inverting (a singular configuration), and nothing proved the target out of reach."""
JOINT_LIMIT = "joint limit"
"""The search that found ``q`` stalled with a joint held at one of the given ``joint_limits`` (the clamp
blocked the step)."""
IK_REASONS = (CONVERGED, MAX_ITERATIONS, TIME_BUDGET, OUT_OF_REACH, SINGULAR, JOINT_LIMIT)
"""Every value ``IKResult.reason`` can take."""
REACH_AGREEMENT = 0.05
"""Relative agreement of two rim stalls' residuals that makes the verdict "out of reach" (position task)."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class IKResult:
    """One IK solve, or a batch of them (every field then has a leading axis B).

    Units: q in rad (revolute) or m (prismatic); errors in m and rad; σ in the units of K's rows (m/rad on
    position rows; the pose task mixes m/rad and rad/rad).
    """

    q: np.ndarray
    """(..., n) the best configuration found (lowest residual over the searches)."""
    success: bool | np.ndarray
    """(...) True exactly when ``position_error <= tol_position`` and ``orientation_error <= tol_orientation``."""
    reason: str | np.ndarray
    """(...) one of ``IK_REASONS`` (a NumPy array of str for a batch)."""
    iterations: int | np.ndarray
    """(...) updates of q, summed over the searches."""
    searches: int | np.ndarray
    """(...) searches started (1: the solve never restarted from a random configuration)."""
    position_error: float | np.ndarray
    """(...) ``||p_target - p(q)||``, m."""
    orientation_error: float | np.ndarray
    """(...) angle of ``R_target R(q)^T``, rad (0 for the position task)."""
    sigma_min: float | np.ndarray
    """(...) smallest singular value of the task Jacobian K at q."""
    filtered_directions: np.ndarray
    """(..., m, m): rows are the unit task-space directions (weakest first) that the method was inverting
    less than half of at q (``FILTERED_FRACTION``); zero rows pad. m = 6 for the pose task (linear rows
    first), 3 for the position task."""

    def __repr__(self) -> str:
        if np.ndim(self.success) == 0:
            return (
                f"IKResult(success={self.success}, reason={self.reason!r}, iterations={self.iterations}, "
                f"searches={self.searches}, position_error={self.position_error:.3g} m, "
                f"orientation_error={self.orientation_error:.3g} rad, sigma_min={self.sigma_min:.3g}, "
                f"q={np.array2string(self.q, precision=4)})"
            )
        reasons = dict(zip(*np.unique(self.reason, return_counts=True), strict=True))
        return f"IKResult(batch of {np.size(self.success)}, {int(np.sum(self.success))} succeeded, reasons={reasons})"
