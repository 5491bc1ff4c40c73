"""Contour labelling (Liu et al. 2011, start of section 5).

After segmentation, the boundary pixels of the segmented regions are assigned to one person:

* a *boundary pixel* is a foreground pixel (label 1 = A or 2 = B) with an 8-neighbour of a
  different label (background or the other person; pixels outside the image count as
  background);
* a boundary pixel whose differing neighbours are all background keeps its own label (a contour
  towards the background belongs to the person whose region it bounds);
* a boundary pixel with a neighbour of the other person (an overlap between the two persons) gets
  the label of the person whose projected model is closest to the camera: the person with the
  lowest average depth over the finite values of ``depth_per_person[k]`` in the
  ``(2 radius + 1)^2`` window around the pixel. If neither model projects into the window, the
  pixel keeps its own label; if only one does, that person wins.

Both sides of an occlusion boundary therefore go to the occluding (front) person, whose true
contour it is; the occluded person gets no contour there.
"""
from __future__ import annotations

import cv2
import numba
import numpy as np

from .windows import nonzero_2d

_K3 = np.ones((3, 3), np.uint8)


def _has_neighbour(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: some 8-neighbour (not the pixel itself) is in ``mask``."""
    m = mask.astype(np.uint8)
    cnt = cv2.filter2D(m, cv2.CV_16S, _K3.astype(np.float32), borderType=cv2.BORDER_CONSTANT)
    return (cnt - m) > 0


def boundary_masks(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(towards_background, towards_other)`` (H, W) bool masks of the boundary pixels."""
    lab = np.asarray(labels)
    fg = lab > 0
    bg = ~fg
    pad_bg = np.pad(bg, 1, constant_values=True)
    to_bg = fg & _has_neighbour(pad_bg)[1:-1, 1:-1]
    to_other = np.zeros(lab.shape, bool)
    for k, o in ((1, 2), (2, 1)):
        to_other |= (lab == k) & _has_neighbour(lab == o)
    return to_bg, to_other


@numba.njit(cache=True)
def _contour_kernel(lab, depth, rows, cols, radius, out):  # pragma: no cover - compiled
    """:func:`label_contours` on ``lab (H, W)`` with the depth of full pixel ``(y, x)`` at
    ``depth[:, rows[y], cols[x]]`` (a coarser map repeated, or ``rows, cols = arange``)."""
    H, W = lab.shape
    for y in range(H):
        for x in range(W):
            own = lab[y, x]
            if own == 0:
                continue
            to_bg = False
            to_other = False
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    if dy == 0 and dx == 0:
                        continue
                    yy, xx = y + dy, x + dx
                    if yy < 0 or yy >= H or xx < 0 or xx >= W:
                        to_bg = True
                        continue
                    v = lab[yy, xx]
                    if v == 0:
                        to_bg = True
                    elif v != own and (v == 1 or v == 2) and (own == 1 or own == 2):
                        to_other = True
            if not (to_bg or to_other):
                continue
            win = own
            if to_other:
                m0 = np.inf
                m1 = np.inf
                for k in range(2):
                    s = 0.0
                    c = 0
                    for yy in range(max(y - radius, 0), min(y + radius + 1, H)):
                        for xx in range(max(x - radius, 0), min(x + radius + 1, W)):
                            d = depth[k, rows[yy], cols[xx]]
                            if np.isfinite(d):
                                s += d
                                c += 1
                    if c > 0:
                        if k == 0:
                            m0 = s / c
                        else:
                            m1 = s / c
                if not (np.isinf(m0) and np.isinf(m1)):
                    if m0 < m1:
                        win = 1
                    elif m1 < m0:
                        win = 2
            out[y, x] = win


def label_contours(labels: np.ndarray, depth_per_person: np.ndarray, radius: int = 2, *,
                   rows: np.ndarray | None = None, cols: np.ndarray | None = None) -> np.ndarray:
    """Contour label map (H, W) uint8: 0 = not a contour pixel, 1 = contour of A, 2 = contour of B.

    labels (H, W) segmentation (0 bg, 1 = A, 2 = B); depth_per_person (2, H, W) camera depth
    of each person's projected model (inf where absent). With ``rows (H,)`` and ``cols (W,)``
    the depth may be a coarser map ``(2, h, w)``: pixel ``(y, x)`` reads ``depth_per_person[:,
    rows[y], cols[x]]`` (nearest-neighbour upsampling without building the full map).

    One compiled pass over the pixels (the rules of the module docstring); the window mean of
    an overlap pixel is the plain sum of the finite depths in the window (clipped to the image)
    over their count."""
    lab = np.ascontiguousarray(labels)
    dep = np.asarray(depth_per_person)
    H, W = lab.shape
    if rows is None and cols is None:
        if dep.shape != (2,) + lab.shape:
            raise ValueError(f"depth_per_person must be (2, {lab.shape[0]}, {lab.shape[1]}), got {dep.shape}")
        rows, cols = np.arange(H), np.arange(W)
    else:
        rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
        if (dep.ndim != 3 or dep.shape[0] != 2 or rows.shape != (H,) or cols.shape != (W,)
                or (H and not 0 <= rows.min() <= rows.max() < dep.shape[1])
                or (W and not 0 <= cols.min() <= cols.max() < dep.shape[2])):
            raise ValueError(f"depth_per_person (2, h, w) {dep.shape} and rows/cols of lengths {H}/{W} into it")
    out = np.zeros(lab.shape, np.uint8)
    _contour_kernel(lab, np.ascontiguousarray(dep, np.float64), np.ascontiguousarray(rows, np.int64),
                    np.ascontiguousarray(cols, np.int64), int(radius), out)
    return out


def contour_pixels(contour_labels: np.ndarray, person: int, order: str = "xy") -> np.ndarray:
    """(N, 2) int coordinates of the contour pixels of ``person`` (label value 1 = A or 2 = B) in
    the output of :func:`label_contours`: its boundary towards the background plus the overlap
    boundaries where it is in front. ``order="xy"`` gives (column, row) = pixel (u, v) as
    :meth:`mhhi.camera.Camera.project` returns them; ``order="rc"`` gives (row, column)."""
    if person not in (1, 2):
        raise ValueError("person must be the label value 1 (A) or 2 (B)")
    ys, xs = nonzero_2d(np.asarray(contour_labels) == person)
    if order == "xy":
        return np.stack([xs, ys], axis=1)
    if order == "rc":
        return np.stack([ys, xs], axis=1)
    raise ValueError("order must be 'xy' or 'rc'")
