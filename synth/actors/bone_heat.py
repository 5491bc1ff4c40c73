"""Skinning weights by bone heat diffusion (Baran & Popović, "Automatic rigging and animation
of 3D characters", SIGGRAPH 2007).

For each bone ``b`` solve ``(L + M H) w_b = M H p_b`` on the mesh, with ``L`` the cotangent
Laplacian (negative cotangent weights clipped to zero, so weights stay in [0, 1]), ``M`` the
lumped (barycentric) vertex areas, ``H`` diagonal with heat ``1 / d^2`` from the nearest visible
bone at distance ``d``, and ``p_b = 1`` where ``b`` is that nearest bone (``1/k`` for ``k`` tied
bones). ``L + M H`` does not depend on ``b``: one sparse LU factorisation serves all 17 bones.

Visibility. Instead of casting rays, a bone counts as visible from a vertex when its closest
point lies behind the vertex's tangent plane (inside the half-space of the inward normal, with a
small tolerance). That keeps, e.g., the side of the chest below a T-pose armpit off the upper
arm even though the shoulder joint is nearer than the spine. A vertex whose closest point on a
bone is that bone's start joint (shared with the parent's bone) is given to the parent, so the
flank above a hip joint belongs to the pelvis and the thigh starts below it. Callers that know
which bone each vertex's flesh belongs to (the primitive tags of :mod:`mhhi.synth.actors.body_sdf`) pass it
as ``bone_hint`` instead.

Leak control (plain bone heat leaks weight across the crotch and from the thighs onto the
chest): after the solve a vertex keeps weight only on the bones of the family of its nearest
bone (that bone, its parent and its children) that lie at most ``cap`` (6 cm) farther than the
nearest bone, the bones of one side fade out within ``cross_midline`` (3 cm) beyond the body's
mid-plane, and the ``max_influences`` largest weights are kept and renormalised.

Bones are segments: each joint to its child, wrists and ankles to their end sites (the foot also
back to the heel), the neck to the head top, the spine joint to the neck, each clavicle joint to
its shoulder, and the pelvis joint down between the hips and out to each hip joint.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from mhhi.geometry import vertex_normals
from mhhi.skeleton import JOINTS, N_JOINTS, PARENTS, Skeleton

_J = {name: i for i, name in enumerate(JOINTS)}
CHILDREN: tuple[tuple[int, ...], ...] = tuple(
    tuple(c for c in range(N_JOINTS) if PARENTS[c] == j) for j in range(N_JOINTS)
)


def bone_segments(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments of the 17 bones at the rest pose.

    Returns
    -------
    bone : (S,) int64, joint index owning each segment.
    a, b : (S, 3) float64, segment end points, metres.
    """
    J = skeleton.rest_joints
    E = skeleton.end_sites
    s = skeleton.stature() / 1.75
    mid_hip = 0.5 * (J[_J["hip_l"]] + J[_J["hip_r"]])
    segs: list[tuple[int, np.ndarray, np.ndarray]] = []

    def add(bone, a, b):
        segs.append((_J[bone], np.asarray(a, float), np.asarray(b, float)))

    add("pelvis", J[_J["pelvis"]], mid_hip)
    add("pelvis", J[_J["pelvis"]], J[_J["hip_l"]])
    add("pelvis", J[_J["pelvis"]], J[_J["hip_r"]])
    add("spine", J[_J["spine"]], J[_J["neck"]])
    head_top = E.get("head_top", J[_J["neck"]] + np.array([0, 0, 0.18 * s * 1.75]))
    add("neck", J[_J["neck"]], head_top)
    for side in ("l", "r"):
        add("clavicle_" + side, J[_J["clavicle_" + side]], J[_J["shoulder_" + side]])
        add("shoulder_" + side, J[_J["shoulder_" + side]], J[_J["elbow_" + side]])
        add("elbow_" + side, J[_J["elbow_" + side]], J[_J["wrist_" + side]])
        wr = J[_J["wrist_" + side]]
        tip = E.get("fingertip_" + side, wr + (wr - J[_J["elbow_" + side]]) * 0.7)
        add("wrist_" + side, wr, tip)
        add("hip_" + side, J[_J["hip_" + side]], J[_J["knee_" + side]])
        add("knee_" + side, J[_J["knee_" + side]], J[_J["ankle_" + side]])
        an = J[_J["ankle_" + side]]
        toe = E.get("toe_" + side, an + np.array([0.0, 0.2 * s, -an[2] * 0.7]))
        add("ankle_" + side, an, toe)
        add("ankle_" + side, an, np.array([an[0], an[1] - 0.045 * s, 0.025 * s]))
    bone = np.array([b for b, _, _ in segs], dtype=np.int64)
    return bone, np.stack([a for _, a, _ in segs]), np.stack([b for _, _, b in segs])


