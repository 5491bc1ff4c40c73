"""Skinning: rest-pose vertices + bone weights + pose -> posed vertices, and its Jacobian.

Two deformations share one interface (``method="dqs"`` or ``"lbs"``):

* Linear blend skinning (LBS): ``v = Σ_b w_b (R_b x + t_b)``. Loses about 28% of a limb's
  radius at a 90-degree elbow (candy-wrapper / collapse).
* Dual-quaternion skinning (DQS, Kavan et al. 2008): blend the bones' unit dual
  quaternions ``B = Σ_b w_b q̂_b`` (signs chosen so each bone lies in the hemisphere of its
  parent), then apply ``B / |B_real|`` as a rigid motion. This is the suite's default:
  the synthesizer and the tracker both call :func:`skin_vertices` with the actor's
  method, so they deform identically.

Jacobian. Changing DOF ``d`` (owned by joint ``j``) by ``ε`` applies one world motion
``T_d(ε)`` to every bone in the subtree of ``j``: a rotation about world axis ``ω_d``
through the joint centre ``o_j``, or a translation along ``e_d`` for the pelvis DOFs.
Hence for LBS ``∂v/∂θ_d = ω_d × Σ_{b∈sub(j)} w_b (M_b x - o_j)`` (translation: ``e_d``), and
for DQS ``∂B/∂θ_d = D_d ⊗ Σ_{b∈sub(j)} w_b q̂_b`` with the twist dual quaternion
``D_d = ((0, ω_d/2), (0, -(ω_d × o_j)/2))`` (translation: ``((0,0), (0, e_d/2))``), pushed
through the normalisation ``v = q(B) / |r|²`` with ``q(r, d) = (r x r*)_vec + 2 (d r*)_vec``.
Both are exact (tested against central finite differences).
"""
from __future__ import annotations

import numba
import numpy as np

from .kinematics import Posed, forward_kinematics
from .rotation import quaternion_conjugate, quaternion_multiply, rigid_to_dual_quaternion, dual_quaternion_transform
from .skeleton import DOF_JOINT, DOFS, N_DOFS, N_JOINTS, PARENTS, Skeleton, descendants_mask

METHODS = ("dqs", "lbs")
_DESC = descendants_mask()  # (17 joints, 17 bones)
_IS_TRANSLATION = np.array([d.kind == "t" for d in DOFS])
_DOF_JOINT = np.ascontiguousarray(np.asarray(DOF_JOINT, np.int64))


