"""The 3D shape prior of Liu et al. 2011, section 4.2.1 (Eqs. 6-10), and the 2D-diffusion
alternatives of Fig. 4(b, c).

``P(i in B_k^j)`` for every view, pixel, person ``k`` and part ``j`` is estimated by importance
sampling poses of *both* persons jointly around the previous poses (Eq. 6), rendering their
body-part label maps (:mod:`mhhi.tracker.label_raster`, with the intersection rule of section
4.2.2), weighting each sample by its silhouette consistency (Eqs. 7, 8) and summing the
weighted label indicators (Eqs. 9, 10).

Choices the paper leaves open (see :class:`ShapePriorConfig`):

* **Proposal.** Independent Gaussians per DOF: ``sigma_deg`` for every rotation DOF (the
  global rotation included), ``sigma_mm`` for the pelvis translation; samples are clamped to
  the joint limits. Sample 0 is the previous pose itself. The generator is
  ``np.random.default_rng([seed, frame])``.
* **Resolution.** Everything (label maps, silhouettes, distances) lives at ``scale`` times
  the camera resolution (0.25: 1296x972 -> 324x243). Silhouettes are downsampled by area
  averaging and thresholded at > 0.5.
* **lambda_j** (Eq. 7) is inversely proportional to the *mean projected pixel area* of part j
  of person k over all views, measured on the previous pose with each person rendered alone
  (so the other person's occlusion does not inflate it), at the prior resolution. Parts seen in
  no view get the largest lambda of that person. lambda is normalised to mean 1 over the 30
  (person, part) pairs; ``part_weighting=False`` sets all lambda to 1.
* **beta** (Eq. 8 uses ``exp(-sum_v d_v)``). With ``d`` a pixel count the paper's form puts all
  weight on one sample (distances of the samples differ by hundreds of pixels). The default
  ``beta=None`` picks the temperature ``w_n ~ exp(-beta d_n)`` by bisection so that the
  effective sample size ``(sum w)^2 / sum w^2`` is ``target_ess`` times ``n_samples`` (0.2 ->
  60 of 300), the particle-survival-rate rule of annealed particle filtering (Deutscher & Reid
  2005). It is invariant to the resolution, the number of views and the silhouette size, and
  gives a prior that is neither a single sample nor the unweighted proposal. A float ``beta``
  uses that fixed temperature (``beta=1`` is the paper's literal Eq. 8).
* **Meshes.** Samples are rendered with a vertex-clustered mesh (``mesh_cell_m`` = 7 cm for
  torso, pelvis and thighs, 5.25 cm for head and limbs, 3.5 cm for hands and feet: about 1.8k
  of the 15k faces of a procedural actor; ``None`` = the full mesh), see
  :func:`mhhi.tracker.coarse_mesh.coarse_mesh`. The raster cost is mostly per face; against the full
  mesh the labels of the previous pose agree on ~92 % of foreground pixels at 324x243 (hands
  ~77 %), the foreground on ~96 %.
* **Memory.** Label maps are kept as bounding-box crops (a few tens of MB at the paper preset);
  if they would exceed ``max_label_bytes`` the samples are rendered twice in chunks (distances
  first, then the weighted sum), so memory stays bounded by that budget plus the ``(C, h, w, 30)``
  float32 result (113 MB at 12 x 324x243).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from mhhi.skeleton import N_DOFS, N_PARTS, clamp_to_limits, dof_sigma

from . import label_raster as lr
from .coarse_mesh import coarse_mesh


@dataclass
class ShapePriorConfig:
    n_samples: int = 300
    #: proposal std of every rotation DOF, degrees
    sigma_deg: float = 3.0
    #: proposal std of the pelvis translation, millimetres
    sigma_mm: float = 15.0
    #: resolution of the prior relative to the camera images
    scale: float = 0.25
    part_weighting: bool = True
    intersection_handling: bool = True
    #: fixed temperature of Eq. 8 (per pixel of distance); None = adaptive (target_ess)
    beta: float | None = None
    #: effective sample size the adaptive beta aims at, as a fraction of n_samples
    target_ess: float = 0.2
    #: vertex-clustering cell of the render meshes, metres (None = full actor meshes)
    mesh_cell_m: float | None = 0.07
    #: above this size of stored label crops the samples are rendered in two chunked passes
    max_label_bytes: int = 256 * 2**20
    seed: int = 0


@dataclass
class ShapePrior:
    """Result of :func:`shape_prior` / :func:`diffused_prior`.

    prob : (C, h, w, 2, 15) float32, ``P(i in B_k^j)`` per view and pixel (Eq. 9), at ``scale``
    weights : (S,) sample weights (Eq. 8), sum 1
    ess : effective sample size ``1 / sum w^2``
    scale : resolution factor of ``prob`` relative to the cameras
    samples : (S, 2, 39) sampled poses (sample 0 = the previous poses)
    distances : (S,) ``sum_v d(F_v, B_v)`` in pixels at the prior resolution
    lambdas : (2, 15) the part weights of Eq. 7
    beta : the temperature used in Eq. 8
    timings : seconds per stage
    """

    prob: np.ndarray
    weights: np.ndarray
    ess: float
    scale: float
    samples: np.ndarray | None = None
    distances: np.ndarray | None = None
    lambdas: np.ndarray | None = None
    beta: float = float("nan")
    timings: dict = field(default_factory=dict)

    def person_prob(self) -> np.ndarray:
        """(C, h, w, 2) ``P(i in B_k)`` (sum over parts)."""
        return self.prob.sum(-1)

    def at_resolution(self, c: int, H: int, W: int) -> np.ndarray:
        """(H, W, 2, 15) view ``c`` bilinearly upsampled to ``H x W`` (pixel centres aligned
        as in ``Camera.scaled``)."""
        p = self.prob[c]
        h, w = p.shape[:2]
        flat = np.ascontiguousarray(p.reshape(h, w, -1))
        return cv2.resize(flat, (W, H), interpolation=cv2.INTER_LINEAR).reshape(H, W, *p.shape[2:])


# ----------------------------------------------------------------------------- stages

def proposal_sigma(config: ShapePriorConfig) -> np.ndarray:
    """(39,) std of the Gaussian proposal: metres for translations, radians for rotations."""
    return dof_sigma(config.sigma_deg, config.sigma_mm)


def sample_poses(prev_poses: np.ndarray, config: ShapePriorConfig, frame: int = 0) -> np.ndarray:
    """(S, 2, 39) poses ~ N(prev, diag(sigma^2)) for both persons, clamped to the joint limits;
    sample 0 is ``prev_poses`` (clamped)."""
    prev = np.asarray(prev_poses, dtype=np.float64).reshape(-1, N_DOFS)
    rng = np.random.default_rng([int(config.seed), int(frame)])
    noise = rng.standard_normal((config.n_samples, len(prev), N_DOFS)) * proposal_sigma(config)
    noise[0] = 0.0
    return clamp_to_limits(prev[None] + noise)


def downsample_silhouettes(silhouettes, h: int, w: int) -> np.ndarray:
    """(C, h, w) bool: area average of each full-resolution silhouette > 0.5."""
    out = np.empty((len(silhouettes), h, w), bool)
    for c, s in enumerate(silhouettes):
        s = np.asarray(s, dtype=np.float32)
        out[c] = (s > 0.5) if s.shape == (h, w) else cv2.resize(s, (w, h), interpolation=cv2.INTER_AREA) > 0.5
    return out


def _meshes(actors, config):
    meshes = [coarse_mesh(a, config.mesh_cell_m) for a in actors]
    faces = [m.faces for m in meshes]
    codes = [lr.label_code(k, m.face_parts) for k, m in enumerate(meshes)]
    return meshes, faces, codes


def skin_samples(meshes, samples: np.ndarray, prev_vertices=None) -> list[np.ndarray]:
    """Per person ``(S, V'_k, 3)`` float32 vertices of the render meshes, one vectorised
    ``skin`` call per person. ``prev_vertices`` (per person ``(V_k, 3)``, the previous
    surfaces ``S_k``) adds their offset from the skinned previous pose to every sample."""
    out = []
    for k, m in enumerate(meshes):
        v = m.actor.skin(samples[:, k])
        if prev_vertices is not None and prev_vertices[k] is not None:
            v = v + (np.asarray(prev_vertices[k])[m.vertex_ids] - v[0])
        out.append(v.astype(np.float32))
    return out


def part_lambdas(cams_small, meshes, faces, codes, prev_vertices_coarse, part_weighting: bool) -> np.ndarray:
    """(31,) lambda per label code (index 0 unused), see the module docstring."""
    lam = np.ones(lr.N_CODES + 1)
    if not part_weighting:
        return lam
    for k in range(len(meshes)):
        labels = lr.render_labels(cams_small, [prev_vertices_coarse[k][None]], [faces[k]], [codes[k]], intersection=False)
        counts = np.bincount(labels.ravel(), minlength=lr.N_CODES + 1)[1:].reshape(lr.N_PERSONS, N_PARTS)[k]
        size = counts / len(cams_small)
        inv = np.where(size > 0, 1.0 / np.maximum(size, 1e-12), 0.0)
        inv[size <= 0] = inv.max() if inv.max() > 0 else 1.0
        lam[1 + k * N_PARTS:1 + (k + 1) * N_PARTS] = inv
    lam[1:] /= lam[1:].mean()
    return lam


def ess_of(weights: np.ndarray) -> float:
    w = np.asarray(weights, dtype=np.float64)
    return float(w.sum() ** 2 / np.sum(w * w))


def sample_weights(distances: np.ndarray, beta: float | None, target_ess: float) -> tuple[np.ndarray, float]:
    """Normalised weights ``exp(-beta d)`` (Eq. 8) and the beta used (adaptive when None)."""
    d = np.asarray(distances, dtype=np.float64)
    dd = d - d.min()
    S = len(d)

    def w_of(b):
        w = np.exp(-b * dd)
        return w / w.sum()

    if beta is not None:
        return w_of(float(beta)), float(beta)
    target = float(np.clip(target_ess, 1.0 / S, 1.0)) * S
    scale = dd.mean()
    if scale <= 0 or target >= S:
        return np.full(S, 1.0 / S), 0.0
    lo, hi = -12.0, 12.0  # log10 of beta * mean distance
    if ess_of(w_of(10**hi / scale)) > target:
        b = 10**hi / scale
        return w_of(b), b
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if ess_of(w_of(10**mid / scale)) > target:
            lo = mid
        else:
            hi = mid
    b = 10 ** (0.5 * (lo + hi)) / scale
    return w_of(b), b


# ----------------------------------------------------------------------------- the prior

def shape_prior(cameras, actors, prev_poses, silhouettes, config: ShapePriorConfig | None = None,
                prev_vertices=None, frame: int = 0) -> ShapePrior:
    """The 3D shape posterior prior (Eqs. 6-10) for all views.

    cameras : full-resolution cameras (``scale`` is applied here)
    actors : the two :class:`mhhi.actor.Actor`
    prev_poses : (2, 39) previous poses
    silhouettes : per camera (H, W) bool foreground (background subtraction)
    prev_vertices : optional per person (V_k, 3) previous surfaces (default: skinned poses)
    frame : frame index (seeds the sampler together with ``config.seed``)
    """
    cfg = config or ShapePriorConfig()
    timings = {}
    t0 = time.perf_counter()
    cams = lr.scaled_cameras(cameras, cfg.scale)
    h, w = cams[0].height, cams[0].width
    C = len(cams)
    meshes, faces, codes = _meshes(actors, cfg)
    samples = sample_poses(prev_poses, cfg, frame)
    t1 = time.perf_counter()
    timings["sampling"] = t1 - t0
    verts = skin_samples(meshes, samples, prev_vertices)
    t2 = time.perf_counter()
    timings["skinning"] = t2 - t1
    sil = downsample_silhouettes(silhouettes, h, w)
    lam = part_lambdas(cams, meshes, faces, codes, [v[0] for v in verts], cfg.part_weighting)
    t3 = time.perf_counter()
    timings["lambdas"] = t3 - t2

    S = cfg.n_samples
    # chunks whose worst-case label crops (whole images) fit the budget; the crops are kept
    # while their actual total fits it, else a second pass re-renders them for Eq. 9
    chunk = max(1, int(cfg.max_label_bytes // (C * h * w)))
    dist = np.empty(S)
    stored, total, keep = [], 0, True
    for a in range(0, S, chunk):
        cr = lr.render_crops(cams, [v[a:a + chunk] for v in verts], faces, codes,
                             intersection=cfg.intersection_handling, silhouettes=sil, lam=lam)
        dist[a:a + chunk] = cr.distances.sum(1)
        if keep:
            total += cr.data.nbytes
            keep = total <= cfg.max_label_bytes
            stored = stored + [(a, cr)] if keep else []
    t4 = time.perf_counter()
    timings["raster"] = t4 - t3
    weights, beta = sample_weights(dist, cfg.beta, cfg.target_ess)
    t5 = time.perf_counter()
    timings["weighting"] = t5 - t4
    acc = np.zeros((C, h, w, lr.N_CODES), np.float32)
    if keep:
        for a, cr in stored:
            lr.accumulate(cr, weights[a:a + len(cr.bbox)], out=acc)
        del stored
    else:
        for a in range(0, S, chunk):
            cr = lr.render_crops(cams, [v[a:a + chunk] for v in verts], faces, codes,
                                 intersection=cfg.intersection_handling)
            lr.accumulate(cr, weights[a:a + chunk], out=acc)
    timings["two_pass"] = not keep
    prob = acc.reshape(C, h, w, lr.N_PERSONS, N_PARTS)
    timings["accumulate"] = time.perf_counter() - t5
    timings["total"] = time.perf_counter() - t0
    return ShapePrior(prob, weights, 1.0 / float(np.sum(weights**2)), cfg.scale, samples, dist,
                      lam[1:].reshape(lr.N_PERSONS, N_PARTS), beta, timings)


def diffused_prior(cameras, actors, prev_poses, config: ShapePriorConfig | None = None,
                   occlusion_removal: bool = True, sigma_px: float = 2.0, prev_vertices=None) -> ShapePrior:
    """2D diffusion of the previous body-part maps (Fig. 4(b) without, 4(c) with occlusion removal).

    Only the previous poses are rendered (at ``config.scale``). Without occlusion removal each
    person's part map is rendered alone (parts hidden by the other person still appear); with
    it both persons are z-buffered together. Each part indicator map is blurred with a
    Gaussian of ``sigma_px`` pixels at the prior resolution (kernel truncated at 3 sigma, so
    far from a part its probability is exactly 0) and the maps are normalised per pixel by
    ``max(1, sum over (k, j))``, so probabilities sum to at most 1.
    """
    cfg = config or ShapePriorConfig()
    cams = lr.scaled_cameras(cameras, cfg.scale)
    h, w = cams[0].height, cams[0].width
    C = len(cams)
    meshes, faces, codes = _meshes(actors, cfg)
    prev = np.asarray(prev_poses, dtype=np.float64).reshape(-1, N_DOFS)[None]
    verts = [v[0] for v in skin_samples(meshes, prev, prev_vertices)]
    if occlusion_removal:
        labels = [lr.render_labels(cams, [v[None] for v in verts], faces, codes,
                                   intersection=cfg.intersection_handling)[0]]
    else:
        labels = [lr.render_labels(cams, [verts[k][None]], [faces[k]], [codes[k]], intersection=False)[0]
                  for k in range(len(verts))]
    prob = np.zeros((C, h, w, lr.N_CODES), np.float32)
    for lab in labels:
        for code in range(1, lr.N_CODES + 1):
            prob[..., code - 1] += (lab == code)
    ks = 2 * int(np.ceil(3 * sigma_px)) + 1
    for c in range(C):
        for i in range(lr.N_CODES):
            if prob[c, :, :, i].any():
                prob[c, :, :, i] = cv2.GaussianBlur(prob[c, :, :, i], (ks, ks), sigma_px, borderType=cv2.BORDER_CONSTANT)
    total = prob.sum(-1, keepdims=True)
    prob /= np.maximum(total, 1.0)
    return ShapePrior(prob.reshape(C, h, w, lr.N_PERSONS, N_PARTS), np.ones(1), 1.0, cfg.scale,
                      prev, None, None, float("nan"), {})
