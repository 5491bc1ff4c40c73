"""Image maps kept as the window where they hold anything: a person's depth and z-buffer.

A mesh's depth map is ``inf`` and its face-id map ``-1`` outside the bounding box of its
projected vertices; at 1296x972 a full map is 10 MB (depth) or 50 MB (ids and barycentrics) to
fill and read, of which a person covers a tenth. :class:`DepthWindow` and :class:`RasterWindow`
keep the box alone (``crop``, top-left pixel ``(x0, y0)`` of an ``height x width`` image) and
answer the lookups the tracker makes at full-image pixels with exactly the values of the full
map: inside the box the crop's, outside it the constant (``inf``, ``-1``).

* :meth:`DepthWindow.window_min_at`: the minimum over the ``(2 r + 1)^2`` window around the
  nearest pixel of each point (:func:`window_min_at` for full maps and windows);
* :func:`sample`: the nearest pixel's value (``fill`` outside the image).

The z-buffer is :mod:`mhhi.raster`'s (``depth_crop``'s box, the same kernel, called with the
window's origin: the core has no public window with face ids), so a window's depth equals
:func:`mhhi.raster.depth_map`'s and its face ids :func:`mhhi.raster.rasterize`'s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from mhhi.raster import _raster_kernel, depth_crop

__all__ = ["DepthWindow", "RasterWindow", "window_min_at", "sample", "mask_box", "nonzero_2d"]


def _pixel_indices(uv: np.ndarray, far: int) -> tuple[np.ndarray, np.ndarray]:
    """Nearest pixel ``(col, row)`` of each ``uv (N, 2)`` (``np.rint``), ``far`` where not finite."""
    uv = np.asarray(uv, np.float64).reshape(-1, 2)
    ok = np.isfinite(uv).all(1)
    safe = np.where(ok[:, None], uv, 0.0)
    c = np.where(ok, np.rint(safe[:, 0]), far).astype(np.int64)
    r = np.where(ok, np.rint(safe[:, 1]), far).astype(np.int64)
    return c, r


@numba.njit(cache=True)
def _window_min_kernel(depth, cols, rows, radius, x0, y0, out):  # pragma: no cover - compiled
    h, w = depth.shape
    for i in range(cols.shape[0]):
        m = np.inf
        for dy in range(-radius, radius + 1):
            y = rows[i] + dy - y0
            if y < 0 or y >= h:
                continue
            for dx in range(-radius, radius + 1):
                x = cols[i] + dx - x0
                if x >= 0 and x < w:
                    d = depth[y, x]
                    if d < m:
                        m = d
        out[i] = m


def window_min_at(depth, uv: np.ndarray, radius: int = 1) -> np.ndarray:
    """(N,) minimum of a depth map (``inf`` = empty; a full ``(H, W)`` array or a
    :class:`DepthWindow`) over the ``(2 radius + 1)^2`` window around the nearest pixel of each
    ``uv (N, 2)``; ``inf`` outside the image and for non-finite points."""
    uv = np.asarray(uv, np.float64).reshape(-1, 2)
    if isinstance(depth, DepthWindow):
        crop, x0, y0 = depth.crop, depth.x0, depth.y0
    else:
        crop, x0, y0 = np.asarray(depth), 0, 0
    out = np.empty(len(uv))
    if len(uv) == 0:
        return out
    if crop.size == 0:
        out[:] = np.inf
        return out
    c, r = _pixel_indices(uv, -10 * (radius + 1) - 2**40)
    _window_min_kernel(np.ascontiguousarray(crop, np.float64), c, r, int(radius), int(x0), int(y0), out)
    return out


def sample(img, uv: np.ndarray, fill, *, origin=(0, 0), shape=None) -> np.ndarray:
    """Nearest-pixel lookup of ``img`` at ``uv (N, 2)``; ``fill`` outside the image.

    ``img`` may be a window of a ``shape = (H, W)`` image whose top-left pixel is ``origin``
    ``(x0, y0)``, the image being ``fill`` outside it (default: the whole image)."""
    img = np.asarray(img)
    x0, y0 = (int(v) for v in origin)
    H, W = img.shape[:2] if shape is None else shape
    uv = np.asarray(uv, np.float64).reshape(-1, 2)
    c = np.rint(uv[:, 0]).astype(np.int64) if len(uv) else np.zeros(0, np.int64)
    r = np.rint(uv[:, 1]).astype(np.int64) if len(uv) else np.zeros(0, np.int64)
    ok = np.isfinite(uv).all(1) & (c >= 0) & (c < W) & (r >= 0) & (r < H)
    c, r = c - x0, r - y0
    ok &= (c >= 0) & (c < img.shape[1]) & (r >= 0) & (r < img.shape[0])
    out = np.full((len(uv),) + img.shape[2:], fill, dtype=np.result_type(img.dtype, np.asarray(fill).dtype))
    out[ok] = img[r[ok], c[ok]]
    return out


def nonzero_2d(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nonzero(mask)`` of a 2-D array (the same rows and columns, in the same row-major
    order), searched in the bounding box of its rows and columns with any non-zero."""
    m = np.asarray(mask)
    rows, cols = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
    if len(rows) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ys, xs = np.nonzero(m[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1])
    return ys + rows[0], xs + cols[0]


