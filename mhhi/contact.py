"""Interpenetration depth and closeness of two skinned bodies (used by the synthesizer to keep
generated motion physical and by the metrics to score estimated meshes).

Method (:func:`interpenetration`)
---------------------------------
Each body's surface is represented by a dense point sample: its vertices (with area-weighted
vertex normals) plus its face centroids (with face normals), about 3x the vertex count. For
every vertex ``p`` of one body the nearest sample ``q`` of the other body is found with a
``scipy.spatial.cKDTree``; ``p`` lies *inside* the other body when ``(p - q) · n_q < 0``
(the normal of the nearest surface point points away from an inside point). The distance of
``p`` to the other surface is estimated by ``|p - q|``. The normal test is a fast filter, not
a proof: far from the surface, or where a refined (estimated) mesh has a crumpled patch, the
nearest sample's normal can point away from an outside point (an estimated head read as
0.5 m "inside" a hand). So the candidates are confirmed, deepest first in chunks of 32, by
the generalised winding number of the other (closed) mesh
(:func:`mhhi.geometry.winding_numbers`, inside when >= 0.5); candidates it rejects count as
outside, and the depth is that of the deepest confirmed one.

Per frame, ``depth`` is the largest such distance over the inside vertices of both bodies
(both directions; 0 when no vertex is inside) and ``min_distance`` is the smallest ``|p - q|``
over outside vertices, or ``-depth`` when the bodies interpenetrate.

Accuracy: ``|p - q|`` over-estimates the true point-to-surface distance by at most the
distance from a surface point to its nearest sample, i.e. about half an edge length
(actors of ~7.5k vertices have edges of ~1-1.5 cm, so <= ~7 mm, typically 2-3 mm); on
two icospheres of radius 0.1 m with centres 0.15 m apart the measured depth is within 3 mm
of the exact 0.05 m (``tests/core/test_contact.py``). The inside test can misjudge points
within about one edge length of a sharp crease (finger gaps); only vertices are tested, so
a thin part crossing the other surface between its vertices is seen only by its vertices.
Cost: about 30-60 ms per frame for two 7.5k-vertex bodies (KD-tree build + two queries).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .geometry import face_normals, vertex_face_incidence, vertex_normals, winding_numbers

__all__ = ["interpenetration"]


def _samples(verts: np.ndarray, faces: np.ndarray, incidence) -> tuple[np.ndarray, np.ndarray]:
    vn = vertex_normals(verts, faces, incidence)
    fn = face_normals(verts, faces)
    cen = verts[faces].mean(axis=1)
    return np.concatenate([verts, cen]), np.concatenate([vn, fn])


def _one_way(p: np.ndarray, other: np.ndarray, faces: np.ndarray, pts: np.ndarray, normals: np.ndarray,
             margin: float = 0.1) -> tuple[float, float]:
    """Deepest inside distance and nearest outside distance of points ``p`` to the surface
    sampled by ``pts``/``normals`` (whose vertices are ``other``, triangles ``faces``). Only points within
    ``margin`` of the other body's bounding box are queried, first only up to ``margin``
    away: a vertex farther than ``margin`` from the other surface is taken as outside unless
    some vertex is found inside (then the far ones are queried exactly). A vertex can thus be
    missed as inside only if no vertex of its body lies within ``margin`` inside the other
    surface, i.e. a whole body part engulfed without crossing vertices. If no vertex is
    nearer than ``margin`` all are queried exactly for the minimum distance."""
    lo, hi = other.min(0) - margin, other.max(0) + margin
    cand = np.all((p >= lo) & (p <= hi), axis=1)
    tree = cKDTree(pts, balanced_tree=False, compact_nodes=False)  # faster on surface samples than the defaults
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
    depth = 0.0
    if inside.any():  # confirm the normal test's candidates, deepest first (module doc)
        cand_idx = np.flatnonzero(inside)
        cand_idx = cand_idx[np.argsort(-d[cand_idx], kind="stable")]
        for s in range(0, len(cand_idx), 32):
            chunk = cand_idx[s:s + 32]
            really = winding_numbers(other, faces, q[chunk]) >= 0.5
            inside[chunk[~really]] = False
            if really.any():
                depth = float(d[chunk[really]].max())
                break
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
        d1, m1 = _one_way(va[t], vb[t], fb, pb, nb)
        d2, m2 = _one_way(vb[t], va[t], fa, pa, na)
        depth[t] = max(d1, d2)
        dist[t] = -depth[t] if depth[t] > 0 else min(m1, m2)
    if single:
        return depth[:1], dist[:1]
    return depth, dist
