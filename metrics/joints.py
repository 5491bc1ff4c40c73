"""3D joint-position metrics: MPJPE, PA-MPJPE, PCK and PCP.

Inputs are ``(T, J, 3)`` arrays of predicted and ground-truth joint positions in metres,
frame-major; functions return metres (or fractions) and the caller converts to mm.

Conventions of the public benchmarks, and what this suite does
--------------------------------------------------------------
* **Human3.6M** (Ionescu et al., TPAMI 2014). MPJPE, reported in millimetres, is the
  Euclidean distance between predicted and ground-truth joints, averaged over the joints of
  a frame and then over all frames. Protocol #1 makes both skeletons root-relative first
  (pelvis subtracted). **This suite reports absolute, unaligned world MPJPE** (no root
  subtraction, no alignment) because the tracker estimates the global position of each
  actor, and a wrong global position must count as error; hence :func:`mpjpe` does not
  subtract the root. It is therefore >= the root-relative number for the same estimate.
* **Human3.6M protocol #2 / PA-MPJPE.** Before the error is taken, each frame's prediction
  is aligned to the ground truth by the similarity transform (rotation, translation and a
  uniform scale) that minimises the summed squared joint distance -- the Procrustes /
  Umeyama (1991) solution, with reflections excluded (``det R = +1``). See
  :func:`procrustes_align`, :func:`pa_mpjpe`.
* **HumanEva** (Sigal et al., IJCV 2010) reports the same average Euclidean joint error
  (mm, averaged over joints then frames) in absolute world coordinates; later papers often
  add a rigid / Procrustes alignment as on Human3.6M -- the two numbers here cover both.
* **PCK** (3D, e.g. MPI-INF-3DHP): fraction of joints whose error is <= a threshold
  (150 mm there); here the thresholds 50 / 100 / 150 mm, without alignment (:func:`pck`).
* **PCP** on Shelf / Campus (Belagiannis et al., CVPR 2014): see :func:`pcp`.

Joint order is that of ``mhhi.skeleton.JOINTS`` (17 joints); only :func:`pcp` needs it.
Non-finite predictions propagate to NaN in :func:`mpjpe` / :func:`pa_mpjpe` and count as
incorrect in :func:`pck` / :func:`pcp`.
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import JOINTS

__all__ = ["mpjpe", "procrustes_align", "pa_mpjpe", "pck", "PCP_LIMBS", "pcp"]

#: Limbs (start joint, end joint) scored by :func:`pcp`: the Shelf/Campus parts minus the
#: head (``JOINTS`` has no head joint -- the neck is the top of the chain, ``head_top`` is
#: only an end site -- so the Shelf/Campus "head" part is omitted). The torso runs from the
#: pelvis (Shelf/Campus: the midpoint of the two hips) to the neck.
PCP_LIMBS: tuple[tuple[str, str], ...] = (
    ("shoulder_l", "elbow_l"),  # upper arm left
    ("elbow_l", "wrist_l"),     # lower arm left
    ("shoulder_r", "elbow_r"),  # upper arm right
    ("elbow_r", "wrist_r"),     # lower arm right
    ("hip_l", "knee_l"),        # thigh left
    ("knee_l", "ankle_l"),      # shin left
    ("hip_r", "knee_r"),        # thigh right
    ("knee_r", "ankle_r"),      # shin right
    ("pelvis", "neck"),         # torso
)


def _pair(pred, gt, fn: str) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(pred, dtype=np.float64)
    g = np.asarray(gt, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise ValueError(f"{fn}: pred must have shape (T, J, 3), got {p.shape}")
    if g.ndim != 3 or g.shape[-1] != 3:
        raise ValueError(f"{fn}: gt must have shape (T, J, 3), got {g.shape}")
    if p.shape != g.shape:
        raise ValueError(f"{fn}: pred and gt shapes differ: pred {p.shape}, gt {g.shape}")
    return p, g


def _joint_errors(p: np.ndarray, g: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p - g, axis=-1)  # (T, J)


def mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame mean per-joint position error, absolute (no root subtraction or alignment).

    ``mpjpe[t] = (1/J) * sum_j ||pred[t, j] - gt[t, j]||_2`` in metres, for pred, gt of shape
    (T, J, 3). The sequence MPJPE is the mean of the result (mean over joints, then frames).
    """
    p, g = _pair(pred, gt, "mpjpe")
    return _joint_errors(p, g).mean(axis=1) if p.shape[1] else np.full(p.shape[0], np.nan)


