"""Distances between points and triangle surfaces, and between two triangle surfaces.

The distance of a point ``p`` to a surface ``S`` (the union of the triangles ``faces`` of
``vertices``) is

    d(p, S) = min_{f in faces} min_{x in triangle f} |p - x|

exact (not to the nearest vertex), computed by libigl's ``point_mesh_squared_distance`` over
an axis-aligned bounding-box tree (``import igl``), then ``sqrt``. Unreferenced vertices are no
part of the surface. The surface-to-surface distances are the two one-sided sets

    d_ab = { d(p, B) : p in P(A) },   d_ba = { d(q, A) : q in P(B) }

with ``P(X)`` the points of surface ``X``: its vertices, or, with ``samples_per_m2``,
``ceil(area(X) * samples_per_m2)`` points drawn uniformly by area (faces chosen with
probability proportional to their area, barycentric coordinates ``(1 - sqrt(r1),
sqrt(r1) (1 - r2), sqrt(r1) r2)``, ``r1, r2 ~ U[0, 1)``; seeded). Their means give the
symmetric (Chamfer-like) surface distance ``0.5 (mean d_ab + mean d_ba)``
(:mod:`mhhi.metrics.surface`). Lengths are in the units of the input (metres in this suite).
"""
from __future__ import annotations

import numpy as np

__all__ = ["SurfaceDistanceError", "point_to_surface", "sample_surface", "surface_to_surface"]


class SurfaceDistanceError(ValueError):
    """A mesh or point set that cannot be used (the message names the parameter)."""


def _points(a, name: str) -> np.ndarray:
    p = np.asarray(a, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SurfaceDistanceError(f"{name} must be (N, 3), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise SurfaceDistanceError(f"{name} contains NaN or inf")
    return np.ascontiguousarray(p)


def _mesh(vertices, faces, vname: str, fname: str) -> tuple[np.ndarray, np.ndarray]:
    v = _points(vertices, vname)
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
        raise SurfaceDistanceError(f"{fname} must be (F, 3) integers, got {f.dtype} {f.shape}")
    if len(f) == 0:
        raise SurfaceDistanceError(f"{fname} is empty: a surface needs at least one triangle")
    if f.min() < 0 or f.max() >= len(v):
        raise SurfaceDistanceError(f"{fname} must index the {len(v)} rows of {vname}, got range {f.min()}..{f.max()}")
    return v, np.ascontiguousarray(f, dtype=np.int64)


def point_to_surface(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Exact distance of each point to the triangle surface ``(vertices, faces)``.

    Parameters
    ----------
    points : (N, 3) float, query points.
    vertices : (V, 3) float, mesh vertices (same units as ``points``).
    faces : (F, 3) int, triangles (rows of ``vertices``); winding is irrelevant.

    Returns
    -------
    (N,) float64 ``d(p, S) = min over triangles of the Euclidean distance`` (to the face
    interior, an edge or a corner, whichever is nearest), >= 0.
    """
    import igl

    p = _points(points, "points")
    v, f = _mesh(vertices, faces, "vertices", "faces")
    if len(p) == 0:
        return np.zeros(0)
    sq, _, _ = igl.point_mesh_squared_distance(p, v, f)
    return np.sqrt(np.maximum(np.asarray(sq, dtype=np.float64), 0.0))


def sample_surface(vertices: np.ndarray, faces: np.ndarray, samples_per_m2: float, seed=0) -> np.ndarray:
    """Points drawn uniformly by area on the surface ``(vertices, faces)``.

    ``n = ceil(A * samples_per_m2)`` points (``A`` the total area, at least one point): face
    ``f`` is drawn with probability ``area_f / A``, then the point
    ``(1 - sqrt(r1)) a + sqrt(r1) (1 - r2) b + sqrt(r1) r2 c`` of its corners, ``r1, r2 ~
    U[0, 1)`` (uniform on the triangle). ``seed`` (an int or a sequence of ints) seeds
    ``np.random.default_rng(np.random.SeedSequence(seed))``: same inputs and seed, same points.

    Returns (n, 3) float64.
    """
    v, f = _mesh(vertices, faces, "vertices", "faces")
    if not (isinstance(samples_per_m2, (int, float, np.floating, np.integer)) and not isinstance(samples_per_m2, bool)
            and np.isfinite(samples_per_m2) and samples_per_m2 > 0):
        raise SurfaceDistanceError(f"samples_per_m2 must be a finite number > 0, got {samples_per_m2!r}")
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    total = float(area.sum())
    if not total > 0:
        raise SurfaceDistanceError("faces have zero total area: nothing to sample")
    n = max(1, int(np.ceil(total * float(samples_per_m2))))
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    idx = rng.choice(len(f), size=n, p=area / total)
    r1 = np.sqrt(rng.random(n))[:, None]
    r2 = rng.random(n)[:, None]
    return (1.0 - r1) * a[idx] + r1 * (1.0 - r2) * b[idx] + r1 * r2 * c[idx]


def surface_to_surface(va: np.ndarray, fa: np.ndarray, vb: np.ndarray, fb: np.ndarray, *,
                       samples_per_m2: float | None = None, seed=0) -> tuple[np.ndarray, np.ndarray]:
    """The one-sided distance sets between surfaces A ``(va, fa)`` and B ``(vb, fb)``.

    Parameters
    ----------
    va, vb : (Va, 3), (Vb, 3) float vertices; fa, fb : (Fa, 3), (Fb, 3) int triangles.
    samples_per_m2 : None: the points of a surface are its vertices (one per vertex, so a
        finely meshed region weighs more); a number: that many points per square unit drawn
        uniformly by area (:func:`sample_surface`, seeded by ``[seed, 0]`` for A and
        ``[seed, 1]`` for B).

    Returns
    -------
    d_ab : (Na,) float64 distances of A's points to surface B.
    d_ba : (Nb,) float64 distances of B's points to surface A.
    """
    va, fa = _mesh(va, fa, "va", "fa")
    vb, fb = _mesh(vb, fb, "vb", "fb")
    if samples_per_m2 is None:
        pa, pb = va, vb
    else:
        seed_list = list(np.atleast_1d(np.asarray(seed, dtype=np.int64)).tolist())
        pa = sample_surface(va, fa, samples_per_m2, seed_list + [0])
        pb = sample_surface(vb, fb, samples_per_m2, seed_list + [1])
    return point_to_surface(pa, vb, fb), point_to_surface(pb, va, fa)
