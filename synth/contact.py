"""Interpenetration and closeness of two skinned bodies, and the push-apart resolution step.

Method (:func:`interpenetration`)
---------------------------------
Each body's surface is represented by a dense point sample: its vertices (with area-weighted
vertex normals) plus its face centroids (with face normals), about 3x the vertex count. For
every vertex ``p`` of one body the nearest sample ``q`` of the other body is found with a
``scipy.spatial.cKDTree``; ``p`` lies *inside* the other body when ``(p - q) · n_q < 0``
(the normal of the nearest surface point points away from an inside point). The distance of
``p`` to the other surface is estimated by ``|p - q|``.

Per frame, ``depth`` is the largest such distance over the inside vertices of both bodies
(both directions; 0 when no vertex is inside) and ``min_distance`` is the smallest ``|p - q|``
over outside vertices, or ``-depth`` when the bodies interpenetrate.

Accuracy: ``|p - q|`` over-estimates the true point-to-surface distance by at most the
distance from a surface point to its nearest sample, i.e. about half an edge length
(actors of ~7.5k vertices have edges of ~1-1.5 cm, so <= ~7 mm, typically 2-3 mm); on
two icospheres of radius 0.1 m with centres 0.15 m apart the measured depth is within 3 mm
of the exact 0.05 m (``tests/test_interactions.py``). The inside test can misjudge points
within about one edge length of a sharp crease (finger gaps); only vertices are tested, so
a thin part crossing the other surface between its vertices is seen only by its vertices.
Cost: about 30-60 ms per frame for two 7.5k-vertex bodies (KD-tree build + two queries).

Resolution (:func:`resolve_by_separation`)
------------------------------------------
Generators call :func:`resolve_by_separation`: where a frame's depth exceeds
:data:`PENETRATION_TOLERANCE` the two people are moved apart horizontally, each by half of a
separation ``s``, along the line between their pelvises; ``s`` is grown in steps until the
frame is within tolerance, then the per-frame separations are smoothed in time (running max,
then moving average, which never lowers any frame's value) so the motion stays smooth, and
depth and distance are measured again *after* resolution.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d
from scipy.spatial import cKDTree

from mhhi.geometry import face_normals, vertex_face_incidence, vertex_normals

#: Interpenetration depth (m) a generator accepts after resolution.
PENETRATION_TOLERANCE = 0.015

__all__ = ["PENETRATION_TOLERANCE", "interpenetration", "resolve_by_separation"]


def _samples(verts: np.ndarray, faces: np.ndarray, incidence) -> tuple[np.ndarray, np.ndarray]:
    vn = vertex_normals(verts, faces, incidence)
    fn = face_normals(verts, faces)
    cen = verts[faces].mean(axis=1)
    return np.concatenate([verts, cen]), np.concatenate([vn, fn])


def _one_way(p: np.ndarray, other: np.ndarray, pts: np.ndarray, normals: np.ndarray, margin: float = 0.1) -> tuple[float, float]:
    """Deepest inside distance and nearest outside distance of points ``p`` to the surface
    sampled by ``pts``/``normals`` (whose vertices are ``other``). Only points within
    ``margin`` of the other body's bounding box are queried, first only up to ``margin``
    away: a vertex farther than ``margin`` from the other surface is taken as outside unless
    some vertex is found inside (then the far ones are queried exactly). A vertex can thus be
    missed as inside only if no vertex of its body lies within ``margin`` inside the other
    surface, i.e. a whole body part engulfed without crossing vertices. If no vertex is
    nearer than ``margin`` all are queried exactly for the minimum distance."""
    lo, hi = other.min(0) - margin, other.max(0) + margin
    cand = np.all((p >= lo) & (p <= hi), axis=1)
    tree = cKDTree(pts, balanced_tree=False, compact_nodes=False)  # ~5x faster queries here
    q = p[cand]
    d, i = tree.query(q, k=1, distance_upper_bound=margin) if q.size else (np.zeros(0), np.zeros(0, dtype=int))
    far = ~np.isfinite(d)
    inside = np.zeros(len(q), dtype=bool)
    inside[~far] = np.einsum("ij,ij->i", q[~far] - pts[i[~far]], normals[i[~far]]) < 0
    if inside.any() and far.any() and d[inside].max() > margin - 0.03:
        # a deep overlap (an inside vertex near the query bound): query the far points
        # exactly too. Otherwise no far vertex can be inside: the body's surface is
        # connected with ~1.5 cm edges, so between a vertex deeper than ``margin`` and the
        # crossing there would be inside vertices found with depths near ``margin``.
        d2, i2 = tree.query(q[far], k=1)
        d[far], i[far] = d2, i2
        inside[far] = np.einsum("ij,ij->i", q[far] - pts[i2], normals[i2]) < 0
        far[:] = False
    depth = float(d[inside].max()) if inside.any() else 0.0
    out = d[~inside & ~far]
    near = float(out.min()) if out.size else np.inf
    if near > margin:
        # far apart: a coarse subsample bounds the gap from above, then only the vertices
        # inside the other's box grown by that bound can be nearer; query those exactly
        bound = float(tree.query(p[::7], k=1)[0].min())
        box = np.all((p >= other.min(0) - bound) & (p <= other.max(0) + bound), axis=1)
        near = min(bound, float(tree.query(p[box], k=1, distance_upper_bound=bound + 1e-9)[0].min()))
    return depth, near


def interpenetration(actor_a, verts_a: np.ndarray, actor_b, verts_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame interpenetration depth and minimum surface distance of two bodies.

    verts_a, verts_b : (V_a, 3) / (V_b, 3) posed vertices of one frame, or (T, V, 3) for T frames;
    the actors (or anything with a ``faces`` attribute) give the triangles.
    Returns ``depth (T,)`` (metres, >= 0) and ``min_distance (T,)`` (metres; ``-depth`` when
    interpenetrating). See the module docstring for the method and its accuracy.
    """
    va, vb = np.asarray(verts_a, dtype=np.float64), np.asarray(verts_b, dtype=np.float64)
    single = va.ndim == 2
    if single:
        va, vb = va[None], vb[None]
    if va.ndim != 3 or vb.ndim != 3 or va.shape[0] != vb.shape[0] or va.shape[-1] != 3 or vb.shape[-1] != 3:
        raise ValueError(f"interpenetration: verts must be (V, 3) or (T, V, 3) with equal T, got {va.shape}, {vb.shape}")
    fa, fb = np.asarray(actor_a.faces), np.asarray(actor_b.faces)
    inc_a, inc_b = vertex_face_incidence(va.shape[1], fa), vertex_face_incidence(vb.shape[1], fb)
    T = va.shape[0]
    depth, dist = np.zeros(T), np.zeros(T)
    for t in range(T):
        pa, na = _samples(va[t], fa, inc_a)
        pb, nb = _samples(vb[t], fb, inc_b)
        d1, m1 = _one_way(va[t], vb[t], pb, nb)
        d2, m2 = _one_way(vb[t], va[t], pa, na)
        depth[t] = max(d1, d2)
        dist[t] = -depth[t] if depth[t] > 0 else min(m1, m2)
    if single:
        return depth[:1], dist[:1]
    return depth, dist


