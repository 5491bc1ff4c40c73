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
import numpy as np

_K3 = np.ones((3, 3), np.uint8)


def _has_neighbour(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: some 8-neighbour (not the pixel itself) is in ``mask``."""
    m = mask.astype(np.uint8)
    cnt = cv2.filter2D(m, cv2.CV_16S, _K3.astype(np.float32), borderType=cv2.BORDER_CONSTANT)
    return (cnt - m) > 0


def _window_mean(depth: np.ndarray, radius: int) -> np.ndarray:
    d = np.asarray(depth, np.float64)
    ok = np.isfinite(d)
    val = np.where(ok, d, 0.0)
    k = (2 * radius + 1, 2 * radius + 1)
    s = cv2.boxFilter(val, cv2.CV_64F, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    c = cv2.boxFilter(ok.astype(np.float64), cv2.CV_64F, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(c > 0.5, s / np.maximum(c, 1.0), np.inf)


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


def label_contours(labels: np.ndarray, depth_per_person: np.ndarray, radius: int = 2) -> np.ndarray:
    """Contour label map (H, W) uint8: 0 = not a contour pixel, 1 = contour of A, 2 = contour of B.

    labels (H, W) segmentation (0 bg, 1 = A, 2 = B); depth_per_person (2, H, W) camera depth
    of each person's projected model (inf where absent)."""
    lab = np.asarray(labels)
    dep = np.asarray(depth_per_person)
    if dep.shape != (2,) + lab.shape:
        raise ValueError(f"depth_per_person must be (2, {lab.shape[0]}, {lab.shape[1]}), got {dep.shape}")
    to_bg, to_other = boundary_masks(lab)
    out = np.zeros(lab.shape, np.uint8)
    out[to_bg] = lab[to_bg]
    if to_other.any():
        ys, xs = np.nonzero(to_other)
        mA = _window_mean(dep[0], radius)[ys, xs]
        mB = _window_mean(dep[1], radius)[ys, xs]
        own = lab[ys, xs]
        win = np.where(mA < mB, 1, np.where(mB < mA, 2, own))
        win = np.where(np.isinf(mA) & np.isinf(mB), own, win)
        out[ys, xs] = win.astype(np.uint8)
    return out


def contour_pixels(contour_labels: np.ndarray, person: int, order: str = "xy") -> np.ndarray:
    """(N, 2) int coordinates of the contour pixels of ``person`` (label value 1 = A or 2 = B) in
    the output of :func:`label_contours`: its boundary towards the background plus the overlap
    boundaries where it is in front. ``order="xy"`` gives (column, row) = pixel (u, v) as
    :meth:`mhhi.camera.Camera.project` returns them; ``order="rc"`` gives (row, column)."""
    if person not in (1, 2):
        raise ValueError("person must be the label value 1 (A) or 2 (B)")
    ys, xs = np.nonzero(np.asarray(contour_labels) == person)
    if order == "xy":
        return np.stack([xs, ys], axis=1)
    if order == "rc":
        return np.stack([ys, xs], axis=1)
    raise ValueError("order must be 'xy' or 'rc'")