def _umeyama(p: np.ndarray, g: np.ndarray, scale: bool) -> np.ndarray:
    """Batched similarity Procrustes: p, g (T, J, 3) -> aligned p (T, J, 3)."""
    mp, mg = p.mean(axis=1, keepdims=True), g.mean(axis=1, keepdims=True)
    pc, gc = p - mp, g - mg
    J = p.shape[1]
    sigma = np.einsum("tji,tjk->tik", gc, pc) / J          # (T,3,3) cross-covariance  Yc^T Xc / J
    U, D, Vt = np.linalg.svd(sigma)
    s = np.ones((p.shape[0], 3))
    s[:, 2] = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    s[s[:, 2] == 0, 2] = 1.0
    R = np.einsum("tij,tj,tjk->tik", U, s, Vt)              # U S V^T
    if scale:
        var_p = (pc ** 2).sum(axis=(1, 2)) / J
        c = np.where(var_p > 0, (D * s).sum(axis=1) / np.where(var_p > 0, var_p, 1.0), 1.0)
    else:
        c = np.ones(p.shape[0])
    return c[:, None, None] * np.einsum("tik,tjk->tji", R, pc) + mg


def procrustes_align(pred: np.ndarray, gt: np.ndarray, scale: bool = True) -> np.ndarray:
    """Prediction aligned to the ground truth by the best similarity transform (Umeyama 1991).

    pred, gt : (J, 3) joints of one frame, metres, J >= 1.
    Finds ``c, R, t`` (``c > 0`` scalar, ``R`` a proper rotation, ``det R = +1``, ``t`` (3,))
    minimising ``sum_j ||gt[j] - (c R pred[j] + t)||^2`` and returns ``c R pred[j] + t``.
    Solution: with centroids ``mu_p, mu_g``, centred ``P, G`` (J, 3), cross-covariance
    ``Sigma = G^T P / J = U D V^T`` (SVD), ``S = diag(1, 1, sign(det U det V))``:
    ``R = U S V^T``, ``c = trace(D S) / sigma_p^2`` with ``sigma_p^2 = ||P||_F^2 / J``
    (``c = 1`` when ``scale`` is False or ``sigma_p^2 = 0``), ``t = mu_g - c R mu_p``.
    The det correction excludes reflections (a mirrored prediction is not "aligned away").
    """
    p = np.asarray(pred, dtype=np.float64)
    g = np.asarray(gt, dtype=np.float64)
    if p.ndim != 2 or p.shape[-1] != 3 or p.shape[0] == 0:
        raise ValueError(f"procrustes_align: pred must have shape (J, 3) with J >= 1, got {p.shape}")
    if g.shape != p.shape:
        raise ValueError(f"procrustes_align: gt must have the shape of pred {p.shape}, got {g.shape}")
    return _umeyama(p[None], g[None], bool(scale))[0]