def _shift(poses: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Move the two people (poses (T, 2, 39)) apart horizontally by s (T,) in total."""
    out = poses.copy()
    d = poses[:, 1, :2] - poses[:, 0, :2]
    n = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    out[:, 0, :2] -= 0.5 * s[:, None] * n
    out[:, 1, :2] += 0.5 * s[:, None] * n
    return out


def measure(actors, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth and minimum distance (T,) each, metres, of a (T, 2, 39) two-person clip."""
    a, b = actors
    return interpenetration(a, a.skin(poses[:, 0]), b, b.skin(poses[:, 1]))


def resolve_by_separation(
    actors, poses: np.ndarray, *, tolerance: float = PENETRATION_TOLERANCE, step: float = 0.005,
    max_separation: float = 0.5, smooth_frames: int = 5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Push the two people apart where they interpenetrate by more than ``tolerance``.

    poses : (T, 2, 39). Returns ``(poses, depth, min_distance)`` with depth and distance
    measured after resolution. Raises RuntimeError if a frame cannot be brought within
    tolerance by ``max_separation`` metres.
    """
    base = np.asarray(poses, dtype=np.float64)
    T = base.shape[0]
    s = np.zeros(T)
    depth, dist = measure(actors, base)
    k = 2 * smooth_frames + 1
    for _ in range(6):
        bad = np.flatnonzero(depth > tolerance)
        if bad.size == 0:
            return _shift(base, s), depth, dist
        need = s.copy()
        for t in bad:
            st, d = s[t], depth[t]
            while d > tolerance:
                st += max(step, d - tolerance + 0.5 * step)
                if st > max_separation:
                    raise RuntimeError(f"frame {t}: interpenetration {depth[t]:.3f} m not resolved by {max_separation} m separation")
                d = measure(actors, _shift(base[t:t + 1], np.array([st])))[0][0]
            need[t] = st
        s = np.maximum(uniform_filter1d(maximum_filter1d(need, k, mode="nearest"), k, mode="nearest"), need)
        depth, dist = measure(actors, _shift(base, s))
    if np.any(depth > tolerance):
        raise RuntimeError("interpenetration not resolved within tolerance after 6 rounds")
    return _shift(base, s), depth, dist
