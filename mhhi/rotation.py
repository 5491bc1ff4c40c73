"""Rotations, quaternions and dual quaternions over numpy arrays.

All functions take and return arrays with arbitrary leading batch dimensions.
Conventions:

* rotation matrices act on column vectors, ``x' = R @ x``;
* quaternions are ``(w, x, y, z)``, scalar first, Hamilton product;
* a dual quaternion is an ``(..., 8)`` array ``(real quaternion, dual quaternion)``;
  the rigid motion ``x -> R x + t`` is ``(r, 0.5 * (0, t) * r)`` with ``r`` the
  unit quaternion of ``R``.
"""
from __future__ import annotations

import numpy as np


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about fixed unit axes (Rodrigues' formula).

    ``R = I + sin(a) [k]x + (1 - cos(a)) [k]x^2``.

    Parameters
    ----------
    axis : (3,) or (..., 3) float, unit vectors
    angle : (...) float, radians (right-handed about ``axis``)

    Returns
    -------
    (..., 3, 3) float
    """
    angle = np.asarray(angle, dtype=np.float64)
    k = np.broadcast_to(np.asarray(axis, dtype=np.float64), angle.shape + (3,))
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    K = skew(k)
    eye = np.eye(3)
    return eye + s * K + (1.0 - c) * (K @ K)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices: ``skew(v) @ x == np.cross(v, x)``. (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=np.float64)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) with ``w >= 0`` of rotation matrices (..., 3, 3) -> (..., 4).

    Uses the numerically stable branch on the largest diagonal term (Shepperd's method).
    """
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack(
        [
            np.stack([1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
            np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
            np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1]], -1),
            np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22], -1),
        ],
        -2,
    )  # (..., 4 candidates, 4)
    diag = np.stack([tr, m00, m11, m22], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of (not necessarily unit) quaternions: ``R(q) x = q x q* / |q|^2``."""
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n
    return np.stack(
        [
            np.stack([1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)], -1),
            np.stack([s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)], -1),
            np.stack([s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)], -1),
        ],
        -2,
    )


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of (..., 4) quaternions."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
    """``(w, -x, -y, -z)``."""
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


def rigid_to_dual_quaternion(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Dual quaternions (..., 8) of rigid motions ``x -> R x + t`` (R: (..., 3, 3), t: (..., 3))."""
    r = matrix_to_quaternion(R)
    tq = np.concatenate([np.zeros(t.shape[:-1] + (1,)), t], -1)
    d = 0.5 * quaternion_multiply(tq, r)
    return np.concatenate([r, d], -1)


def dual_quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product ``a * b`` of (..., 8) dual quaternions: ``(ar br, ar bd + ad br)``."""
    ar, ad = a[..., :4], a[..., 4:]
    br, bd = b[..., :4], b[..., 4:]
    return np.concatenate(
        [quaternion_multiply(ar, br), quaternion_multiply(ar, bd) + quaternion_multiply(ad, br)], -1
    )


def dual_quaternion_transform(dq: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Apply blended (non-normalised) dual quaternions to points.

    Kavan et al. 2008, "Geometric skinning with approximate dual quaternion blending":
    with ``dq = (r, d)``, normalise by ``|r|`` and apply the rigid motion, i.e.

    ``x' = (r x r* + 2 d r*)_vec / |r|^2``.

    dq : (..., 8); x : (..., 3) -> (..., 3)
    """
    r, d = dq[..., :4], dq[..., 4:]
    n2 = np.sum(r * r, axis=-1, keepdims=True)
    rv = r[..., 1:]
    w = r[..., :1]
    # r x r*  =  (w^2 - |v|^2) x + 2 (v.x) v + 2 w (v x x)
    rot = (w * w - np.sum(rv * rv, -1, keepdims=True)) * x + 2.0 * np.sum(rv * x, -1, keepdims=True) * rv + 2.0 * w * np.cross(rv, x)
    # 2 (d r*)_vec = 2 (w_r d_v - w_d r_v - d_v x r_v)   (vector part of d * conj(r))
    dw, dv = d[..., :1], d[..., 1:]
    trans = 2.0 * (w * dv - dw * rv - np.cross(dv, rv))
    return (rot + trans) / n2
