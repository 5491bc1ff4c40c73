"""3D joint-position metrics: MPJPE, PA-MPJPE, PCK and PCP.

Inputs are ``(T, J, 3)`` arrays of ground-truth and estimated joint positions in metres,
frame-major, always in the order ``(gt, estimate)``; options are keyword-only. Functions
return metres (or fractions / booleans); the registry converts to mm.

Conventions of the public benchmarks, and what this suite does
--------------------------------------------------------------
* **Human3.6M** (Ionescu et al., TPAMI 2014). MPJPE, reported in millimetres, is the
  Euclidean distance between estimated and ground-truth joints, averaged over the joints of
  a frame and then over all frames. Protocol #1 makes both skeletons root-relative first
  (pelvis subtracted). **This suite reports absolute, unaligned world MPJPE** (no root
  subtraction, no alignment) because the tracker estimates the global position of each
  actor, and a wrong global position must count as error; hence :func:`mpjpe` does not
  subtract the root. It is therefore >= the root-relative number for the same estimate.
* **Human3.6M protocol #2 / PA-MPJPE.** Before the error is taken, each frame's estimate
  is aligned to the ground truth by the similarity transform (rotation, translation and a
  uniform scale) that minimises the summed squared joint distance -- the Procrustes /
  Umeyama (1991) solution, with reflections excluded (``det R = +1``). See
  :func:`procrustes_align`, :func:`pa_mpjpe`.
* **HumanEva** (Sigal et al., IJCV 2010) reports the same average Euclidean joint error
  (mm, averaged over joints then frames) in absolute world coordinates; later papers often
  add a rigid / Procrustes alignment as on Human3.6M -- the two numbers here cover both.
* **PCK** (3D, e.g. MPI-INF-3DHP): fraction of joints whose error is <= a threshold
  (150 mm there); here the thresholds 50 / 100 / 150 mm, without alignment (:func:`pck`,
  per joint :func:`pck_correct`).
* **PCP** on Shelf / Campus (Belagiannis et al., CVPR 2014): see :func:`pcp`,
  :func:`pcp_correct`.

Joint order is that of ``mhhi.skeleton.JOINTS`` (17 joints); only the PCP functions need it.
Non-finite estimates propagate to NaN in :func:`mpjpe` / :func:`pa_mpjpe` and count as
incorrect in the PCK / PCP functions.
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import JOINTS

__all__ = ["joint_errors", "mpjpe", "procrustes_align", "pa_mpjpe", "pck_correct", "pck", "PCP_LIMBS",
           "pcp_correct", "pcp"]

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


def _pair(gt, estimate, fn: str) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(gt, dtype=np.float64)
    p = np.asarray(estimate, dtype=np.float64)
    if g.ndim != 3 or g.shape[-1] != 3:
        raise ValueError(f"{fn}: gt must have shape (T, J, 3), got {g.shape}")
    if p.ndim != 3 or p.shape[-1] != 3:
        raise ValueError(f"{fn}: estimate must have shape (T, J, 3), got {p.shape}")
    if p.shape != g.shape:
        raise ValueError(f"{fn}: gt and estimate shapes differ: gt {g.shape}, estimate {p.shape}")
    return g, p


def _errors(g: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p - g, axis=-1)  # (T, J)


def joint_errors(gt: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """Per-frame, per-joint position error: ``e[t, j] = ||estimate[t, j] - gt[t, j]||_2``,
    metres, (T, J) for gt, estimate (T, J, 3); NaN where a coordinate is NaN."""
    return _errors(*_pair(gt, estimate, "joint_errors"))


def mpjpe(gt: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """Per-frame mean per-joint position error, absolute (no root subtraction or alignment).

    ``mpjpe[t] = (1/J) * sum_j ||estimate[t, j] - gt[t, j]||_2`` in metres, for gt, estimate
    of shape (T, J, 3). The sequence MPJPE is the mean of the result (mean over joints, then
    frames). NaN for a frame with a non-finite joint, and for every frame when J = 0.
    """
    g, p = _pair(gt, estimate, "mpjpe")
    return _errors(g, p).mean(axis=1) if p.shape[1] else np.full(p.shape[0], np.nan)


def _umeyama(p: np.ndarray, g: np.ndarray, scale: bool) -> np.ndarray:
    """Batched similarity Procrustes: p (estimate), g (gt), (T, J, 3) -> aligned p (T, J, 3)."""
    mp, mg = p.mean(axis=1, keepdims=True), g.mean(axis=1, keepdims=True)
    pc, gc = p - mp, g - mg
    J = p.shape[1]
    sigma = np.einsum("tji,tjk->tik", gc, pc) / J          # (T,3,3) cross-covariance  G^T P / J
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


def procrustes_align(gt: np.ndarray, estimate: np.ndarray, *, scale: bool = True) -> np.ndarray:
    """The estimate aligned to the ground truth by the best similarity transform (Umeyama 1991).

    gt, estimate : (J, 3) joints of one frame, metres, J >= 1.
    Finds ``c, R, t`` (``c > 0`` scalar, ``R`` a proper rotation, ``det R = +1``, ``t`` (3,))
    minimising ``sum_j ||gt[j] - (c R estimate[j] + t)||^2`` and returns ``c R estimate[j] + t``.
    Solution: with centroids ``mu_p`` (estimate), ``mu_g`` (gt), centred ``P, G`` (J, 3),
    cross-covariance ``Sigma = G^T P / J = U D V^T`` (SVD), ``S = diag(1, 1, sign(det U det V))``:
    ``R = U S V^T``, ``c = trace(D S) / sigma_p^2`` with ``sigma_p^2 = ||P||_F^2 / J``
    (``c = 1`` when ``scale`` is False or ``sigma_p^2 = 0``), ``t = mu_g - c R mu_p``.
    The det correction excludes reflections (a mirrored estimate is not "aligned away").
    """
    g = np.asarray(gt, dtype=np.float64)
    p = np.asarray(estimate, dtype=np.float64)
    if g.ndim != 2 or g.shape[-1] != 3 or g.shape[0] == 0:
        raise ValueError(f"procrustes_align: gt must have shape (J, 3) with J >= 1, got {g.shape}")
    if p.shape != g.shape:
        raise ValueError(f"procrustes_align: estimate must have the shape of gt {g.shape}, got {p.shape}")
    return _umeyama(p[None], g[None], bool(scale))[0]


def pa_mpjpe(gt: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """Per-frame Procrustes-aligned MPJPE (Human3.6M protocol #2), metres.

    ``pa_mpjpe[t] = (1/J) sum_j ||procrustes_align(gt[t], estimate[t])[j] - gt[t, j]||`` for
    gt, estimate (T, J, 3): a separate similarity transform (rotation, translation, uniform
    scale, no reflection; :func:`procrustes_align`) per frame. Invariant to any similarity
    transform of ``estimate[t]``. The alignment minimises the *squared* error, so the aligned
    RMS joint error never exceeds the unaligned one; for the mean error reported here
    ``pa_mpjpe <= mpjpe`` holds in practice but is not guaranteed. A frame with a non-finite
    joint gives NaN.
    """
    g, p = _pair(gt, estimate, "pa_mpjpe")
    if p.shape[0] == 0:
        return np.zeros(0)
    if p.shape[1] == 0:
        return np.full(p.shape[0], np.nan)
    out = np.full(p.shape[0], np.nan)
    ok = np.isfinite(p).all(axis=(1, 2)) & np.isfinite(g).all(axis=(1, 2))
    if ok.any():
        out[ok] = _errors(g[ok], _umeyama(p[ok], g[ok], True)).mean(axis=1)
    return out


def _threshold(tau, fn: str) -> float:
    t = float(tau)
    if not (np.isfinite(t) and t >= 0):
        raise ValueError(f"{fn}: threshold must be finite and >= 0, got {tau!r}")
    return t


def pck_correct(gt: np.ndarray, estimate: np.ndarray, *, threshold: float) -> np.ndarray:
    """Correct keypoints: ``ok[t, j] = ||estimate[t, j] - gt[t, j]|| <= threshold`` (metres),
    (T, J) bool, without alignment; a non-finite error is incorrect. Its mean is the PCK."""
    g, p = _pair(gt, estimate, "pck_correct")
    return _errors(g, p) <= _threshold(threshold, "pck_correct")


def pck(gt: np.ndarray, estimate: np.ndarray, *, thresholds=(0.05, 0.10, 0.15)) -> dict[float, float]:
    """Percentage of correct keypoints, as fractions, without alignment.

    For each threshold ``tau`` (metres): ``pck[tau] = #{(t, j): ||estimate[t, j] - gt[t, j]|| <= tau} / (T J)``
    over all frame-joint pairs (a non-finite error counts as incorrect; :func:`pck_correct`).
    Keys are the thresholds as floats, in the given order; NaN values when T J = 0.
    """
    g, p = _pair(gt, estimate, "pck")
    th = np.asarray(thresholds, dtype=np.float64).ravel()
    if (th < 0).any() or not np.isfinite(th).all():
        raise ValueError(f"pck: thresholds must be finite and >= 0, got {thresholds!r}")
    e = _errors(g, p)
    if e.size == 0:
        return {float(t): float("nan") for t in th}
    return {float(t): float(np.mean(e <= t)) for t in th}


def pcp_correct(gt: np.ndarray, estimate: np.ndarray, *, limbs=PCP_LIMBS, alpha: float = 0.5) -> np.ndarray:
    """Correct parts, Shelf/Campus rule (Belagiannis et al., CVPR 2014): (T, L) bool.

    gt, estimate : (T, 17, 3) joints in ``mhhi.skeleton.JOINTS`` order, metres.
    limbs : sequence of (start, end) joint names; default :data:`PCP_LIMBS` (9 limbs, no head).
    Rule, as in the authors' evaluation code: limb ``l = (s, e)`` is correct in frame t when
    ``(||p_s - g_s|| + ||p_e - g_e||) / 2 <= alpha * ||g_s - g_e||``, i.e. the mean of the
    two end-point errors is at most ``alpha`` times the ground-truth limb length
    (``alpha = 0.5``; non-finite estimates are incorrect).
    """
    return _pcp_correct(gt, estimate, limbs, alpha, "pcp_correct")


def _pcp_correct(gt, estimate, limbs, alpha, fn: str) -> np.ndarray:
    g, p = _pair(gt, estimate, fn)
    if p.shape[1] != len(JOINTS):
        raise ValueError(f"{fn}: gt and estimate must have the {len(JOINTS)} joints of mhhi.skeleton.JOINTS, got J = {p.shape[1]}")
    try:
        idx = np.array([[JOINTS.index(a), JOINTS.index(b)] for a, b in limbs], dtype=np.int64).reshape(-1, 2)
    except (ValueError, TypeError):
        raise ValueError(f"{fn}: limbs must be (start, end) pairs of names in mhhi.skeleton.JOINTS, got {limbs!r}") from None
    if not alpha >= 0:
        raise ValueError(f"{fn}: alpha must be >= 0, got {alpha!r}")
    e = _errors(g, p)                                               # (T, J)
    err = (e[:, idx[:, 0]] + e[:, idx[:, 1]]) / 2.0                 # (T, L)
    length = np.linalg.norm(g[:, idx[:, 0]] - g[:, idx[:, 1]], axis=-1)
    return err <= alpha * length


def pcp(gt: np.ndarray, estimate: np.ndarray, *, limbs=PCP_LIMBS, alpha: float = 0.5) -> tuple[float, np.ndarray]:
    """Percentage of correct parts, Shelf/Campus rule (:func:`pcp_correct`).

    Returns ``(overall, per_limb)``: ``per_limb`` (len(limbs),) is the fraction of frames in
    which each limb is correct, ``overall`` the fraction of correct (frame, limb) pairs
    (= mean of ``per_limb``). NaN when T = 0 (or no limbs).
    """
    ok = _pcp_correct(gt, estimate, limbs, alpha, "pcp")
    if ok.size == 0:
        return float("nan"), np.full(ok.shape[1], np.nan)
    return float(ok.mean()), ok.mean(axis=0)