def pa_mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame Procrustes-aligned MPJPE (Human3.6M protocol #2), metres.

    ``pa_mpjpe[t] = (1/J) sum_j ||procrustes_align(pred[t], gt[t])[j] - gt[t, j]||`` for pred,
    gt (T, J, 3): a separate similarity transform (rotation, translation, uniform scale, no
    reflection) per frame. Invariant to any similarity transform of ``pred[t]``. The
    alignment minimises the *squared* error, so the aligned RMS joint error never exceeds the
    unaligned one; for the mean error reported here ``pa_mpjpe <= mpjpe`` holds in practice
    but is not guaranteed. A frame with a non-finite joint gives NaN.
    """
    p, g = _pair(pred, gt, "pa_mpjpe")
    if p.shape[0] == 0:
        return np.zeros(0)
    if p.shape[1] == 0:
        return np.full(p.shape[0], np.nan)
    out = np.full(p.shape[0], np.nan)
    ok = np.isfinite(p).all(axis=(1, 2)) & np.isfinite(g).all(axis=(1, 2))
    if ok.any():
        out[ok] = _joint_errors(_umeyama(p[ok], g[ok], True), g[ok]).mean(axis=1)
    return out


def pck(pred: np.ndarray, gt: np.ndarray, thresholds=(0.05, 0.10, 0.15)) -> dict[float, float]:
    """Percentage of correct keypoints, as fractions, without alignment.

    For each threshold ``tau`` (metres): ``pck[tau] = #{(t, j): ||pred[t, j] - gt[t, j]|| <= tau} / (T J)``
    over all frame-joint pairs (a non-finite error counts as incorrect). Keys are the
    thresholds as floats, in the given order; NaN values when T J = 0.
    """
    p, g = _pair(pred, gt, "pck")
    th = np.asarray(thresholds, dtype=np.float64).ravel()
    if (th < 0).any() or not np.isfinite(th).all():
        raise ValueError(f"pck: thresholds must be finite and >= 0, got {thresholds!r}")
    e = _joint_errors(p, g)
    if e.size == 0:
        return {float(t): float("nan") for t in th}
    return {float(t): float(np.mean(e <= t)) for t in th}


def pcp(pred: np.ndarray, gt: np.ndarray, limbs=PCP_LIMBS, alpha: float = 0.5) -> tuple[float, np.ndarray]:
    """Percentage of correct parts, Shelf/Campus rule (Belagiannis et al., CVPR 2014).

    pred, gt : (T, 17, 3) joints in ``mhhi.skeleton.JOINTS`` order, metres.
    limbs : sequence of (start, end) joint names; default :data:`PCP_LIMBS` (9 limbs, no head).
    Rule, as in the authors' evaluation code: limb (s, e) is correct in frame t when
    ``(||p_s - g_s|| + ||p_e - g_e||) / 2 <= alpha * ||g_s - g_e||``, i.e. the mean of the
    two end-point errors is at most ``alpha`` times the ground-truth limb length
    (``alpha = 0.5``; non-finite predictions are incorrect).
    Returns ``(overall, per_limb)``: ``per_limb`` (len(limbs),) is the fraction of frames in
    which each limb is correct, ``overall`` the fraction of correct (frame, limb) pairs
    (= mean of ``per_limb``). NaN when T = 0 (or no limbs).
    """
    p, g = _pair(pred, gt, "pcp")
    if p.shape[1] != len(JOINTS):
        raise ValueError(f"pcp: pred and gt must have the {len(JOINTS)} joints of mhhi.skeleton.JOINTS, got J = {p.shape[1]}")
    try:
        idx = np.array([[JOINTS.index(a), JOINTS.index(b)] for a, b in limbs], dtype=np.int64).reshape(-1, 2)
    except (ValueError, TypeError):
        raise ValueError(f"pcp: limbs must be (start, end) pairs of names in mhhi.skeleton.JOINTS, got {limbs!r}") from None
    if not alpha >= 0:
        raise ValueError(f"pcp: alpha must be >= 0, got {alpha!r}")
    if p.shape[0] == 0 or len(idx) == 0:
        return float("nan"), np.full(len(idx), np.nan)
    e = _joint_errors(p, g)                                         # (T, J)
    err = (e[:, idx[:, 0]] + e[:, idx[:, 1]]) / 2.0                 # (T, L)
    length = np.linalg.norm(g[:, idx[:, 0]] - g[:, idx[:, 1]], axis=-1)
    ok = err <= alpha * length
    return float(ok.mean()), ok.mean(axis=0)
