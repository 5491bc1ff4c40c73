"""The tracker's full-image computations as they were before the windowed ones (issue 25),
verbatim from tracker/ at d8b18c9: the reference the windowed code must equal bit for bit
(tests/tracker/test_windows.py).

Each function below is the old body of the function or method named in its comment (the
old ``Liu2011Tracker._sift_matches`` as ``_sift_matches_old``, behind a two-line adapter);
:func:`install` puts them back into the tracker's modules (a pytest ``monkeypatch``), so a
tracker built afterwards runs the old full-image path: full-size depth maps and z-buffers,
the segmentation, colour likelihood, contour labelling, contour normals and silhouette
refinement on whole views, the rim vertices and surface targets on full-size occluder
depths, the colour search against full-size scene depths. The SIFT search in the
silhouette's box is not among them: it is an approximate change, compared by accuracy
(docs/experiments.md).
"""
from __future__ import annotations

import cv2
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from mhhi.geometry import join_meshes, vertex_normals
from mhhi.raster import Raster, depth_crop, depth_map, rasterize
from mhhi.skeleton import LOWER, UPPER, dof_index
from mhhi.tracker.contour import boundary_masks
from mhhi.tracker.contour_matching import boundary_pixels, contour_matches
from mhhi.tracker.liu2011 import _Observation, _Previous
from mhhi.tracker.mrf import segment_view
from mhhi.tracker.segmentation import FrameSegmentation
from mhhi.tracker.sift_matching import keyframe_correspondences, select_features, sift_correspondences
from mhhi.tracker.silhouette_refine import background_noise_sigma
from mhhi.tracker.stage_timer import StageTimer
from mhhi.tracker.surface import SurfaceConfig, _window_min, laplacian, unfold
from mhhi.tracker.texture_search import DEFAULT_TRUNCATION, VISIBLE_TOL_M, VertexColours, _facing, _pixels, moved_vertices


# --- tracker/contour_matching.py: _window_min_at
def _window_min_at(depth: np.ndarray, uv: np.ndarray, radius: int = 1) -> np.ndarray:
    """Minimum of ``depth`` (inf = empty) over the (2 r + 1)^2 window around the nearest pixel of
    each ``uv (N, 2)`` (inf outside the image); only the N windows are read."""
    H, W = depth.shape
    if len(uv) == 0:
        return np.zeros(0)
    if depth.size == 0:
        return np.full(len(uv), np.inf)
    ok = np.isfinite(uv).all(1)
    c = np.where(ok, np.rint(np.where(ok[:, None], uv, 0.0)[:, 0]), -10 * (radius + 1)).astype(np.int64)
    r = np.where(ok, np.rint(np.where(ok[:, None], uv, 0.0)[:, 1]), -10 * (radius + 1)).astype(np.int64)
    o = np.arange(-radius, radius + 1)
    cc = c[:, None, None] + o[None, None, :]
    rr = r[:, None, None] + o[None, :, None]
    inside = (cc >= 0) & (cc < W) & (rr >= 0) & (rr < H)
    vals = np.where(inside, np.asarray(depth)[rr.clip(0, H - 1), cc.clip(0, W - 1)], np.inf)
    return vals.reshape(len(uv), -1).min(1)


