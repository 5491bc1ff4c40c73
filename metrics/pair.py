"""Metrics of the pair as a whole: joint error after one alignment of both persons, the
error of the vector between them, and whether a camera sees them in the right depth order.

Inputs are the joints of all actors, ``(T, N, J, 3)`` metres, ground truth first and the
estimate second (``estimate[:, i]`` is meant to track ground-truth actor ``i``); J = 17 in
the order of :data:`mhhi.skeleton.JOINTS`, whose joint 0 (the pelvis) is the root.

* :func:`pair_pa_mpjpe`: per frame, the N J joints of all actors together aligned to the
  ground truth by ONE similarity transform (rotation, translation, uniform scale; Umeyama
  1991, reflections excluded, :func:`mhhi.metrics.joints.procrustes_align`), then the mean
  joint error. Unlike the per-actor PA-MPJPE it keeps the persons' placement relative to each
  other: moving one person is an error, moving both together is not.
* :func:`root_vector_error`: per frame ``||(e_j - e_i) - (g_j - g_i)||`` for the roots
  ``e``, ``g`` (joint 0) of each actor pair ``i < j``, averaged over the pairs (one pair for
  N = 2): the error of the vector from one person to the other.
* :func:`root_depths` / :func:`depth_order_correct`: per (frame, view) and actor pair, whether
  the estimate orders the two persons' depths as the ground truth does. Depth = camera-frame
  ``z`` of the root joint (the pelvis), in the views of the true calibration.
"""
from __future__ import annotations

import numpy as np

from .joints import _errors, _umeyama

__all__ = ["ROOT_JOINT", "pair_pa_mpjpe", "root_vector_error", "root_depths", "depth_order_correct"]

#: Index of the root joint (the pelvis, ``mhhi.skeleton.JOINTS[0]``).
ROOT_JOINT = 0


def _actors(gt, estimate, fn: str) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(gt, dtype=np.float64)
    p = np.asarray(estimate, dtype=np.float64)
    if g.ndim != 4 or g.shape[-1] != 3:
        raise ValueError(f"{fn}: gt must have shape (T, N, J, 3), got {g.shape}")
    if p.shape != g.shape:
        raise ValueError(f"{fn}: gt and estimate shapes differ: gt {g.shape}, estimate {p.shape}")
    return g, p


def _actor_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(n, k=1)
    return i, j


def pair_pa_mpjpe(gt: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """Per-frame MPJPE of the pair after one joint similarity alignment, metres.

    With ``G_t``, ``E_t`` the (N J, 3) joints of all actors of frame t stacked:
    ``pair_pa_mpjpe[t] = (1/(N J)) sum_k ||(c R E_t[k] + tau) - G_t[k]||`` for the ``c, R, tau``
    (scale > 0, proper rotation, translation) minimising ``sum_k ||c R E_t[k] + tau - G_t[k]||^2``
    (Umeyama; :func:`mhhi.metrics.joints.procrustes_align`). Invariant to one similarity
    transform of the whole estimated pair, not to moving one person. NaN for a frame with a
    non-finite joint. Returns (T,) float64.
    """
    g, p = _actors(gt, estimate, "pair_pa_mpjpe")
    T = g.shape[0]
    g, p = g.reshape(T, -1, 3), p.reshape(T, -1, 3)
    out = np.full(T, np.nan)
    if g.shape[1] == 0:
        return out
    ok = np.isfinite(p).all(axis=(1, 2)) & np.isfinite(g).all(axis=(1, 2))
    if ok.any():
        out[ok] = _errors(g[ok], _umeyama(p[ok], g[ok], True)).mean(axis=1)
    return out


def root_vector_error(gt: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """Per-frame error of the root-to-root vector, metres: the mean over actor pairs
    ``i < j`` of ``||(est[t, j, 0] - est[t, i, 0]) - (gt[t, j, 0] - gt[t, i, 0])||`` (joint 0 =
    the pelvis). Invariant to a common translation of both estimates; NaN with N < 2 or a
    non-finite root. Returns (T,) float64."""
    g, p = _actors(gt, estimate, "root_vector_error")
    T, N = g.shape[:2]
    if N < 2 or g.shape[2] == 0:
        return np.full(T, np.nan)
    i, j = _actor_pairs(N)
    gr, pr = g[:, :, ROOT_JOINT], p[:, :, ROOT_JOINT]
    err = np.linalg.norm((pr[:, j] - pr[:, i]) - (gr[:, j] - gr[:, i]), axis=-1)  # (T, pairs)
    return err.mean(axis=1)


def root_depths(joints: np.ndarray, cameras) -> np.ndarray:
    """(T, C, N) float64 metres: the camera-frame depth ``z = R[2] X + t[2]`` of each actor's
    root joint (the pelvis) in each camera (``cameras``: a sequence of
    :class:`mhhi.camera.Camera`, e.g. a :class:`mhhi.rig.Rig`) for joints (T, N, J, 3)."""
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 4 or j.shape[-1] != 3 or j.shape[2] == 0:
        raise ValueError(f"root_depths: joints must have shape (T, N, J, 3) with J >= 1, got {j.shape}")
    roots = j[:, :, ROOT_JOINT]                                           # (T, N, 3)
    cams = list(cameras)
    if not cams:
        return np.zeros((j.shape[0], 0, j.shape[1]))
    return np.stack([c.depth(roots) for c in cams], axis=1)


def depth_order_correct(gt_depths: np.ndarray, est_depths: np.ndarray) -> np.ndarray:
    """Per (frame, view, actor pair ``i < j``) whether the estimate orders the two depths as
    the ground truth does: 1.0 when ``sign(est[t, c, j] - est[t, c, i]) == sign(gt[t, c, j] -
    gt[t, c, i])``, else 0.0 (an estimated tie counts as wrong); NaN where the true depths are
    equal (no order to get right) or a depth is not finite. Inputs (T, C, N) depths
    (:func:`root_depths`); returns (T, C, N (N - 1) / 2) float64 (one pair for N = 2), whose
    non-NaN mean is ``depth_order_accuracy``."""
    g = np.asarray(gt_depths, dtype=np.float64)
    p = np.asarray(est_depths, dtype=np.float64)
    if g.ndim != 3:
        raise ValueError(f"depth_order_correct: gt_depths must have shape (T, C, N), got {g.shape}")
    if p.shape != g.shape:
        raise ValueError(f"depth_order_correct: gt_depths and est_depths shapes differ: {g.shape}, {p.shape}")
    i, j = _actor_pairs(g.shape[2])
    dg, dp = g[..., j] - g[..., i], p[..., j] - p[..., i]
    out = (np.sign(dg) == np.sign(dp)).astype(np.float64)
    out[(dg == 0) | ~np.isfinite(dg) | ~np.isfinite(dp)] = np.nan
    return out
