"""Unit quaternions in ``wxyz`` order (viser's and jaxlie's convention) and the orientation error.

All functions accept leading batch axes: quaternions are ``(..., 4)``, rotation matrices ``(..., 3, 3)``.
"""

from __future__ import annotations

import math

import numpy as np

from fi_core.exceptions import InvalidParameterError
from fi_core.validation import check_array


def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3, 3) skew-symmetric matrix Q(v) with ``Q(v) @ w == cross(v, w)``."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def normalize(quat: np.ndarray, name: str = "quaternion") -> np.ndarray:
    """Validate and normalise a ``wxyz`` quaternion; a (near) zero norm raises."""
    q = check_array(name, quat, (4,))
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-9):
        raise InvalidParameterError(name, quat, "a non-zero quaternion (w, x, y, z)")
    return q / norm


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of ``wxyz`` quaternions."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def conjugate(quat: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse, for unit quaternions)."""
    return np.asarray(quat, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def from_axis_angle(axis: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """Quaternion of a rotation by ``angle`` (rad) about the unit ``axis``."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate((np.cos(half), np.sin(half) * axis), axis=-1)


def as_matrix(quat: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrix of a unit ``wxyz`` quaternion."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), axis=-1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), axis=-1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), axis=-1),
        ),
        axis=-2,
    )


def from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit ``wxyz`` quaternion (w >= 0) of a rotation matrix (..., 3, 3), robust near 180 degrees."""
    R = np.asarray(R, dtype=float)
    if R.ndim == 2:
        return _from_matrix_single(R)
    q = _shepperd_rows(R)  # (4, ...) unnormalised
    q *= np.where(q[0] < 0, -1.0, 1.0) / np.sqrt(np.sum(q * q, axis=0))
    return np.moveaxis(q, 0, -1)


def _shepperd_rows(R: np.ndarray) -> np.ndarray:
    """(4, ...) quaternions of rotation matrices (..., 3, 3), unnormalised and unsigned (Shepperd).

    Row i of the symmetric 4 x 4 matrix below is 4 q_i q; the row with the largest diagonal entry is the
    well-conditioned one (the first on ties). Components first: every line runs on contiguous rows, and
    the common case (w largest everywhere) costs one comparison.
    """
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = ((R[..., i, 0], R[..., i, 1], R[..., i, 2]) for i in range(3))
    t0, t1, t2, t3 = 1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22
    a, b, c = m21 - m12, m02 - m20, m10 - m01
    top = np.maximum(np.maximum(t0, t1), np.maximum(t2, t3))
    first = t0 == top
    q = np.array((t0, a, b, c))
    if first.all():
        return q
    d, e, f = m01 + m10, m02 + m20, m12 + m21
    second = t1 == top
    third = t2 == top
    q = np.where(first, q, np.where(second, (a, t1, d, e), np.where(third, (b, d, t2, f), (c, e, f, t3))))
    return q


def _from_matrix_single(R: np.ndarray) -> np.ndarray:
    # Shepperd's method on Python floats: the hot loop calls this once per step.
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = R.tolist()
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        r = math.sqrt(max(1.0 + tr, 0.0)) * 2.0  # 4 w
        q = (0.25 * r, (m21 - m12) / r, (m02 - m20) / r, (m10 - m01) / r)
    elif m00 >= m11 and m00 >= m22:
        r = math.sqrt(max(1.0 + m00 - m11 - m22, 0.0)) * 2.0  # 4 x
        q = ((m21 - m12) / r, 0.25 * r, (m01 + m10) / r, (m02 + m20) / r)
    elif m11 >= m22:
        r = math.sqrt(max(1.0 - m00 + m11 - m22, 0.0)) * 2.0  # 4 y
        q = ((m02 - m20) / r, (m01 + m10) / r, 0.25 * r, (m12 + m21) / r)
    else:
        r = math.sqrt(max(1.0 - m00 - m11 + m22, 0.0)) * 2.0  # 4 z
        q = ((m10 - m01) / r, (m02 + m20) / r, (m12 + m21) / r, 0.25 * r)
    out = np.array(q)
    out /= math.sqrt(out @ out)
    return -out if out[0] < 0 else out


def orientation_error(quat_desired: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Orientation error e_o of eq. (34): the vector part of ``phi_d * phi^{-1}``.

    ``e_o = eta * eps_d - eta_d * eps - Q(eps_d) @ eps`` with ``phi = (eta, eps)``. It vanishes when the
    orientations coincide and has norm ``sin(angle / 2)``; the paper's law drives it with ``omega_d +
    Lambda_o e_o``. Both inputs are unit ``wxyz`` quaternions, (..., 4) -> (..., 3).
    """
    qd = np.asarray(quat_desired, dtype=float)
    q = np.asarray(quat, dtype=float)
    if qd.ndim == 1 and q.ndim == 1:  # the hot loop's case, on Python floats
        (ed, xd, yd, zd), (e, x, y, z) = qd.tolist(), q.tolist()
        return np.array(
            (
                e * xd - ed * x - (yd * z - zd * y),
                e * yd - ed * y - (zd * x - xd * z),
                e * zd - ed * z - (xd * y - yd * x),
            )
        )
    eta_d, eps_d = qd[..., :1], qd[..., 1:]
    eta, eps = q[..., :1], q[..., 1:]
    cross = np.stack(
        (
            eps_d[..., 1] * eps[..., 2] - eps_d[..., 2] * eps[..., 1],
            eps_d[..., 2] * eps[..., 0] - eps_d[..., 0] * eps[..., 2],
            eps_d[..., 0] * eps[..., 1] - eps_d[..., 1] * eps[..., 0],
        ),
        axis=-1,
    )
    return eta * eps_d - eta_d * eps - cross  # eq. (34)


def signed_error_floats(
    quat_desired: np.ndarray, R: np.ndarray
) -> tuple[tuple[float, float, float, float], tuple[float, float, float]]:
    """:func:`signed_error` of one (3, 3) rotation, as Python floats: ``((w, x, y, z), e_o)``.

    Shepperd's method and eq. (34) on floats: the single-robot hot loop's path (no array is built).
    """
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = R.tolist()
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        r = math.sqrt(max(1.0 + tr, 0.0)) * 2.0  # 4 w
        w, x, y, z = 0.25 * r, (m21 - m12) / r, (m02 - m20) / r, (m10 - m01) / r
    elif m00 >= m11 and m00 >= m22:
        r = math.sqrt(max(1.0 + m00 - m11 - m22, 0.0)) * 2.0  # 4 x
        w, x, y, z = (m21 - m12) / r, 0.25 * r, (m01 + m10) / r, (m02 + m20) / r
    elif m11 >= m22:
        r = math.sqrt(max(1.0 - m00 + m11 - m22, 0.0)) * 2.0  # 4 y
        w, x, y, z = (m02 - m20) / r, (m01 + m10) / r, 0.25 * r, (m12 + m21) / r
    else:
        r = math.sqrt(max(1.0 - m00 - m11 + m22, 0.0)) * 2.0  # 4 z
        w, x, y, z = (m10 - m01) / r, (m02 + m20) / r, (m12 + m21) / r, 0.25 * r
    ed, xd, yd, zd = quat_desired.tolist()
    scale = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    if w * ed + x * xd + y * yd + z * zd < 0.0:
        scale = -scale
    w, x, y, z = w * scale, x * scale, y * scale, z * scale
    e_o = (
        w * xd - ed * x - (yd * z - zd * y),
        w * yd - ed * y - (zd * x - xd * z),
        w * zd - ed * z - (xd * y - yd * x),
    )  # eq. (34)
    return (w, x, y, z), e_o


def signed_error(quat_desired: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The orientation phi of R signed towards phi_d, and the error e_o of eq. (34) (the hot loop's path).

    phi and -phi are the same rotation; the one with ``phi_d . phi >= 0`` makes e_o turn the short way round.

    Args:
        quat_desired: (4,) unit wxyz phi_d, or (..., 4): one per rotation.
        R: (..., 3, 3) rotation matrices.

    Returns:
        ``(phi, e_o)``: (..., 4) and (..., 3).
    """
    if R.ndim == 2:  # one robot: on Python floats (a few microseconds)
        quat, e_o = signed_error_floats(quat_desired, R)
        return np.array(quat), np.array(e_o)
    q = _shepperd_rows(R)  # (4, ...): components first, so that every line below runs on contiguous rows
    qd = quat_desired
    if qd.ndim == 1:
        dots = qd.dot(q.reshape(4, -1)).reshape(q.shape[1:])
    else:  # one phi_d per robot (a batch of targets)
        dots = np.sum(np.moveaxis(qd, -1, 0) * q, axis=0)
    q *= np.where(dots < 0, -1.0, 1.0) / np.sqrt(np.sum(q * q, axis=0))
    quat = np.moveaxis(q, 0, -1)
    return quat, orientation_error(qd, quat)  # eq. (34)


def orientation_error_batch(quat_desired: np.ndarray, R: np.ndarray) -> np.ndarray | None:
    """e_o of eq. (34) for a batch of rotations (B, 3, 3) towards one phi_d (4,), or one each (B, 4), without
    quaternions.

    e_o is the vector part of ``phi_d * phi^{-1}`` (phi signed so that its scalar part ``phi_d . phi`` is
    >= 0), whose rotation matrix is ``M = R_d R^T``; so ``e_o = (M_21 - M_12, M_02 - M_20, M_10 - M_01) / (4 w)``
    with ``4 w = 2 sqrt(1 + tr M)``: one product over the batch and a few rows. Accurate while w is not
    small: returns None when some error exceeds 120 degrees (w < 1/2), for :func:`signed_error` to handle.
    """
    Rd = as_matrix(quat_desired)
    if Rd.ndim == 2:
        Rs = R.transpose(2, 1, 0)  # Rs[l, j, b] = R[b, j, l] (a contiguous view for the batched kinematics)
        M = Rd.dot(Rs.reshape(3, -1)).reshape(3, 3, -1)  # M[i, j, b] = (R_d R_b^T)[i, j]
    else:  # one R_d per robot
        M = np.einsum("bik,bjk->ijb", Rd, R)
    one_tr = 1.0 + M[0, 0] + M[1, 1] + M[2, 2]  # 4 w^2
    if not one_tr.min(initial=1.0) >= 1.0:  # some w < 1/2 (or NaN): the quaternion path
        return None
    inv = 0.5 / np.sqrt(one_tr)  # 1 / (4 w)
    e_o = np.empty((R.shape[0], 3))
    np.multiply(M[2, 1] - M[1, 2], inv, out=e_o[:, 0])
    np.multiply(M[0, 2] - M[2, 0], inv, out=e_o[:, 1])
    np.multiply(M[1, 0] - M[0, 1], inv, out=e_o[:, 2])
    return e_o
