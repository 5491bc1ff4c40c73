"""Interpenetration of the two estimated meshes.

A thin wrapper around :func:`mhhi.contact.interpenetration` (read its module docstring for
the method): per frame, the largest distance by which a vertex of one mesh lies inside the
other (both directions), 0 when the meshes do not interpenetrate. Accuracy: the distance of
a vertex to the other surface is measured to the other mesh's nearest vertex or face
centroid, an over-estimate by at most about half an edge length (a few mm on 7.5k-vertex
bodies; within 3 mm on two radius-0.1 m icospheres of subdivision 3 overlapping by 5 cm).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mhhi.contact import interpenetration

__all__ = ["penetration_depth_mm"]


def _mesh(faces, verts, fname: str, vname: str) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(faces)
    v = np.asarray(verts, dtype=np.float64)
    fn = "penetration_depth_mm"
    if v.ndim != 3 or v.shape[-1] != 3 or v.shape[1] == 0:
        raise ValueError(f"{fn}: {vname} must have shape (T, V, 3) with V >= 1, got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"{fn}: {fname} must be an (F, 3) integer triangle array, got shape {f.shape} dtype {f.dtype}")
    if f.min() < 0 or f.max() >= v.shape[1]:
        raise ValueError(f"{fn}: {fname} indices must lie in [0, {v.shape[1] - 1}] ({vname} has V = {v.shape[1]}), got [{f.min()}, {f.max()}]")
    return f, v


def penetration_depth_mm(verts_a: np.ndarray, verts_b: np.ndarray, *, faces_a: np.ndarray, faces_b: np.ndarray) -> np.ndarray:
    """Per-frame interpenetration depth of two meshes, millimetres.

    verts_a, verts_b : (T, Va, 3) / (T, Vb, 3) posed vertices, metres, same T (two
        estimates: this metric has no ground truth);
    faces_a, faces_b : (F, 3) int triangles (consistently oriented, outward normals -- the
        inside test uses the normals).
    ``depth[t] = 1000 * max over vertices p of either mesh lying inside the other mesh of the
    distance from p to the other surface`` (0 when no vertex is inside), computed by
    :func:`mhhi.contact.interpenetration`. Returns (T,) float64, >= 0.
    """
    fa, va = _mesh(faces_a, verts_a, "faces_a", "verts_a")
    fb, vb = _mesh(faces_b, verts_b, "faces_b", "verts_b")
    if va.shape[0] != vb.shape[0]:
        raise ValueError(f"penetration_depth_mm: verts_a and verts_b must have the same number of frames, got {va.shape[0]} and {vb.shape[0]}")
    if va.shape[0] == 0:
        return np.zeros(0)
    depth, _ = interpenetration(SimpleNamespace(faces=fa), va, SimpleNamespace(faces=fb), vb)
    return 1000.0 * depth
