"""Surface metrics: a run's estimated surface against the performer's ground-truth surface.

The ground truth of actor ``k`` in frame ``t`` is the *performer*'s surface ``G_t`` (the
person as rendered: body plus garments, its own topology; ``seq.gt.surface``); the estimate
is the run's surface ``E_t`` (its vertices, with its faces or the faces of the sequence's
``actors/<actor>``, or that actor skinned with the run's poses; :meth:`mhhi.run.Run.mesh`).
With the exact point-to-surface distance ``d(p, S)`` (:func:`mhhi.surface_distance.point_to_surface`)
and the points of a surface its vertices:

* :func:`surface_distances`: per frame, the pooled one-sided distances
  ``[d(e, G_t) for e in vertices(E_t)] + [d(g, E_t) for g in vertices(G_t)]`` (metres), shape
  ``(T, V_E + V_G)``; ``surface_p90_mm`` is 1000 x their 90th percentile over all frames.
* :func:`symmetric_surface_distance`: per frame
  ``0.5 * (mean_e d(e, G_t) + mean_g d(g, E_t))`` (metres), shape ``(T,)``;
  ``surface_mean_mm`` is 1000 x its mean over the frames.
* :func:`part_surface_distance`: the pooled distances averaged per body part (the part of a
  vertex is that of its largest skinning weight, ``Actor.vertex_parts``), ``(T, 15)``.

Both distance sets are computed once per (ground truth, estimate) pair and shared by the
metrics (cached on the :class:`Surface` of the estimate).

Silhouettes: :func:`project_labels` z-buffers the estimated surfaces of all actors into a
camera (:func:`mhhi.raster.rasterize`, pixel centres, the nearest surface wins) and labels each
pixel with its person ``k + 1`` (0 background); ``silhouette_iou`` compares those person masks
with the ground-truth person labels by :func:`mhhi.metrics.segmentation.iou`, per
(frame, view), mean over views and frames.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mhhi.geometry import join_meshes
from mhhi.raster import rasterize
from mhhi.skeleton import N_PARTS
from mhhi.surface_distance import point_to_surface

__all__ = ["Surface", "surface_distances", "symmetric_surface_distance", "part_surface_distance", "project_labels"]


@dataclass(eq=False)
class Surface:
    """A triangle surface over frames.

    vertices : (T, V, 3) float64 world metres; faces : (F, 3) int, rows of ``vertices``;
    parts : optional (V,) int body part 0..14 of each vertex (for :func:`part_surface_distance`).
    """

    vertices: np.ndarray
    faces: np.ndarray
    parts: np.ndarray | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=np.float64)
        self.faces = np.asarray(self.faces, dtype=np.int64)
        if self.vertices.ndim != 3 or self.vertices.shape[2] != 3:
            raise ValueError(f"Surface: vertices must be (T, V, 3), got {self.vertices.shape}")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise ValueError(f"Surface: faces must be (F, 3), got {self.faces.shape}")
        if self.parts is not None:
            self.parts = np.asarray(self.parts, dtype=np.int64)
            if self.parts.shape != (self.vertices.shape[1],):
                raise ValueError(f"Surface: parts must be ({self.vertices.shape[1]},), got {self.parts.shape}")


def _one_sided(gt: Surface, estimate: Surface) -> tuple[np.ndarray, np.ndarray]:
    """``(d_eg (T, V_E), d_ge (T, V_G))`` metres, computed once per pair (cached on ``estimate``)."""
    hit = estimate._cache.get(id(gt))
    if hit is not None and hit[0] is gt:
        return hit[1]
    if len(gt.vertices) != len(estimate.vertices):
        raise ValueError(f"surface metrics: the ground truth has {len(gt.vertices)} frames, the estimate "
                         f"{len(estimate.vertices)}")
    d_eg = np.stack([point_to_surface(e, g, gt.faces) for e, g in zip(estimate.vertices, gt.vertices)])
    d_ge = np.stack([point_to_surface(g, e, estimate.faces) for e, g in zip(estimate.vertices, gt.vertices)])
    estimate._cache[id(gt)] = (gt, (d_eg, d_ge))
    return d_eg, d_ge


def surface_distances(gt: Surface, estimate: Surface) -> np.ndarray:
    """(T, V_E + V_G) float64 metres: per frame, the distances of the estimate's vertices to
    the ground-truth surface, then those of the ground truth's vertices to the estimate."""
    d_eg, d_ge = _one_sided(gt, estimate)
    return np.concatenate([d_eg, d_ge], axis=1)


def symmetric_surface_distance(gt: Surface, estimate: Surface) -> np.ndarray:
    """(T,) float64 metres: ``0.5 * (mean_e d(e, G_t) + mean_g d(g, E_t))`` per frame."""
    d_eg, d_ge = _one_sided(gt, estimate)
    return 0.5 * (d_eg.mean(axis=1) + d_ge.mean(axis=1))


def part_surface_distance(gt: Surface, estimate: Surface) -> np.ndarray:
    """(T, 15) float64 metres: per frame and body part ``p``, the mean of the pooled distances
    of the vertices of part ``p`` (estimate vertices by ``estimate.parts``, ground-truth
    vertices by ``gt.parts``); NaN for a part with no vertex in either."""
    if gt.parts is None or estimate.parts is None:  # a surface whose vertices have no parts
        return np.full((len(gt.vertices), N_PARTS), np.nan)
    d = surface_distances(gt, estimate)
    parts = np.concatenate([estimate.parts, gt.parts])
    out = np.full((len(d), N_PARTS), np.nan)
    for p in range(N_PARTS):
        sel = parts == p
        if sel.any():
            out[:, p] = d[:, sel].mean(axis=1)
    return out


def project_labels(camera, meshes: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """(H, W) uint8 person labels of the meshes ``[(vertices (V_k, 3), faces (F_k, 3)), ...]``
    (person ``k + 1``, 0 background) seen by ``camera`` (an :class:`mhhi.camera.Camera`): the
    z-buffered rasterisation (:func:`mhhi.raster.rasterize`) of all of them together, so a
    nearer person hides a farther one."""
    verts, faces = join_meshes(meshes)
    owner = np.concatenate([np.full(len(f), k + 1, dtype=np.uint8) for k, (_, f) in enumerate(meshes)])
    r = rasterize(camera, verts, faces)
    return np.where(r.face_id >= 0, owner[np.maximum(r.face_id, 0)], 0).astype(np.uint8)