# --- tracker/contour_matching.py: rim_vertices
def rim_vertices(
    camera,
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray | None = None,
    depth: np.ndarray | None = None,
    *,
    occluder_depth: np.ndarray | None = None,
    rim_px: float = 1.5,
    max_cos: float = 0.5,
    depth_tol: float = 0.03,
    occluder_tol: float = 0.02,
    occluder_radius: int = 2,
    depth_origin: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """Ids of the vertices of one person's posed mesh that lie on its projected silhouette
    contour in ``camera`` (sorted int array).

    Rule: a vertex is a rim vertex when all of

    1. it is in front of the camera and projects inside the image;
    2. it lies on the *boundary of the person's projected mask*: its projection is within
       ``rim_px`` pixels of a boundary pixel (a mask pixel with a non-mask 8-neighbour) of the
       mask ``isfinite(depth)``; interior occluding contours (an arm in front of the torso) are
       therefore not rim vertices, since the image contour only has the outer silhouette;
    3. it is visible in the person's own z-buffer ``depth`` (H, W): its camera depth is at most
       ``depth_tol`` metres behind the minimum z-buffer depth in the 3x3 window around its
       pixel (the window because a silhouette vertex sits on the mask edge, where its own pixel
       may be background or grazing);
    4. its normal is nearly perpendicular to the viewing ray: ``|n . ray| <= max_cos`` (a loose
       guard against front-facing vertices that are close to the boundary at low resolution);
    5. optionally, it is not hidden behind the *other* person: if ``occluder_depth`` (H, W) is
       given, the vertex is dropped when the other person's depth anywhere in the
       ``(2 occluder_radius + 1)^2`` window is more than ``occluder_tol`` in front of it (the
       margin also drops vertices just beside an overlap, whose contour went to the front person) (at such overlaps the labelled contour belongs
       to the front person, see :mod:`mhhi.tracker.contour`).

    ``normals`` (V, 3) defaults to :func:`mhhi.geometry.vertex_normals`; ``depth`` defaults to a
    fresh :func:`mhhi.raster.depth_crop` of the mesh. ``depth`` may be a window of the image's
    map whose top-left pixel is ``depth_origin`` (x0, y0) (the map being inf outside it, as
    :func:`mhhi.raster.depth_crop` returns it): the result is the same as with the whole map.
    """
    V = np.asarray(vertices, np.float64)
    if depth is None:
        depth, x0, y0 = depth_crop(camera, V, faces)
        org = np.array([x0, y0], np.float64)
    else:
        org = np.asarray(depth_origin, np.float64).reshape(2)
    depth = np.asarray(depth)
    mask = np.isfinite(depth)
    z = camera.depth(V)
    uv = camera.project(V)
    H, W = camera.height, camera.width
    cand = (z > 1e-6) & np.isfinite(uv).all(1)
    cand &= (uv[:, 0] > -rim_px) & (uv[:, 0] < W - 1 + rim_px) & (uv[:, 1] > -rim_px) & (uv[:, 1] < H - 1 + rim_px)
    if max_cos < 1.0:
        n = vertex_normals(V, faces) if normals is None else np.asarray(normals, np.float64)
        ray = V - camera.center
        ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
        cand &= np.abs(np.einsum("ij,ij->i", n, ray)) <= max_cos
    ids = np.nonzero(cand)[0]
    if len(ids) == 0:
        return ids
    # 3. own visibility (outside the window the map is inf, as _window_min_at reads outside it)
    zmin = _window_min_at(depth, uv[ids] - org, 1)
    ids = ids[z[ids] <= zmin + depth_tol]
    # 5. other person in front
    if occluder_depth is not None and len(ids):
        omin = _window_min_at(np.asarray(occluder_depth), uv[ids], occluder_radius)
        ids = ids[~(omin < z[ids] - occluder_tol)]
    # 2. on the boundary of the projected mask (outside the window is outside the mask)
    bnd = boundary_pixels(mask) + org
    if len(bnd) == 0 or len(ids) == 0:
        return ids[:0]
    d, _ = cKDTree(bnd).query(uv[ids], distance_upper_bound=rim_px + 1e-9)
    return ids[d <= rim_px]


# --- tracker/contour_matching.py: contour_normals_from_mask
def contour_normals_from_mask(mask: np.ndarray, contour_px: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """(N, 2) unit *outward* normals of a person's contour at ``contour_px (N, 2)`` (u, v): minus
    the gradient of the Gaussian-smoothed person mask ``mask (H, W)`` (e.g. ``labels == k``)."""
    m = cv2.GaussianBlur(np.asarray(mask, np.float32), (0, 0), sigma)
    gx = cv2.Sobel(m, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(m, cv2.CV_32F, 0, 1, ksize=3)
    px = np.asarray(contour_px).astype(np.int64)
    g = -np.stack([gx[px[:, 1], px[:, 0]], gy[px[:, 1], px[:, 0]]], 1).astype(np.float64)
    n = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(n > 1e-9, g / np.maximum(n, 1e-12), 0.0)


# --- tracker/contour.py: _window_mean
def _window_mean(depth: np.ndarray, radius: int) -> np.ndarray:
    d = np.asarray(depth, np.float64)
    ok = np.isfinite(d)
    val = np.where(ok, d, 0.0)
    k = (2 * radius + 1, 2 * radius + 1)
    s = cv2.boxFilter(val, cv2.CV_64F, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    c = cv2.boxFilter(ok.astype(np.float64), cv2.CV_64F, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(c > 0.5, s / np.maximum(c, 1.0), np.inf)


# --- tracker/contour.py: label_contours
def label_contours(labels: np.ndarray, depth_per_person: np.ndarray, radius: int = 2) -> np.ndarray:
    """Contour label map (H, W) uint8: 0 = not a contour pixel, 1 = contour of A, 2 = contour of B.

    labels (H, W) segmentation (0 bg, 1 = A, 2 = B); depth_per_person (2, H, W) camera depth
    of each person's projected model (inf where absent)."""
    lab = np.asarray(labels)
    dep = np.asarray(depth_per_person)
    if dep.shape != (2,) + lab.shape:
        raise ValueError(f"depth_per_person must be (2, {lab.shape[0]}, {lab.shape[1]}), got {dep.shape}")
    to_bg, to_other = boundary_masks(lab)
    out = np.zeros(lab.shape, np.uint8)
    out[to_bg] = lab[to_bg]
    if to_other.any():
        ys, xs = np.nonzero(to_other)
        mA = _window_mean(dep[0], radius)[ys, xs]
        mB = _window_mean(dep[1], radius)[ys, xs]
        own = lab[ys, xs]
        win = np.where(mA < mB, 1, np.where(mB < mA, 2, own))
        win = np.where(np.isinf(mA) & np.isinf(mB), own, win)
        out[ys, xs] = win.astype(np.uint8)
    return out


# --- tracker/segmentation.py: bilinear_at
def bilinear_at(grid: np.ndarray, ys: np.ndarray, xs: np.ndarray, scale: float) -> np.ndarray:
    """``grid (h, w, ...)`` sampled bilinearly at full-resolution pixel centres (ys, xs): a
    pixel centre ``x`` maps to ``(x + 0.5) * scale - 0.5`` (as ``Camera.scaled``)."""
    h, w = grid.shape[:2]
    fy = np.clip((ys + 0.5) * scale - 0.5, 0, h - 1)
    fx = np.clip((xs + 0.5) * scale - 0.5, 0, w - 1)
    y0, x0 = np.floor(fy).astype(np.int64), np.floor(fx).astype(np.int64)
    y1, x1 = np.minimum(y0 + 1, h - 1), np.minimum(x0 + 1, w - 1)
    wy, wx = (fy - y0).astype(np.float32), (fx - x0).astype(np.float32)
    extra = (slice(None),) + (None,) * (grid.ndim - 2)
    wy, wx = wy[extra], wx[extra]
    return ((1 - wy) * ((1 - wx) * grid[y0, x0] + wx * grid[y0, x1])
            + wy * ((1 - wx) * grid[y1, x0] + wx * grid[y1, x1])).astype(np.float32)


# --- tracker/segmentation.py: Segmenter._contours
def _contours(self, labels: np.ndarray, depth_small: np.ndarray) -> np.ndarray:
    """Contour labels of one view, computed on the bounding box of the foreground only,
    with the low-resolution model depth repeated to full resolution there (nearest)."""
    out = np.zeros_like(labels)
    ys, xs = np.nonzero(labels)
    if ys.size == 0:
        return out
    m = self.config.contour_radius + 2
    H, W = labels.shape
    y0, y1 = max(ys.min() - m, 0), min(ys.max() + m + 1, H)
    x0, x1 = max(xs.min() - m, 0), min(xs.max() + m + 1, W)
    scale = self.prior_config.scale
    h, w = depth_small.shape[1:]
    yy = np.clip(((np.arange(y0, y1) + 0.5) * scale).astype(int), 0, h - 1)
    xx = np.clip(((np.arange(x0, x1) + 0.5) * scale).astype(int), 0, w - 1)
    depth = depth_small[:, yy][:, :, xx]
    out[y0:y1, x0:x1] = label_contours(labels[y0:y1, x0:x1], depth, radius=self.config.contour_radius)
    return out


# --- tracker/segmentation.py: Segmenter.segment
def segment(self, images, silhouettes, prev_poses, frame: int) -> FrameSegmentation:
    """Segment every view of one frame (see the module docstring)."""
    if self.appearance is None and self.config.mode != "prior_only":
        raise RuntimeError("Segmenter.learn(first frame) must run before segment()")
    timer = StageTimer()
    with timer("prior"):
        sils = [np.asarray(s, bool) for s in silhouettes]
        pr = self.prior(sils, prev_poses, frame) if self.config.mode != "colour_only" else None
    timer.declare("appearance", "graphcut")
    labels = []
    for c, (img, fg) in enumerate(zip(images, sils)):
        with timer("appearance"):
            ys, xs = np.nonzero(fg)
            lik = self.appearance.likelihood_at(img, fg) if self.config.mode != "prior_only" else None
            prior_fg = None
            if pr is not None:
                prior_fg = bilinear_at(pr.prob[c], ys, xs, pr.scale)
        with timer("graphcut"):
            labels.append(segment_view(img, fg, prior_fg, lik, self.params))
    with timer("contours"):
        depths = self.model_depths(prev_poses)
        contours = [self._contours(lab, d) for lab, d in zip(labels, depths)]
    return FrameSegmentation(labels, contours, pr, timer.seconds)


# --- tracker/silhouette_refine.py: complete_silhouette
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
    if erode_px:
        model = cv2.erode(model.astype(np.uint8), np.ones((2 * erode_px + 1,) * 2, np.uint8)) > 0
    cand = model & ~sil
    if not cand.any():
        return sil.copy()
    # only the candidates' bounding box, with a margin wider than the blur's kernel radius
    # (OpenCV's 2 ceil(4 sigma) + 1 taps), so the values equal those of a whole-image blur
    ys, xs = np.nonzero(cand)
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


# --- tracker/silhouette_refine.py: refine_silhouette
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
    I = image.astype(np.float32)
    d = I - plate.astype(np.float32)
    s8 = sil.astype(np.uint8)
    inner = cv2.erode(s8, np.ones((3, 3), np.uint8)) > 0
    band = (cv2.dilate(s8, np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)) > 0) & ~inner
    if not grow:
        band &= sil
    ys, xs = np.nonzero(band)
    if sigma is None:
        sigma = background_noise_sigma(image, plate, sil)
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


# --- tracker/sift_matching.py: _sample
def _sample(img: np.ndarray, uv: np.ndarray, fill) -> np.ndarray:
    """Nearest-pixel lookup of ``img`` at ``uv (N, 2)``; ``fill`` outside the image."""
    H, W = img.shape[:2]
    c = np.rint(uv[:, 0]).astype(np.int64) if len(uv) else np.zeros(0, np.int64)
    r = np.rint(uv[:, 1]).astype(np.int64) if len(uv) else np.zeros(0, np.int64)
    ok = np.isfinite(uv).all(1) & (c >= 0) & (c < W) & (r >= 0) & (r < H)
    out = np.full((len(uv),) + img.shape[2:], fill, dtype=np.result_type(img.dtype, np.asarray(fill).dtype))
    out[ok] = img[r[ok], c[ok]]
    return out


# --- tracker/sift_matching.py: lift_to_mesh
def lift_to_mesh(
    camera,
    vertices: np.ndarray,
    faces: np.ndarray,
    keypoints: np.ndarray,
    raster: Raster | None = None,
    *,
    occluder_depth: np.ndarray | None = None,
    occluder_tol: float = 0.02,
    edge_px: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Mesh points under ``keypoints (K, 2)`` on the *visible* mesh of one person.

    The face is the z-buffer's front face at the keypoint's pixel (``raster`` of this mesh in
    this camera, computed if None); the barycentric coordinates are those of the exact sub-pixel
    keypoint in the face's projected triangle (screen space, clipped to the triangle).
    Keypoints are not lifted (face id -1) when their pixel shows no face of this mesh, when any
    pixel within ``edge_px`` is background (a depth discontinuity: unreliable), or when the
    other person's ``occluder_depth`` is in front there.

    Returns ``face_ids (K,)`` int (-1 = not lifted) and ``bary (K, 3)``.
    """
    V = np.asarray(vertices, np.float64)
    kp = np.asarray(keypoints, np.float64).reshape(-1, 2)
    if raster is None:
        raster = rasterize(camera, V, faces)
    fid = _sample(raster.face_id, kp, -1).astype(np.int64)
    if edge_px > 0:
        bg = (~raster.mask).astype(np.uint8)
        near_bg = cv2.dilate(bg, np.ones((2 * edge_px + 1,) * 2, np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=1)
        fid[_sample(near_bg, kp, 1) > 0] = -1
    if occluder_depth is not None:
        zk = _sample(raster.depth, kp, np.inf)
        oz = _sample(np.asarray(occluder_depth), kp, np.inf)
        fid[oz < zk - occluder_tol] = -1
    bary = np.zeros((len(kp), 3))
    ok = fid >= 0
    if ok.any():
        tri = camera.project(V[np.asarray(faces)[fid[ok]].reshape(-1)]).reshape(-1, 3, 2)
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        p = kp[ok]
        area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        area = np.where(np.abs(area) > 1e-12, area, 1e-12)
        w0 = ((b[:, 0] - p[:, 0]) * (c[:, 1] - p[:, 1]) - (b[:, 1] - p[:, 1]) * (c[:, 0] - p[:, 0])) / area
        w1 = ((c[:, 0] - p[:, 0]) * (a[:, 1] - p[:, 1]) - (c[:, 1] - p[:, 1]) * (a[:, 0] - p[:, 0])) / area
        w = np.clip(np.stack([w0, w1, 1.0 - w0 - w1], 1), 0.0, None)
        bary[ok] = w / np.maximum(w.sum(1, keepdims=True), 1e-12)
    return fid, bary


# --- tracker/texture_search.py: colour_cost
def colour_cost(vertex_batch: np.ndarray, normal_batch: np.ndarray, ids: np.ndarray, model: VertexColours, cameras,
                images, scene_depths, *, truncation: float = DEFAULT_TRUNCATION) -> tuple[np.ndarray, np.ndarray]:
    """The colour cost ``s`` (module docstring) of N poses of one person.

    ``vertex_batch (N, M, 3)`` / ``normal_batch (N, M, 3)``: positions and normals of the
    scored vertices ``ids (M,)`` in each pose; ``scene_depths`` per view (H, W) depth of the
    rest of the scene. Vertices the model has not seen are not scored.

    Returns ``cost (N,)`` (inf where no sample is visible) and ``count (N,)`` samples."""
    X = np.asarray(vertex_batch, np.float64)
    Nn = np.asarray(normal_batch, np.float64)
    known = model.known[ids]
    target = model.colours[ids]
    total = np.zeros(len(X))
    count = np.zeros(len(X))
    for v, cam in enumerate(cameras):
        iu, iv, ok = _pixels(cam, X)
        z = cam.depth(X.reshape(-1, 3)).reshape(X.shape[:2])
        ok &= known[None, :] & _facing(cam, X, Nn) & (z <= scene_depths[v][iv, iu] + VISIBLE_TOL_M)
        seen = np.asarray(images[v])[iv, iu, :3].astype(np.float64)  # index first: no full-size float copy
        e = np.minimum(np.abs(seen - target[None]).sum(-1), truncation)
        total += np.where(ok, e, 0.0).sum(1)
        count += ok.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cost = np.where(count > 0, total / np.maximum(count, 1), np.inf)
    return cost, count


# --- tracker/texture_search.py: search_rotation
def search_rotation(actor, pose: np.ndarray, dof: str, model: VertexColours, cameras, images, occluder_depths, *,
                    half_range_deg: float = 45.0, step_deg: float = 5.0, min_samples: int = 30,
                    truncation: float = DEFAULT_TRUNCATION) -> tuple[np.ndarray, dict]:
    """The pose with ``dof`` set to the colour cost's minimum over offsets in
    ``[-half_range_deg, half_range_deg]`` (``step_deg`` apart, clipped to the joint limits)
    around its value in ``pose``, refined by a parabola through the best offset and its two
    neighbours. Keeps ``pose`` when fewer than ``min_samples`` (view, vertex) samples are
    visible at it (a hidden head tells nothing).

    ``occluder_depths`` per view (H, W): the other person's depth. Returns the pose (a copy)
    and an info dict: ``offsets_deg``, ``costs``, ``samples`` (at the input pose),
    ``chosen_deg`` (0 when kept)."""
    pose = np.asarray(pose, np.float64)
    j = dof_index(dof)
    base = actor.skin(pose)
    moved = moved_vertices(actor, pose, dof, skinned=base)
    ids = np.where(moved)[0]
    static_faces = actor.faces[~moved[actor.faces].any(1)]
    scene = []
    for v, cam in enumerate(cameras):
        d = depth_map(cam, base, static_faces)
        if occluder_depths is not None and occluder_depths[v] is not None:
            d = np.minimum(d, occluder_depths[v])
        scene.append(d)
    offs = np.arange(-half_range_deg, half_range_deg + 1e-9, step_deg)
    vals = np.clip(pose[j] + np.deg2rad(offs), LOWER[j], UPPER[j])
    vals = np.unique(np.concatenate([[pose[j]], vals]))
    P = np.repeat(pose[None], len(vals), 0)
    P[:, j] = vals
    Vb = actor.skin(P)
    Nb = vertex_normals(Vb, actor.faces)[:, ids]
    cost, count = colour_cost(Vb[:, ids], Nb, ids, model, cameras, images, scene, truncation=truncation)
    i0 = int(np.argmin(np.abs(vals - pose[j])))
    info = {"offsets_deg": np.rad2deg(vals - pose[j]), "costs": cost, "samples": int(count[i0]), "chosen_deg": 0.0}
    if count[i0] < min_samples or not np.isfinite(cost).any():
        return pose.copy(), info
    b = int(np.argmin(cost))
    best = vals[b]
    if 0 < b < len(vals) - 1 and np.all(np.isfinite(cost[b - 1:b + 2])):
        x0, x1, x2 = vals[b - 1:b + 2]
        y0, y1, y2 = cost[b - 1:b + 2]
        den = (x0 - x1) * (x0 - x2) * (x1 - x2)
        a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
        bb = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
        if a > 0:
            best = float(np.clip(-bb / (2 * a), x0, x2))
    out = pose.copy()
    out[j] = best
    info["chosen_deg"] = float(np.rad2deg(best - pose[j]))
    return out, info


# --- tracker/pose_local.py: _build_terms
def _build_terms(actor, pose, cameras, conts, sift_terms, occluder_depths, cfg, max_dist, inc):
    V = actor.skin(pose)
    N = vertex_normals(V, actor.faces, inc)
    terms_c = []
    for v, cam in enumerate(cameras):
        px, cn, signed, tree = conts[v]
        if len(px) == 0:
            continue
        depth, x0, y0 = depth_crop(cam, V, actor.faces)
        occ = None if occluder_depths is None else occluder_depths[v]
        rim = rim_vertices(cam, V, actor.faces, N, depth, occluder_depth=occ, depth_origin=(x0, y0), **cfg.rim_kwargs)
        ids, tg, n = contour_matches(cam, V, rim, px, max_dist, normals=N, contour_normals=cn, signed=signed,
                                     max_angle_deg=cfg.max_angle_deg, tree=tree)
        if len(ids) == 0:
            continue
        if signed and cfg.contour_offset_px:
            tg = tg + cfg.contour_offset_px * n
        terms_c.append((v, ids, tg, n))
    return terms_c, sift_terms


# --- tracker/surface.py: rim_targets
def rim_targets(camera, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, contour: np.ndarray,
                config: SurfaceConfig, occluder_depth: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rim vertices of one view and their 3D targets: ``ids (M,)``, ``targets (M, 3)``
    (module docstring, steps 2-5). ``occluder_depth (H, W)``: the camera depth of the other
    persons (inf where none); a rim vertex, or its matched contour pixel, within
    ``occlusion_px`` of a pixel where another person is nearer than the vertex is dropped (step 4)."""
    cfg = config
    empty = (np.zeros(0, np.int64), np.zeros((0, 3)))
    contour = np.asarray(contour, np.float64).reshape(-1, 2)
    if len(contour) == 0:
        return empty
    depth, x0, y0 = depth_crop(camera, vertices, faces)  # inf outside the crop
    bnd = boundary_pixels(np.isfinite(depth)) + [x0, y0]
    if len(bnd) == 0:
        return empty
    uv = camera.project(vertices)
    z = camera.depth(vertices)
    h, w = depth.shape
    ui, vi = np.rint(uv[:, 0]).astype(np.int64) - x0, np.rint(uv[:, 1]).astype(np.int64) - y0
    inside = (z > 0) & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    zmin = _window_min(depth)  # the 3x3 minimum; the crop's edges replicate, as the map is inf beyond them
    vis = np.zeros(len(vertices), bool)
    vis[inside] = z[inside] <= zmin[vi[inside], ui[inside]] + cfg.visible_tol_m
    ray = vertices - camera.center
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    grazing = np.abs(np.einsum("ij,ij->i", ray, normals)) < cfg.rim_cos
    cand = np.nonzero(vis & grazing)[0]
    if len(cand) == 0:
        return empty
    dm, im = cKDTree(bnd).query(uv[cand])
    ok = dm <= cfg.rim_px
    cand, cm = cand[ok], bnd[im[ok]]
    dt, it = cKDTree(contour).query(cm)
    ok = dt <= cfg.max_match_px
    cand, cm, ct = cand[ok], cm[ok], contour[it[ok]]
    if occluder_depth is not None and cfg.occlusion_px > 0 and len(cand):
        r = int(cfg.occlusion_px)
        ok = ~((_window_min_at(occluder_depth, uv[cand], r) < z[cand]) | (_window_min_at(occluder_depth, ct, r) < z[cand]))
        cand, cm, ct = cand[ok], cm[ok], ct[ok]
    if len(cand) == 0:
        return empty
    off = ct - cm
    if cfg.normal_only:
        # projected normal: image motion of the vertex moved along its normal
        eps = 1e-3
        n2 = camera.project(vertices[cand] + eps * normals[cand]) - uv[cand]
        n2 /= np.maximum(np.linalg.norm(n2, axis=1, keepdims=True), 1e-12)
        s = np.einsum("ij,ij->i", off, n2)
        s = np.sign(s) * np.maximum(np.abs(s) - cfg.deadzone_px, 0.0)
        off = s[:, None] * n2
    else:
        L = np.linalg.norm(off, axis=1, keepdims=True)
        off = off * (np.maximum(L - cfg.deadzone_px, 0.0) / np.maximum(L, 1e-12))
    tgt = camera.unproject(uv[cand] + off, z[cand])
    d = tgt - vertices[cand]
    dn = np.linalg.norm(d, axis=1, keepdims=True)
    lim = cfg.max_offset_mm * 1e-3
    d = d * np.minimum(1.0, lim / np.maximum(dn, 1e-12))
    return cand, vertices[cand] + d


# --- tracker/surface.py: laplacian_solve
def laplacian_solve(L: sp.csr_matrix, V: np.ndarray, ids: np.ndarray, targets: np.ndarray, w_contour: float,
                    w_anchor: float) -> np.ndarray:
    """``V'`` minimising ``||L (V' - V)||^2 + w_contour sum ||V'_i - t_i||^2 + w_anchor ||V' - V||^2``
    (one constraint per row of ``ids``/``targets``; repeated ids add up)."""
    n = len(V)
    w = np.full(n, float(w_anchor))
    rhs = np.zeros((n, 3))
    if len(ids):
        np.add.at(w, ids, w_contour)
        np.add.at(rhs, ids, w_contour * (targets - V[ids]))
    A = (L.T @ L + sp.diags(w)).tocsc()
    # A is symmetric positive definite: a symmetric fill-reducing ordering and no pivoting
    # (1.5x faster than the default COLAMD on a 7460-vertex body, same solution to 1e-12)
    D = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}).solve(rhs)
    return V + D


# --- tracker/surface.py: refine_surface
def refine_surface(actor, pose: np.ndarray, cameras, contours, config: SurfaceConfig | None = None,
                   *, vertices: np.ndarray | None = None, info: dict | None = None,
                   occluders: list | None = None) -> np.ndarray:
    """Refined vertices ``(V, 3)`` of ``actor`` in ``pose`` (or of given skinned ``vertices``).

    contours: per view ``(N, 2)`` pixel coordinates (u, v) of this person's contour at the
    cameras' resolution (:func:`mhhi.tracker.contour.contour_pixels`, ``order="xy"``); an empty array
    for a view without contour. ``info`` (a dict) receives ``n_rim`` per iteration and
    ``n_unfolded``, the vertices whose displacement :func:`unfold` reduced. ``occluders``: the
    other persons' meshes ``[(vertices (V', 3), faces (F', 3)), ...]``, whose projections hide
    this person's outline (:func:`rim_targets`)."""
    cfg = config or SurfaceConfig()
    occ_depth = [None] * len(cameras)
    if occluders and cfg.occlusion_px > 0:  # the same for every iteration: once per view
        ov, of = join_meshes(occluders)
        occ_depth = [depth_map(cam, ov, of) for cam in cameras]
    V = np.asarray(actor.skin(np.asarray(pose, np.float64)) if vertices is None else vertices, np.float64)
    faces = actor.faces
    L = laplacian(V, faces, cfg.laplacian)
    cur = V
    ids_all, tg_all = [], []
    n_rim = []
    for _ in range(max(1, cfg.n_iterations)):
        normals = vertex_normals(cur, faces)
        ids_it, tg_it = [], []
        for cam, cont, occ in zip(cameras, contours, occ_depth):
            ids, tg = rim_targets(cam, cur, faces, normals, cont, cfg, occ)
            ids_it.append(ids)
            tg_it.append(tg)
        ids = np.concatenate(ids_it) if ids_it else np.zeros(0, np.int64)
        tg = np.concatenate(tg_it) if tg_it else np.zeros((0, 3))
        n_rim.append(len(ids))
        # a vertex re-detected in a later pass replaces its earlier constraints
        if ids_all:
            keep = ~np.isin(ids_all[-1], ids)
            ids_all, tg_all = [np.concatenate([ids_all[-1][keep], ids])], [np.concatenate([tg_all[-1][keep], tg])]
        else:
            ids_all, tg_all = [ids], [tg]
        cur = laplacian_solve(L, V, ids_all[0], tg_all[0], cfg.w_contour, cfg.w_anchor)
    cur, n_unfolded = unfold(V, cur, faces)
    if info is not None:
        info["n_rim"] = n_rim
        info["n_unfolded"] = n_unfolded
    return cur


# --- tracker/liu2011.py: Liu2011Tracker._surfaces
def _surfaces(self, poses, contours) -> list[np.ndarray]:
    """Stage 6: per person the surface refined towards its contours (``use_surface``), else
    the skinned pose."""
    cfg = self.config
    scfg = SurfaceConfig(w_contour=cfg.surface_w_contour, max_offset_mm=cfg.surface_max_offset_mm,
                         max_match_px=cfg.surface_max_match_px, n_iterations=cfg.surface_iterations,
                         occlusion_px=cfg.surface_occlusion_px)
    skinned = [a.skin(p) for a, p in zip(self.actors, poses)] if cfg.use_surface else []
    verts = []
    for k, actor in enumerate(self.actors):
        if cfg.use_surface:
            others = [(skinned[j], self.actors[j].faces) for j in range(len(self.actors)) if j != k]
            verts.append(refine_surface(actor, poses[k], self.cams,
                                        [c[0] if isinstance(c, tuple) else c for c in contours[k]], scfg,
                                        vertices=skinned[k], occluders=others or None))
        else:
            verts.append(actor.skin(poses[k]))
    return verts


# --- tracker/liu2011.py: Liu2011Tracker._depths
def _depths(self, verts) -> list[np.ndarray]:
    """Per view (2, H, W) depth of each person's mesh (inf = absent)."""
    return [np.stack([depth_map(cam, v, a.faces) for a, v in zip(self.actors, verts)]) for cam in self.cams]


# --- tracker/liu2011.py: Liu2011Tracker._sift_matches
def _sift_matches_old(self, k: int, c: int, cam, mask, obs: _Observation, depths_prev):
    """Person k's SIFT correspondences in view c: the previous frame's features lifted onto
    the previous estimate and matched (within 40 px at 324 px wide), then the key frame's
    (within ``sift_keyframe_px``)."""
    prev_mask = self._person_mask(k, self.labels_prev, self.sils_prev, c)
    faces = self.actors[k].faces
    raster = rasterize(cam, self.verts[k], faces)
    curr = select_features(obs.features[c], mask)
    max_px = 40.0 * cam.width / 324.0
    corr = sift_correspondences(cam, self.verts[k], faces, self.images_prev[c], prev_mask, obs.images[c], mask,
                                raster_prev=raster, occluder_depth_prev=depths_prev[c][1 - k], max_px=max_px,
                                features_prev=select_features(self.features_prev[c], prev_mask),
                                features_curr=curr)
    if self.keyframe is not None:
        key = keyframe_correspondences(cam, self.keyframe[k][c], self.verts[k], faces, curr, raster_prev=raster,
                                       max_px=self.config.sift_keyframe_px * cam.width / 324.0)
        corr = tuple(np.concatenate([a, b]) for a, b in zip(corr, key))
    return corr


def _sift_matches(self, k, c, cam, mask, obs, prev):
    """The old method takes the depth maps where the new one takes the previous z-buffers."""
    return _sift_matches_old(self, k, c, cam, mask, obs, prev.depths)


def _previous(self):
    """The old ``depth`` stage: full-size depth maps (the old :func:`_sift_matches`
    rasterises the previous estimate again)."""
    return _Previous(self._depths(self.verts), None)


def install(monkeypatch) -> None:
    """Put the full-image functions back into the tracker's modules."""
    import mhhi.tracker.contour_matching as cm
    import mhhi.tracker.liu2011 as liu
    import mhhi.tracker.pose_local as pl
    import mhhi.tracker.segmentation as seg
    import mhhi.tracker.sift_matching as sm
    import mhhi.tracker.surface as surf
    import mhhi.tracker.texture_search as ts

    for module, name, fn in ((cm, "_window_min_at", _window_min_at), (surf, "_window_min_at", _window_min_at),
                             (pl, "rim_vertices", rim_vertices), (pl, "_build_terms", _build_terms),
                             (surf, "rim_targets", rim_targets), (surf, "laplacian_solve", laplacian_solve),
                             (liu, "refine_surface", refine_surface),
                             (liu, "contour_normals_from_mask", contour_normals_from_mask),
                             (liu, "refine_silhouette", refine_silhouette),
                             (liu, "complete_silhouette", complete_silhouette), (liu, "search_rotation", search_rotation),
                             (ts, "colour_cost", colour_cost), (sm, "lift_to_mesh", lift_to_mesh),
                             (seg, "bilinear_at", bilinear_at), (seg.Segmenter, "segment", segment),
                             (seg.Segmenter, "_contours", _contours), (liu.Liu2011Tracker, "_depths", _depths),
                             (liu.Liu2011Tracker, "_previous", _previous),
                             (liu.Liu2011Tracker, "_surfaces", _surfaces),
                             (liu.Liu2011Tracker, "_sift_matches", _sift_matches)):
        monkeypatch.setattr(module, name, fn)
