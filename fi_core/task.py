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


def gain_rows(
    task: str, position_axes: tuple[int, ...], lambda_p: float | np.ndarray, lambda_o: float | np.ndarray
) -> np.ndarray:
    """The diagonal of Lambda over the rows of the task, for :func:`compute_task`.

    Args:
        task: "position" or "pose".
        position_axes: Rows of the position task; ignored for "pose".
        lambda_p: Position gain, 1/s: a scalar, or (B, 1) for per-robot gains over a batch.
        lambda_o: Orientation gain, 1/s: a scalar, or (B, 1).

    Returns:
        (m,) or (B, m): ``[Lambda_p] * 3 + [Lambda_o] * 3`` for the pose, ``[Lambda_p] * len(axes)`` otherwise.
    """
    m_p = 3 if task == "pose" else len(position_axes)
    if not isinstance(lambda_p, np.ndarray) and not isinstance(lambda_o, np.ndarray):  # scalars: one list
        return np.array([float(lambda_p)] * m_p + ([float(lambda_o)] * 3 if task == "pose" else []))
    rows_p = np.multiply(lambda_p, np.ones(m_p))
    if task != "pose":
        return rows_p
    rows_o = np.multiply(lambda_o, np.ones(3))
    rows_p, rows_o = np.broadcast_arrays(rows_p, rows_o)
    return np.concatenate((rows_p, rows_o), axis=-1)


def compute_task(
    task: str,
    position_axes: tuple[int, ...],
    J: np.ndarray,
    e_p: np.ndarray,
    e_o: np.ndarray | None,
    reference_velocity: np.ndarray,
    reference_omega: np.ndarray,
    gains: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The task Jacobian K and the command ``v = r_dot + Lambda e`` that the closed loop inverts (eqs. 11, 35).

    The one place where K and v are assembled (``Simulation.step`` calls it). Unvalidated (hot loop).

    Args:
        task: "position" or "pose" (one of ``TASKS``).
        position_axes: Rows of the position task (e.g. ``(0, 1)`` for a planar arm); ignored for "pose".
        J: (..., 6, n) geometric Jacobian of the controlled point, linear rows first.
        e_p: (..., 3) position error p_d - p, m.
        e_o: (..., 3) orientation error of eq. (34) (pose task; None for "position").
        reference_velocity: (3,) desired linear velocity, m/s, or (..., 3): one per robot.
        reference_omega: (3,) desired angular velocity, rad/s, or (..., 3).
        gains: (m,) or (B, m) diagonal of Lambda over the task rows, 1/s (see :func:`gain_rows`).

    Returns:
        ``(K, v)``: (..., m, n) and (..., m), m = 6 for the pose task, ``len(position_axes)`` otherwise.
    """
    if task == "pose":
        rate = np.concatenate((reference_velocity, reference_omega), axis=-1)
        return J, rate + gains * np.concatenate((e_p, e_o), axis=-1)  # eq. (35)
    if position_axes == (0, 1, 2):
        if J.shape[-2] == 3 or J.ndim == 2:  # a batch's 3 rows come batch-last (see point_kinematics_soa)
            K = J[..., :3, :]
        else:
            K = np.ascontiguousarray(J[..., :3, :])  # a batch: contiguous once
        return K, reference_velocity + gains * e_p  # eq. (11)
    ax = list(position_axes)
    return J[..., ax, :], reference_velocity[..., ax] + gains * e_p[..., ax]  # eq. (11) on the chosen rows
