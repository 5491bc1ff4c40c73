"""Refinement of the input silhouettes' borders against the clean background plates (an addition
to the paper, which takes the background subtraction's silhouettes as they are).

Why: at 324x243 one pixel is 15-30 mm on a limb, and a thresholded background subtraction is
biased along the border: where the clothing contrasts strongly with the backdrop, pixels that a
person covers by a third already pass the threshold (the silhouette grows by up to a pixel);
where it contrasts weakly, pixels covered by two thirds fail it. The tracker does much better
on the exact silhouettes, so these border errors are what limits it.

The method (a closed-form matting of the border pixels). A pixel's colour is the compositing
equation

    I = alpha * F + (1 - alpha) * B,

with ``B`` the background plate's colour there and ``F`` a foreground colour. For every pixel
within ``radius`` of the silhouette's border, each interior pixel ``q`` of the silhouette (the
silhouette eroded by a 3x3 square) within ``radius`` (a square window) is a candidate ``F = I_q``;
its coverage is the least-squares

    alpha_q = clip(<I - B, F - B> / |F - B|^2, 0, 1),

and the candidate with the smallest compositing residual ``|I - B - alpha_q (F - B)|^2``
explains the pixel. The pixel is foreground iff its ``alpha > threshold``. Candidates whose
contrast ``|F - B|`` is under ``min_contrast`` times the image noise ``sigma`` are not used
(there alpha is noise); a pixel with no usable candidate keeps the input label. ``sigma`` is the
robust (MAD) standard deviation of ``I - B`` on the pixels far (> 7 px) from the silhouette.

``grow`` (default False): whether pixels outside the input silhouette may turn foreground.
Growing also matts the dark contact shadows beside dark shoes as foreground (the shoe is a
candidate F, and a shadow lies between it and the plate), so by default the refinement only
removes pixels, which tracks better than growing.

``threshold`` 0.4 rather than 0.5: the plates and images are path traced with a reconstruction
filter, so a border pixel's colour mixes its neighbours' too; 0.4 balances the missed and the
extra foreground pixels against the ground truth on the synthetic sequences.

Completion inside the predicted persons (:func:`complete_silhouette`)
--------------------------------------------------------------------
A background subtraction with a shadow test cannot tell a cast shadow from clothing that is
darker than the backdrop by a uniform factor (grey shoes, trousers in shade): both are removed.
The tracker knows more: where the previous frame's estimate projects, the persons stand in front
of the floor, so no cast shadow can be seen there, and a pixel whose colour differs from the
plate shows a person. The completion adds the pixels

    model(x) and |G_s * (I - B)|(x) > min_contrast * sqrt(3) * sigma

to the silhouette (``sqrt(3) sigma`` is about the norm of the noise alone over three channels),
``model`` the union of the persons' projected masks at the previous estimate, eroded by
``erode_px``, and ``G_s`` a Gaussian of ``blur_sigma`` px (as the synthesizer's
subtraction). Pixels the persons left since the previous frame show the floor again and match
the plate (unless a shadow falls there), so they stay background. It runs before the border
matting, which then places the completed border by coverage. Faces lower than a clearance above
the floor are left out of ``model`` by the tracker (:mod:`mhhi.tracker.liu2011`): without that, a
person's contact shadow, inside the projection of its soles, is added and the person sinks into
it over the frames. The tracker completes by default (off: variant
``liu2011-no-silhouette-completion``), with the projection eroded by one pixel at 324 px wide:
the model's rim, one pixel wide, may hold the other person or a shadow.
"""
from __future__ import annotations

import cv2
import numpy as np

from .windows import mask_box, nonzero_2d

__all__ = ["refine_silhouette", "complete_silhouette", "background_noise_sigma"]


def background_noise_sigma(image: np.ndarray, plate: np.ndarray, silhouette: np.ndarray, margin: int = 7,
                           stride: int = 3) -> float:
    """Robust standard deviation (1.4826 MAD, mean over the channels) of ``image - plate`` on the
    pixels more than ``margin`` pixels from the silhouette, every ``stride``-th row and column;
    1.0 if there are fewer than 16 of them."""
    s = np.s_[::stride, ::stride]
    far = (cv2.dilate(silhouette.astype(np.uint8), np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)) == 0)[s]
    if far.sum() < 16:
        return 1.0
    d = image[s][far].astype(np.float32) - plate[s][far].astype(np.float32)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    return float(1.4826 * mad.mean()) + 1e-3


