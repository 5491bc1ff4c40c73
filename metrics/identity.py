"""Identity swaps between the tracked actors.

An identity swap is a frame in which the tracker's estimate labelled ``i`` is closer to the
ground truth of a *different* actor than to actor ``i``'s own ground truth (closeness: the
mean distance over the joints). Arguments are ``(gt, estimate)``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["identity_swaps"]


def identity_swaps(gt_joints: np.ndarray, est_joints: np.ndarray) -> np.ndarray:
    """Per-frame identity-swap flags.

    gt_joints, est_joints : (T, N, J, 3) joints of N actors, metres; estimate ``i`` is meant
    to track ground-truth actor ``i``.
    With ``D[t, i, j] = (1/J) sum_k ||est[t, i, k] - gt[t, j, k]||`` (mean joint distance of
    estimate i to ground truth j), frame t is a swap when there are actors ``i != j`` with
    ``D[t, i, j] < D[t, i, i]`` (strict: a tie is not a swap). The count of swap frames is
    ``result.sum()``. NaN distances (a missing estimate) never make a swap; with N = 1 no
    frame is a swap. Returns (T,) bool.
    """
    g = np.asarray(gt_joints, dtype=np.float64)
    p = np.asarray(est_joints, dtype=np.float64)
    if g.ndim != 4 or g.shape[-1] != 3:
        raise ValueError(f"identity_swaps: gt_joints must have shape (T, N, J, 3), got {g.shape}")
    if p.ndim != 4 or p.shape[-1] != 3:
        raise ValueError(f"identity_swaps: est_joints must have shape (T, N, J, 3), got {p.shape}")
    if p.shape != g.shape:
        raise ValueError(f"identity_swaps: gt_joints and est_joints shapes differ: gt_joints {g.shape}, est_joints {p.shape}")
    T, N, J = p.shape[:3]
    if N < 2 or J == 0 or T == 0:
        return np.zeros(T, dtype=bool)
    D = np.linalg.norm(p[:, :, None] - g[:, None, :], axis=-1).mean(axis=-1)   # (T, N, N)
    own = np.diagonal(D, axis1=1, axis2=2)                                      # (T, N)
    closer = D < own[:, :, None]
    closer[:, np.arange(N), np.arange(N)] = False
    return closer.any(axis=(1, 2))
