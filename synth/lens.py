"""Lens distortion for the renderer, applied by warping an undistorted render.

Mitsuba's ``perspective`` sensor is an ideal pinhole with square pixels. A calibrated OpenCV
camera with distortion ``(k1, k2, p1, p2, k3)`` (or with ``fx != fy``) is rendered as follows:

1. :func:`lens_warp` builds a *virtual* pinhole camera: same pose, zero distortion, square
   pixels with focal length ``f = max(fx, fy)``, and an image just large enough (plus a
   :data:`MARGIN_PX` border) that the undistorted location of every pixel of the real image
   lies inside it (barrel distortion needs a larger virtual image, pincushion a smaller one).
2. For every pixel centre ``(u, v)`` of the real (distorted) image, the warp stores the
   virtual pixel to sample: ``x_d = ((u - cx) / fx, (v - cy) / fy)``, ``x = undistort(x_d)``
   (:func:`mhhi.camera.remove_distortion`, Newton's method on OpenCV's model, the inverse of
   ``cv2.projectPoints``' distortion; the same as ``cv2.undistortPoints`` with ``P`` set to
   the virtual ``K``, which iterates a fixed point and is less exact), ``(u', v') = K' x``.
   This is the direction ``cv2.remap`` needs: *destination* pixel -> *source* pixel.
   (``cv2.initUndistortRectifyMap`` gives the opposite map, undistorted -> distorted.)
3. The renderer renders the virtual camera and :meth:`LensWarp.color` (bilinear,
   ``cv2.remap``) / :meth:`LensWarp.nearest` (nearest pixel centre: integer labels stay
   exact, NaN depth stays NaN) resample it to the real image.

Depth needs no conversion: the virtual camera has the real camera's rotation and centre, so
camera z of a surface point is the same in both.

Both cameras use OpenCV's convention (pixel centres at integers); the renderer's sensor dict
handles Mitsuba's half-pixel shift for the virtual camera as for any other.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mhhi.camera import Camera, apply_distortion, remove_distortion

#: Border (virtual pixels) around the undistorted footprint of the real image: bilinear
#: interpolation needs the pixel beyond the sample, plus slack for rounding.
MARGIN_PX = 2


def needs_warp(camera: Camera) -> bool:
    """Whether ``camera`` needs the render-and-warp path (distortion or ``fx != fy``)."""
    K = camera.K
    return bool(np.any(camera.dist)) or abs(K[0, 0] - K[1, 1]) > 1e-9 * K[0, 0]


@dataclass(frozen=True)
class LensWarp:
    """The warp of one real camera: ``virtual`` (the pinhole camera to render) and
    ``map_x, map_y`` ((H, W) float32: for each real pixel, the virtual pixel to sample;
    OpenCV's pixel-centre convention in both images)."""

    camera: Camera
    virtual: Camera
    map_x: np.ndarray
    map_y: np.ndarray

    @property
    def _index(self) -> tuple[np.ndarray, np.ndarray]:
        ix = np.clip(np.rint(self.map_x).astype(np.intp), 0, self.virtual.width - 1)
        iy = np.clip(np.rint(self.map_y).astype(np.intp), 0, self.virtual.height - 1)
        return iy, ix

    def nearest(self, img: np.ndarray) -> np.ndarray:
        """Nearest-neighbour resampling of a virtual-camera image ``(H', W', ...)`` (labels,
        depth): every output value is one input value, exactly (NaN stays NaN)."""
        iy, ix = self._index
        return np.ascontiguousarray(np.asarray(img)[iy, ix])

    def color(self, img: np.ndarray) -> np.ndarray:
        """Bilinear resampling (``cv2.remap``) of a virtual-camera image ``(H', W', C)``."""
        import cv2

        a = np.ascontiguousarray(img)
        return cv2.remap(a, self.map_x, self.map_y, interpolation=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)


def undistorted_pixels(camera: Camera, pixels: np.ndarray, K_virtual: np.ndarray) -> np.ndarray:
    """(..., 2) pixels of the real (distorted) ``camera`` -> pixels of an undistorted pinhole
    camera with intrinsics ``K_virtual`` and the same pose (NaN where undistortion fails)."""
    K = camera.K
    if K[0, 1] != 0 or K_virtual[0, 1] != 0:
        raise NotImplementedError(f"camera {camera.name!r}: skew is not supported")
    p = np.asarray(pixels, dtype=np.float64)
    xd = np.stack([(p[..., 0] - K[0, 2]) / K[0, 0], (p[..., 1] - K[1, 2]) / K[1, 1]], axis=-1)
    x = remove_distortion(xd, camera.dist)
    return np.stack([K_virtual[0, 0] * x[..., 0] + K_virtual[0, 2], K_virtual[1, 1] * x[..., 1] + K_virtual[1, 2]], axis=-1)


def distorted_pixels(camera: Camera, pixels_virtual: np.ndarray, K_virtual: np.ndarray) -> np.ndarray:
    """The inverse of :func:`undistorted_pixels`: virtual pinhole pixels -> real pixels."""
    K = camera.K
    q = np.asarray(pixels_virtual, dtype=np.float64)
    x = np.stack([(q[..., 0] - K_virtual[0, 2]) / K_virtual[0, 0], (q[..., 1] - K_virtual[1, 2]) / K_virtual[1, 1]], axis=-1)
    xd = apply_distortion(x, camera.dist)
    return np.stack([K[0, 0] * xd[..., 0] + K[0, 2], K[1, 1] * xd[..., 1] + K[1, 2]], axis=-1)


def lens_warp(camera: Camera, margin_px: int = MARGIN_PX) -> LensWarp:
    """The virtual pinhole camera and the remap tables of ``camera`` (see the module doc).

    Raises ValueError (naming the camera) when some pixel of the image cannot be undistorted
    (a distortion polynomial that folds over inside the image)."""
    K = camera.K
    if K[0, 1] != 0:
        raise NotImplementedError(f"camera {camera.name!r}: skew K[0, 1] = {K[0, 1]} is not supported")
    W, H = camera.width, camera.height
    f = float(max(K[0, 0], K[1, 1]))
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    grid = np.stack([u, v], axis=-1)
    # undistorted normalised coordinates of every pixel centre and of the image's outer edge
    unit = np.array([[f, 0.0, 0.0], [0.0, f, 0.0], [0.0, 0.0, 1.0]])
    und = undistorted_pixels(camera, grid, unit) / f  # normalised (x, y)
    edge = np.concatenate([
        np.stack([np.linspace(-0.5, W - 0.5, 4 * W + 1), np.full(4 * W + 1, -0.5)], -1),
        np.stack([np.linspace(-0.5, W - 0.5, 4 * W + 1), np.full(4 * W + 1, H - 0.5)], -1),
        np.stack([np.full(4 * H + 1, -0.5), np.linspace(-0.5, H - 0.5, 4 * H + 1)], -1),
        np.stack([np.full(4 * H + 1, W - 0.5), np.linspace(-0.5, H - 0.5, 4 * H + 1)], -1),
    ])
    und_edge = undistorted_pixels(camera, edge, unit) / f
    if not (np.isfinite(und).all() and np.isfinite(und_edge).all()):
        raise ValueError(f"camera {camera.name!r}: distortion {camera.dist.tolist()} cannot be inverted "
                         "over the whole image")
    allx = np.concatenate([und[..., 0].ravel(), und_edge[:, 0]]) * f
    ally = np.concatenate([und[..., 1].ravel(), und_edge[:, 1]]) * f
    # virtual pixel u' = f x + cx'; put min(u') at margin, size to cover max(u') + margin
    cxv = margin_px - math.floor(allx.min())
    cyv = margin_px - math.floor(ally.min())
    Wv = int(math.ceil(allx.max() + cxv)) + margin_px + 1
    Hv = int(math.ceil(ally.max() + cyv)) + margin_px + 1
    Kv = np.array([[f, 0.0, float(cxv)], [0.0, f, float(cyv)], [0.0, 0.0, 1.0]])
    virtual = Camera(f"{camera.name}", Kv, np.zeros(5), camera.R, camera.t, Wv, Hv)
    m = und * f + np.array([cxv, cyv], dtype=np.float64)
    return LensWarp(camera, virtual, np.ascontiguousarray(m[..., 0], np.float32),
                    np.ascontiguousarray(m[..., 1], np.float32))


__all__ = ["LensWarp", "lens_warp", "needs_warp", "undistorted_pixels", "distorted_pixels", "MARGIN_PX"]