def cotangent_laplacian(vertices: np.ndarray, faces: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
    """Cotangent stiffness matrix ``L`` (V, V) (positive semi-definite, rows sum to 0; negative
    edge weights clipped to 0) and lumped vertex areas ``M`` (V,)."""
    V = len(vertices)
    v = vertices
    rows, cols, vals = [], [], []
    area = np.zeros(V)
    a2 = np.linalg.norm(np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]]), axis=1)
    for k in range(3):
        i, j, o = faces[:, (k + 1) % 3], faces[:, (k + 2) % 3], faces[:, k]
        e1 = v[i] - v[o]
        e2 = v[j] - v[o]
        cot = np.einsum("ij,ij->i", e1, e2) / np.maximum(a2, 1e-20)
        rows += [i, j]
        cols += [j, i]
        vals += [0.5 * cot, 0.5 * cot]
        np.add.at(area, o, a2 / 6.0)
    W = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(V, V)).tocsr()
    W.data = np.maximum(W.data, 0.0)
    L = sp.diags(np.asarray(W.sum(1)).ravel()) - W
    return L.tocsc(), area


def _segment_distances(points, a, b):
    """Distances (N, S), closest points (N, S, 3) and 'beyond the start' flags (N, S) from
    points to segments."""
    ab = b - a
    t = np.einsum("nsk,sk->ns", points[:, None, :] - a[None], ab) / np.maximum((ab * ab).sum(1), 1e-20)
    before = t <= 0.0
    t = np.clip(t, 0.0, 1.0)
    c = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - c, axis=2), c, before


