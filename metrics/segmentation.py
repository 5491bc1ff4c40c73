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
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

__all__ = ["iou", "boundary_mask", "boundary_fscore", "person_boundary_f", "segmentation_scores"]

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
