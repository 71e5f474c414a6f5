"""Per-robot statistics of a run, accumulated step by step, and the score that picks the best cell.

Every statistic covers the whole run, t = 0 included (the sweep is about the transient as much as the steady
state: a small Γ leaves Theta(0) = 0 unconverged for long).
"""

from __future__ import annotations

import numpy as np

import fi_core as fc

METRICS = (
    "max_position_error",
    "rms_position_error",
    "max_joint_speed",
    "max_applied_joint_speed",
    "min_manipulability",
    "min_obstacle_distance",
)
"""Every per-cell statistic, in CSV column order (``min_obstacle_distance`` only with an obstacle)."""

DESCRIPTIONS = {
    "max_position_error": "max over time of ||p_d - p|| over the tracked position axes",
    "rms_position_error": "root mean square over the steps of that error",
    "max_joint_speed": "max over time and joints of |u_i|, the law's command before the joint speed limit",
    "max_applied_joint_speed": "max over time and joints of |q_dot_i| (after the joint speed limit)",
    "min_manipulability": "min over time of w = sqrt(det(K K^T)) of the task rows K",
    "min_obstacle_distance": "closest approach of the control points to the obstacle's centre mu",
}


def metric_units(params: fc.SimulationParams) -> dict[str, str]:
    """SI unit of every metric (joint speeds in rad/s: m/s for a prismatic joint)."""
    rows = 3 if params.task == "pose" else len(params.position_axes)
    return {
        "max_position_error": "m",
        "rms_position_error": "m",
        "max_joint_speed": "rad/s",
        "max_applied_joint_speed": "rad/s",
        "min_manipulability": "m" + {1: "", 2: "²", 3: "³"}.get(rows, f"^{rows}"),
        "min_obstacle_distance": "m",
    }


class RunMetrics:
    """Running statistics of B robots of one batch (B = 1 for a single robot).

    Args:
        size: B.
        params: The run's parameters (task rows and obstacle).
        chain: The chain (to place the control points).
        control_points: Where the obstacle objective is evaluated, or None.
    """

    def __init__(
        self, size: int, params: fc.SimulationParams, chain: fc.Chain, control_points: fc.ControlPoints | None
    ) -> None:
        self.size = size
        self.steps = 0
        self._axes = None if params.task == "pose" or params.position_axes == (0, 1, 2) else list(params.position_axes)
        self._obstacle = params.obstacle
        self._chain = chain
        self._points = control_points
        self.max_position_error = np.zeros(size)
        self._sum_sq_error = np.zeros(size)
        self.max_joint_speed = np.zeros(size)
        self.max_applied_joint_speed = np.zeros(size)
        self.min_manipulability = np.full(size, np.inf)
        self.min_obstacle_distance = np.full(size, np.inf)
        self.final_q: np.ndarray | None = None

    def update(self, snap: fc.Snapshot) -> None:
        """Fold in one step's snapshot (the instant t, before the step's motion)."""
        e = snap.position_error if self._axes is None else snap.position_error[..., self._axes]
        err = np.sqrt(np.sum(e * e, axis=-1)).reshape(self.size)
        np.maximum(self.max_position_error, err, out=self.max_position_error)
        self._sum_sq_error += err * err
        u = snap.u_command.reshape(self.size, -1)
        if u.shape[1]:
            np.maximum(self.max_joint_speed, np.max(np.abs(u), axis=1), out=self.max_joint_speed)
            applied = np.max(np.abs(snap.q_dot.reshape(self.size, -1)), axis=1)
            np.maximum(self.max_applied_joint_speed, applied, out=self.max_applied_joint_speed)
        np.minimum(self.min_manipulability, np.reshape(snap.manipulability, self.size), out=self.min_manipulability)
        if self._obstacle is not None:
            distance = np.min(fc.distance_to_center(self._obstacle, self._control_points(snap)), axis=-1)
            np.minimum(self.min_obstacle_distance, distance.reshape(self.size), out=self.min_obstacle_distance)
        self.steps += 1

    def finish(self, q: np.ndarray) -> None:
        """Record the configuration after the last step, (B, n)."""
        self.final_q = np.reshape(q, (self.size, -1)).copy()

    def _control_points(self, snap: fc.Snapshot) -> np.ndarray:
        # (..., P, 3) world positions at the snapshot's q; the controlled point alone needs no kinematics.
        if self._points is None:
            return snap.position[..., None, :]
        T = self._chain.forward(snap.q).link_frames(self._points.links)  # (..., P, 4, 4)
        return np.einsum("...pij,pj->...pi", T[..., :3, :3], self._points.points) + T[..., :3, 3]

    def as_dict(self, has_obstacle: bool) -> dict[str, np.ndarray]:
        """(B,) arrays of every metric (``METRICS``; the obstacle distance only when ``has_obstacle``)."""
        rms = np.sqrt(self._sum_sq_error / max(self.steps, 1))
        out = {
            "max_position_error": self.max_position_error,
            "rms_position_error": rms,
            "max_joint_speed": self.max_joint_speed,
            "max_applied_joint_speed": self.max_applied_joint_speed,
            "min_manipulability": self.min_manipulability,
        }
        if has_obstacle:
            out["min_obstacle_distance"] = self.min_obstacle_distance
        return {k: np.where(self.steps > 0, v, np.nan) for k, v in out.items()}


SCORE_TEXT = (
    "score = max_position_error x (1 + max(0, max_joint_speed / speed_limit - 1)), in m; lower is better; "
    "a diverged cell scores +inf"
)
"""The rule that picks the best cell, as written in summary.json."""


def compute_score(
    max_position_error: np.ndarray, max_joint_speed: np.ndarray, diverged: np.ndarray, speed_limit: float
) -> np.ndarray:
    """The best-cell score (:data:`SCORE_TEXT`), same shape as the inputs.

    The tracking error, inflated by how far the law's commanded joint speed goes beyond the joint speed limit
    (at twice the limit the error counts double): a cell that tracks well only because the limit clips an
    exploding command does not win.
    """
    excess = np.maximum(0.0, np.asarray(max_joint_speed) / speed_limit - 1.0)
    score = np.asarray(max_position_error) * (1.0 + excess)
    return np.where(np.asarray(diverged) | ~np.isfinite(score), np.inf, score)