def sparse_weights(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dense (V, 17) weights as ``index (V, k) int64`` and ``value (V, k) float64`` with
    ``k`` the largest number of non-zero influences of any vertex (zero-padded)."""
    k = max(1, int((weights > 0).sum(1).max()))
    idx = np.argsort(-weights, axis=1, kind="stable")[:, :k]
    return np.ascontiguousarray(idx), np.ascontiguousarray(np.take_along_axis(weights, idx, 1))


@numba.njit(cache=True, parallel=True, fastmath=False)
def _dqs_kernel(q, idx, val, x, out):  # pragma: no cover - compiled
    """out[p, v] = DQS of x[v] with bone dual quaternions q[p] (see dual_quaternion_transform)."""
    P, V, K = q.shape[0], x.shape[0], idx.shape[1]
    for p in numba.prange(P):
        for v in range(V):
            b = np.zeros(8)
            for k in range(K):
                wk = val[v, k]
                if wk != 0.0:
                    for c in range(8):
                        b[c] += wk * q[p, idx[v, k], c]
            w, rx, ry, rz = b[0], b[1], b[2], b[3]
            dw, dx, dy, dz = b[4], b[5], b[6], b[7]
            n2 = w * w + rx * rx + ry * ry + rz * rz
            px, py, pz = x[v, 0], x[v, 1], x[v, 2]
            vv = rx * rx + ry * ry + rz * rz
            rdot = rx * px + ry * py + rz * pz
            # r x r* = (w^2 - |r|^2) x + 2 (r.x) r + 2 w (r cross x)
            ox = (w * w - vv) * px + 2.0 * rdot * rx + 2.0 * w * (ry * pz - rz * py)
            oy = (w * w - vv) * py + 2.0 * rdot * ry + 2.0 * w * (rz * px - rx * pz)
            oz = (w * w - vv) * pz + 2.0 * rdot * rz + 2.0 * w * (rx * py - ry * px)
            # 2 (d r*)_vec = 2 (w d_v - d_w r_v - d_v cross r_v)
            ox += 2.0 * (w * dx - dw * rx - (dy * rz - dz * ry))
            oy += 2.0 * (w * dy - dw * ry - (dz * rx - dx * rz))
            oz += 2.0 * (w * dz - dw * rz - (dx * ry - dy * rx))
            out[p, v, 0] = ox / n2
            out[p, v, 1] = oy / n2
            out[p, v, 2] = oz / n2


@numba.njit(cache=True, parallel=True, fastmath=False)
def _lbs_kernel(R, t, idx, val, x, out):  # pragma: no cover - compiled
    """out[p, v] = sum_k val[v,k] (R[p, b] x[v] + t[p, b]) with b = idx[v, k]."""
    P, V, K = R.shape[0], x.shape[0], idx.shape[1]
    for p in numba.prange(P):
        for v in range(V):
            ox = 0.0
            oy = 0.0
            oz = 0.0
            for k in range(K):
                wk = val[v, k]
                if wk != 0.0:
                    b = idx[v, k]
                    for i in range(3):
                        s = t[p, b, i] + R[p, b, i, 0] * x[v, 0] + R[p, b, i, 1] * x[v, 1] + R[p, b, i, 2] * x[v, 2]
                        if i == 0:
                            ox += wk * s
                        elif i == 1:
                            oy += wk * s
                        else:
                            oz += wk * s
            out[p, v, 0] = ox
            out[p, v, 1] = oy
            out[p, v, 2] = oz


def _check(weights: np.ndarray, rest_vertices: np.ndarray, method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"skinning method must be one of {METHODS}, got {method!r}")
    if weights.ndim != 2 or weights.shape[1] != N_JOINTS:
        raise ValueError(f"weights must have shape (n_vertices, {N_JOINTS}), got {weights.shape}")
    if rest_vertices.shape != (weights.shape[0], 3):
        raise ValueError(f"rest_vertices must have shape ({weights.shape[0]}, 3), got {rest_vertices.shape}")


def bone_dual_quaternions(posed: Posed, skeleton: Skeleton) -> np.ndarray:
    """(..., 17, 8) unit dual quaternions of the skinning transforms, each in the
    hemisphere of its parent's (so blending neighbouring bones never cancels)."""
    R, t = posed.skinning_transforms(skeleton)
    q = rigid_to_dual_quaternion(R, t)
    for b in range(1, N_JOINTS):
        p = PARENTS[b]
        flip = np.sum(q[..., b, :4] * q[..., p, :4], axis=-1) < 0
        q[..., b, :] = np.where(flip[..., None], -q[..., b, :], q[..., b, :])
    return q


def skin_vertices(
    skeleton: Skeleton,
    weights: np.ndarray,
    rest_vertices: np.ndarray,
    poses: np.ndarray,
    *,
    method: str = "dqs",
    posed: Posed | None = None,
) -> np.ndarray:
    """Posed vertex positions.

    Parameters
    ----------
    skeleton : the actor's rest skeleton.
    weights : (V, 17) float, rows sum to 1.
    rest_vertices : (V, 3) float, metres, rest-pose positions.
    poses : (..., 39) pose vectors.
    method : "dqs" (default) or "lbs".
    posed : optional precomputed ``forward_kinematics(skeleton, poses)``.

    Returns
    -------
    (..., V, 3) float, metres.
    """
    weights = np.asarray(weights, dtype=np.float64)
    rest_vertices = np.asarray(rest_vertices, dtype=np.float64)
    _check(weights, rest_vertices, method)
    if posed is None:
        posed = forward_kinematics(skeleton, poses)
    batch = posed.positions.shape[:-2]
    idx, val = sparse_weights(weights)
    out = np.empty((int(np.prod(batch, dtype=np.int64)), len(rest_vertices), 3))
    if method == "lbs":
        R, t = posed.skinning_transforms(skeleton)
        _lbs_kernel(R.reshape(-1, N_JOINTS, 3, 3), t.reshape(-1, N_JOINTS, 3), idx, val, rest_vertices, out)
    else:
        q = bone_dual_quaternions(posed, skeleton)
        _dqs_kernel(np.ascontiguousarray(q.reshape(-1, N_JOINTS, 8)), idx, val, rest_vertices, out)
    return out.reshape(batch + (len(rest_vertices), 3))


def skin_vertices_reference(
    skeleton: Skeleton, weights: np.ndarray, rest_vertices: np.ndarray, poses: np.ndarray, *, method: str = "dqs"
) -> np.ndarray:
    """Plain-numpy :func:`skin_vertices` (dense weights), the reference its compiled
    kernels are tested against."""
    weights = np.asarray(weights, dtype=np.float64)
    rest_vertices = np.asarray(rest_vertices, dtype=np.float64)
    _check(weights, rest_vertices, method)
    posed = forward_kinematics(skeleton, poses)
    if method == "lbs":
        R, t = posed.skinning_transforms(skeleton)
        A = np.concatenate([R.reshape(R.shape[:-2] + (9,)), t], -1)  # (..., 17, 12)
        blend = weights @ A  # (..., V, 12)
        M = blend[..., :9].reshape(blend.shape[:-1] + (3, 3))
        return np.einsum("...vij,vj->...vi", M, rest_vertices) + blend[..., 9:]
    q = bone_dual_quaternions(posed, skeleton)
    return dual_quaternion_transform(weights @ q, rest_vertices)


def _sandwich(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Vector part of ``a ⊗ (0, x) ⊗ conj(b)`` for quaternions a, b (..., 4), x (..., 3)."""
    xq = np.concatenate([np.zeros(x.shape[:-1] + (1,)), x], -1)
    xq = np.broadcast_to(xq, np.broadcast_shapes(xq.shape, a.shape))
    return quaternion_multiply(quaternion_multiply(a, xq), quaternion_conjugate(b))[..., 1:]


@numba.njit(cache=True, inline="always")
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):  # pragma: no cover - compiled
    """Hamilton product of two quaternions given by components."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@numba.njit(cache=True, parallel=True, fastmath=False)
def _dqs_jacobian_kernel(q, D, dof_joint, desc, idx, val, x, out):  # pragma: no cover - compiled
    """out[v, k] = d x'_v / d theta_k for one pose, the DQS Jacobian of
    :func:`skinning_jacobian` vertex by vertex (same equations, no (V, 39, 8) temporaries).
    q (17, 8) bone dual quaternions; D (39, 8) DOF generators; dof_joint (39,); desc (17, 17)
    joint -> descendant bone mask; idx, val (V, K) sparse weights; x (V, 3) rest vertices."""
    V, K, ND = x.shape[0], idx.shape[1], D.shape[0]
    for v in numba.prange(V):
        B = np.zeros(8)
        for kk in range(K):
            wk = val[v, kk]
            if wk != 0.0:
                for c in range(8):
                    B[c] += wk * q[idx[v, kk], c]
        r0, r1, r2, r3 = B[0], B[1], B[2], B[3]
        d0, d1, d2, d3 = B[4], B[5], B[6], B[7]
        n2 = r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3
        px, py, pz = x[v, 0], x[v, 1], x[v, 2]
        # x' = (r x r* + 2 d r*)_vec / |r|^2
        a0, a1, a2, a3 = _qmul(r0, r1, r2, r3, 0.0, px, py, pz)
        _, o1, o2, o3 = _qmul(a0, a1, a2, a3, r0, -r1, -r2, -r3)
        _, t1, t2, t3 = _qmul(d0, d1, d2, d3, r0, -r1, -r2, -r3)
        vx, vy, vz = (o1 + 2.0 * t1) / n2, (o2 + 2.0 * t2) / n2, (o3 + 2.0 * t3) / n2
        S = np.zeros(8)
        for k in range(ND):
            j = dof_joint[k]
            for c in range(8):
                S[c] = 0.0
            for kk in range(K):
                wk = val[v, kk]
                b = idx[v, kk]
                if wk != 0.0 and desc[j, b]:
                    for c in range(8):
                        S[c] += wk * q[b, c]
            # dr = Dr S_r, dd = Dr S_d + Dd S_r
            e0, e1, e2, e3 = _qmul(D[k, 0], D[k, 1], D[k, 2], D[k, 3], S[0], S[1], S[2], S[3])
            f0, f1, f2, f3 = _qmul(D[k, 0], D[k, 1], D[k, 2], D[k, 3], S[4], S[5], S[6], S[7])
            g0, g1, g2, g3 = _qmul(D[k, 4], D[k, 5], D[k, 6], D[k, 7], S[0], S[1], S[2], S[3])
            f0, f1, f2, f3 = f0 + g0, f1 + g1, f2 + g2, f3 + g3
            # dnum = (dr x r*) + (r x dr*) + 2 (dd r*) + 2 (d dr*), vector parts
            a0, a1, a2, a3 = _qmul(e0, e1, e2, e3, 0.0, px, py, pz)
            _, s1, s2, s3 = _qmul(a0, a1, a2, a3, r0, -r1, -r2, -r3)
            a0, a1, a2, a3 = _qmul(r0, r1, r2, r3, 0.0, px, py, pz)
            _, u1, u2, u3 = _qmul(a0, a1, a2, a3, e0, -e1, -e2, -e3)
            _, w1, w2, w3 = _qmul(f0, f1, f2, f3, r0, -r1, -r2, -r3)
            _, z1, z2, z3 = _qmul(d0, d1, d2, d3, e0, -e1, -e2, -e3)
            dn2 = 2.0 * (r0 * e0 + r1 * e1 + r2 * e2 + r3 * e3)
            out[v, k, 0] = (s1 + u1 + 2.0 * w1 + 2.0 * z1 - vx * dn2) / n2
            out[v, k, 1] = (s2 + u2 + 2.0 * w2 + 2.0 * z2 - vy * dn2) / n2
            out[v, k, 2] = (s3 + u3 + 2.0 * w3 + 2.0 * z3 - vz * dn2) / n2


def skinning_jacobian(
    skeleton: Skeleton,
    weights: np.ndarray,
    rest_vertices: np.ndarray,
    pose: np.ndarray,
    *,
    method: str = "dqs",
    reference: bool = False,
) -> np.ndarray:
    """Exact Jacobian of posed vertices with respect to the 39 pose parameters.

    Parameters as :func:`skin_vertices`, with ``pose`` of shape (..., 39). One DQS pose is
    computed by a compiled kernel vertex by vertex; a batch of poses (and ``reference=True``)
    by the plain-numpy expressions below, against which the tests check the kernel.

    Returns
    -------
    (..., V, 39, 3) float: ``J[..., v, d, :] = ∂ vertex_v / ∂ θ_d`` (metres per radian, or
    per metre for the pelvis translation).
    """
    weights = np.asarray(weights, dtype=np.float64)
    rest_vertices = np.asarray(rest_vertices, dtype=np.float64)
    _check(weights, rest_vertices, method)
    posed = forward_kinematics(skeleton, pose)
    omega = posed.dof_axes  # (..., 39, 3)
    centre = posed.positions[..., DOF_JOINT, :]  # (..., 39, 3)
    if method == "lbs":
        sub_w = weights[:, None, :] * _DESC[None, :, :]  # (V, 17 joints, 17 bones)
        R, t = posed.skinning_transforms(skeleton)
        per_bone = np.einsum("...bij,vj->...vbi", R, rest_vertices) + t[..., None, :, :]  # (..., V, 17, 3)
        S = np.einsum("vjb,...vbi->...vji", sub_w, per_bone)  # (..., V, 17, 3)
        s = sub_w.sum(-1)  # (V, 17)
        lever = S[..., DOF_JOINT, :] - s[:, DOF_JOINT, None] * centre[..., None, :, :]  # (..., V, 39, 3)
        J = np.cross(omega[..., None, :, :], lever)
        J[..., _IS_TRANSLATION, :] = omega[..., None, _IS_TRANSLATION, :]
        return J
    q = bone_dual_quaternions(posed, skeleton)  # (..., 17, 8)
    D = np.zeros(omega.shape[:-1] + (8,))
    rot = ~_IS_TRANSLATION
    D[..., rot, 1:4] = 0.5 * omega[..., rot, :]
    D[..., rot, 5:8] = -0.5 * np.cross(omega[..., rot, :], centre[..., rot, :])
    D[..., _IS_TRANSLATION, 5:8] = 0.5 * omega[..., _IS_TRANSLATION, :]
    if q.ndim == 2 and not reference:  # one pose: the compiled kernel, vertex by vertex
        idx, val = sparse_weights(weights)
        out = np.empty((len(rest_vertices), N_DOFS, 3))
        _dqs_jacobian_kernel(np.ascontiguousarray(q), np.ascontiguousarray(D), _DOF_JOINT, _DESC, idx, val,
                             np.ascontiguousarray(rest_vertices), out)
        return out
    sub_w = weights[:, None, :] * _DESC[None, :, :]  # (V, 17 joints, 17 bones)
    S = np.einsum("vjb,...bk->...vjk", sub_w, q)[..., DOF_JOINT, :]  # (..., V, 39, 8)
    Dq = D[..., None, :, :]  # (..., 1, 39, 8)
    dr = quaternion_multiply(Dq[..., :4], S[..., :4])
    dd = quaternion_multiply(Dq[..., :4], S[..., 4:]) + quaternion_multiply(Dq[..., 4:], S[..., :4])
    B = weights @ q  # (..., V, 8)
    r = B[..., None, :4]
    d = B[..., None, 4:]
    x = rest_vertices[:, None, :]
    n2 = np.sum(r * r, -1, keepdims=True)
    v = dual_quaternion_transform(B, rest_vertices)[..., None, :]
    dnum = (
        _sandwich(dr, r, x)
        + _sandwich(r, dr, x)
        + 2.0 * quaternion_multiply(dd, quaternion_conjugate(r))[..., 1:]
        + 2.0 * quaternion_multiply(d, quaternion_conjugate(dr))[..., 1:]
    )
    dn2 = 2.0 * np.sum(r * dr, -1, keepdims=True)
    return (dnum - v * dn2) / n2
