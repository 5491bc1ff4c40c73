"""Functions over triangle meshes in array form: ``vertices (..., V, 3)``, ``faces (F, 3)`` int.

Batch dimensions on ``vertices`` are allowed everywhere (many posed copies of one mesh).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


def face_normals(vertices: np.ndarray, faces: np.ndarray, *, normalize: bool = True) -> np.ndarray:
    """(..., F, 3) face normals ``(v1 - v0) × (v2 - v0)`` (unit length when ``normalize``)."""
    v = np.asarray(vertices)
    a, b, c = v[..., faces[:, 0], :], v[..., faces[:, 1], :], v[..., faces[:, 2], :]
    n = np.cross(b - a, c - a)
    if normalize:
        n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
    return n


def vertex_face_incidence(n_vertices: int, faces: np.ndarray) -> "scipy.sparse.csr_matrix":
    """(V, F) sparse 0/1 matrix: entry (v, f) is 1 when vertex v is a corner of face f."""
    from scipy.sparse import csr_matrix

    rows = np.asarray(faces).reshape(-1)
    cols = np.repeat(np.arange(len(faces)), 3)
    return csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vertices, len(faces)))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, incidence=None) -> np.ndarray:
    """(..., V, 3) unit vertex normals: the area-weighted sum of adjacent face normals.

    ``incidence`` may pass a precomputed :func:`vertex_face_incidence` for speed.
    """
    v = np.asarray(vertices, dtype=np.float64)
    n_v = v.shape[-2]
    A = vertex_face_incidence(n_v, faces) if incidence is None else incidence
    fn = face_normals(v, faces, normalize=False)  # (..., F, 3), length = 2 x area
    batch = fn.shape[:-2]
    flat = np.moveaxis(fn.reshape((-1,) + fn.shape[-2:]), 0, 1).reshape(fn.shape[-2], -1)  # (F, B*3)
    out = np.asarray(A @ flat).reshape(n_v, -1, 3)
    out = np.moveaxis(out, 1, 0).reshape(batch + (n_v, 3))
    return out / np.maximum(np.linalg.norm(out, axis=-1, keepdims=True), 1e-300)


def join_meshes(meshes) -> tuple[np.ndarray, np.ndarray]:
    """One mesh of several ``[(vertices (V_k, 3), faces (F_k, 3)), ...]``: the vertices stacked
    in order (float64) and each mesh's faces shifted by the vertices before it (int64), so face
    rows keep their order too."""
    meshes = list(meshes)
    if not meshes:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    offs = np.cumsum([0] + [len(v) for v, _ in meshes])
    V = np.concatenate([np.asarray(v, dtype=np.float64).reshape(-1, 3) for v, _ in meshes])
    F = np.concatenate([np.asarray(f, dtype=np.int64).reshape(-1, 3) + o for (_, f), o in zip(meshes, offs)])
    return V, F


def face_majority(vertex_labels: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) label of each face: the label two or three of its corners share, else its first
    corner's (``vertex_labels (V,)`` int)."""
    fp = np.asarray(vertex_labels)[faces]
    maj = np.where(fp[:, 1] == fp[:, 2], fp[:, 1], fp[:, 0])
    return np.where(fp[:, 0] == fp[:, 1], fp[:, 0], maj)


def mesh_volume(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed volume (...,) of a closed mesh (positive for outward winding), divergence theorem:
    ``V = Σ_f v0 · (v1 × v2) / 6``."""
    v = np.asarray(vertices, dtype=np.float64)
    a, b, c = v[..., faces[:, 0], :], v[..., faces[:, 1], :], v[..., faces[:, 2], :]
    return np.einsum("...fi,...fi->...", a, np.cross(b, c)) / 6.0


def connected_components(faces: np.ndarray, n_vertices: int) -> tuple[int, np.ndarray]:
    """Connected components of a mesh's vertex graph: (count, (V,) component label per vertex)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as _components

    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    g = coo_matrix((np.ones(len(e), dtype=np.int8), (e[:, 0], e[:, 1])), shape=(n_vertices, n_vertices))
    return _components(g, directed=False)


def winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of a closed mesh at ``points (N, 3)`` -> (N,): 1 inside, 0
    outside, the sum of the triangles' solid angles over 4π, each from Van Oosterom & Strackee
    (1983): ``tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|)``.
    A numba kernel, parallel over the points (the N x F loop is the cost of contact tests)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"winding_numbers: vertices must be (V, 3) and faces (F, 3), got {v.shape}, {f.shape}")
    return _winding_kernel(v, f, pts)


@njit(cache=True, parallel=True)
def _winding_kernel(v, f, pts):
    out = np.empty(len(pts))
    for i in prange(len(pts)):
        px, py, pz = pts[i, 0], pts[i, 1], pts[i, 2]
        s = 0.0
        for k in range(len(f)):
            i0, i1, i2 = f[k, 0], f[k, 1], f[k, 2]
            ax, ay, az = v[i0, 0] - px, v[i0, 1] - py, v[i0, 2] - pz
            bx, by, bz = v[i1, 0] - px, v[i1, 1] - py, v[i1, 2] - pz
            cx, cy, cz = v[i2, 0] - px, v[i2, 1] - py, v[i2, 2] - pz
            la = np.sqrt(ax * ax + ay * ay + az * az)
            lb = np.sqrt(bx * bx + by * by + bz * bz)
            lc = np.sqrt(cx * cx + cy * cy + cz * cz)
            det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
            den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la
                   + (cx * ax + cy * ay + cz * az) * lb)
            s += np.arctan2(det, den)
        out[i] = s / (2.0 * np.pi)
    return out


def first_ray_hits(origins: np.ndarray, directions: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest intersection of each ray with a triangle mesh (Möller–Trumbore, both windings).

    origins, directions : (R, 3); returns ``t (R,)`` (distance along the unit-normalised
    direction, ``inf`` on a miss) and ``face (R,)`` (-1 on a miss). Vectorised over all
    R x F pairs: meant for tens of rays, not millions.
    """
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    v0, v1, v2 = (np.asarray(vertices, dtype=np.float64)[faces[:, k]] for k in range(3))
    e1, e2 = v1 - v0, v2 - v0  # (F, 3)
    p = np.cross(d[:, None, :], e2[None])  # (R, F, 3)
    det = np.einsum("rfi,fi->rf", p, e1)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o[:, None, :] - v0[None]
    u = np.einsum("rfi,rfi->rf", s, p) * inv
    q = np.cross(s, e1[None])
    w = np.einsum("ri,rfi->rf", d, q) * inv
    t = np.einsum("rfi,fi->rf", q, e2) * inv
    hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0)
    t = np.where(hit, t, np.inf)
    face = np.argmin(t, axis=1)
    tmin = t[np.arange(len(o)), face]
    return tmin, np.where(np.isfinite(tmin), face, -1)
