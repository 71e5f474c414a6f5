"""Tracking tasks: position and full-pose errors and the Cartesian command v (eqs. 11, 33-35)."""

from __future__ import annotations

import numpy as np

from fi_core import quaternion

TASKS = ("position", "pose")


def position_error(p_desired: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``e_p = p_d - p`` (section 5.3), (..., 3)."""
    return np.asarray(p_desired, dtype=float) - np.asarray(p, dtype=float)


def orientation_error(quat_desired: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """``e_o`` of eq. (34); see :func:`fi_core.quaternion.orientation_error`."""
    return quaternion.orientation_error(quat_desired, quat)


def command(reference_rate: np.ndarray, error: np.ndarray, gain: float | np.ndarray) -> np.ndarray:
    """``v = r_dot + Lambda e`` (eq. 11), with ``Lambda`` a positive scalar or SPD matrix.

    Args:
        reference_rate: (..., k) reference velocity (m/s, or rad/s for the orientation rows).
        error: (..., k) tracking error.
        gain: Scalar or (k, k) gain, 1/s.
    """
    error = np.asarray(error, dtype=float)
    if isinstance(gain, np.ndarray) and gain.ndim == 2:
        return reference_rate + (gain @ error[..., None])[..., 0]
    return reference_rate + gain * error


def pose_command(
    p_desired: np.ndarray,
    p_desired_rate: np.ndarray,
    quat_desired: np.ndarray,
    omega_desired: np.ndarray,
    p: np.ndarray,
    quat: np.ndarray,
    lambda_p: float | np.ndarray,
    lambda_o: float | np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full-pose command of eq. (35): ``v = [p_d_dot + Lambda_p e_p; omega_d + Lambda_o e_o]``.

    Returns:
        ``(v, e_p, e_o)`` with shapes (..., 6), (..., 3), (..., 3).
    """
    e_p = position_error(p_desired, p)
    e_o = orientation_error(quat_desired, quat)
    v = np.concatenate((command(p_desired_rate, e_p, lambda_p), command(omega_desired, e_o, lambda_o)), axis=-1)
    return v, e_p, e_o


def compute_task(
    task: str,
    position_axes: tuple[int, ...],
    J_lin: np.ndarray,
    J_ang: np.ndarray,
    e_p: np.ndarray,
    e_o: np.ndarray | None,
    reference_velocity: np.ndarray,
    reference_omega: np.ndarray,
    lambda_p: float | np.ndarray,
    lambda_o: float | np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The task Jacobian K and the command v that the closed loop inverts (eqs. 11, 35).

    The one place where K and v are assembled (``Simulation.step`` calls it). Unvalidated (hot loop).

    Args:
        task: "position" or "pose" (one of ``TASKS``).
        position_axes: Rows of the position task (e.g. ``(0, 1)`` for a planar arm); ignored for "pose".
        J_lin: (..., 3, n) linear Jacobian rows of the controlled point, m/rad.
        J_ang: (..., 3, n) angular Jacobian rows, rad/rad.
        e_p: (..., 3) position error p_d - p, m.
        e_o: (..., 3) orientation error of eq. (34) (pose task; None for "position").
        reference_velocity: (3,) desired linear velocity, m/s.
        reference_omega: (3,) desired angular velocity, rad/s.
        lambda_p: Position gain Lambda_p, 1/s: a scalar, or (..., 1) over a batch of robots.
        lambda_o: Orientation gain Lambda_o, 1/s: a scalar, or (..., 1) over a batch of robots.

    Returns:
        ``(K, v)``: (..., m, n) and (..., m), m = 6 for the pose task, ``len(position_axes)`` otherwise.
    """
    if task == "pose":
        K = np.concatenate((J_lin, J_ang), axis=-2)
        v = np.concatenate((reference_velocity + lambda_p * e_p, reference_omega + lambda_o * e_o), axis=-1)  # eq. (35)
        return K, v
    if position_axes == (0, 1, 2):
        return J_lin, reference_velocity + lambda_p * e_p  # eq. (11)
    ax = list(position_axes)
    return J_lin[..., ax, :], reference_velocity[ax] + lambda_p * e_p[..., ax]  # eq. (11) on the chosen rows