def skinning_weights(
    vertices: np.ndarray,
    faces: np.ndarray,
    skeleton: Skeleton,
    *,
    max_influences: int = 4,
    cap: float = 0.06,
    visibility_tolerance: float = 0.1,
    bone_hint: np.ndarray | None = None,
    cross_midline: float = 0.03,
) -> np.ndarray:
    """Bone-heat skinning weights of a rest-pose mesh.

    Parameters
    ----------
    vertices : (V, 3) float, metres, rest pose of ``skeleton``.
    faces : (F, 3) int, outward winding (closed mesh).
    skeleton : the rest skeleton the mesh was built around.
    max_influences : bones kept per vertex (1..17).
    cap : a bone keeps weight at a vertex only if it is at most this much (metres) farther
        than the vertex's nearest bone.
    visibility_tolerance : a bone is visible from a vertex when the cosine between the inward
        normal and the direction to its closest point exceeds ``-visibility_tolerance``.
    bone_hint : optional (V,) int, the bone each vertex's flesh belongs to (e.g. the tags of
        the signed-distance primitives, ``BuildInfo.tags``); replaces the nearest visible bone
        as heat source and family root. Negative entries fall back to the nearest visible bone.
    cross_midline : metres; the weight of a left-side bone (clavicle, arm, leg) fades linearly to
        zero from the mid-sagittal plane (x of the pelvis) to this far into the right side, and
        vice versa (the crotch and groin otherwise take weight from the opposite thigh).

    Returns
    -------
    (V, 17) float64 weights: non-negative, at most ``max_influences`` non-zero per row, rows
    sum to 1. The body part of a vertex is ``skeleton.JOINT_PART[argmax]``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"skinning_weights: vertices must be (V, 3) and faces (F, 3), got {v.shape}, {f.shape}")
    if not (1 <= max_influences <= N_JOINTS):
        raise ValueError(f"skinning_weights: max_influences must lie in [1, {N_JOINTS}], got {max_influences}")
    V = len(v)
    seg_bone, sa, sb = bone_segments(skeleton)
    dseg, cseg, before = _segment_distances(v, sa, sb)  # (V, S), (V, S, 3), (V, S)
    # per bone: nearest segment
    d = np.full((V, N_JOINTS), np.inf)
    c = np.zeros((V, N_JOINTS, 3))
    beyond = np.zeros((V, N_JOINTS), dtype=bool)
    for s_i, bone in enumerate(seg_bone):
        better = dseg[:, s_i] < d[:, bone]
        d[better, bone] = dseg[better, s_i]
        c[better, bone] = cseg[better, s_i]
        beyond[better, bone] = before[better, s_i]
    n = vertex_normals(v, f)
    to_bone = c - v[:, None, :]
    cosang = -np.einsum("vbk,vk->vb", to_bone, n) / np.maximum(np.linalg.norm(to_bone, axis=2), 1e-12)
    visible = cosang > -visibility_tolerance
    none_visible = ~visible.any(1)
    visible[none_visible] = True
    # a vertex beyond the start of a bone (closest point = its joint, shared with the parent's
    # bone end) goes to the parent: a small penalty breaks that tie towards the proximal bone
    dv = np.where(visible, d + 2e-3 * beyond, np.inf)
    dmin = dv.min(1)
    tie = dv <= dmin[:, None] + 5e-4
    dmin = np.where(tie, d, np.inf).min(1)
    if bone_hint is not None:
        hint = np.asarray(bone_hint, dtype=np.int64).reshape(-1)
        if hint.shape != (V,) or hint.max(initial=-1) >= N_JOINTS:
            raise ValueError(f"skinning_weights: bone_hint must be (V,) = ({V},) joint indices < {N_JOINTS}, "
                             f"got shape {hint.shape}")
        ok = hint >= 0
        tie[ok] = False
        tie[np.flatnonzero(ok), hint[ok]] = True
        dmin = np.where(ok, d[np.arange(V), np.maximum(hint, 0)], dmin)
    p = tie / tie.sum(1, keepdims=True)
    dmin = np.maximum(dmin, 1e-3)

    L, area = cotangent_laplacian(v, f)
    h = area / dmin**2
    A = (L + sp.diags(h)).tocsc()
    lu = splu(A)
    w = lu.solve(h[:, None] * p)
    w = np.clip(w, 0.0, None)

    # leak control: family of the nearest bone(s), within cap of the nearest distance
    fam = np.zeros((N_JOINTS, N_JOINTS), dtype=bool)
    for j in range(N_JOINTS):
        fam[j, j] = True
        if PARENTS[j] >= 0:
            fam[j, PARENTS[j]] = True
        for ch in CHILDREN[j]:
            fam[j, ch] = True
    allowed = (tie.astype(np.int64) @ fam.astype(np.int64)) > 0
    allowed &= d <= dmin[:, None] + cap
    w = np.where(allowed, w, 0.0)
    if cross_midline > 0:
        side = np.array([(-1.0 if n.endswith("_l") else 1.0 if n.endswith("_r") else 0.0) for n in JOINTS])
        into = (v[:, 0:1] - skeleton.rest_joints[0, 0]) * -side[None, :]  # > 0: on the far side
        w = w * np.clip(1.0 - into / cross_midline, 0.0, 1.0)
    return _keep_largest(w, p, max_influences)


def _keep_largest(w: np.ndarray, fallback: np.ndarray, k: int) -> np.ndarray:
    """Keep the k largest weights per row and renormalise (rows of zeros take ``fallback``)."""
    w = w.copy()
    bad = w.sum(1) <= 1e-12
    w[bad] = fallback[bad]
    if k < w.shape[1]:
        idx = np.argpartition(-w, k - 1, axis=1)[:, k:]
        np.put_along_axis(w, idx, 0.0, axis=1)
    return w / w.sum(1, keepdims=True)
