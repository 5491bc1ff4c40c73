"""Person-segmentation metrics: mask IoU and boundary F-measure.

Label images are (H, W) integer arrays: 0 background, ``k`` = person ``k`` (1-based).
Masks are (H, W) boolean arrays. Arguments are always ``(gt, estimate)``: the ground-truth
image first, the predicted one second; options (the person, the tolerance) keyword-only. Results are fractions in [0, 1], or NaN when undefined
(both masks empty): NaN views/frames are skipped when averaging (``np.nanmean``).

Boundary (used by :func:`boundary_fscore`): the boundary of a mask ``M`` is
``M & ~erode4(M)``, where ``erode4`` is binary erosion by the 3x3 cross (the pixel and its
4 neighbours up/down/left/right), i.e. the mask pixels with at least one 4-neighbour outside
the mask. Pixels beyond the image edge count as *inside* the mask (erosion border value 1):
the image border is not an object contour, so a person cut by the frame edge gets no
boundary along it. The boundary is a closed 8-connected curve one pixel thick on the inner
side of the contour.

Boundary band between the persons (used by :func:`iou_band`): the pixels of each person
within ``k`` px of a pixel of another person in the *ground-truth* labels,

    band = {x : L(x) > 0 and dist(x, {y : L(y) > 0, L(y) != L(x)}) <= k}

(Euclidean distance between pixel centres, ``cv2.distanceTransform`` with ``DIST_L2`` and the
precise mask), i.e. the pixels of person 1 near person 2 and those of person 2 near person 1.
``k`` scales with the image: ``k = max(1, round(k0 * W / 324))`` for an image ``W`` pixels wide,
``k0`` = :data:`BAND_K0` = 4 px at the ``small`` preset's 324 px (1 px at the ``tiny`` preset's
96, 16 px at the ``paper`` preset's 1296; halves round up). The band is where the two
persons' masks are hardest to separate (touching or overlapping in the image, in contact in
3D or not).
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

__all__ = ["iou", "boundary_mask", "boundary_fscore", "person_boundary_f", "segmentation_scores", "BAND_K0",
           "BAND_REF_WIDTH", "band_width_px", "within_px", "person_boundary_band", "restrict_labels", "iou_band"]

#: Width of the boundary band between the persons at the reference width (px).
BAND_K0 = 4.0
#: The reference image width of :data:`BAND_K0`: the ``small`` preset's 324 px.
BAND_REF_WIDTH = 324

_CROSS = ndimage.generate_binary_structure(2, 1)


def _labels(a, name: str, fn: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"{fn}: {name} must be an (H, W) label image, got shape {a.shape}")
    if not (np.issubdtype(a.dtype, np.integer) or a.dtype == bool):
        raise ValueError(f"{fn}: {name} must hold integer labels, got dtype {a.dtype}")
    return a


def _same(p: np.ndarray, g: np.ndarray, pn: str, gn: str, fn: str) -> None:
    if p.shape != g.shape:
        raise ValueError(f"{fn}: {pn} and {gn} shapes differ: {pn} {p.shape}, {gn} {g.shape}")


def iou(gt_labels: np.ndarray, pred_labels: np.ndarray, *, person: int) -> float:
    """Intersection over union (Jaccard index) of one person's masks.

    With ``G = gt_labels == person`` and ``P = pred_labels == person`` (H, W):
    ``iou = |P & G| / |P | G|``. NaN when both masks are empty (the person is not visible and
    not predicted in this view): such views are skipped in means.
    """
    g = _labels(gt_labels, "gt_labels", "iou")
    p = _labels(pred_labels, "pred_labels", "iou")
    _same(g, p, "gt_labels", "pred_labels", "iou")
    P, G = p == person, g == person
    union = np.count_nonzero(P | G)
    if union == 0:
        return float("nan")
    return np.count_nonzero(P & G) / union


def boundary_mask(mask: np.ndarray) -> np.ndarray:
    """Boundary pixels of a boolean (H, W) mask: ``mask & ~erode4(mask)`` (module docstring)."""
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"boundary_mask: mask must be (H, W), got shape {m.shape}")
    return m & ~ndimage.binary_erosion(m, structure=_CROSS, border_value=1)


def _mask(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"boundary_fscore: {name} must be an (H, W) boolean mask, got shape {a.shape}")
    if a.dtype != bool and not np.isin(a, (0, 1)).all():
        raise ValueError(f"boundary_fscore: {name} must be boolean (or 0/1), got dtype {a.dtype}")
    return a.astype(bool)


def boundary_fscore(gt_mask: np.ndarray, pred_mask: np.ndarray, *, tolerance_px: float = 2.0) -> float:
    """Boundary F-measure of two masks (DAVIS contour accuracy F, Perazzi et al., CVPR 2016).

    ``Bp``, ``Bg``: boundary pixels of ``pred_mask`` and ``gt_mask`` (:func:`boundary_mask`).
    ``d_g(x)``: Euclidean distance (pixels, between pixel centres; exact EDT,
    ``scipy.ndimage.distance_transform_edt``) from pixel ``x`` to the nearest pixel of ``Bg``;
    ``d_p`` likewise for ``Bp``.
    Precision ``P = #{x in Bp: d_g(x) <= tolerance_px} / |Bp|``, recall
    ``R = #{x in Bg: d_p(x) <= tolerance_px} / |Bg|``, ``F = 2 P R / (P + R)`` (0 when
    ``P + R = 0``). NaN when both boundaries are empty, 0 when exactly one is.
    (DAVIS matches by dilating the other boundary with a disk of radius
    ``ceil(0.008 * image diagonal)``, the same test ``distance <= r``, with no one-to-one
    matching, as here; its boundary map differs slightly: it marks pixels whose
    right/bottom/bottom-right neighbour differs.)
    """
    gm, pm = _mask(gt_mask, "gt_mask"), _mask(pred_mask, "pred_mask")
    _same(gm, pm, "gt_mask", "pred_mask", "boundary_fscore")
    if not tolerance_px >= 0:
        raise ValueError(f"boundary_fscore: tolerance_px must be >= 0, got {tolerance_px!r}")
    bp, bg = boundary_mask(pm), boundary_mask(gm)
    n_p, n_g = np.count_nonzero(bp), np.count_nonzero(bg)
    if n_p == 0 and n_g == 0:
        return float("nan")
    if n_p == 0 or n_g == 0:
        return 0.0
    d_g = ndimage.distance_transform_edt(~bg)
    d_p = ndimage.distance_transform_edt(~bp)
    prec = np.count_nonzero(d_g[bp] <= tolerance_px) / n_p
    rec = np.count_nonzero(d_p[bg] <= tolerance_px) / n_g
    if prec + rec == 0:
        return 0.0
    return 2.0 * prec * rec / (prec + rec)


def person_boundary_f(gt_labels: np.ndarray, pred_labels: np.ndarray, *, person: int, tolerance_px: float = 2.0) -> float:
    """Boundary F-measure of one person's masks in two label images:
    ``boundary_fscore(gt_labels == person, pred_labels == person, tolerance_px=...)``
    (:func:`boundary_fscore`; NaN when the person is in neither image)."""
    g = _labels(gt_labels, "gt_labels", "person_boundary_f")
    p = _labels(pred_labels, "pred_labels", "person_boundary_f")
    _same(g, p, "gt_labels", "pred_labels", "person_boundary_f")
    return boundary_fscore(g == person, p == person, tolerance_px=tolerance_px)


def segmentation_scores(gt_labels: np.ndarray, pred_labels: np.ndarray, *, n_persons: int) -> dict[int, tuple[float, float]]:
    """``{k: (iou(gt, pred, person=k), person_boundary_f(gt, pred, person=k))}`` for
    ``k = 1..n_persons`` (2 px tolerance); entries may be NaN when person ``k`` is absent from
    both images."""
    g = _labels(gt_labels, "gt_labels", "segmentation_scores")
    p = _labels(pred_labels, "pred_labels", "segmentation_scores")
    _same(g, p, "gt_labels", "pred_labels", "segmentation_scores")
    if int(n_persons) != n_persons or n_persons < 0:
        raise ValueError(f"segmentation_scores: n_persons must be a non-negative integer, got {n_persons!r}")
    return {k: (iou(g, p, person=k), person_boundary_f(g, p, person=k)) for k in range(1, int(n_persons) + 1)}


def band_width_px(width: int, k0: float = BAND_K0, ref_width: int = BAND_REF_WIDTH) -> int:
    """The band width ``k = max(1, round(k0 * width / ref_width))`` px (halves round up)."""
    if not (width > 0 and k0 >= 0 and ref_width > 0):
        raise ValueError(f"band_width_px: width and ref_width must be > 0 and k0 >= 0, got {width!r}, {ref_width!r}, {k0!r}")
    return max(1, int(np.floor(k0 * width / ref_width + 0.5)))


def within_px(mask: np.ndarray, k: float) -> np.ndarray:
    """(H, W) bool: the pixels within ``k`` px (Euclidean, between pixel centres) of a pixel of
    ``mask`` (the mask itself included); all False for an empty mask."""
    m = np.asarray(mask, dtype=bool)
    out = np.zeros(m.shape, dtype=bool)
    if m.ndim != 2 or not m.any():
        return out
    # only the mask's bounding box grown by k can be within k: the transform runs on that crop
    r = int(np.ceil(k))
    rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
    y0, y1 = max(rows[0] - r, 0), min(rows[-1] + r + 1, m.shape[0])
    x0, x1 = max(cols[0] - r, 0), min(cols[-1] + r + 1, m.shape[1])
    crop = m[y0:y1, x0:x1]
    # distance of every pixel to the nearest zero of the source: the mask's pixels are the zeros
    d = cv2.distanceTransform(np.where(crop, 0, 1).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    out[y0:y1, x0:x1] = d <= k + 1e-4  # float32 distances: an exact k (e.g. 3-4-5) is within
    return out


def person_boundary_band(gt_labels: np.ndarray, *, k: float) -> np.ndarray:
    """(H, W) bool: the boundary band between the persons of ``gt_labels`` (module docstring):
    the pixels of each person within ``k`` px of a pixel of another person."""
    g = _labels(gt_labels, "gt_labels", "person_boundary_band")
    band = np.zeros(g.shape, dtype=bool)
    persons = [int(v) for v in np.unique(g) if v > 0]
    if len(persons) >= 2:
        for q in persons:
            band |= (g > 0) & (g != q) & within_px(g == q, k)
    return band


def restrict_labels(gt_labels: np.ndarray, pred_labels: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both label images set to 0 (background) outside the pixels of ``region`` (H, W) bool:
    a label metric of the results reads only those pixels (``iou_fg``, ``iou_band``, ``iou_contact``)."""
    return np.where(region, gt_labels, 0), np.where(region, pred_labels, 0)


def iou_band(gt_labels: np.ndarray, pred_labels: np.ndarray, *, person: int, k0: float = BAND_K0,
             ref_width: int = BAND_REF_WIDTH) -> float:
    """IoU of one person's masks restricted to the boundary band between the persons.

    With ``B = person_boundary_band(gt_labels, k)``, ``k = band_width_px(W, k0, ref_width)`` for
    the image width ``W``, ``G = (gt_labels == person) & B`` and ``P = (pred_labels == person) & B``:
    ``iou_band = |P & G| / |P | G|``, i.e. :func:`iou` of the images restricted to the band
    (:func:`restrict_labels`). NaN when the band is empty (fewer than two persons in the
    ground truth, or they are more than k px apart): such images are not counted.
    """
    g = _labels(gt_labels, "gt_labels", "iou_band")
    p = _labels(pred_labels, "pred_labels", "iou_band")
    _same(g, p, "gt_labels", "pred_labels", "iou_band")
    band = person_boundary_band(g, k=band_width_px(g.shape[1], k0, ref_width))
    return iou(*restrict_labels(g, p, band), person=person)
