"""Identity over time: identity swaps, IDF1 and HOTA's association accuracy.

Arguments are ``(gt, estimate)``: the joints of all actors, (T, N, J, 3) metres; estimate
``i`` is the tracker's track ``i`` (meant to follow ground-truth actor ``i``). Closeness is
the mean joint distance ``D[t, i, j] = (1/J) sum_k ||est[t, i, k] - gt[t, j, k]||``.

* :func:`identity_swaps`: a frame in which the tracker's estimate labelled ``i`` is closer to
  the ground truth of a *different* actor than to actor ``i``'s own ground truth.
* Detections, for IDF1 and HOTA: every ground-truth actor in every frame is a ground-truth
  detection; every estimate with finite joints is a tracker detection (track id = its index).
* :func:`idf1_counts` (IDF1, Ristani et al., "Performance Measures and a Data Set for
  Multi-Target, Multi-Camera Tracking", ECCV workshops 2016; computed as TrackEval's
  ``Identity`` metric does): a tracker detection of track ``r`` and a ground-truth detection of
  actor ``g`` in the same frame *match* when ``D[t, r, g] < threshold`` (default
  :data:`IDENTITY_THRESHOLD` = 0.2 m). Each ground-truth actor is assigned at most one track
  (and each track one actor) by the assignment that maximises the number of matching frames
  (Hungarian, ``scipy.optimize.linear_sum_assignment``), over the whole sequence. With
  ``sigma`` that assignment, ``IDTP = sum_g #{t: (sigma(g), g) match at t}``,
  ``IDFN = #gt detections - IDTP``, ``IDFP = #tracker detections - IDTP``, and

      IDF1 = 2 IDTP / (2 IDTP + IDFP + IDFN).

  Per actor ``g`` the same with the counts of ``g`` and its track ``sigma(g)``; pooled over the
  actors the counts add up (the pair's IDF1).
* :func:`hota_assa_terms` (HOTA's association accuracy AssA, Luiten et al., "HOTA: A Higher
  Order Metric for Evaluating Multi-Object Tracking", IJCV 2021; computed as TrackEval's
  ``HOTA`` metric does): similarity ``S[t, g, r] = max(0, 1 - D[t, r, g] / d0)`` (default
  ``d0`` = :data:`HOTA_D0` = 0.2 m, so a detection farther than d0 never matches). First, over
  all frames, ``pot[g, r] = sum_t S / (sum_r' S[t, g, r'] + sum_g' S[t, g', r] - S)`` and the
  global alignment score ``A0[g, r] = pot / (n_g + n_r - pot)`` (``n_g``, ``n_r``: detection
  counts). Per frame the Hungarian assignment maximising ``A0[g, r] S[t, g, r]``; for each
  ``alpha`` in :data:`HOTA_ALPHAS` (0.05, 0.10, ..., 0.95) an assigned pair with
  ``S >= alpha`` is a true positive ``c`` (TP_alpha). With ``TPA(g, r)`` the number of such
  TPs between ``g`` and ``r``, ``A(c) = TPA / (TPA + FNA + FPA) = TPA / (n_g + n_r - TPA)`` and

      AssA_alpha = (1 / max(1, |TP_alpha|)) sum_{c in TP_alpha} A(c),   AssA = mean_alpha AssA_alpha

  (0 at an alpha without TP, as in TrackEval). Per actor ``g`` the sums run over its TPs only;
  pooled over the actors they add up to the pair's AssA.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["identity_swaps", "IDENTITY_THRESHOLD", "HOTA_D0", "HOTA_ALPHAS", "joint_distances", "idf1_counts",
           "hota_assa_terms"]

#: IDF1: a track matches a ground-truth actor in a frame when their mean joint distance is below this (metres).
IDENTITY_THRESHOLD = 0.2
#: HOTA: the distance (metres) at which the similarity ``max(0, 1 - d / d0)`` reaches 0.
HOTA_D0 = 0.2
#: HOTA's localisation thresholds alpha, as TrackEval's ``np.arange(0.05, 0.99, 0.05)`` (19 values).
HOTA_ALPHAS = np.arange(0.05, 0.99, 0.05)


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


def _tracks(gt_joints, est_joints, fn: str) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(gt_joints, dtype=np.float64)
    p = np.asarray(est_joints, dtype=np.float64)
    if g.ndim != 4 or g.shape[-1] != 3:
        raise ValueError(f"{fn}: gt_joints must have shape (T, N, J, 3), got {g.shape}")
    if p.shape != g.shape:
        raise ValueError(f"{fn}: gt_joints and est_joints shapes differ: gt_joints {g.shape}, est_joints {p.shape}")
    if g.shape[2] == 0:
        raise ValueError(f"{fn}: the joints are empty (J = 0)")
    return g, p


def _actor(actor, n: int, fn: str) -> int:
    if isinstance(actor, bool) or int(actor) != actor or not 0 <= int(actor) < n:
        raise ValueError(f"{fn}: actor must be an index 0..{n - 1}, got {actor!r}")
    return int(actor)


def joint_distances(gt_joints: np.ndarray, est_joints: np.ndarray) -> np.ndarray:
    """(T, N_est, N_gt) mean joint distance ``D[t, r, g]`` of estimate r to ground truth g
    (metres); NaN where the estimate (or the ground truth) has a non-finite joint."""
    g, p = _tracks(gt_joints, est_joints, "joint_distances")
    return np.linalg.norm(p[:, :, None] - g[:, None, :], axis=-1).mean(axis=-1)


def idf1_counts(gt_joints: np.ndarray, est_joints: np.ndarray, *, actor: int,
                threshold: float = IDENTITY_THRESHOLD) -> np.ndarray:
    """(T, 3) float64 per-frame ``(IDTP, IDFP, IDFN)`` of ground-truth actor ``actor`` and its
    track ``sigma(actor)`` (module docstring): at frame t, IDTP = 1 when they match, IDFN =
    [actor present] - IDTP, IDFP = [track present] - IDTP. Summed over frames (and over the
    actors for the pair) they give IDF1 = 2 IDTP / (2 IDTP + IDFP + IDFN) (reduction
    ``pooled_f1``)."""
    g, p = _tracks(gt_joints, est_joints, "idf1_counts")
    T, N = g.shape[:2]
    a = _actor(actor, N, "idf1_counts")
    if not (np.isfinite(threshold) and threshold >= 0):
        raise ValueError(f"idf1_counts: threshold must be finite and >= 0 metres, got {threshold!r}")
    D = joint_distances(g, p)                                               # (T, r, g)
    gt_on = np.isfinite(g).all(axis=(2, 3))                                 # (T, N)
    tr_on = np.isfinite(p).all(axis=(2, 3))
    with np.errstate(invalid="ignore"):
        match = (D < threshold) & tr_on[:, :, None] & gt_on[:, None, :]     # (T, r, g)
    rows, cols = linear_sum_assignment(-match.sum(axis=0).T)                # gt rows, track columns
    r = int(cols[list(rows).index(a)])
    tp = match[:, r, a].astype(np.float64)
    return np.stack([tp, tr_on[:, r] - tp, gt_on[:, a] - tp], axis=1)


def hota_assa_terms(gt_joints: np.ndarray, est_joints: np.ndarray, *, actor: int, d0: float = HOTA_D0,
                    alphas=HOTA_ALPHAS) -> np.ndarray:
    """(T, len(alphas), 2) float64: per frame and alpha, ``(A(c), 1)`` when ground-truth actor
    ``actor``'s detection is a true positive ``c`` at that alpha, ``(0, 0)`` otherwise (module
    docstring: TrackEval's HOTA matching with ``S = max(0, 1 - D / d0)``). Pooled over frames
    (and actors) ``AssA = mean_alpha sum A(c) / max(1, #TP)`` (reduction ``mean_of_pooled_ratios``)."""
    g, p = _tracks(gt_joints, est_joints, "hota_assa_terms")
    T, N = g.shape[:2]
    a = _actor(actor, N, "hota_assa_terms")
    if not (np.isfinite(d0) and d0 > 0):
        raise ValueError(f"hota_assa_terms: d0 must be finite and > 0 metres, got {d0!r}")
    alphas = np.asarray(alphas, dtype=np.float64).ravel()
    eps = np.finfo(float).eps
    D = joint_distances(g, p).transpose(0, 2, 1)                            # (T, g, r)
    gt_on = np.isfinite(g).all(axis=(2, 3))
    tr_on = np.isfinite(p).all(axis=(2, 3))
    S = np.where(gt_on[:, :, None] & tr_on[:, None, :], np.maximum(0.0, 1.0 - np.nan_to_num(D, nan=np.inf) / d0), 0.0)
    # global alignment score between ids, before the unique matching
    pot = np.zeros((N, N))
    for t in range(T):
        s = S[t]
        denom = s.sum(axis=0)[None, :] + s.sum(axis=1)[:, None] - s
        ok = denom > 0 + eps
        pot[ok] += s[ok] / denom[ok]
    n_g, n_r = gt_on.sum(axis=0).astype(float), tr_on.sum(axis=0).astype(float)
    A0 = pot / np.maximum(n_g[:, None] + n_r[None, :] - pot, eps)
    matched = np.full((T, len(alphas)), -1, dtype=np.int64)                 # actor's track per (t, alpha)
    tpa = np.zeros((len(alphas), N, N))
    for t in range(T):
        gi, ri = np.flatnonzero(gt_on[t]), np.flatnonzero(tr_on[t])
        if not gi.size or not ri.size:
            continue
        s = S[t][np.ix_(gi, ri)]
        rows, cols = linear_sum_assignment(-(A0[np.ix_(gi, ri)] * s))
        for k, alpha in enumerate(alphas):
            ok = s[rows, cols] >= alpha - eps
            mg, mr = gi[rows[ok]], ri[cols[ok]]
            tpa[k, mg, mr] += 1
            hit = mg == a
            if hit.any():
                matched[t, k] = mr[hit][0]
    out = np.zeros((T, len(alphas), 2))
    ass = tpa / np.maximum(1.0, n_g[None, :, None] + n_r[None, None, :] - tpa)   # A(c) per (alpha, g, r)
    t_idx, k_idx = np.nonzero(matched >= 0)
    out[t_idx, k_idx, 0] = ass[k_idx, a, matched[t_idx, k_idx]]
    out[t_idx, k_idx, 1] = 1.0
    return out
