"""Pictures of a tracker's estimate over the input images, for people to inspect.

Per view (:func:`draw_estimate`): the image, tinted with the estimated person labels (alpha
``tint_alpha``), then for each person the outline of its estimated mesh projected into the view
(the boundary of the z-buffered mask, :func:`mhhi.raster.depth_crop` and
:func:`mhhi.tracker.contour_matching.mask_boundary`) and its skeleton (the 17
joints of :meth:`mhhi.actor.Actor.joints` projected, bones to their parents,
:data:`mhhi.skeleton.PARENTS`), all in the person's colour (:data:`PERSON_TINT`). The outline is
the whole projected mesh, hidden parts included, so a limb estimated behind the partner is
still visible. Small views are enlarged by an integer factor first so lines stay legible.
"""
from __future__ import annotations

import cv2
import numpy as np

from mhhi.raster import depth_crop
from mhhi.skeleton import PARENTS

from .contour_matching import mask_boundary

__all__ = ["PERSON_TINT", "label_tint", "draw_estimate", "tile"]

#: RGB tint of person labels 1, 2, ... (and of their outlines and skeletons).
PERSON_TINT = np.array([[230, 60, 50], [40, 120, 230], [60, 190, 80], [220, 180, 40]], dtype=np.float64)


def _colour(k: int) -> np.ndarray:
    """The colour of person index ``k`` (0-based, label ``k + 1``)."""
    return PERSON_TINT[k % len(PERSON_TINT)]


def label_tint(rgb: np.ndarray, labels: np.ndarray, alpha: float = 0.45) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 blended with the person colour of ``labels`` (H, W) where nonzero:
    ``(1 - alpha) rgb + alpha colour(label)``."""
    out = rgb.astype(np.float64).copy()
    for k in range(1, int(labels.max(initial=0)) + 1):
        m = labels == k
        out[m] = (1 - alpha) * out[m] + alpha * _colour(k - 1)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def draw_estimate(rgb: np.ndarray, camera, actors, poses, vertices=None, labels: np.ndarray | None = None, *,
                  tint_alpha: float = 0.35, min_width: int = 600) -> np.ndarray:
    """One view of an estimate: ``rgb`` (H, W, 3) uint8 tinted by ``labels`` (H, W) int (0 =
    background, k = person k; None: no tint), with each person's mesh outline and skeleton.

    actors, poses : the persons and their (39,) poses; ``vertices`` optionally per person the
    estimated surface (V, 3) (default: the skinned pose). Returns an (s H, s W, 3) uint8 image,
    ``s = ceil(min_width / W)`` (1 for views at least ``min_width`` wide).
    """
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"draw_estimate: rgb must be (H, W, 3), got {img.shape}")
    if labels is not None:
        img = label_tint(img, np.asarray(labels), tint_alpha)
    s = max(1, -(-int(min_width) // img.shape[1]))
    if s > 1:
        img = cv2.resize(img, (img.shape[1] * s, img.shape[0] * s), interpolation=cv2.INTER_NEAREST)
    img = np.ascontiguousarray(img)
    cam = camera.scaled(s) if s > 1 else camera
    thick = max(1, round(img.shape[1] / 700))
    for k, (actor, pose) in enumerate(zip(actors, poses)):
        col = tuple(int(c) for c in _colour(k))
        bright = tuple(int(min(255, c + 80)) for c in _colour(k))
        V = actor.skin(np.asarray(pose)) if vertices is None or vertices[k] is None else np.asarray(vertices[k])
        depth, x0, y0 = depth_crop(cam, V, actor.faces)  # the mask is empty outside the crop
        edge = np.zeros(img.shape[:2], np.uint8)
        edge[y0:y0 + depth.shape[0], x0:x0 + depth.shape[1]] = mask_boundary(np.isfinite(depth))
        if thick > 1:
            edge = cv2.dilate(edge, np.ones((thick, thick), np.uint8))
        img[edge > 0] = bright
        J = np.asarray(actor.joints(np.asarray(pose)), np.float64).reshape(-1, 3)
        uv = cam.project(J)
        ok = np.isfinite(uv).all(1) & (cam.depth(J) > 0)
        for j, p in enumerate(PARENTS):
            if p >= 0 and ok[j] and ok[p]:
                cv2.line(img, tuple(np.rint(uv[p]).astype(int)), tuple(np.rint(uv[j]).astype(int)), col,
                         thick + 1, cv2.LINE_AA)
        for j in np.flatnonzero(ok):
            c = tuple(np.rint(uv[j]).astype(int))
            cv2.circle(img, c, thick + 2, (255, 255, 255), -1, cv2.LINE_AA)
            cv2.circle(img, c, thick + 2, col, 1, cv2.LINE_AA)
    return img


def tile(images: list[np.ndarray], cols: int | None = None) -> np.ndarray:
    """Images of one size in a grid (``cols`` per row, default 4 for more than 4 images, else 2),
    padded with black tiles."""
    tiles = list(images)
    cols = cols or (4 if len(tiles) > 4 else 2)
    cols = min(cols, len(tiles))
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    return np.concatenate([np.concatenate(tiles[i:i + cols], axis=1) for i in range(0, len(tiles), cols)], axis=0)
