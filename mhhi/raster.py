"""A small z-buffer rasteriser for triangle meshes seen by an OpenCV camera (numba).

Used for previews and contact sheets of actors, and as an independent check of projected
geometry; photoreal rendering is the synthesizer's job (Mitsuba).

For every pixel centre (integer coordinates, OpenCV convention) the nearest triangle whose
projection covers it is found; covered means the barycentric coordinates of the pixel centre
in the projected triangle are all >= 0 (top-left ties are not resolved: a pixel exactly on a
shared edge goes to the nearer face). Depth is interpolated linearly in screen space
(``1/z`` would be exact; the difference is sub-millimetre for the triangle sizes of a body).
Lens distortion is applied to the vertices only (edges stay straight), which is exact at
vertices and close for small triangles.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@numba.njit(cache=True)
def _raster_kernel(uv, z, faces, ox, oy, depth, face_id, bary, with_ids):  # pragma: no cover - compiled
    """Z-buffer the faces into ``depth (h, w)``, the window of the image whose top-left pixel is
    (ox, oy) (pixel-centre arithmetic in image coordinates); with ``with_ids`` also the nearest
    face's id and barycentrics into ``face_id (h, w)`` and ``bary (h, w, 3)``."""
    height, width = depth.shape
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        za, zb, zc = z[a], z[b], z[c]
        if za <= 0.0 or zb <= 0.0 or zc <= 0.0:
            continue
        ax, ay = uv[a, 0], uv[a, 1]
        bx, by = uv[b, 0], uv[b, 1]
        cx, cy = uv[c, 0], uv[c, 1]
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area == 0.0:
            continue
        x0 = max(int(np.ceil(min(ax, bx, cx))), ox)
        x1 = min(int(np.floor(max(ax, bx, cx))), ox + width - 1)
        y0 = max(int(np.ceil(min(ay, by, cy))), oy)
        y1 = min(int(np.floor(max(ay, by, cy))), oy + height - 1)
        inv = 1.0 / area
        for py in range(y0, y1 + 1):
            for px in range(x0, x1 + 1):
                w0 = ((bx - px) * (cy - py) - (by - py) * (cx - px)) * inv
                w1 = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) * inv
                w2 = 1.0 - w0 - w1
                if w0 < 0.0 or w1 < 0.0 or w2 < 0.0:
                    continue
                d = w0 * za + w1 * zb + w2 * zc
                if d < depth[py - oy, px - ox]:
                    depth[py - oy, px - ox] = d
                    if with_ids:
                        face_id[py - oy, px - ox] = f
                        bary[py - oy, px - ox, 0] = w0
                        bary[py - oy, px - ox, 1] = w1
                        bary[py - oy, px - ox, 2] = w2


@dataclass
class Raster:
    """Per-pixel result: ``face_id (H, W)`` int (-1 = background), ``depth (H, W)`` camera z in
    metres (inf = background), ``bary (H, W, 3)`` barycentric weights of the face corners."""

    face_id: np.ndarray
    depth: np.ndarray
    bary: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        return self.face_id >= 0


def rasterize(camera, vertices: np.ndarray, faces: np.ndarray) -> Raster:
    """Rasterise a mesh (``vertices (V, 3)`` world metres, ``faces (F, 3)``) into ``camera``
    (an :class:`mhhi.camera.Camera`). Both windings are drawn (no culling)."""
    v = np.asarray(vertices, dtype=np.float64)
    uv = np.ascontiguousarray(camera.project(v), dtype=np.float64)
    z = np.ascontiguousarray(camera.depth(v), dtype=np.float64)
    H, W = camera.height, camera.width
    depth = np.full((H, W), np.inf)
    face_id = np.full((H, W), -1, dtype=np.int64)
    bary = np.zeros((H, W, 3))
    _raster_kernel(uv, z, np.ascontiguousarray(faces, dtype=np.int64), 0, 0, depth, face_id, bary, True)
    return Raster(face_id, depth, bary)


