"""Local pose optimisation of one person (Liu et al. 2011, section 5, after Gall et al. CVPR 2009
[16]): silhouette-contour and SIFT texture correspondences, then a robust least-squares fit of
the 39 pose DOFs.

Energy (pixels squared, summed over the views v)::

    E(θ) = Σ_v Σ_contour  w_c  ρ( n_i · (π_v(X_i(θ)) - c_i) )            point-to-line
         + Σ_v Σ_sift     w_s  ρ( | π_v(Σ_k b_ik X_ik(θ)) - s_i | )      point-to-point
         + λ_p Σ_d ((θ_d - θ0_d) / σ_d)^2                                 Tikhonov pull to θ0

* ``X_i`` a rim vertex of the current estimate, ``c_i`` its nearest contour pixel of the same
  person and ``n_i`` the contour normal there. The *point-to-line* distance is used for contours
  because the nearest contour pixel is only a guess of the corresponding point along the contour:
  the distance to the contour's tangent line does not penalise sliding along the contour, which
  converges faster and is not biased by the pixel discretisation; the many orientations of a
  body outline constrain all directions.
* SIFT terms are point-to-point: the mesh point (face, barycentric) lifted from the previous
  frame should project onto its matched current keypoint.
* ``ρ`` is the Huber loss with threshold ``huber_px`` (``ρ(r) = r^2`` for ``|r| <= δ``, else
  ``2 δ |r| - δ^2``) minimised by iteratively reweighted least squares (IRLS): the weights
  ``min(1, δ/|r|)`` are recomputed at every Levenberg-Marquardt iteration.
* ``σ_d`` is 1 for angles (radians) and ``translation_scale`` metres for the pelvis
  translation (1 rad of rotation is worth ``translation_scale`` m of translation).

Optimisation: ``outer_iterations`` times the correspondences are re-established at the current
estimate (rim vertices, nearest contour pixels; the SIFT correspondences are fixed), then
``lm_iterations`` Levenberg-Marquardt steps with the correspondences fixed. The vertex Jacobian
comes from :meth:`mhhi.actor.Actor.jacobian` (exact) and only for the vertices in use, chained
with the exact projection Jacobian (distortion included,
:meth:`mhhi.camera.Camera.projection_jacobian`), evaluated again after every accepted step.

* **Scaling.** The damping is Marquardt's ``λ diag(JᵀWJ)`` (plus a tiny floor), which is
  invariant to the units of each DOF, so metres of pelvis translation and radians of rotation are
  handled alike; the prior uses ``σ_d`` as above.
* **Step control.** A step is accepted if it lowers the robust energy (λ /= 3), otherwise it is
  rejected and λ *= 8; the inner loop stops early on a negligible relative decrease.
* **Joint limits** (:data:`mhhi.skeleton.LOWER`/``UPPER``): a projected step with one active-set
  correction: the step is computed, the DOFs it would push beyond a limit are fixed *at* the
  limit and the system is re-solved for the remaining DOFs with those fixed; the result is
  clamped (:func:`mhhi.skeleton.clamp_to_limits`) as a final guard. The start pose is clamped
  too, so the returned pose is always within the limits.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from mhhi.geometry import vertex_face_incidence, vertex_normals
from mhhi.skeleton import DOFS, LOWER, UPPER, clamp_to_limits, dof_index
from mhhi.skinning import skin_vertices

from .contour_matching import contour_matches, contour_normals_pca, rim_vertices
from .windows import DepthWindow

_IS_T = np.array([d.kind == "t" for d in DOFS])


@dataclass
class LocalFitConfig:
    """Parameters of :func:`fit_pose` (pixel values are for the image size of the views; scale
    them with the resolution, e.g. x4 at 1296x972 relative to 324x243)."""

    outer_iterations: int = 4
    lm_iterations: int = 8
    contour_weight: float = 1.0
    sift_weight: float = 0.5
    huber_px: float = 2.0
    max_dist_px: float = 15.0  # contour match gate in the first outer iteration
    max_dist_final_px: float = 8.0  # ... shrinking geometrically to this in the last one
    max_angle_deg: float = 60.0  # model vs contour normal agreement
    contour_offset_px: float = 0.2  # shift targets outward (pixel centres lie inside the edge; measured)
    prior_weight: float = 100.0  # px^2 per (rad or translation_scale m)^2
    #: weight (px^2 per rad^2) of a prior pulling ``neutral_dofs`` towards 0 (the rest pose):
    #: for rotations the images barely constrain, e.g. the head's twist about its own axis,
    #: which otherwise drifts to its joint limit; 0 = off
    neutral_weight: float = 0.0
    neutral_dofs: tuple = ("neck_twist",)
    translation_scale: float = 0.5
    use_sift: bool = True
    lambda_init: float = 1e-3
    min_rel_decrease: float = 1e-4
    rim_kwargs: dict = field(default_factory=dict)  # passed to rim_vertices


def _huber_w(r: np.ndarray, delta: float) -> np.ndarray:
    a = np.abs(r)
    return np.where(a <= delta, 1.0, delta / np.maximum(a, 1e-12))


def _huber_cost(a: np.ndarray, delta: float) -> np.ndarray:
    return np.where(a <= delta, a * a, 2.0 * delta * a - delta * delta)


def _as_contour(c):
    """(px (N, 2) float, normals (N, 2), signed) from an (N, 2) array or a (px, normals) pair."""
    if isinstance(c, (tuple, list)) and len(c) == 2 and np.ndim(c[0]) == 2:
        px = np.asarray(c[0], np.float64).reshape(-1, 2)
        return px, np.asarray(c[1], np.float64).reshape(-1, 2), True
    px = np.asarray(c, np.float64).reshape(-1, 2)
    return px, contour_normals_pca(px), False


class _Problem:
    """Correspondences fixed for one outer iteration, with residuals and Jacobians."""

    def __init__(self, actor, cameras, terms_c, terms_s, cfg):
        self.actor, self.cameras, self.cfg = actor, cameras, cfg
        ids = [t[1] for t in terms_c] + [t[1].reshape(-1) for t in terms_s]
        self.U = np.unique(np.concatenate(ids)) if ids else np.zeros(0, np.int64)
        self.w_rest, self.v_rest = actor.weights[self.U], actor.vertices[self.U]
        # per view blocks with local indices into U
        self.cblocks = [(v, np.searchsorted(self.U, vid), tg, n) for v, vid, tg, n in terms_c]
        self.sblocks = [(v, np.searchsorted(self.U, vid), b, tg) for v, vid, b, tg in terms_s]
        self.n_contour = int(sum(len(t[1]) for t in terms_c))
        self.n_sift = int(sum(len(t[1]) for t in terms_s))

    def points(self, pose):
        return skin_vertices(self.actor.skeleton, self.w_rest, self.v_rest, pose, method=self.actor.skinning)

    def residuals(self, pose, X=None):
        """Concatenated residual vector (contour scalars, then SIFT (u, v) pairs) and the
        per-term magnitude used by the robust loss (contour |r|, SIFT |r_uv| repeated twice)."""
        X = self.points(pose) if X is None else X
        rs, mags, wts = [], [], []
        for v, li, tg, n in self.cblocks:
            uv = self.cameras[v].project(X[li])
            r = np.einsum("ij,ij->i", n, uv - tg)
            rs.append(r)
            mags.append(np.abs(r))
            wts.append(np.full(len(r), self.cfg.contour_weight))
        for v, li, b, tg in self.sblocks:
            P = np.einsum("mk,mki->mi", b, X[li])
            d = self.cameras[v].project(P) - tg
            rs.append(d.reshape(-1))
            m = np.linalg.norm(d, axis=1)
            mags.append(np.repeat(m, 2))
            wts.append(np.full(2 * len(d), self.cfg.sift_weight))
        if not rs:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        return np.concatenate(rs), np.concatenate(mags), np.concatenate(wts)

    def cost(self, pose, pose0, X=None):
        return self.cost_of(self.residuals(pose, X), pose, pose0)

    def cost_of(self, res, pose, pose0):
        """:meth:`cost` from the :meth:`residuals` ``res`` of ``pose``."""
        r, m, w = res
        c = self.cfg
        # SIFT magnitudes are repeated per (u, v) row: halve their contribution
        data = _huber_cost(m, c.huber_px)
        data = np.where(np.arange(len(m)) >= self.n_contour, 0.5 * data, data)
        return float(np.sum(w * data)) + prior_cost(pose, pose0, c)

    def jacobian(self, pose, X):
        """(R, 39) Jacobian of :meth:`residuals`."""
        Jv = self.actor.jacobian(pose, self.U)  # (U, 39, 3)
        rows = []
        for v, li, tg, n in self.cblocks:
            Jp = self.cameras[v].projection_jacobian(X[li])  # (M, 2, 3)
            a = np.einsum("mi,mij->mj", n, Jp)  # (M, 3)
            rows.append(np.einsum("mj,mdj->md", a, Jv[li]))
        for v, li, b, tg in self.sblocks:
            P = np.einsum("mk,mki->mi", b, X[li])
            Jp = self.cameras[v].projection_jacobian(P)  # (M, 2, 3)
            JP = np.einsum("mk,mkdj->mdj", b, Jv[li])  # (M, 39, 3)
            rows.append(np.einsum("mij,mdj->mid", Jp, JP).reshape(-1, Jv.shape[1]))
        return np.concatenate(rows, 0) if rows else np.zeros((0, Jv.shape[1]))


def prior_diag(cfg: LocalFitConfig) -> np.ndarray:
    """(39,) weights ``p_d = prior_weight / sigma_d^2`` of the Tikhonov pull to the start pose
    (``sigma_d`` = 1 for angles, ``translation_scale`` for the pelvis translation)."""
    s = np.where(_IS_T, cfg.translation_scale, 1.0)
    return cfg.prior_weight / (s * s)


def neutral_diag(cfg: LocalFitConfig) -> np.ndarray:
    """(39,) weights ``n_d`` of the pull to the rest pose: ``neutral_weight`` on
    ``neutral_dofs``, 0 elsewhere (all 0 when ``neutral_weight`` is 0)."""
    w = np.zeros(len(_IS_T))
    if cfg.neutral_weight > 0:
        w[[dof_index(n) for n in cfg.neutral_dofs]] = cfg.neutral_weight
    return w


def prior_cost(pose, pose0, cfg: LocalFitConfig) -> float:
    """The prior terms of the energy: ``sum_d p_d (theta_d - theta0_d)^2 + sum_d n_d theta_d^2``
    (:func:`prior_diag`, :func:`neutral_diag`)."""
    d = pose - pose0
    return float(np.sum(prior_diag(cfg) * d * d) + np.sum(neutral_diag(cfg) * pose * pose))


def _solve(H, g, lam, pose):
    """Projected LM step with one active-set correction for the joint limits."""
    n = len(g)
    A = H + lam * np.diag(np.diag(H) + 1e-9 * max(np.trace(H) / n, 1e-12))
    try:
        step = np.linalg.solve(A, -g)
    except np.linalg.LinAlgError:
        step = np.linalg.lstsq(A, -g, rcond=None)[0]
    new = pose + step
    out = (new < LOWER) | (new > UPPER)
    if out.any():
        fixed = out
        dfix = np.clip(new, LOWER, UPPER)[fixed] - pose[fixed]
        free = ~fixed
        rhs = -g[free] - A[np.ix_(free, fixed)] @ dfix
        try:
            sf = np.linalg.solve(A[np.ix_(free, free)], rhs)
        except np.linalg.LinAlgError:
            sf = np.linalg.lstsq(A[np.ix_(free, free)], rhs, rcond=None)[0]
        step = np.zeros(n)
        step[fixed], step[free] = dfix, sf
    return clamp_to_limits(pose + step)


def _build_terms(actor, pose, cameras, conts, sift_terms, occluder_depths, cfg, max_dist, inc):
    V = actor.skin(pose)
    N = vertex_normals(V, actor.faces, inc)
    terms_c = []
    for v, cam in enumerate(cameras):
        px, cn, signed, tree = conts[v]
        if len(px) == 0:
            continue
        uv, z = cam.project(V), cam.depth(V)  # once for the z-buffer and the rim test
        dw = DepthWindow.of_projected(uv, z, actor.faces, cam.height, cam.width)
        occ = None if occluder_depths is None else occluder_depths[v]
        rim = rim_vertices(cam, V, actor.faces, N, dw.crop, occluder_depth=occ, depth_origin=(dw.x0, dw.y0),
                           uv=uv, z=z, **cfg.rim_kwargs)
        ids, tg, n = contour_matches(cam, V, rim, px, max_dist, normals=N, contour_normals=cn, signed=signed,
                                     max_angle_deg=cfg.max_angle_deg, tree=tree)
        if len(ids) == 0:
            continue
        if signed and cfg.contour_offset_px:
            tg = tg + cfg.contour_offset_px * n
        terms_c.append((v, ids, tg, n))
    return terms_c, sift_terms


def fit_pose(
    actor,
    pose0: np.ndarray,
    cameras,
    contours,
    sift=None,
    config: LocalFitConfig | None = None,
    occluder_depths=None,
) -> tuple[np.ndarray, dict]:
    """Fit the 39 pose DOFs of ``actor`` to one frame, starting at ``pose0``.

    Parameters
    ----------
    actor : :class:`mhhi.actor.Actor` of this person.
    pose0 : (39,) start pose (usually the previous frame's estimate); also the target of the
        Tikhonov prior.
    cameras : the views (:class:`mhhi.camera.Camera`).
    contours : per view the contour pixels of *this* person, (N, 2) (u, v) (e.g.
        :func:`mhhi.tracker.contour.contour_pixels`), or a pair ``(pixels, outward normals (N, 2))``
        (normals from :func:`mhhi.tracker.contour_matching.contour_normals_from_mask`), which enables
        the signed normal test and the sub-pixel offset. Without normals they are estimated from
        the pixels (unsigned).
    sift : None, or per view ``(face_ids (M,), bary (M, 3), targets (M, 2))`` or None
        (:func:`mhhi.tracker.sift_matching.sift_correspondences`); ignored unless
        ``config.use_sift``.
    config : :class:`LocalFitConfig`.
    occluder_depths : None or per view the other person's depth map (H, W) (inf where absent);
        rim vertices hidden behind the other person are not matched.

    Returns
    -------
    pose (39,) within the joint limits, and an info dict: ``cost`` (robust energy after every
    accepted LM step, per outer iteration a list), ``rms_px`` (per outer iteration, the RMS
    contour point-to-line residual at its start), ``n_contour`` / ``n_sift`` (correspondences per
    outer iteration), ``iterations`` (LM iterations run), ``accepted`` (steps accepted).
    """
    cfg = LocalFitConfig() if config is None else config
    pose0 = clamp_to_limits(np.asarray(pose0, np.float64).reshape(-1))
    cameras = list(cameras)
    conts = []
    for c in contours:
        px, cn, signed = _as_contour(c)
        conts.append((px, cn, signed, cKDTree(px) if len(px) else None))
    sift_terms = []
    if cfg.use_sift and sift is not None:
        for v, s in enumerate(sift):
            if s is None:
                continue
            fid, bary, tg = s
            fid = np.asarray(fid, np.int64)
            if len(fid) == 0:
                continue
            sift_terms.append((v, actor.faces[fid], np.asarray(bary, np.float64), np.asarray(tg, np.float64)))
    inc = vertex_face_incidence(actor.n_vertices, actor.faces)
    info = dict(cost=[], rms_px=[], n_contour=[], n_sift=[], iterations=0, accepted=0)
    pose = pose0.copy()
    K = max(cfg.outer_iterations, 1)
    for k in range(cfg.outer_iterations):
        f = 0.0 if K == 1 else k / (K - 1)
        max_dist = cfg.max_dist_px * (cfg.max_dist_final_px / cfg.max_dist_px) ** f
        terms_c, terms_s = _build_terms(actor, pose, cameras, conts, sift_terms, occluder_depths, cfg, max_dist, inc)
        prob = _Problem(actor, cameras, terms_c, terms_s, cfg)
        info["n_contour"].append(prob.n_contour)
        info["n_sift"].append(prob.n_sift)
        if len(prob.U) == 0:
            info["rms_px"].append(float("nan"))
            info["cost"].append([])
            break
        X = prob.points(pose)
        res = prob.residuals(pose, X)
        r, m, w = res
        nc = prob.n_contour
        info["rms_px"].append(float(np.sqrt(np.mean(r[:nc] ** 2))) if nc else float("nan"))
        cost = prob.cost_of(res, pose, pose0)
        hist = [cost]
        lam = cfg.lambda_init
        pd = prior_diag(cfg)
        pn = neutral_diag(cfg)
        J = None
        for _ in range(cfg.lm_iterations):
            info["iterations"] += 1
            if J is None:
                J = prob.jacobian(pose, X)
                W = w * _huber_w(m, cfg.huber_px)
                JW = J * W[:, None]
                # einsum, not BLAS: a threaded BLAS call on this tall-thin product was measured
                # 100x slower on a busy 2-core machine (thread oversubscription)
                H = np.einsum("ri,rj->ij", JW, J) + np.diag(pd + pn)
                g = np.einsum("ri,r->i", JW, r) + pd * (pose - pose0) + pn * pose
            cand = _solve(H, g, lam, pose)
            Xc = prob.points(cand)
            res = prob.residuals(cand, Xc)
            ccost = prob.cost_of(res, cand, pose0)
            if ccost < cost:
                rel = (cost - ccost) / max(cost, 1e-12)
                pose, X, cost = cand, Xc, ccost
                r, m, w = res
                J = None
                lam = max(lam / 3.0, 1e-7)
                hist.append(cost)
                info["accepted"] += 1
                if rel < cfg.min_rel_decrease:
                    break
            else:
                lam *= 8.0
                if lam > 1e6:
                    break
        info["cost"].append(hist)
    return clamp_to_limits(pose), info