def complete_silhouette(image: np.ndarray, plate: np.ndarray, silhouette: np.ndarray, model: np.ndarray, *,
                        sigma: float, min_contrast: float = 3.0, erode_px: int = 0,
                        blur_sigma: float = 0.5) -> np.ndarray:
    """(H, W) bool: ``silhouette`` or the pixels of ``model`` (eroded by ``erode_px``) whose
    smoothed colour difference to the plate exceeds ``min_contrast * sqrt(3) * sigma`` (module
    docstring).
    ``image`` and ``plate`` (H, W, 3) of the same type; ``silhouette`` and ``model`` (H, W)
    bool; ``sigma`` the image noise (:func:`background_noise_sigma`)."""
    sil = np.asarray(silhouette, bool)
    model = np.asarray(model, bool)
    if image.shape != plate.shape or image.ndim != 3 or image.shape[:2] != sil.shape or model.shape != sil.shape:
        raise ValueError(f"complete_silhouette: image {image.shape}, plate {plate.shape}, silhouette {sil.shape} and "
                         f"model {model.shape} must be (H, W, 3), (H, W, 3), (H, W) and (H, W)")
    if erode_px < 0 or min_contrast < 0 or blur_sigma < 0 or not np.isfinite(sigma) or sigma <= 0:
        raise ValueError(f"complete_silhouette: erode_px {erode_px}, min_contrast {min_contrast} and blur_sigma "
                         f"{blur_sigma} must be >= 0 and sigma {sigma} > 0")
    # the model's bounding box (with a margin of background for the erosion) holds every candidate
    box = mask_box(model, erode_px + 1)
    if box is None:
        return sil.copy()
    m_box = model[box]
    if erode_px:
        m_box = cv2.erode(m_box.astype(np.uint8), np.ones((2 * erode_px + 1,) * 2, np.uint8)) > 0
    cand = m_box & ~sil[box]
    if not cand.any():
        return sil.copy()
    # only the candidates' bounding box, with a margin wider than the blur's kernel radius
    # (OpenCV's 2 ceil(4 sigma) + 1 taps), so the values equal those of a whole-image blur
    ys, xs = nonzero_2d(cand)
    ys, xs = ys + box[0].start, xs + box[1].start
    m = int(np.ceil(4.0 * blur_sigma)) + 1
    y0, y1 = max(ys.min() - m, 0), min(ys.max() + m + 1, sil.shape[0])
    x0, x1 = max(xs.min() - m, 0), min(xs.max() + m + 1, sil.shape[1])
    d = image[y0:y1, x0:x1].astype(np.float32) - plate[y0:y1, x0:x1].astype(np.float32)
    if blur_sigma > 0:
        d = cv2.GaussianBlur(d, (0, 0), blur_sigma)
    out = sil.copy()
    dc = d[ys - y0, xs - x0]
    add = np.einsum("nc,nc->n", dc, dc) > 3.0 * (min_contrast * sigma) ** 2
    out[ys[add], xs[add]] = True
    return out


def refine_silhouette(image: np.ndarray, plate: np.ndarray, silhouette: np.ndarray, *, radius: int = 2,
                      threshold: float = 0.4, min_contrast: float = 3.0, sigma: float | None = None,
                      grow: bool = False) -> np.ndarray:
    """(H, W) bool: ``silhouette`` with the pixels within ``radius`` of its border relabelled by
    their matted coverage (module docstring). ``image`` and ``plate`` are (H, W, 3) of the same
    type; ``silhouette`` (H, W) bool; ``sigma``: the image noise (None: measured by
    :func:`background_noise_sigma`; a tracker measures it once per camera); ``grow``: pixels
    outside the silhouette may turn foreground too (False: the border only shrinks)."""
    sil = np.asarray(silhouette, bool)
    if image.shape != plate.shape or image.ndim != 3 or image.shape[:2] != sil.shape:
        raise ValueError(f"refine_silhouette: image {image.shape}, plate {plate.shape} and silhouette {sil.shape} "
                         "must be (H, W, 3), (H, W, 3) and (H, W)")
    if radius < 1 or not sil.any():
        return sil.copy()
    if sigma is None:
        sigma = background_noise_sigma(image, plate, sil)
    # every pixel read lies within 2 radius of the silhouette: the rest of the image is left out
    # (erosion and dilation see background beyond the box's margin either way)
    box = mask_box(sil, 2 * radius + 2)
    out = sil.copy()
    out[box] = _refine_box(image[box], plate[box], sil[box], radius, threshold, min_contrast, sigma, grow)
    return out


def _refine_box(image, plate, sil, radius, threshold, min_contrast, sigma, grow) -> np.ndarray:
    """:func:`refine_silhouette` on a box holding the silhouette with a margin of ``2 radius``."""
    I = image.astype(np.float32)
    d = I - plate.astype(np.float32)
    s8 = sil.astype(np.uint8)
    inner = cv2.erode(s8, np.ones((3, 3), np.uint8)) > 0
    band = (cv2.dilate(s8, np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)) > 0) & ~inner
    if not grow:
        band &= sil
    ys, xs = np.nonzero(band)
    h, w = sil.shape
    dp = d[ys, xs]                                            # (N, 3) I - B at the band pixels
    bp = plate[ys, xs].astype(np.float32)
    best_res = np.full(len(ys), np.inf, np.float32)
    best_a = np.zeros(len(ys), np.float32)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            qy, qx = ys + dy, xs + dx
            ok = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
            qy, qx = np.clip(qy, 0, h - 1), np.clip(qx, 0, w - 1)
            ok &= inner[qy, qx]
            fb = I[qy, qx] - bp                               # F - B
            n2 = np.einsum("nc,nc->n", fb, fb)
            ok &= n2 > (min_contrast * sigma) ** 2
            a = np.clip(np.einsum("nc,nc->n", dp, fb) / np.maximum(n2, 1e-6), 0.0, 1.0)
            r = dp - a[:, None] * fb
            res = np.einsum("nc,nc->n", r, r)
            better = ok & (res < best_res)
            best_res[better], best_a[better] = res[better], a[better]
    out = sil.copy()
    usable = np.isfinite(best_res)
    out[ys[usable], xs[usable]] = best_a[usable] > threshold
    return out