def rasterize_2d(corners: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Rasterise flat triangles given by their corners' pixel coordinates ``corners (F, 3, 2)``
    (x, y; pixel centres at integers) into an ``(height, width)`` image: ``face_id (H, W)``
    (-1 = none; where triangles overlap, the first one) and ``bary (H, W, 3)``, the pixel
    centre's barycentric weights in its triangle. For UV atlases (texture space has no depth)."""
    c = np.ascontiguousarray(np.asarray(corners, dtype=np.float64).reshape(-1, 2))
    faces = np.arange(len(c), dtype=np.int64).reshape(-1, 3)
    depth = np.full((int(height), int(width)), np.inf)
    face_id = np.full((int(height), int(width)), -1, dtype=np.int64)
    bary = np.zeros((int(height), int(width), 3))
    _raster_kernel(c, np.ones(len(c)), faces, 0, 0, depth, face_id, bary, True)
    return face_id, bary


def depth_crop(camera, vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, int, int]:
    """``(crop (h, w), x0, y0)``: :func:`depth_map` in the bounding box (within the image) of the
    projected vertices, whose top-left pixel is ``(x0, y0)``; the map is inf everywhere outside
    it. ``(0, 0)`` crop when the mesh projects nowhere. For callers that only read near the mesh:
    at 1296x972 a full map is 10 MB to fill per call."""
    v = np.asarray(vertices, dtype=np.float64)
    uv = np.ascontiguousarray(camera.project(v), dtype=np.float64)
    z = np.ascontiguousarray(camera.depth(v), dtype=np.float64)
    H, W = camera.height, camera.width
    front = (z > 0.0) & np.isfinite(uv).all(1)
    if not front.any():
        return np.full((0, 0), np.inf), 0, 0
    lo = np.floor(uv[front].min(0)).astype(np.int64)
    hi = np.ceil(uv[front].max(0)).astype(np.int64)
    x0, y0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
    x1, y1 = min(int(hi[0]), W - 1), min(int(hi[1]), H - 1)
    if x1 < x0 or y1 < y0:
        return np.full((0, 0), np.inf), 0, 0
    crop = np.full((y1 - y0 + 1, x1 - x0 + 1), np.inf)
    _raster_kernel(uv, z, np.ascontiguousarray(faces, dtype=np.int64), x0, y0, crop,
                   np.empty((0, 0), np.int64), np.empty((0, 0, 3)), False)
    return crop, x0, y0


def depth_map(camera, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(H, W)`` camera depth of the nearest surface (inf = background): exactly
    :func:`rasterize`'s ``depth``, computed in the bounding box of the projected vertices only
    (:func:`depth_crop`) and without face ids or barycentrics (at 1296x972 those are 40 MB per call)."""
    out = np.full((camera.height, camera.width), np.inf)
    crop, x0, y0 = depth_crop(camera, vertices, faces)
    out[y0:y0 + crop.shape[0], x0:x0 + crop.shape[1]] = crop
    return out


def shade(
    raster: Raster,
    vertices: np.ndarray,
    faces: np.ndarray,
    camera,
    *,
    face_colors: np.ndarray | None = None,
    uv: np.ndarray | None = None,
    texture: np.ndarray | None = None,
    background: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> np.ndarray:
    """Lambert-shaded RGB image (H, W, 3) uint8 with a head light at the camera.

    Albedo per pixel from ``texture`` sampled at the interpolated per-corner ``uv (F, 3, 2)``
    (nearest texel; uv (0,0) is the texture's top-left), else ``face_colors (F, 3)`` in [0, 1],
    else light grey.
    """
    from .geometry import face_normals

    H, W = raster.face_id.shape
    img = np.empty((H, W, 3))
    img[:] = background
    m = raster.mask
    f = raster.face_id[m]
    n = face_normals(np.asarray(vertices, dtype=np.float64), faces)[f]
    centres = np.asarray(vertices)[faces[f]].mean(1)
    view = camera.center - centres
    view /= np.linalg.norm(view, axis=1, keepdims=True)
    lam = np.abs(np.sum(n * view, axis=1))
    if texture is not None and uv is not None:
        t = np.einsum("pc,pcd->pd", raster.bary[m], uv[f])
        th, tw = texture.shape[:2]
        tx = np.clip((t[:, 0] * tw).astype(int), 0, tw - 1)
        ty = np.clip((t[:, 1] * th).astype(int), 0, th - 1)
        albedo = texture[ty, tx, :3] / 255.0
    elif face_colors is not None:
        albedo = np.asarray(face_colors)[f]
    else:
        albedo = np.full((len(f), 3), 0.8)
    img[m] = albedo * (0.25 + 0.75 * lam[:, None])
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