def mask_box(mask: np.ndarray, margin: int) -> tuple[slice, slice] | None:
    """``(rows, cols)`` slices of the bounding box of ``mask``'s pixels grown by ``margin`` and
    clipped to the image, or None for an empty mask."""
    m = np.asarray(mask, bool)
    rows, cols = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
    if len(rows) == 0:
        return None
    H, W = m.shape
    return (slice(max(rows[0] - margin, 0), min(rows[-1] + margin + 1, H)),
            slice(max(cols[0] - margin, 0), min(cols[-1] + margin + 1, W)))


def _front_box(uv: np.ndarray, z: np.ndarray, height: int, width: int) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)``, inclusive: the pixel box of the projected vertices in front of the
    camera (``z > 0``, finite ``uv``), floor and ceiling, clipped to the image; ``x1 < x0`` or
    ``y1 < y0`` when nothing projects into it (:func:`mhhi.raster.depth_crop`'s box)."""
    front = (z > 0.0) & np.isfinite(uv).all(1)
    if not front.any():
        return 0, 0, -1, -1
    lo = np.floor(uv[front].min(0)).astype(np.int64)
    hi = np.ceil(uv[front].max(0)).astype(np.int64)
    return max(int(lo[0]), 0), max(int(lo[1]), 0), min(int(hi[0]), width - 1), min(int(hi[1]), height - 1)


@dataclass
class DepthWindow:
    """A ``height x width`` camera-depth map that is ``inf`` outside the window ``crop (h, w)``
    whose top-left pixel is ``(x0, y0)``."""

    crop: np.ndarray
    x0: int
    y0: int
    height: int
    width: int

    @classmethod
    def of_mesh(cls, camera, vertices: np.ndarray, faces: np.ndarray) -> "DepthWindow":
        """The mesh's depth (:func:`mhhi.raster.depth_crop`)."""
        crop, x0, y0 = depth_crop(camera, vertices, faces)
        return cls(crop, int(x0), int(y0), camera.height, camera.width)

    @classmethod
    def of_projected(cls, uv: np.ndarray, z: np.ndarray, faces: np.ndarray, height: int, width: int) -> "DepthWindow":
        """:meth:`of_mesh` from the vertices' pixels ``uv = camera.project(V)`` and depths
        ``z = camera.depth(V)`` computed already (the same box and values)."""
        uv = np.ascontiguousarray(uv, dtype=np.float64)
        z = np.ascontiguousarray(z, dtype=np.float64)
        x0, y0, x1, y1 = _front_box(uv, z, height, width)
        if x1 < x0 or y1 < y0:
            return cls(np.full((0, 0), np.inf), 0, 0, height, width)
        crop = np.full((y1 - y0 + 1, x1 - x0 + 1), np.inf)
        _raster_kernel(uv, z, np.ascontiguousarray(faces, dtype=np.int64), x0, y0, crop,
                       np.empty((0, 0), np.int64), np.empty((0, 0, 3)), False)
        return cls(crop, x0, y0, height, width)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    def full(self) -> np.ndarray:
        """The ``(height, width)`` map."""
        out = np.full((self.height, self.width), np.inf)
        out[self.y0:self.y0 + self.crop.shape[0], self.x0:self.x0 + self.crop.shape[1]] = self.crop
        return out

    @classmethod
    def of_mesh_in(cls, camera, vertices: np.ndarray, faces: np.ndarray, box) -> "DepthWindow":
        """The mesh's depth in the window ``box = (x0, y0, x1, y1)`` (inclusive, clipped to the
        image) only: the values of :func:`mhhi.raster.depth_map` there (the same projection and
        kernel; triangles are clipped to the window)."""
        v = np.asarray(vertices, dtype=np.float64)
        uv = np.ascontiguousarray(camera.project(v), dtype=np.float64)
        z = np.ascontiguousarray(camera.depth(v), dtype=np.float64)
        x0, y0 = max(int(box[0]), 0), max(int(box[1]), 0)
        x1, y1 = min(int(box[2]), camera.width - 1), min(int(box[3]), camera.height - 1)
        crop = np.full((max(y1 - y0 + 1, 0), max(x1 - x0 + 1, 0)), np.inf)
        if crop.size:
            _raster_kernel(uv, z, np.ascontiguousarray(faces, dtype=np.int64), x0, y0, crop,
                           np.empty((0, 0), np.int64), np.empty((0, 0, 3)), False)
        return cls(crop, x0, y0, camera.height, camera.width)

    def at(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Depth at integer pixels ``(rows, cols)`` of the image (any equal shapes), ``inf``
        outside the window: ``self.full()[rows, cols]``."""
        r = np.asarray(rows, np.int64) - self.y0
        c = np.asarray(cols, np.int64) - self.x0
        h, w = self.crop.shape
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        out = np.full(r.shape, np.inf)
        out[ok] = self.crop[r[ok], c[ok]]
        return out

    def sample(self, uv: np.ndarray) -> np.ndarray:
        """(N,) depth at the nearest pixel of each ``uv`` (``inf`` outside)."""
        return sample(self.crop, uv, np.inf, origin=(self.x0, self.y0), shape=self.shape)

    def window_min_at(self, uv: np.ndarray, radius: int = 1) -> np.ndarray:
        return window_min_at(self, uv, radius)


@dataclass
class RasterWindow:
    """:class:`mhhi.raster.Raster` of one mesh in its window: ``face_id (h, w)`` (-1 = none),
    ``depth (h, w)`` (inf = none), ``bary (h, w, 3)``, top-left pixel ``(x0, y0)`` of a
    ``height x width`` image."""

    face_id: np.ndarray
    depth: np.ndarray
    bary: np.ndarray
    x0: int
    y0: int
    height: int
    width: int

    @classmethod
    def of_mesh(cls, camera, vertices: np.ndarray, faces: np.ndarray) -> "RasterWindow":
        """The z-buffer of :func:`mhhi.raster.rasterize` in the box of
        :func:`mhhi.raster.depth_crop` (the bounding box of the projected vertices in front)."""
        v = np.asarray(vertices, dtype=np.float64)
        uv = np.ascontiguousarray(camera.project(v), dtype=np.float64)
        z = np.ascontiguousarray(camera.depth(v), dtype=np.float64)
        H, W = camera.height, camera.width
        x0, y0, x1, y1 = _front_box(uv, z, H, W)
        if x1 < x0 or y1 < y0:
            x0 = y0 = 0
            x1 = y1 = -1
        h, w = y1 - y0 + 1, x1 - x0 + 1
        depth = np.full((h, w), np.inf)
        face_id = np.full((h, w), -1, dtype=np.int64)
        bary = np.zeros((h, w, 3))
        if h > 0 and w > 0:
            _raster_kernel(uv, z, np.ascontiguousarray(faces, dtype=np.int64), x0, y0, depth, face_id, bary, True)
        return cls(face_id, depth, bary, x0, y0, H, W)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    @property
    def origin(self) -> tuple[int, int]:
        return (self.x0, self.y0)

    def depth_window(self) -> DepthWindow:
        """The depth as a :class:`DepthWindow` (the crop shared, not copied)."""
        return DepthWindow(self.depth, self.x0, self.y0, self.height, self.width)
